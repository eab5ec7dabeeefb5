"""The batched engine on scenarios: ``N`` runs that differ only in their initial state, in
lock-step through one call of :func:`fxst.engine.run_batch` (plant and nominal dynamics through
Pinocchio's ``ModelPool`` batch calls), with metrics accumulated online.

:func:`simulate_batch` is to a batch what :func:`fxst.simulate` is to one run: each column's
metrics are those ``simulate`` gives for the same scenario, bit for bit (tested).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fxst.engine import run_batch
from fxst.errors import ScenarioError
from fxst.metrics import Metrics
from fxst.robot import Robot
from fxst.scenario import Scenario, resolve

__all__ = ["BatchResult", "simulate_batch", "batch_key"]


@dataclass(frozen=True)
class BatchResult:
    """``N`` runs simulated together.

    Attributes:
        metrics: per run (online, at every control tick; NaN for a failed run).
        failure: per run, "" or the reason it failed; ``t_fail_s`` its time (s, NaN if none).
        failure_kind: per run, "" or one of :data:`fxst.failures.FAILURE_KINDS`.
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
    failure_kind: tuple[str, ...]


def batch_key(s: Scenario) -> str:
    """What runs must share to be batched: the scenario without its initial state (JSON)."""
    d = s.to_dict()
    d.pop("x0", None)
    d.pop("v0", None)
    return json.dumps(d, sort_keys=True, default=str)


def simulate_batch(scenarios: Sequence[Scenario], robot: Robot, threads: int | None = None,
                   record_every: int | None = None, backend: str = "auto",
                   progress: Callable[[float], None] | None = None) -> BatchResult:
    """Simulate scenarios of ``robot`` that differ only in ``x0`` / ``v0``, as one batch.

    Args:
        scenarios: scenarios of ``robot`` (resolved or not: the first is resolved once).
        threads: OpenMP threads of the batch calls (default: the cores this process may use).
        record_every: keep every k-th control tick of the trajectories (None: keep none).
        backend: as :func:`fxst.engine.run_batch` (``"auto"``: ``ModelPool`` calls for N > 1).
        progress: called now and then with the fraction of the batch done since the last
            call (summing to 1).

    Raises:
        ScenarioError: no scenario, or scenarios that differ in more than their initial state.
    """
    if not scenarios:
        raise ScenarioError("simulate_batch needs at least one scenario")
    run = resolve(scenarios[0], robot)
    full = [run.scenario] + [s if _is_resolved(s) else resolve(s, robot).scenario
                             for s in scenarios[1:]]
    key = batch_key(run.scenario)
    if any(batch_key(s) != key for s in full[1:]):
        raise ScenarioError("a batch holds runs that differ only in x0 and v0; split the others")
    n_ticks = run.n_ticks
    step = max(1, n_ticks // 100)
    done = [0]

    def on_tick(k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        if k and (k % step == 0 or k == n_ticks):
            assert progress is not None
            progress((k - done[0]) / n_ticks)
            done[0] = k

    x0 = np.array([s.x0 for s in full], dtype=float).T
    v0 = np.array([s.v0 for s in full], dtype=float).T
    t0 = time.perf_counter()
    res = run_batch(run, x0=x0, v0=v0, record_every=record_every, backend=backend,
                    threads=threads, on_tick=on_tick if progress is not None else None)
    wall = time.perf_counter() - t0
    if progress is not None and done[0] < n_ticks:
        progress((n_ticks - done[0]) / n_ticks)
    return BatchResult(res.metrics, res.failure, res.t_fail_s, res.e0, res.t,
                       res.arrays if record_every is not None else {}, wall, res.failure_kind)


def _is_resolved(s: Scenario) -> bool:
    """True when no field of ``s`` is left for :func:`fxst.scenario.resolve` to fill in."""
    return None not in (s.x0, s.v0, s.reference, s.perturbation, s.disturbance,
                        s.control_period_s)
