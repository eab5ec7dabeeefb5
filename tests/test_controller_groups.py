"""Several controllers stepping one plant (:class:`fxst.loop.driver.ControllerGroups`): each
run's numbers are those of its controller's runs alone, bit for bit — metrics, failures (their
text, time and kind), initial errors and every recorded signal — with groups of columns that are
not contiguous, a controller whose law raises on some columns, one whose torque is not finite,
one that diverges, a sensor and a saturation; a controller refusing its runs in ``reset`` fails
(or raises) as alone and the others keep their numbers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fxst import Scenario, load_robot
from fxst.controllers import registry
from fxst.controllers.base import ControlOutput
from fxst.errors import ControllerError
from fxst.loop.driver import ControllerGroups
from fxst.loop.failures import CONTROLLER_ERROR, ControllerRefusal
from fxst.plants.sensors import SensorModel
from fxst.sweep.batch import loop_key, simulate_batch
from fxst.sweep.execute import ChunkTask, run_task


class Breaks:
    """Computed torque that breaks at t >= 0.01 s on the runs starting with q1 > 1 rad: its
    law raises (``mode="law"``), its torque is NaN (``"nan"``, :class:`BreaksNaN`) or huge
    (``"huge"``, :class:`BreaksHuge`: the state diverges)."""

    name = "breaks"
    mode = "law"

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return (q[:1] > 1.0).astype(float)  # (1, N): the flag, column-wise

    def law(self, t, q, v, e, de, a_ref, x):
        bad = (x[0] > 0.5) & (t >= 0.01)
        if self.mode == "law" and bad.any():
            raise np.linalg.LinAlgError("Singular matrix")
        a = a_ref - 400.0 * e - 40.0 * de
        u = self.nominal.rnea(q, v, a)
        u = np.where(bad, np.nan if self.mode == "nan" else 1e9, u) if self.mode != "law" else u
        return ControlOutput(u, a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        return np.zeros_like(x)


class BreaksNaN(Breaks):
    name, mode = "breaks_nan", "nan"


class BreaksHuge(Breaks):
    name, mode = "breaks_huge", "huge"


class Refuses(Breaks):
    """Refuses every state in ``reset``."""

    name = "refuses"

    def reset(self, nominal, q, v, e, de):
        raise ControllerError("refuses drives no arm")


@pytest.fixture()
def breaks(monkeypatch):
    for cls in (Breaks, BreaksNaN, BreaksHuge):
        monkeypatch.setitem(registry._REGISTRY, cls.name, cls)
    monkeypatch.setitem(registry._REGISTRY, "refuses", Refuses)


X0 = [(1.5, 0.2), (-1.0, 2.0), (0.3, -2.4), (1.2, 0.5), (-2.0, -2.5)]


def _runs(base: Scenario, controllers: list[tuple[str, dict]], blocks: bool = False
          ) -> list[Scenario]:
    """The runs of each controller, interleaved (run j of controller i at column
    ``j * len(controllers) + i``: no group is consecutive) or in ``blocks`` (controller i's
    runs at ``i * len(X0) …``: each group consecutive)."""
    if blocks:
        return [base.replace(controller=name, gains=gains, x0=x0)
                for name, gains in controllers for x0 in X0]
    return [base.replace(controller=name, gains=gains, x0=x0)
            for x0 in X0 for name, gains in controllers]


def _cols(i: int, n_ctrl: int, blocks: bool) -> list[int]:
    """The columns of controller ``i`` of ``n_ctrl`` in :func:`_runs`'s layout."""
    return (list(range(i * len(X0), (i + 1) * len(X0))) if blocks
            else list(range(i, len(X0) * n_ctrl, n_ctrl)))


def _assert_same(part, alone) -> None:
    assert part.metrics == alone.metrics
    assert part.failure == alone.failure and part.failure_kind == alone.failure_kind
    assert np.array_equal(part.t_fail_s, alone.t_fail_s, equal_nan=True)
    assert np.array_equal(part.e0, alone.e0, equal_nan=True)
    assert part.trajectory.keys() == alone.trajectory.keys()
    for k, arr in alone.trajectory.items():
        assert np.array_equal(part.trajectory[k][: len(arr)], arr, equal_nan=True), k


def _columns(result, cols):
    """The runs ``cols`` of a batch's result, as a result of their own."""
    return dataclasses.replace(
        result, metrics=tuple(result.metrics[j] for j in cols),
        failure=tuple(result.failure[j] for j in cols),
        failure_kind=tuple(result.failure_kind[j] for j in cols),
        t_fail_s=result.t_fail_s[cols], e0=result.e0[cols],
        trajectory={k: a[..., cols] for k, a in result.trajectory.items()})


@pytest.mark.parametrize("blocks", [False, True], ids=["interleaved", "blocks"])
@pytest.mark.parametrize("setting", ["ideal", "saturated", "sensors"])
def test_each_controller_of_a_batch_equals_its_runs_alone(breaks, setting, blocks):
    robot = load_robot("two_link")
    base = Scenario(robot="two_link", duration_s=0.03, dt_s=2e-4, v_max_rad_s=200.0,
                    saturate=setting == "saturated",
                    sensors=SensorModel(q_noise_rad=1e-3, seed=3) if setting == "sensors"
                    else None)
    controllers = [("fixtc", {}), ("breaks", {}), ("pid", {}),
                   ("breaks_nan", {}), ("fixtc", {"ks1": 300.0}),
                   ("breaks_huge", {}), ("ctc", {})]
    runs = _runs(base, controllers, blocks)
    assert len({loop_key(s) for s in runs}) == 1  # one loop: the controllers share it
    batch = simulate_batch(runs, robot, threads=1, record_every=3)
    kinds = set()
    for i in range(len(controllers)):
        cols = _cols(i, len(controllers), blocks)
        alone = simulate_batch([runs[j] for j in cols], robot, threads=1, record_every=3,
                               backend="pool")
        _assert_same(_columns(batch, cols), alone)
        kinds |= set(alone.failure_kind)
    # the failures did happen (a huge torque clipped at the limits does not diverge)
    assert {CONTROLLER_ERROR, ""} <= kinds
    assert ("diverged" in kinds) == (setting != "saturated")
    # the controllers do differ: one state under each gives other torques (saturated at the
    # limits from these far states, they are all the limits)
    u = batch.trajectory["u"]
    first = [_cols(i, len(controllers), blocks)[0] for i in (0, 2, 4, 6)]
    assert setting == "saturated" or all(not np.array_equal(u[..., first[i]], u[..., first[j]])
                                         for i, j in ((0, 1), (0, 2), (1, 3)))


def test_a_controller_refusing_in_a_batch_fails_alone(breaks):
    robot = load_robot("two_link")
    base = Scenario(robot="two_link", duration_s=0.02, dt_s=2e-4)
    runs = _runs(base, [("pid", {}), ("refuses", {}), ("ctc", {})])
    task = ChunkTask(0, robot, tuple(runs), refusal_fails=True)
    _, res = run_task(task)
    for i in (0, 2):
        cols = list(range(i, len(runs), 3))
        _assert_same(_columns(res, cols), simulate_batch([runs[j] for j in cols], robot, 1))
    refused = [res.failure[j] for j in range(1, len(runs), 3)]
    assert all(f == "controller 'refuses' cannot run: refuses drives no arm" for f in refused)
    with pytest.raises(ControllerRefusal, match="'refuses' cannot run"):  # a sweep: bad input
        run_task(dataclasses.replace(task, refusal_fails=False))


def test_controller_groups_must_cover_each_column_once():
    from fxst.controllers.pid import PID

    for cols in (((0, 1), (1, 2)), ((0,), (2,)), ((1, 0), (2,)), ((0, 1, 2), ())):
        with pytest.raises(ValueError, match="are not the columns 0..2 once each"):
            ControllerGroups((PID(), PID()), cols).check(3)
    ControllerGroups((PID(), PID()), ((0, 2), (1,))).check(3)


def test_a_recorder_of_some_signals_keeps_their_values_and_computes_no_other(monkeypatch):
    """A batch recording ``q, v, q_ref`` only (the bench's rows) keeps those arrays as a full
    record has them, keeps nothing else, sizes its memory by them, and never asks for the
    nominal ``aba`` of ``η``; an unknown signal is a bug (ValueError)."""
    from fxst.loop import recorder
    from fxst.robots.dynamics import PoolDynamics

    robot = load_robot("two_link")
    runs = _runs(Scenario(robot="two_link", duration_s=0.02, dt_s=2e-4, saturate=True),
                 [("pid", {}), ("ctc", {})])
    full = simulate_batch(runs, robot, threads=1, record_every=2)
    calls = []
    aba = PoolDynamics.aba
    monkeypatch.setattr(PoolDynamics, "aba", lambda self, *a: calls.append(1) or aba(self, *a))
    some = simulate_batch(runs, robot, threads=1, record_every=2,
                          record_signals=("v", "q", "q_ref"))
    n_plant_calls = len(calls)
    calls.clear()
    simulate_batch(runs, robot, threads=1, record_every=2)
    assert len(calls) > n_plant_calls  # the full record computes aba_nominal for η
    assert tuple(some.trajectory) == ("q", "v", "q_ref")
    for k, arr in some.trajectory.items():
        assert np.array_equal(arr, full.trajectory[k]), k
    assert some.metrics == full.metrics
    args = (100, 2, 7, 7, 4)
    assert recorder.record_bytes(*args, ("q", "v")) < recorder.record_bytes(*args)
    with pytest.raises(ValueError, match=r"\['tau'\] are not among"):
        recorder.Recorder(2, 2, 1, 10, 1, ("q", "tau"))
