"""What a bench run is asked to do: the controllers, the mode and tasks, where it runs, and its
tuned track, as one frozen value (:class:`BenchOptions`) that
:func:`fxst.bench.runs.runner.run_bench` and the tuned track's plan
(:func:`fxst.bench.runs.tuned.plan_tuning`) read."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fxst.loop.timeout import RUN_TIMEOUT_S

__all__ = ["BenchOptions"]


@dataclass(frozen=True)
class BenchOptions:
    """The run options of a bench (``fxst bench``'s flags).

    Attributes:
        controllers: names or plug-in specs, ``"all"`` for every registered controller (the
            suite's references are always added).
        quick: the suite's quick mode (else its full mode).
        tasks: task ids / ``robot/*`` / ``*/condition`` to keep (None: all).
        families: keep the scored tasks of these task families only
            (:data:`fxst.families.registry.FAMILIES`; None: every task).
        seed: the suite's draws (initial states, plants, sensor noise; None: the suite's
            ``seed``); a folder of another seed is not resumed.
        workers: local worker processes (None: one per core).
        dask: ``"local"`` or a scheduler address (None: local workers); ``dask_workers``: the
            workers of a ``"local"`` Dask cluster.
        force: start a folder of another bench afresh; resume one computed with other versions
            of :data:`fxst.provenance.DECIDING`.
        progress: show the progress bar (stderr).
        leaderboard: write the leaderboard when the runs are done.
        run_timeout_s: wall-time limit of a run, s (None: none; see
            :func:`fxst.sweep.execute.simulate_limited`).
        tuned: the tuned track's budget, trials per (controller, robot) (None: no tuned
            track; see :mod:`fxst.bench.runs.tuned`).
        gains_dir: where the tuned gains are kept (None: ``OUT/gains``).
        ranges: per controller label, gain ranges
            (:class:`fxst.controllers.params.GainRange` by gain) over the declared ones.
    """

    controllers: tuple[str, ...] = ("all",)
    quick: bool = False
    tasks: tuple[str, ...] | None = None
    families: tuple[str, ...] | None = None
    seed: int | None = None
    workers: int | None = None
    dask: str | None = None
    dask_workers: int = 2
    force: bool = False
    progress: bool = True
    leaderboard: bool = True
    run_timeout_s: float | None = RUN_TIMEOUT_S
    tuned: int | None = None
    gains_dir: str | Path | None = None
    ranges: dict[str, dict[str, Any]] | None = None

    @property
    def mode(self) -> str:
        """``"quick"`` or ``"full"``."""
        return "quick" if self.quick else "full"
