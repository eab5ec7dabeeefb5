"""Run many scenarios at once, in parallel processes, with a progress bar.

Scenarios that share a loop (the same :func:`fxst.sweep.batch.loop_key`: they differ only in
their initial state, plant and controller) are simulated as one batch
(:func:`fxst.sweep.batch.simulate_batch`, at most :data:`MAX_BATCH_RECORD_BYTES` of recorded
trajectory each; a run that fails there is simulated again alone, whose record stops where it
fails), the others one by one (``fxst.simulate``); each comes back as the
:class:`fxst.simulation.RunResult` of its own run, in the order given, with the numbers of its
run alone (``tests/test_reproduce_runs.py``). ``workers = 1`` runs in this process.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from fxst.loop.recorder import record_bytes
from fxst.robots.catalog import load_robot
from fxst.scenario import Scenario, resolve
from fxst.simulation import RunResult, Trajectory, simulate
from fxst.sweep.batch import loop_key, simulate_batch

__all__ = ["run_many", "default_workers", "loop_batches", "MAX_BATCH_RECORD_BYTES"]

#: The most trajectory (bytes) one batch of :func:`run_many` records: its runs are split into
#: batches of at most this much (a run needing more is a batch of its own).
MAX_BATCH_RECORD_BYTES = 256 * 2**20


def default_workers() -> int:
    """One worker per core (this machine: 2)."""
    return max(1, os.cpu_count() or 1)


def loop_batches(scenarios: Sequence[Scenario], workers: int = 1) -> list[list[int]]:
    """The indices of ``scenarios`` simulated together: those sharing a loop (in the order of
    their first run), split into parts of near-equal size, as many as the most of
    :data:`MAX_BATCH_RECORD_BYTES` and ``workers`` ask (so that one loop's runs keep every worker
    busy); the dearest batch (most run-steps) first."""
    by_loop: dict[str, list[int]] = {}  # the key names the robot, its files and joints too
    for i, s in enumerate(scenarios):
        by_loop.setdefault(loop_key(s), []).append(i)
    batches: list[list[int]] = []
    cost: list[int] = []
    for idx in by_loop.values():
        first = scenarios[idx[0]]
        run = resolve(first, load_robot(first.robot, first.package_dirs, first.joints))
        per_run = max(1, record_bytes(run.n_ticks, run.scenario.record_every,
                                      run.robot.model.nq, run.robot.nv, 1))
        fit = max(1, MAX_BATCH_RECORD_BYTES // per_run)
        parts = min(len(idx), max(-(-len(idx) // fit), workers))
        for part in range(parts):
            batches.append(idx[part * len(idx) // parts:(part + 1) * len(idx) // parts])
            cost.append(run.n_ticks * run.steps_per_period * len(batches[-1]))
    order = sorted(range(len(batches)), key=lambda b: -cost[b])
    return [batches[b] for b in order]


def _run(scenarios: list[Scenario]) -> list[RunResult]:
    """The runs of one batch of :func:`loop_batches` (one scenario, and each run that failed
    in the batch: ``fxst.simulate``)."""
    if len(scenarios) == 1:
        return [simulate(scenarios[0])]
    first = scenarios[0]
    robot = load_robot(first.robot, first.package_dirs, first.joints)
    full = [resolve(s, robot).scenario for s in scenarios]  # resolved once, here
    t0 = time.perf_counter()
    res = simulate_batch(full, robot, threads=1, record_every=full[0].record_every)
    share = (time.perf_counter() - t0) / len(full)
    out = []
    for j, s in enumerate(full):
        if res.failure[j]:  # alone, a failed run's record ends where it failed: run it so
            out.append(simulate(s, robot))
            continue
        arrays = {k: v[:, :, j] for k, v in res.trajectory.items()}
        traj = Trajectory(t=res.t, joint_names=robot.joint_names, failure=res.failure[j],
                          **arrays)
        out.append(RunResult(s, traj, res.metrics[j], share))
    return out


def _advance(bar: tqdm, n: int, _future: object) -> None:
    bar.update(n)


def run_many(scenarios: Sequence[Scenario], workers: int | None = None, desc: str = "runs",
             progress: bool = True) -> list[RunResult]:
    """Simulate ``scenarios`` (those sharing a loop as one batch: :func:`loop_batches`) and
    return each one's result, in order; a batched run's ``wall_time_s`` is its share of its
    batch's."""
    workers = workers or default_workers()
    batches = loop_batches(scenarios, workers)
    workers = max(1, min(workers, len(batches)))
    bar = tqdm(total=len(scenarios), desc=desc, unit="run", disable=not progress, leave=False)
    results: list[RunResult | None] = [None] * len(scenarios)
    try:
        if workers == 1:
            for idx in batches:
                for i, r in zip(idx, _run([scenarios[i] for i in idx]), strict=True):
                    results[i] = r
                bar.update(len(idx))
        else:
            # spawn, not fork: the parent may hold OpenMP threads (Pinocchio's parallel calls)
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futures = [pool.submit(_run, [scenarios[i] for i in idx]) for idx in batches]
                for f, idx in zip(futures, batches, strict=True):
                    f.add_done_callback(functools.partial(_advance, bar, len(idx)))
                for f, idx in zip(futures, batches, strict=True):
                    for i, r in zip(idx, f.result(), strict=True):
                        results[i] = r
    finally:
        bar.close()
    assert all(r is not None for r in results)
    return [r for r in results if r is not None]
