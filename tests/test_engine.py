"""The batched engine: Pinocchio's ModelPool calls, a batch of N runs = N single runs, frozen
diverging runs, online metrics = the metrics of a recorded trajectory.

Both paths run ABA in the WORLD convention (``pin.aba(..., Convention.WORLD)`` for one run,
``pin.abaInParallel`` for a batch), so "the same Pinocchio calls" holds and the tolerance is
1e-12 (relative to each signal's magnitude).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from fxst import Scenario, simulate
from fxst.controllers.base import ControlOutput
from fxst.engine import Backend, run_batch
from fxst.measures.metrics import Metrics, compute_metrics
from fxst.measures.running_metrics import RunningMetrics
from fxst.robots.dynamics import PoolDynamics
from fxst.scenario import resolve
from fxst.sweep.batch import simulate_batch

X0S = [(1.5, 0.2), (-1.0, 2.0), (0.3, -2.4), (2.0, 2.5), (-2.0, -2.5)]
METRICS = tuple(f.name for f in dataclasses.fields(Metrics)
                if f.name not in ("convergence_tol_rad", "accuracy_window_fraction"))


def close(a, b, tol=1e-12):
    """``|a − b| ≤ tol · max(1, |a|)`` element-wise (NaN = NaN, inf = inf)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    np.testing.assert_allclose(a, b, rtol=0, atol=tol * max(1.0, float(np.nanmax(
        np.where(np.isfinite(a), np.abs(a), 0.0), initial=0.0))), equal_nan=True)


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    n = 37
    return (rng.uniform(-np.pi, np.pi, (2, n)), rng.uniform(-5, 5, (2, n)),
            rng.uniform(-50, 50, (2, n)))


def test_pool_calls_are_pin_calls_column_by_column(two_link, states):
    q, v, tau = states
    model, data = two_link.model, two_link.model.createData()
    pool = PoolDynamics(model, threads=2)
    a = pool.aba(q, v, tau)
    r = pool.rnea(q, v, a)
    assert a.shape == r.shape == (2, q.shape[1])
    world = pin.Convention.WORLD
    for j in range(q.shape[1]):
        np.testing.assert_array_equal(a[:, j], pin.aba(model, data, q[:, j], v[:, j], tau[:, j],
                                                       world))
        np.testing.assert_array_equal(r[:, j], pin.rnea(model, data, q[:, j], v[:, j], a[:, j]))
    close(r, tau, 1e-11)  # RNEA inverts ABA
    # pin.aba's default LOCAL convention agrees only to rounding
    local = np.stack([pin.aba(model, data, q[:, j], v[:, j], tau[:, j])
                      for j in range(q.shape[1])], axis=1)
    close(local, a, 1e-12)


def test_pool_keeps_column_shape_for_one_run(two_link, states):
    q, v, tau = (x[:, :1] for x in states)
    pool = PoolDynamics(two_link.model, threads=1)
    assert pool.aba(q, v, tau).shape == (2, 1) and pool.rnea(q, v, tau).shape == (2, 1)


def test_sync_inertias_reaches_every_thread_model(two_link, states):
    q, v, tau = (x[:, :8] for x in states)
    plant = pin.Model(two_link.model)
    pool = PoolDynamics(plant, threads=2)  # thread 0 computes columns 0-3, thread 1 4-7
    live = plant.inertias[2]
    live.mass = 1.7 * live.mass
    live.inertia = 1.3 * live.inertia
    data = plant.createData()
    expected = np.stack([pin.aba(plant, data, q[:, j], v[:, j], tau[:, j],
                                 pin.Convention.WORLD) for j in range(8)], axis=1)
    stale = pool.aba(q, v, tau)
    assert np.all(np.abs(stale - expected).max(axis=0) > 1e-6)  # the pool has its own copies
    pool.sync_inertias([2])
    np.testing.assert_array_equal(pool.aba(q, v, tau), expected)


def _scenarios(robot, controller, duration=0.4, **kw):
    return [resolve(Scenario(controller=controller, duration_s=duration, x0=x, **kw),
                    robot).scenario for x in X0S]


def _assert_same_run(batch, j, single):
    for key in ("q", "v", "e", "u", "s", "eta_hat", "eta"):
        close(batch.trajectory[key][:, :, j], getattr(single.trajectory, key))
    close(batch.t, single.trajectory.t)
    for name in METRICS:
        got, want = getattr(batch.metrics[j], name), getattr(single.metrics, name)
        if want is None:
            assert got is None
        else:
            close(got, want)


# 2 threads only on a short run: OpenMP threads spin-wait, and on a machine busy with other
# work every parallel call of a small batch can then cost milliseconds
@pytest.mark.parametrize("controller,threads,duration", [
    ("fixtc", 1, 0.4), ("finitetc", 1, 0.4), ("pid", 1, 0.4), ("fixtc", 2, 0.03)])
def test_batch_equals_single_runs(two_link, controller, threads, duration):
    """5 runs in lock-step (ModelPool) = the same 5 runs one by one (pin.aba)."""
    scenarios = _scenarios(two_link, controller, duration=duration)
    batch = simulate_batch(scenarios, two_link, threads=threads, record_every=1)
    assert batch.failure == ("",) * len(X0S)
    for j, s in enumerate(scenarios):
        single = simulate(s, two_link)
        assert single.ok
        _assert_same_run(batch, j, single)
        close(batch.e0[j], single.trajectory.e[0])


def test_batch_equals_single_runs_under_saturation(two_link):
    """Clipped torques: FixTC's observer then calls the nominal ABA (pool vs pin.aba)."""
    model = pin.Model(two_link.model)
    model.effortLimit = np.array([150.0, 40.0])
    robot = dataclasses.replace(two_link, model=model)
    scenarios = _scenarios(robot, "fixtc", duration=0.3, saturate=True)
    batch = simulate_batch(scenarios, robot, threads=1, record_every=1)
    clipped = 0.0
    for j, s in enumerate(scenarios):
        single = simulate(s, robot)
        _assert_same_run(batch, j, single)
        clipped += sum(single.metrics.saturated_time_s)
    assert clipped > 0.01  # saturation did happen


def test_pool_backend_with_one_run_is_the_serial_path(two_link):
    run = resolve(Scenario(duration_s=0.2), two_link)
    out = {b: run_batch(run, backend=Backend(b, 1), record_every=1) for b in ("serial", "pool")}
    for key in ("q", "v", "u", "eta"):
        np.testing.assert_array_equal(out["pool"].arrays[key], out["serial"].arrays[key])
    assert out["pool"].metrics == out["serial"].metrics


class NaNAfter:
    """A PD law whose column 1 returns a NaN torque from t = 0.05 s on (a broken controller)."""

    name = "nan-after"

    def reset(self, nominal, q, v, e, de):
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        u = -400.0 * e - 40.0 * de
        if t >= 0.05:
            u[:, 1] = np.nan
        return ControlOutput(u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


def test_diverging_runs_are_frozen_and_the_others_go_on(two_link):
    base = _scenarios(two_link, "fixtc", duration=0.3)[:3]
    fast = base[1].replace(v0=(2.0e4, 0.0))  # |v| > v_max = 1e4 rad/s from the start
    scenarios = [base[0], fast, base[2]]
    batch = simulate_batch(scenarios, two_link, threads=1, record_every=1)
    assert batch.failure[0] == batch.failure[2] == ""
    assert batch.failure[1].startswith("state diverged")
    # diverged over the first period: frozen at the state of t = 0 and stamped with its time
    assert batch.t_fail_s[1] == 0.0
    assert np.isnan(batch.t_fail_s[[0, 2]]).all()
    assert all(np.isnan(x) for x in batch.metrics[1].accuracy_rad)
    q = batch.trajectory["q"][:, :, 1]
    assert np.all(q[1:] == q[0])  # frozen at its last good state
    for j in (0, 2):
        _assert_same_run(batch, j, simulate(scenarios[j], two_link))

    # a non-finite torque in one column: that column fails, the others run to the end
    s = base[0]
    raw = run_batch(resolve(s, two_link), controller=NaNAfter(),
                    x0=np.array([x.x0 for x in base]).T, v0=np.array([x.v0 for x in base]).T,
                    backend=Backend(threads=1), record_every=1)
    assert raw.failure[0] == raw.failure[2] == ""
    assert "non-finite torque" in raw.failure[1] and raw.t_fail_s[1] == pytest.approx(0.05)
    assert raw.t[-1] == pytest.approx(s.duration_s)
    assert np.isfinite(raw.arrays["q"]).all()


def test_running_metrics_equal_compute_metrics():
    rng = np.random.default_rng(3)
    dt, n_ticks, nv, n = 1e-3, 1000, 3, 4
    t = np.arange(n_ticks + 1) * dt
    e = 1e-2 * np.exp(-5 * t)[:, None, None] * rng.normal(size=(1, nv, n))
    e[-1, 0, 1] = 1.0     # over the tolerance at the last tick: convergence time inf
    e[:, 2, 2] = 0.0      # never over: convergence time 0
    u = rng.normal(size=(n_ticks + 1, nv, n)) * 30
    rm = RunningMetrics(nv, n, t[-1], tol=1e-3, window=0.3)
    for k in range(n_ticks + 1):
        rm.update(k, t[k], e[k], u[k])
    for j in range(n):
        want = compute_metrics(t, e[:, :, j], u[:, :, j], 1e-3, 0.3)
        got = rm.metrics(j)
        for name in METRICS[:-1]:
            close(getattr(got, name), getattr(want, name))
    assert rm.metrics(1).convergence_time_s[0] == np.inf
    assert rm.metrics(2).convergence_time_s[2] == 0.0
