"""The batched engine on scenarios: ``N`` runs that differ only in their initial state, in
lock-step through one call of :func:`fxst.loop.run_loop` (plant and nominal dynamics through
Pinocchio's ``ModelPool`` batch calls), with metrics accumulated online.

:func:`simulate_batch` is to a batch what :func:`fxst.simulate` is to one run: each column's
metrics are those ``simulate`` gives for the same scenario, to rounding (tested).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fxst.controllers.base import get_controller
from fxst.loop import run_loop
from fxst.metrics import Metrics
from fxst.robot import Robot
from fxst.running_metrics import RunningMetrics
from fxst.scenario import Scenario

__all__ = ["BatchResult", "simulate_batch", "batch_key"]


@dataclass(frozen=True)
class BatchResult:
    """``N`` runs simulated together.

    Attributes:
        metrics: per run (online, at every control tick; NaN for a failed run).
        failure: per run, "" or the reason it failed; ``t_fail_s`` its time (s, NaN if none).
        e0: initial tracking error ``q0 ⊖ q_ref(0)`` (rad), ``(N, nv)``.
        t: recorded times (s), ``(K,)``; ``trajectory`` the recorded arrays ``(K, n, N)``
            (``q, v, e, u, ...``); both empty unless ``record_every`` was given.
        wall_time_s: wall time of the whole batch (s).
    """

    metrics: tuple[Metrics, ...]
    failure: tuple[str, ...]
    t_fail_s: np.ndarray
    e0: np.ndarray
    t: np.ndarray
    trajectory: dict[str, np.ndarray]
    wall_time_s: float


def batch_key(s: Scenario) -> str:
    """What runs must share to be batched: the scenario without its initial state (JSON)."""
    import json

    d = s.to_dict()
    d.pop("x0", None)
    d.pop("v0", None)
    return json.dumps(d, sort_keys=True, default=str)


def simulate_batch(scenarios: Sequence[Scenario], robot: Robot, threads: int | None = None,
                   record_every: int | None = None, backend: str = "auto",
                   progress: Callable[[float], None] | None = None) -> BatchResult:
    """Simulate resolved scenarios that differ only in ``x0`` / ``v0``, as one batch.

    Args:
        scenarios: resolved (:func:`fxst.scenario.resolve`) scenarios of ``robot``.
        threads: OpenMP threads of the batch calls (default: the cores this process may use).
        record_every: keep every k-th control tick of the trajectories (None: keep none).
        backend: as :func:`fxst.loop.run_loop` (``"auto"``: ``ModelPool`` calls for ``N > 1``).
        progress: called now and then with the fraction of the batch done since the last
            call (summing to 1).

    Raises:
        ValueError: the scenarios differ in more than their initial state.
    """
    if not scenarios:
        raise ValueError("simulate_batch needs at least one scenario")
    s0 = scenarios[0]
    key = batch_key(s0)
    if any(batch_key(s) != key for s in scenarios[1:]):
        raise ValueError("a batch holds runs that differ only in x0 and v0; split the others")
    n, nv = len(scenarios), robot.nv
    controller = get_controller(s0.controller)(**s0.gains)
    if getattr(s0, "sensors", None) is not None:  # as fxst.simulate does
        from fxst.sensors import Measured

        controller = Measured(controller, s0.sensors)
    running = RunningMetrics(nv, n, s0.duration_s, s0.convergence_tol_rad,
                             s0.accuracy_window_fraction)
    e0 = np.full((nv, n), np.nan)  # NaN if the loop never ticks (the controller's reset failed)
    n_ticks = int(round(s0.duration_s / s0.control_period_s))
    step = max(1, n_ticks // 100)
    done = [0]

    def on_tick(k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        running.update(k, t, e, u)
        if k == 0:
            e0[:] = e
        if progress is not None and k and (k % step == 0 or k == n_ticks):
            progress((k - done[0]) / n_ticks)
            done[0] = k

    x0 = np.array([s.x0 for s in scenarios], dtype=float).T
    v0 = np.array([s.v0 for s in scenarios], dtype=float).T
    t0 = time.perf_counter()
    raw = run_loop(robot.model, controller, s0.reference, s0.perturbation, s0.disturbance,
                   x0, v0, s0.duration_s, s0.dt_s, s0.control_period_s,
                   record_every=record_every or 1, v_max=s0.v_max_rad_s,
                   effort_limit=np.array(robot.model.effortLimit) if s0.saturate else None,
                   record=record_every is not None, on_tick=on_tick, backend=backend,
                   threads=threads)
    wall = time.perf_counter() - t0
    if progress is not None and done[0] < n_ticks:
        progress((n_ticks - done[0]) / n_ticks)
    nan = tuple([float("nan")] * nv)
    metrics = []
    for j in range(n):
        if raw.failed[j]:
            metrics.append(Metrics(nan, nan, nan, nan, nan, s0.convergence_tol_rad,
                                   s0.accuracy_window_fraction,
                                   nan if s0.saturate else None))
        else:
            sat = raw.saturated_s[:, j] if raw.saturated_s is not None else None
            metrics.append(running.metrics(j, sat))
    return BatchResult(tuple(metrics), raw.failed, raw.t_fail, e0.T.copy(), raw.t,
                       raw.arrays if record_every is not None else {}, wall)
