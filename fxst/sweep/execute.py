"""Where the chunks of a sweep run: in this process, in local worker processes, or on a Dask
distributed cluster (an existing scheduler ``tcp://host:port``, or a ``LocalCluster``).

A task is one chunk: its scenarios and the pickled :class:`fxst.robot.Robot` (with its
``pin.Model``), so a worker needs no file but fxst itself; it returns the
:class:`fxst.sweep.batch.BatchResult` and the client writes the output. A chunk's numbers do not
depend on where it runs, nor on its OpenMP threads (each column is computed by one thread, on its
own copy of the model).

Threads: the batch calls spin-wait between OpenMP regions, so threads are never oversubscribed:
``workers × threads ≤ cores`` locally (default: one single-threaded worker process per core when
there are at least as many chunks, else fewer workers with more threads each); one thread per
task on Dask (``threads_per_worker = 1`` for a ``LocalCluster``).
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from fxst.dynamics import default_threads
from fxst.robot import Robot
from fxst.scenario import Scenario
from fxst.sweep.batch import BatchResult, simulate_batch

__all__ = ["ChunkTask", "run_task", "local_layout", "run_local", "run_dask",
           "check_dask_address"]


@dataclass(frozen=True)
class ChunkTask:
    """One chunk to simulate: its id, robot, scenarios, OpenMP threads, trajectory sampling."""

    chunk_id: int
    robot: Robot
    scenarios: tuple[Scenario, ...]
    threads: int | None = 1
    record_every: int | None = None


def run_task(task: ChunkTask, progress: Callable[[float], None] | None = None
             ) -> tuple[int, BatchResult]:
    """Simulate one chunk (in whatever process this is called)."""
    return task.chunk_id, simulate_batch(task.scenarios, task.robot, task.threads,
                                         task.record_every, progress=progress)


def local_layout(n_chunks: int, workers: int | None = None, threads: int | None = None,
                 cores: int | None = None) -> tuple[int, int | None]:
    """``(worker processes, OpenMP threads each)`` for ``n_chunks`` chunks on this machine.

    Default: as many single-threaded workers as cores when there are that many chunks; with
    fewer chunks, one worker per chunk and the cores shared among them. ``workers = 1`` runs in
    this process, with threads ``None``: :func:`fxst.loop.run_loop`'s default (the cores, at
    most one per 128 runs). Values given are kept (``workers × threads`` may exceed the cores).
    """
    cores = cores or default_threads()
    if workers is None:
        workers = max(1, min(cores, n_chunks))
    if workers < 1:
        raise ValueError(f"workers={workers!r} must be an integer >= 1")
    if threads is None:
        return workers, (None if workers == 1 else max(1, cores // workers))
    if threads < 1:
        raise ValueError(f"threads={threads!r} must be an integer >= 1")
    return workers, threads


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (no traceback from each worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(tasks: Sequence[ChunkTask], workers: int,
              progress: Callable[[int, float], None] | None = None
              ) -> Iterator[tuple[int, BatchResult]]:
    """Run ``tasks`` here (``workers = 1``, with progress inside each chunk) or in ``workers``
    spawned processes; yields ``(chunk_id, result)`` as chunks finish.

    ``progress(chunk_id, fraction)`` reports the fraction of a chunk done since the last call.
    """
    if workers == 1:
        for task in tasks:
            cb = (lambda f, cid=task.chunk_id: progress(cid, f)) if progress else None
            yield run_task(task, cb)
        return
    ctx = multiprocessing.get_context("spawn")  # no fork of a process with OpenMP threads
    pool = ctx.Pool(workers, initializer=_ignore_sigint)
    try:
        yield from pool.imap_unordered(run_task, tasks, chunksize=1)
        pool.close()
    except BaseException:  # Ctrl-C, or the consumer stopped: the running chunks are dropped
        pool.terminate()
        raise
    finally:
        pool.join()


def check_dask_address(address: str) -> None:
    """ValueError unless ``address`` is ``"local"`` or a scheduler URL (``tcp://host:port``)."""
    if address != "local" and not address.startswith(("tcp://", "tls://", "inproc://", "ws://",
                                                      "wss://")):
        raise ValueError(f"--dask {address!r} is not a scheduler address (tcp://host:port) or "
                         "'local'")


def run_dask(tasks: Sequence[ChunkTask], address: str, n_workers: int = 2
             ) -> Iterator[tuple[int, BatchResult]]:
    """Run ``tasks`` on a Dask distributed cluster; yields ``(chunk_id, result)`` as they finish.

    Args:
        address: a scheduler address (``tcp://host:8786``), or ``"local"`` to start a
            ``LocalCluster`` of ``n_workers`` single-threaded worker processes on the loopback
            interface (shut down at the end).
    """
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:  # pragma: no cover - a dependency of fxst
        raise ValueError("--dask needs the 'distributed' package (pip install "
                         "'dask[distributed]')") from None
    cluster = None
    if address == "local":
        if n_workers < 1:
            raise ValueError(f"--dask-workers {n_workers!r} must be an integer >= 1")
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    else:
        check_dask_address(address)
        try:
            client = Client(address, timeout=10)
        except OSError as exc:
            raise ValueError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        futures = [client.submit(run_task, t, pure=False) for t in tasks]
        try:
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
