"""Run many scenarios at once, in parallel processes, with a progress bar.

Each scenario is an independent single run (``fxst.simulate``); results come back in the order
given. ``workers = 1`` runs in this process.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from tqdm import tqdm

from fxst.scenario import Scenario
from fxst.simulation import RunResult, simulate

__all__ = ["run_many", "default_workers"]


def default_workers() -> int:
    """One worker per core (this machine: 2)."""
    return max(1, os.cpu_count() or 1)


def _run(scenario: Scenario) -> RunResult:
    return simulate(scenario)


def run_many(scenarios: Sequence[Scenario], workers: int | None = None, desc: str = "runs",
             progress: bool = True) -> list[RunResult]:
    """Simulate ``scenarios`` (each independently) and return their results in order."""
    workers = min(workers or default_workers(), len(scenarios)) or 1
    bar = tqdm(total=len(scenarios), desc=desc, unit="run", disable=not progress, leave=False)
    try:
        if workers == 1:
            out = []
            for s in scenarios:
                out.append(_run(s))
                bar.update()
            return out
        # spawn, not fork: the parent may hold OpenMP threads (Pinocchio's parallel calls)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = [pool.submit(_run, s) for s in scenarios]
            for f in futures:
                f.add_done_callback(lambda _f: bar.update())
            return [f.result() for f in futures]
    finally:
        bar.close()
