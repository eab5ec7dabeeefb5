"""The paper's section 5.1 scenario, plant step 1e-4 s, with its three controllers."""

from __future__ import annotations

import numpy as np
import pytest

from fxst import Scenario, simulate
from fxst.controllers import ControllerError


def test_fixtc_accuracy_and_convergence(paper_runs):
    m = paper_runs["fixtc"].metrics
    print("FixTC accuracy (rad):", m.accuracy_rad, "convergence (s):", m.convergence_time_s)
    assert paper_runs["fixtc"].ok
    assert max(m.accuracy_rad) < 1e-8
    assert max(m.convergence_time_s) < 0.5


def test_baselines_bounded_and_settle(paper_runs):
    """PID settles to ~1e-2 rad (no gravity compensation), FiniteTC to ~1e-4 rad."""
    pid, fin = paper_runs["pid"], paper_runs["finitetc"]
    for r in (pid, fin):
        assert r.ok
        assert np.all(np.isfinite(r.trajectory.u))
        assert np.abs(r.trajectory.e).max() < 2.0  # never worse than the initial error
    print("PID accuracy:", pid.metrics.accuracy_rad, "FiniteTC:", fin.metrics.accuracy_rad)
    assert 1e-3 < max(pid.metrics.accuracy_rad) < 5e-2
    assert max(fin.metrics.accuracy_rad) < 1e-3
    assert max(fin.metrics.convergence_time_s) < 1.0
    # the ranking the paper reports: FixTC is the most accurate, PID the least
    acc = {k: max(r.metrics.accuracy_rad) for k, r in paper_runs.items()}
    assert acc["fixtc"] < acc["finitetc"] < acc["pid"]


def test_trajectory_contents(paper_runs):
    tr = paper_runs["fixtc"].trajectory
    k = len(tr.t)
    assert k == 50001 and tr.t[-1] == pytest.approx(5.0)
    for name in ("q", "v", "q_ref", "v_ref", "e", "u", "s", "eta_hat", "eta"):
        assert getattr(tr, name).shape == (k, 2), name
    np.testing.assert_allclose(tr.q[0], [1.5, 0.2])
    np.testing.assert_allclose(tr.v[0], [0.1, 0.1])
    np.testing.assert_allclose(tr.q_ref[:, 0], np.sin(3 * tr.t), atol=1e-12)
    np.testing.assert_allclose(tr.e, tr.q - tr.q_ref, atol=1e-12)
    # the observer follows the true lumped uncertainty, with the lag of a first-order filter
    # at kII = 10 1/s (η here moves at 3 rad/s with the reference, and chatters with u)
    late = tr.t > 1.0
    for j in range(2):
        assert np.corrcoef(tr.eta[late, j], tr.eta_hat[late, j])[0, 1] > 0.6
        assert np.abs(tr.eta[late, j] - tr.eta_hat[late, j]).max() < np.abs(tr.eta[late, j]).max()
    assert np.all(paper_runs["pid"].trajectory.s == 0)  # PID has no sliding variable


def test_deterministic():
    a = simulate(Scenario(duration_s=0.3)).trajectory
    b = simulate(Scenario(duration_s=0.3)).trajectory
    for name in a.ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_control_period_zero_order_hold():
    """A control period of 5 plant steps: one record (and one torque) per period."""
    r = simulate(Scenario(duration_s=1.0, control_period_s=5e-4))
    assert len(r.trajectory.t) == 2001
    assert np.diff(r.trajectory.t).max() == pytest.approx(5e-4)
    assert r.ok and max(r.metrics.accuracy_rad) < 1e-5


def test_ablation_options_change_the_law():
    base = simulate(Scenario(duration_s=0.5)).trajectory
    no_obs = simulate(Scenario(duration_s=0.5, gains={"observer": "false"})).trajectory
    assert np.all(no_obs.eta_hat == 0) and not np.allclose(base.u, no_obs.u)
    lin = simulate(Scenario(duration_s=0.5, gains={"surface": "linear",
                                                   "reaching": "super_twisting"}))
    assert lin.ok and not np.allclose(lin.trajectory.u, base.u)


def test_bad_gains_refused():
    with pytest.raises(ControllerError, match="unknown gain 'k9'"):
        simulate(Scenario(gains={"k9": 1}))
    with pytest.raises(ControllerError, match="must be > 0"):
        simulate(Scenario(gains={"ks1": -1}))
    with pytest.raises(ControllerError, match="not one of"):
        simulate(Scenario(gains={"reaching": "bang"}))


def test_diverging_run_is_marked_failed():
    r = simulate(Scenario(controller="pid", gains={"kp": 0, "kd": 0, "ki": 0}, duration_s=3.0,
                          v_max_rad_s=5.0))
    assert not r.ok and "diverged" in r.trajectory.failure
    assert r.trajectory.t[-1] < 3.0


def test_saturation_clips_and_is_reported(two_link):
    limit = 2000.0
    model = two_link.model.copy()
    model.effortLimit[:] = limit
    from fxst.robots.robot import Robot

    robot = Robot("two_link", two_link.urdf_path, model, two_link.package_dirs)
    r = simulate(Scenario(duration_s=1.0, saturate=True), robot)
    assert np.abs(r.trajectory.u).max() <= limit
    sat = r.metrics.saturated_time_s
    assert sat is not None and sat[0] > 0
    assert simulate(Scenario(duration_s=0.2)).metrics.saturated_time_s is None
