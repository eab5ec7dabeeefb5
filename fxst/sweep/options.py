"""How a sweep is run (not what it computes): local processes and threads or a Dask cluster,
the progress bar, the plot, the wall-time limit of a run. None of them changes a number of the
sweep's rows (``fxst sweep``'s "execution" flags)."""

from __future__ import annotations

from dataclasses import dataclass

from fxst.loop.timeout import RUN_TIMEOUT_S

__all__ = ["SweepOptions"]


@dataclass(frozen=True)
class SweepOptions:
    """The run options of :func:`fxst.sweep.runner.run_sweep`.

    Attributes:
        workers, threads: local worker processes and OpenMP threads per worker (None: the
            default of :func:`fxst.sweep.execute.local_layout`); ignored with ``dask``.
        dask: ``"local"`` (a ``LocalCluster`` of ``dask_workers`` processes) or a scheduler
            address ``tcp://host:port`` (given up after ``dask_timeout_s`` s); each task then
            uses ``threads`` (default 1) threads. None: local processes.
        dask_workers: worker processes of ``dask="local"``.
        dask_timeout_s: how long connecting to the scheduler may take, s.
        progress: show a progress bar (tqdm, on stderr).
        plot: write ``convergence.png`` at the end.
        run_timeout_s: wall-time limit of a run, s (None: none): a run past it is failed
            with kind ``timed_out``, the others of its chunk keep their numbers
            (:func:`fxst.sweep.execute.simulate_limited`; not enforced on Dask).
    """

    workers: int | None = None
    threads: int | None = None
    dask: str | None = None
    dask_workers: int = 2
    dask_timeout_s: float = 10.0
    progress: bool = True
    plot: bool = True
    run_timeout_s: float | None = RUN_TIMEOUT_S
