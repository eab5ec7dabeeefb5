"""The loop's parts together: one metric path whatever is recorded, bounded memory over long
horizons, a plug-in that exits, the recorded signals at t = 0."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from fxst import Scenario, simulate
from fxst.controllers.base import ControlOutput
from fxst.engine import run_batch
from fxst.errors import ScenarioError
from fxst.plants.perturbation import NO_PERTURBATION
from fxst.scenario import resolve


@pytest.mark.parametrize("controller", ["fixtc", "pid"])
def test_metrics_do_not_depend_on_what_is_recorded(two_link, controller):
    """The metrics of a run are identical (==) for record_every 1, 10 and 100 — before the
    one metric path, record_every=10 moved the chattering index from 301 to 18 N·m."""
    base = Scenario(controller=controller, duration_s=0.5)
    runs = {k: simulate(base.replace(record_every=k), two_link) for k in (1, 10, 100)}
    assert runs[1].metrics == runs[10].metrics == runs[100].metrics
    assert len(runs[10].trajectory.t) == 5000 // 10 + 1 and len(runs[100].trajectory.t) == 51
    np.testing.assert_array_equal(runs[10].trajectory.e, runs[1].trajectory.e[::10])


def test_observer_estimate_starts_at_zero(two_link):
    """FixTC's I&I observer starts at z(0) = −kII v(0), so η̂(0) = z + kII v = 0 (v0 ≠ 0 in the
    paper scenario; with z(0) = 0 it would be kII v0 = 1 rad/s²)."""
    r = simulate(Scenario(duration_s=0.01), two_link)
    assert r.scenario.v0 == (0.1, 0.1)
    np.testing.assert_array_equal(r.trajectory.eta_hat[0], [0.0, 0.0])
    assert np.abs(r.trajectory.eta_hat[1:]).max() > 0  # it does move afterwards


def test_long_horizons_do_not_grow_memory(two_link):
    """What depends on time alone (reference, d(t), perturbed inertials) is sampled in blocks:
    without a record, 40 s of simulated time need no more memory than 10 s."""
    base = Scenario(controller="ctc", dt_s=1e-3, perturbation=None)

    def peak(duration: float) -> int:
        run = resolve(base.replace(duration_s=duration), two_link)
        tracemalloc.start()
        res = run_batch(run)
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert res.failure == ("",)
        return top

    short, long = peak(10.0), peak(40.0)
    # the old engine sampled 80 001 stage times of d (1.3 MB) and of 2 links' inertials (12 MB)
    assert long < short + 256 * 1024, (short, long)


def test_a_record_that_cannot_fit_is_refused_before_the_run(two_link, monkeypatch):
    monkeypatch.setenv("FXST_MAX_RECORD_BYTES", str(10 * 2**20))
    with pytest.raises(ScenarioError, match=r"record_every \(fxst run --record-every\) >= \d+"):
        simulate(Scenario(duration_s=20.0), two_link)  # 200 001 ticks × 18 arrays × 8 B
    r = simulate(Scenario(duration_s=0.05, perturbation=NO_PERTURBATION), two_link)
    assert r.ok  # a small record fits


class ExitLaw:
    """A plug-in whose law calls sys.exit (an exit is a failure of that controller)."""

    name = "exit-law"

    def reset(self, nominal, q, v, e, de):
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        if t > 0.01:
            raise SystemExit(0)
        return ControlOutput(-100.0 * e - 20.0 * de)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


def test_a_law_that_exits_fails_its_run(two_link):
    res = run_batch(resolve(Scenario(duration_s=0.05), two_link), controller=ExitLaw())
    assert res.failure[0] == "controller 'exit-law' raised SystemExit: 0"
    assert res.t_fail_s[0] == pytest.approx(0.0101)
    assert np.isnan(res.metrics[0].accuracy_rad).all()


def test_huge_initial_state_prints_no_numpy_warning(two_link, recwarn):
    r = simulate(Scenario(duration_s=0.01, x0=(1e300, 0.0)), two_link)
    assert not r.ok and r.trajectory.failure
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_a_batch_keeps_no_record_so_a_long_sweep_is_not_refused(two_link, monkeypatch):
    """The record check is the single run's (its record_every); a batch that records nothing
    is not refused for a horizon whose trajectory would not fit."""
    monkeypatch.setenv("FXST_MAX_RECORD_BYTES", str(2**20))
    long = Scenario(duration_s=20.0)
    run = resolve(long, two_link)  # a batch's resolve: no record check
    assert run.n_ticks == 200_000
    with pytest.raises(ScenarioError, match="record_every"):
        resolve(long, two_link, check_record=True)
    with pytest.raises(ScenarioError, match="record_every"):
        run_batch(run, record_every=1)  # the engine checks what it is asked to keep
