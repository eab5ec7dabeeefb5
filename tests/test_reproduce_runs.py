"""``fxst.reproduce.runs.run_many``: runs sharing a loop simulated as one batch, each result
that of its run alone, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fxst import Scenario, simulate
from fxst.loop.recorder import record_bytes
from fxst.plants.disturbance import Disturbance, DisturbanceTerm
from fxst.reproduce import runs
from fxst.reproduce.runs import loop_batches, run_many


def _mixed(duration: float) -> list[Scenario]:
    """Runs of one loop (three controllers, two initial states, a diverging start, another
    disturbance) among two of their own (another step, another horizon)."""
    base = Scenario(duration_s=duration)
    return [base.replace(controller="pid"),
            base.replace(dt_s=5e-5, control_period_s=5e-5),  # another loop
            base.replace(controller="finitetc", x0=(0.5, 2.5)),
            base.replace(v0=(2.0e4, 0.0)),  # |v| > v_max: fails at t = 0
            base.replace(controller="fixtc", disturbance=Disturbance(
                (DisturbanceTerm(2.0, 1.0), DisturbanceTerm(1.0, 2.0)), "test")),
            base.replace(duration_s=duration / 2),  # another loop
            base.replace(controller="fixtc", x0=(-1.5, -2.5))]


def _same(a, b) -> bool:
    """The two results' scenario, failure, metrics and every recorded signal, bit for bit."""
    ta, tb = a.trajectory, b.trajectory
    fields = [f.name for f in dataclasses.fields(ta) if isinstance(getattr(ta, f.name),
                                                                np.ndarray)]
    return (a.scenario == b.scenario and ta.failure == tb.failure
            and repr(a.metrics) == repr(b.metrics) and list(ta.joint_names) == list(tb.joint_names)
            and all(np.array_equal(getattr(ta, k), getattr(tb, k), equal_nan=True)
                    for k in fields))


def test_runs_of_one_loop_are_one_batch_dearest_first():
    scen = _mixed(0.2)
    batches = loop_batches(scen)
    assert sorted(i for b in batches for i in b) == list(range(len(scen)))
    assert batches[0] == [0, 2, 3, 4, 6]
    assert sorted(batches[1:]) == [[1], [5]] and batches[1] == [1]  # 4000 plant steps > 1000
    # two workers: the loop in two near-equal parts, so that both have work
    assert loop_batches(scen, workers=2) == [[3, 4, 6], [0, 2], [1], [5]]
    assert loop_batches(scen[:1], workers=2) == [[0]] and loop_batches([], workers=2) == []
    assert run_many([], workers=2) == []


def test_a_batch_is_split_at_its_record_budget(monkeypatch):
    scen = _mixed(0.2)
    one = loop_batches([scen[0]])
    assert one == [[0]]
    per_run = record_bytes(2000, 1, 2, 2, 1)  # 0.2 s at 1e-4 s: 2000 ticks, every signal
    monkeypatch.setattr(runs, "MAX_BATCH_RECORD_BYTES", 2 * per_run + per_run // 2)
    batches = loop_batches(scen)
    loop = [b for b in batches if set(b) <= {0, 2, 3, 4, 6}]
    assert sorted(len(b) for b in loop) == [1, 2, 2]  # five runs, two at most: three parts
    assert sorted(i for b in batches for i in b) == list(range(len(scen)))


@pytest.mark.parametrize("workers", [1, 2])
def test_each_run_is_its_run_alone(workers):
    """In this process and in worker processes: each result as ``fxst.simulate`` gives it
    (the diverging run too), in the order given."""
    scen = _mixed(0.15)
    got = run_many(scen, workers=workers, progress=False)
    assert got[3].trajectory.failure.startswith("state diverged")
    assert got[0].ok and got[6].ok
    for s, r in zip(scen, got, strict=True):
        assert _same(r, simulate(s))
