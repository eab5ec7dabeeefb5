"""Where the chunks of a sweep run: in this process, in local worker processes, or on a Dask
distributed cluster (an existing scheduler ``tcp://host:port``, or a ``LocalCluster``).

A task is one chunk: its scenarios and the pickled :class:`fxst.robots.robot.Robot` (with its
``pin.Model``), so a worker needs no file but fxst itself; it returns the
:class:`fxst.sweep.batch.BatchResult` and the client writes the output. A chunk's numbers do not
depend on where it runs, nor on its OpenMP threads (each column is computed by one thread, on its
own copy of the model).

Local worker processes are supervised (:func:`run_local`): each worker is handed one piece of a
chunk at a time over its own pipe, so the parent always knows which runs a worker holds. A
plug-in controller's chunks (:func:`isolated`) run in a supervised child process also with one
worker, so that its death cannot take fxst with it. A worker that dies (killed, out of memory, a
plug-in calling ``os._exit``) is noticed at once through its process sentinel: its chunk is run
again in a new worker (``max_retries`` times, default 1); if it dies again, its runs are
computed in halves, each in a fresh process, a half that dies split again, down to single runs,
each run again ``max_retries`` times: a run whose process dies every time is failed with kind
``crashed`` (:func:`crashed_result`), the others keep their numbers (a column's numbers do not
depend on its batch). The sweep finishes either way and never waits for a process that is gone.
Workers die with the parent: each asks the kernel for ``SIGKILL`` when its parent dies (Linux
``prctl(PR_SET_PDEATHSIG)``; the signal is tied to the parent's thread that started the worker,
so call :func:`run_local` from a thread that lives as long as the sweep), and exits if the
parent died before it asked. Bad input found in a worker (an :class:`fxst.errors.FxstError`: the
RK4 stiffness check) is raised in the parent as it was raised there; any other exception inside
a chunk is a bug: raised in the parent as :class:`WorkerError` with the worker's traceback.

Run time limit (``run_timeout_s``, :func:`simulate_limited`): a chunk's runs are computed
together, so the chunk's loop is limited to ``run_timeout_s`` of wall time
(:mod:`fxst.loop.timeout`). When it passes, every run of the chunk is computed again alone, each
limited to ``run_timeout_s``: a run that passes it alone is failed with kind ``timed_out``, the
others get the numbers they have alone, which equal their columns' bit for bit. A controller that
hangs on some states thus fails those runs only, at the cost of ``run_timeout_s`` for the chunk and
for each hanging run. The limit is enforced where a chunk runs in its process's main thread (here, a
local worker process, a plug-in's child process). On Dask tasks run in threads: a plug-in's
chunk runs in a child process of its Dask worker (:func:`dask_task`), where the limit holds; the
built-ins' chunks (which always return) run in the task's thread, unlimited; on a cluster whose
workers are daemon processes (Dask's default; ``--dask local`` starts them otherwise) no child
can be started and nothing is limited: a hanging run blocks its task.
A worker whose call never returns to Python (which no alarm interrupts) is killed by the
parent after :func:`hard_limit_s` and handled as a death: a run killed so each time it is
computed alone fails as ``timed_out``. :func:`simulate_chunk` is one batch under these rules,
for callers outside a sweep.

Threads (:mod:`fxst.threads`): a batch in this process gets the cores not busy with other work
when it starts, so a busy machine costs a fair share, not a multiple. Threads are never
oversubscribed: ``workers × threads ≤
cores`` locally (default: one single-threaded worker process per core when there are at least as
many chunks, else fewer workers with more threads each); one thread per task on Dask
(``threads_per_worker = 1`` for a ``LocalCluster``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import multiprocessing
import os
import signal
import sys
import time
import traceback
import typing
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

import numpy as np

from fxst.controllers.registry import is_plugin
from fxst.errors import FxstError, MissingExtraError, SweepError
from fxst.loop.failures import (
    CONTROLLER_ERROR,
    CRASHED,
    INFRASTRUCTURE,
    TIMED_OUT,
    ControllerRefusal,
)
from fxst.loop.recorder import RECORDED
from fxst.loop.timeout import RunTimeout, can_limit, time_limit
from fxst.measures.metrics import Metrics
from fxst.robots.dynamics import default_threads
from fxst.robots.robot import Robot
from fxst.scenario import Scenario
from fxst.sweep.batch import BatchResult, controller_columns, simulate_batch, split_result

__all__ = ["ChunkTask", "run_task", "local_layout", "run_local", "run_dask",
           "check_dask_address", "DaskConnection", "connect_dask", "lost_chunk_result",
           "undefined_metrics", "MAX_RETRIES", "WorkerError", "simulate_limited",
           "crashed_result", "isolated", "simulate_chunk", "dask_task", "hard_limit_s",
           "HARD_LIMIT_GRACE_S"]

#: How many times a chunk (or one run of it) whose process died is run again before it is
#: bisected (or, a single run, failed as ``crashed``).
MAX_RETRIES = 1

#: What a worker process is given beyond its runs' limits before it is killed (s): its start
#: (imports), the robot's unpickling, the result's return (:func:`hard_limit_s`).
HARD_LIMIT_GRACE_S = 30.0

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


@dataclass(frozen=True)
class ChunkTask:
    """One chunk to simulate: its id, robot, scenarios, OpenMP threads, trajectory sampling,
    the wall-time limit of a run in s (None: none; see :func:`simulate_limited`), and what a
    controller refusing every run in ``reset`` gives
    (:class:`fxst.loop.failures.ControllerRefusal`): raised (``refusal_fails`` False: bad input,
    ``fxst sweep``), or every run failed with kind ``controller_error`` and its message (True:
    ``fxst bench``'s "cannot run" rows); the recorded signals kept (``record_signals``: every
    one of :data:`fxst.loop.recorder.RECORDED` by default)."""

    chunk_id: int
    robot: Robot
    scenarios: tuple[Scenario, ...]
    threads: int | None = 1
    record_every: int | None = None
    run_timeout_s: float | None = None
    refusal_fails: bool = False
    record_signals: tuple[str, ...] = RECORDED


def run_task(task: ChunkTask, progress: Callable[[float], None] | None = None
             ) -> tuple[int, BatchResult]:
    """Simulate one chunk (in whatever process this is called)."""
    try:
        if task.run_timeout_s is None:
            return task.chunk_id, simulate_batch(task.scenarios, task.robot, task.threads,
                                                 task.record_every, progress=progress,
                                                 record_signals=task.record_signals)
        return task.chunk_id, simulate_limited(task.scenarios, task.robot, task.run_timeout_s,
                                               task.threads, task.record_every, progress,
                                               record_signals=task.record_signals)
    except ControllerRefusal as exc:
        groups = controller_columns(task.scenarios)
        if len(groups) > 1:  # one controller refused its runs: each computed as if alone
            return task.chunk_id, _by_controller(task, groups, progress)
        if not task.refusal_fails:
            raise
        return task.chunk_id, _refused(task, exc)


def _by_controller(task: ChunkTask, groups: Sequence[Sequence[int]],
                   progress: Callable[[float], None] | None) -> BatchResult:
    """``task`` computed one controller's runs (``groups``: their indices) at a time, each as a
    chunk of its own (a refusal failing or raising as there), in the runs' order."""
    t0 = time.perf_counter()
    runs: dict[int, BatchResult] = {}
    for cols in groups:
        sub = dataclasses.replace(task, scenarios=tuple(task.scenarios[j] for j in cols))
        _, res = run_task(sub, progress)
        runs.update(zip(cols, split_result(res, [1] * len(cols)), strict=True))
    return _joined([runs[j] for j in range(len(task.scenarios))], time.perf_counter() - t0)


def _refused(task: ChunkTask, exc: ControllerRefusal) -> BatchResult:
    """Every run of ``task`` failed at ``t = 0`` with the refusal's message
    (``controller_error``)."""
    return dataclasses.replace(lost_chunk_result(task, str(exc)),
                               failure_kind=(CONTROLLER_ERROR,) * len(task.scenarios),
                               t_fail_s=np.zeros(len(task.scenarios)))


def _alone(scenario: Scenario, robot: Robot, run_timeout_s: float,
           record_every: int | None, record_signals: tuple[str, ...] = RECORDED) -> BatchResult:
    """One run of a chunk that passed its limit, again alone within it; a refusal of its state
    in ``reset`` fails it (the chunk as a whole was not refused)."""
    try:
        return simulate_limited([scenario], robot, run_timeout_s, 1, record_every,
                                record_signals=record_signals)
    except ControllerRefusal as exc:
        return _refused(ChunkTask(0, robot, (scenario,)), exc)


def simulate_limited(scenarios: Sequence[Scenario], robot: Robot, run_timeout_s: float,
                     threads: int | None = None, record_every: int | None = None,
                     progress: Callable[[float], None] | None = None, *,
                     record_signals: tuple[str, ...] = RECORDED) -> BatchResult:
    """:func:`fxst.sweep.batch.simulate_batch` with a wall-time limit of ``run_timeout_s`` s
    per run (see the module docstring): the batch within the limit, or every run again alone
    within it, those that pass it again failed with kind ``timed_out``.

    The result is that of the batch when no run timed out. Otherwise the runs' own results, in
    order (``wall_time_s`` the whole time; recorded arrays ``(K, n, N)`` of the longest run, a
    shorter one, which failed, padded with NaN). ``progress`` is not called for the reruns.
    """
    t0 = time.perf_counter()
    try:
        with time_limit(run_timeout_s):
            res: BatchResult | None = simulate_batch(scenarios, robot, threads, record_every,
                                                     progress=progress,
                                                     record_signals=record_signals)
    except RunTimeout as exc:  # it passed in fxst's code, not in the controller's
        res, reason = None, f"the run did not finish: {exc}"
    if res is not None and TIMED_OUT not in res.failure_kind:
        return res
    if len(scenarios) > 1:
        parts = [_alone(s, robot, run_timeout_s, record_every, record_signals)
                 for s in scenarios]
        return _joined(parts, time.perf_counter() - t0)
    if res is not None:
        return res
    task = ChunkTask(0, robot, tuple(scenarios))
    return dataclasses.replace(lost_chunk_result(task, reason), failure_kind=(TIMED_OUT,),
                               wall_time_s=time.perf_counter() - t0)


def simulate_chunk(scenarios: Sequence[Scenario], robot: Robot, run_timeout_s: float | None,
                   threads: int | None = None, record_every: int | None = None, *,
                   refusal_fails: bool = False,
                   progress: Callable[[float], None] | None = None,
                   on_event: Callable[[str], None] | None = None) -> BatchResult:
    """One batch of runs (scenarios of ``robot`` that differ only in their initial state) as a
    sweep or the bench computes a chunk with one worker: a plug-in's (:func:`isolated`) in a
    supervised child process, where a run that kills its process twice alone is failed as
    ``crashed`` and the others keep their numbers (:func:`run_local`); fxst's own controllers
    in this process. Each run is limited to ``run_timeout_s`` s of wall time (None: none;
    :func:`simulate_limited`): one that passes it alone fails as ``timed_out``. For callers
    outside a sweep (the bench's tuned track, tuning trials).

    Args:
        refusal_fails: a controller refusing every run in ``reset`` gives failed runs
            (``controller_error``) instead of raising :class:`fxst.loop.failures.ControllerRefusal`.
        progress: the fraction of the batch done since the last call (negative when a child
            process died and its progress was lost).
        on_event: a one-line note when a child process dies (default: printed on stderr).

    Raises:
        FxstError: bad input found while computing (the RK4 stiffness check, a refusal).
        WorkerError: a bug in fxst raised in the child process (with its traceback).
    """
    task = ChunkTask(0, robot, tuple(scenarios), threads, record_every, run_timeout_s,
                     refusal_fails)
    cb = (lambda cid, fraction: progress(fraction)) if progress is not None else None
    for _, result in run_local([task], 1, cb, on_event=on_event):
        return result
    raise RuntimeError("bug: run_local returned no result for a chunk")  # pragma: no cover


def _joined(parts: Sequence[BatchResult], wall_time_s: float) -> BatchResult:
    """Single-run results as one batch (columns in order; shorter recordings NaN-padded)."""
    longest = max(parts, key=lambda r: len(r.t))
    trajectory: dict[str, np.ndarray] = {}
    for name, arr in longest.trajectory.items():
        cols = []
        for r in parts:
            col = np.full(arr.shape[:-1] + (1,), np.nan)
            got = r.trajectory.get(name)
            if got is not None:
                col[:got.shape[0]] = got
            cols.append(col)
        trajectory[name] = np.concatenate(cols, axis=-1)
    return BatchResult(metrics=tuple(m for r in parts for m in r.metrics),
                       failure=tuple(f for r in parts for f in r.failure),
                       t_fail_s=np.concatenate([r.t_fail_s for r in parts]),
                       e0=np.concatenate([r.e0 for r in parts], axis=0),
                       t=longest.t, trajectory=trajectory, wall_time_s=wall_time_s,
                       failure_kind=tuple(k for r in parts for k in r.failure_kind))


def local_layout(n_chunks: int, workers: int | None = None, threads: int | None = None,
                 cores: int | None = None) -> tuple[int, int | None]:
    """``(worker processes, OpenMP threads each)`` for ``n_chunks`` chunks on this machine.

    Default: as many single-threaded workers as cores when there are that many chunks; with
    fewer chunks, one worker per chunk and the cores shared among them. ``workers = 1`` runs in
    this process, with threads ``None``: :func:`fxst.threads.batch_threads` (the cores free of
    other work, at most one per 128 runs). Values given are kept (``workers × threads`` may
    exceed the cores).

    Raises:
        SweepError: ``workers`` or ``threads`` below 1.
    """
    cores = cores or default_threads()
    if workers is None:
        workers = max(1, min(cores, n_chunks))
    if workers < 1:
        raise SweepError(f"workers={workers!r} must be an integer >= 1")
    if threads is None:
        return workers, (None if workers == 1 else max(1, cores // workers))
    if threads < 1:
        raise SweepError(f"threads={threads!r} must be an integer >= 1")
    return workers, threads


# -- failed rows of a lost chunk ---------------------------------------------------------------

def undefined_metrics(nv: int, tol: float, window: float, saturate: bool = False) -> Metrics:
    """The :class:`fxst.measures.metrics.Metrics` of a run that was never computed: NaN everywhere.

    Built from the fields of ``Metrics`` (``Metrics.undefined`` when it has one), so metrics
    added there need no change here: a tuple field is ``nv`` NaNs (``None`` when optional,
    ``saturated_time_s`` NaNs with ``saturate``), a float field NaN, the settings given.
    """
    make = getattr(Metrics, "undefined", None)
    if callable(make):
        return typing.cast(Metrics, make(nv, tol, window, saturate))
    nan_joints = tuple([math.nan] * nv)
    hints = typing.get_type_hints(Metrics)
    settings = {"convergence_tol_rad": float(tol), "accuracy_window_fraction": float(window)}
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(Metrics):
        hint = hints[f.name]
        optional = type(None) in typing.get_args(hint)
        is_tuple = typing.get_origin(hint) is tuple or any(
            typing.get_origin(a) is tuple for a in typing.get_args(hint))
        if f.name in settings:
            kw[f.name] = settings[f.name]
        elif f.name == "saturated_time_s":
            kw[f.name] = nan_joints if saturate else None
        elif is_tuple:
            kw[f.name] = None if optional else nan_joints
        else:
            kw[f.name] = math.nan
    return Metrics(**kw)


def lost_chunk_result(task: ChunkTask, reason: str) -> BatchResult:
    """The result of a chunk that could not be computed: every run failed with ``reason``, NaN
    metrics, time of failure and initial error (``(N, nv)``) NaN, no trajectory."""
    s0, nv, n = task.scenarios[0], task.robot.nv, len(task.scenarios)
    m = undefined_metrics(nv, s0.convergence_tol_rad, s0.accuracy_window_fraction, s0.saturate)
    return BatchResult(metrics=(m,) * n, failure=(reason,) * n, t_fail_s=np.full(n, np.nan),
                       e0=np.full((n, nv), np.nan), t=np.zeros(0), trajectory={},
                       wall_time_s=0.0, failure_kind=(INFRASTRUCTURE,) * n)


def crashed_result(task: ChunkTask, exitcode: int | None, times: int) -> BatchResult:
    """The result of a one-run ``task`` whose process died each of the ``times`` times it was
    computed alone (exit code ``exitcode`` the last time): failed with kind ``crashed``
    (:data:`fxst.loop.failures.CRASHED`, the controller's failure), NaN metrics."""
    reason = (f"crashed: its process died ({_exit_text(exitcode)}) each of the {times} times "
              "this run was computed alone")
    return dataclasses.replace(lost_chunk_result(task, reason),
                               failure_kind=(CRASHED,) * len(task.scenarios))


def _exit_text(exitcode: int | None) -> str:
    """``"exit code N"``, with the signal's name when the process was killed by one."""
    code = f"exit code {exitcode}"
    if exitcode is not None and exitcode < 0:
        try:
            code += f", {signal.Signals(-exitcode).name}"
        except ValueError:
            pass
    return code


def _death_reason(exitcode: int | None, where: str = "this chunk") -> str:
    """``"worker process died (exit code N) while running <where>"`` (with the signal's name
    when it was killed by one)."""
    return f"worker process died ({_exit_text(exitcode)}) while running {where}"


# -- supervised local worker processes -----------------------------------------------------------

class WorkerError(RuntimeError):
    """An exception raised inside a worker process while it ran a chunk (a bug: the message
    holds the worker's traceback)."""


def _die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux); exit now if the
    parent is already gone (it died before the request was made)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: rely on the pipe
            pass
    if os.getppid() != parent_pid:
        os._exit(1)


def _worker_main(conn: Connection, parent_pid: int) -> None:
    """A worker: take a :class:`ChunkTask` from ``conn``, send progress and the result back,
    until ``None`` (or the pipe closes)."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        cid = task.chunk_id

        def progress(fraction: float, cid: int = cid) -> None:
            conn.send(("progress", cid, fraction))

        try:
            result = run_task(task, progress)[1]
        except FxstError as exc:  # bad input (a stiffness refusal): the parent raises it
            conn.send(("refused", cid, exc))
            return
        except Exception as exc:  # sent to the parent, which raises it (a bug, not a failure)
            conn.send(("error", cid, f"{type(exc).__name__}: {exc}", traceback.format_exc()))
            return
        conn.send(("done", cid, result))


@dataclass
class _Piece:
    """Columns ``cols`` of chunk ``cid`` to compute in one process (``whole``: the chunk
    itself), and how many times they were sent to a worker."""

    cid: int
    cols: tuple[int, ...]
    whole: bool
    attempts: int = 0


@dataclass
class _Worker:
    process: Any  # multiprocessing.context.SpawnProcess
    conn: Connection
    piece: _Piece | None = None
    closed: bool = False  # its pipe is at end of file: it is exiting
    deadline: float | None = None  # time.monotonic() when its piece is overdue (hard limit)
    overdue: float | None = None   # the hard limit (s) it was stopped at


class _Supervisor:
    """Worker processes handed one piece of a chunk at a time; see :func:`run_local`."""

    def __init__(self, tasks: Sequence[ChunkTask], workers: int, max_retries: int,
                 progress: Callable[[int, float], None] | None,
                 on_event: Callable[[str], None]) -> None:
        self.tasks = {t.chunk_id: t for t in tasks}
        self.queue: deque[_Piece] = deque(
            _Piece(t.chunk_id, tuple(range(len(t.scenarios))), True) for t in tasks)
        self.n_workers = workers
        self.max_retries = max_retries
        self.progress = progress
        self.on_event = on_event
        self.parts: dict[int, dict[tuple[int, ...], BatchResult]] = {c: {} for c in self.tasks}
        self.open = dict.fromkeys(self.tasks, 1)  # pieces of each chunk not finished
        self.reported: dict[int, float] = {}  # id(piece) → progress reported (of its chunk)
        self.workers: list[_Worker] = []
        self.ctx = multiprocessing.get_context("spawn")  # no fork of a process with OpenMP
        self.outstanding = len(self.tasks)

    def _spawn(self) -> _Worker:
        parent, child = self.ctx.Pipe(duplex=True)
        proc = self.ctx.Process(target=_worker_main, args=(child, os.getpid()), daemon=True,
                                name="fxst-sweep-worker")
        proc.start()
        child.close()
        w = _Worker(proc, parent)
        self.workers.append(w)
        return w

    def _assign(self) -> None:
        """Hand queued pieces to idle workers, starting workers up to ``n_workers`` (all
        started before any is sent a piece: a send waits until the worker has started)."""
        idle = sum(1 for w in self.workers if w.piece is None and not w.closed)
        while len(self.queue) > idle and len(self.workers) < self.n_workers:
            self._spawn()
            idle += 1
        for w in self.workers:
            if not self.queue:
                return
            if w.piece is None and not w.closed:
                self._send(w, self.queue.popleft())

    def _send(self, w: _Worker, piece: _Piece) -> None:
        w.piece = piece
        piece.attempts += 1
        self.reported[id(piece)] = 0.0
        task = self.tasks[piece.cid]
        w.deadline = (None if task.run_timeout_s is None else
                      time.monotonic() + hard_limit_s(task.run_timeout_s, len(piece.cols)))
        if not piece.whole:  # the chunk got past reset: a part refused there fails its runs
            task = dataclasses.replace(task, scenarios=tuple(task.scenarios[j]
                                                             for j in piece.cols),
                                       refusal_fails=True)
        try:
            w.conn.send(task)
        except OSError:
            pass  # the worker is gone: its sentinel says so, and the piece is charged to it

    def _finished(self, piece: _Piece, result: BatchResult
                  ) -> Iterator[tuple[int, BatchResult]]:
        """``piece`` is computed: yield its chunk once every piece of it is."""
        cid = piece.cid
        self.parts[cid][piece.cols] = result
        self.open[cid] -= 1
        if self.open[cid]:
            return
        parts = self.parts.pop(cid)
        self.outstanding -= 1
        if len(parts) == 1:
            yield cid, parts[next(iter(parts))]
        else:
            yield cid, _joined([parts[k] for k in sorted(parts)],
                               sum(r.wall_time_s for r in parts.values()))

    def _where(self, piece: _Piece) -> str:
        if piece.whole:
            return f"chunk {piece.cid}"
        if len(piece.cols) == 1:
            return f"run {piece.cols[0]} of chunk {piece.cid} alone"
        return f"runs {piece.cols[0]}-{piece.cols[-1]} of chunk {piece.cid}"

    def _lost(self, w: _Worker) -> Iterator[tuple[int, BatchResult]]:
        """``w`` has exited: run its piece again, bisect it, or fail its one run as crashed."""
        self.workers.remove(w)
        w.process.join()
        code = w.process.exitcode
        w.conn.close()
        piece = w.piece
        if piece is None:  # it held no piece (nothing was left to do)
            return
        lost = self.reported.pop(id(piece), 0.0)
        if self.progress is not None and lost:
            self.progress(piece.cid, -lost)  # that attempt's progress is lost
        died = (_death_reason(code, self._where(piece)) if w.overdue is None else
                f"worker process stopped after {w.overdue:g} s, its hard limit, while running "
                f"{self._where(piece)} (the run time limit's alarm did not stop it)")
        if (piece.whole or len(piece.cols) == 1) and piece.attempts <= self.max_retries:
            self.on_event(f"{died}; running it again (attempt {piece.attempts + 1} of "
                          f"{self.max_retries + 1})")
            self.queue.appendleft(dataclasses.replace(piece, attempts=piece.attempts))
            return
        if len(piece.cols) > 1:  # it died again: each half in a fresh process
            mid = len(piece.cols) // 2
            halves = (piece.cols[:mid], piece.cols[mid:])
            self.on_event(f"{died}; computing its runs in halves to find the runs that kill "
                          "their process")
            self.open[piece.cid] += 1
            for h in reversed(halves):
                self.queue.appendleft(_Piece(piece.cid, h, False))
            return
        one = dataclasses.replace(self.tasks[piece.cid],
                                  scenarios=(self.tasks[piece.cid].scenarios[piece.cols[0]],))
        if w.overdue is not None:  # a call that never returned to Python, not even to the alarm
            self.on_event(f"{died}, {piece.attempts} times: the run is failed as timed out")
            yield from self._finished(piece, dataclasses.replace(lost_chunk_result(
                one, f"the run did not finish: its process was stopped after {w.overdue:g} s, "
                f"each of the {piece.attempts} times it was computed alone"),
                failure_kind=(TIMED_OUT,)))
            return
        self.on_event(f"{died}, {piece.attempts} times: the run is failed as crashed")
        yield from self._finished(piece, crashed_result(one, code, piece.attempts))

    def _stop_overdue(self) -> None:
        """Kill the workers whose piece passed its hard limit (:func:`hard_limit_s`): a call
        that never returns to Python, which the run time limit's alarm cannot interrupt. Their
        sentinels then say they are gone, and their pieces are handled as deaths."""
        now = time.monotonic()
        for w in self.workers:
            if (w.piece is not None and w.deadline is not None and now >= w.deadline
                    and w.overdue is None):
                task = self.tasks[w.piece.cid]
                assert task.run_timeout_s is not None
                w.overdue = hard_limit_s(task.run_timeout_s, len(w.piece.cols))
                w.process.kill()

    def _message(self, w: _Worker) -> Iterator[tuple[int, BatchResult]]:
        """Read what ``w`` sent (it may have died: then nothing is read)."""
        while True:
            try:
                if not w.conn.poll():
                    return
                msg = w.conn.recv()
            except (EOFError, OSError):
                w.closed = True  # it is exiting: its sentinel says when it is gone
                return
            kind, piece = msg[0], w.piece
            assert piece is not None, msg
            cid = piece.cid
            if kind == "progress":
                step = msg[2] * len(piece.cols) / len(self.tasks[cid].scenarios)
                self.reported[id(piece)] += step
                if self.progress is not None:
                    self.progress(cid, step)
            elif kind == "done":
                w.piece, w.deadline = None, None
                self.reported.pop(id(piece), None)
                yield from self._finished(piece, msg[2])
            elif kind == "refused":  # bad input found in the worker (FxstError): one line
                raise msg[2]
            else:  # "error": a bug in a chunk; its traceback is the worker's
                raise WorkerError(f"chunk {cid} raised {msg[2]} in a worker process; the "
                                  f"worker's traceback:\n{msg[3]}")

    def run(self) -> Iterator[tuple[int, BatchResult]]:
        try:
            while self.outstanding:
                self._assign()
                if not self.workers:
                    raise RuntimeError(f"bug: {self.outstanding} chunks outstanding, no worker")
                deadlines = [w.deadline for w in self.workers
                             if w.deadline is not None and w.piece is not None]
                ready = set(wait([w.conn for w in self.workers if not w.closed]
                                 + [w.process.sentinel for w in self.workers],
                                 None if not deadlines else
                                 max(0.0, min(deadlines) - time.monotonic())))
                self._stop_overdue()
                for w in list(self.workers):
                    if w.conn in ready:
                        yield from self._message(w)
                for w in list(self.workers):
                    if w.process.sentinel in ready:
                        yield from self._message(w)  # what it sent before it died
                        yield from self._lost(w)
            for w in self.workers:
                try:
                    w.conn.send(None)
                except OSError:
                    pass
            for w in self.workers:
                w.process.join(timeout=5)
        finally:  # done, Ctrl-C, a bug, or the consumer stopped: no worker outlives the sweep
            for w in self.workers:
                if w.process.is_alive():
                    w.process.kill()
            for w in self.workers:
                w.process.join()
                w.conn.close()
            self.workers.clear()


def hard_limit_s(run_timeout_s: float, n_runs: int) -> float:
    """The wall time (s) after which a worker computing ``n_runs`` runs with a run time limit
    of ``run_timeout_s`` s is killed: ``run_timeout_s × (n_runs + 1)`` (the batch, then each
    run alone: the most :func:`simulate_limited` takes) plus :data:`HARD_LIMIT_GRACE_S`."""
    return run_timeout_s * (n_runs + 1) + HARD_LIMIT_GRACE_S


def _print_event(message: str) -> None:
    print(f"fxst sweep: {message}", file=sys.stderr)


def isolated(spec: str) -> bool:
    """True when the controller ``spec`` is a plug-in (:func:`fxst.controllers.registry.is_plugin`:
    ``file.py:Class``, another package's ``module:Class``, an installed entry point of another
    package): its chunks run in a child process even with one worker, so that its death
    (``os._exit``, a segfault) cannot take fxst with it. fxst's own controllers (their names,
    ``fxst.…:Class`` specs, and classes :func:`fxst.controllers.register`-ed in this process)
    run here."""
    return is_plugin(spec)


def run_local(tasks: Sequence[ChunkTask], workers: int,
              progress: Callable[[int, float], None] | None = None, *,
              max_retries: int = MAX_RETRIES, on_event: Callable[[str], None] | None = None
              ) -> Iterator[tuple[int, BatchResult]]:
    """Run ``tasks`` here (``workers = 1``) or in ``workers`` spawned, supervised processes;
    yields ``(chunk_id, result)`` as chunks finish. With one worker, the chunks of plug-in
    controllers (:func:`isolated`) run in one supervised child process, after the others.

    A chunk whose process dies is run again (``max_retries`` times); if it dies again its runs
    are computed in halves, each in a fresh process, a half that dies split again, down to
    single runs, each run again ``max_retries`` times: a run whose process dies every time is
    failed with kind ``crashed`` (:func:`crashed_result`), and every other run has its own
    numbers (equal bit for bit to its column's in the whole chunk).

    Args:
        progress: ``progress(chunk_id, fraction)`` reports the fraction of a chunk done since
            the last call (from the workers too; negative when a worker died and the chunk's
            progress so far is lost).
        max_retries: how many times a chunk (or a single run) whose process died is run again
            before it is bisected (or failed as crashed).
        on_event: called with a one-line note when a worker dies (default: printed on stderr).

    Raises:
        WorkerError: a chunk raised an exception in a worker (a bug; the worker's traceback).
        FxstError: a chunk's bad input found in a worker (e.g. the RK4 stiffness check), as
            raised there.
    """
    if max_retries < 0:
        raise SweepError(f"max_retries={max_retries!r} must be an integer >= 0")
    if not tasks:
        return
    if workers == 1:
        specs = {t.scenarios[0].controller for t in tasks}
        away = {spec for spec in specs if isolated(spec)}  # once per controller, not per chunk
        aside = [t for t in tasks if t.scenarios[0].controller in away]
        for task in tasks:
            if task.scenarios[0].controller in away:
                continue
            cb = (lambda f, cid=task.chunk_id: progress(cid, f)) if progress else None
            yield run_task(task, cb)
        tasks = aside
        if not tasks:
            return
    yield from _Supervisor(tasks, workers, max_retries, progress,
                           on_event or _print_event).run()


# -- Dask ----------------------------------------------------------------------------------------

def check_dask_address(address: str) -> None:
    """SweepError unless ``address`` is ``"local"`` or a scheduler URL (``tcp://host:port``)."""
    if address != "local" and not address.startswith(("tcp://", "tls://", "inproc://", "ws://",
                                                      "wss://")):
        raise SweepError(f"--dask {address!r} is not a scheduler address (tcp://host:port) or "
                         "'local'")


def _distributed() -> Any:
    """The ``distributed`` module, or MissingExtraError naming the extra that installs it."""
    try:
        import distributed
    except ImportError:
        raise MissingExtraError("--dask needs the 'distributed' package, which is not "
                                "installed: pip install 'fxst[dask]'") from None
    return distributed


@dataclass
class DaskConnection:
    """A connected Dask client (and the ``LocalCluster`` it started, if any); close it."""

    address: str
    client: Any
    cluster: Any = None

    def close(self) -> None:
        """Close the client, and the cluster if this connection started it."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def connect_dask(address: str, n_workers: int = 2, *, timeout_s: float = 10.0
                 ) -> DaskConnection:
    """Connect to a scheduler (``tcp://host:8786``) or start a ``LocalCluster`` of ``n_workers``
    single-threaded worker processes on the loopback interface (``"local"``).

    Raises:
        MissingExtraError: ``distributed`` is not installed.
        SweepError: a bad address or worker count, or no scheduler answering at ``address``
            within ``timeout_s`` s.
    """
    check_dask_address(address)
    dist = _distributed()
    if address == "local":
        if n_workers < 1:
            raise SweepError(f"--dask-workers {n_workers!r} must be an integer >= 1")
        import dask

        # workers that may start a child process: a plug-in's chunk and a limited chunk run in
        # one there (dask_task), where the run time limit's alarm can reach them
        with dask.config.set({"distributed.worker.daemon": False}):
            cluster = dist.LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                        processes=True, host="127.0.0.1",
                                        dashboard_address=None)
        try:
            return DaskConnection(address, dist.Client(cluster), cluster)
        except BaseException:
            cluster.close()
            raise
    try:
        return DaskConnection(address, dist.Client(address, timeout=timeout_s))
    except OSError as exc:  # includes TimeoutError and refused connections
        raise SweepError(f"cannot reach the Dask scheduler at {address}: "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                         ) from None


def dask_task(task: ChunkTask) -> tuple[int, BatchResult]:
    """One chunk in a Dask worker. A Dask worker runs its tasks in threads, where no alarm
    arrives: a plug-in controller's chunk (:func:`isolated`) is computed in a supervised child
    process of the worker (as :func:`run_local` does: the run time limit enforced per run, a
    crash bisected to ``crashed`` runs), when the worker may start one (not a daemon process:
    ``--dask local`` starts its workers so; a cluster of your own needs
    ``distributed.worker.daemon: false``). Otherwise, and for fxst's own controllers (which
    always return: a child process per task would cost its start-up, ~1 s), in the task's
    thread (:func:`run_task`: the limit is not enforced, a crash loses the worker)."""
    if (can_limit() or multiprocessing.current_process().daemon
            or not isolated(task.scenarios[0].controller)):
        return run_task(task)
    for result in _Supervisor([task], 1, MAX_RETRIES, None, _print_event).run():
        return result
    raise RuntimeError("bug: no result for a chunk")  # pragma: no cover


def run_dask(tasks: Sequence[ChunkTask], address: str, n_workers: int = 2, *,
             connection: DaskConnection | None = None) -> Iterator[tuple[int, BatchResult]]:
    """Run ``tasks`` on a Dask distributed cluster; yields ``(chunk_id, result)`` as they finish.

    Args:
        address: a scheduler address (``tcp://host:8786``), or ``"local"`` to start a
            ``LocalCluster`` of ``n_workers`` single-threaded worker processes on the loopback
            interface (shut down at the end).
        connection: an open :func:`connect_dask` connection to use instead (left open).

    A chunk whose workers Dask gave up on (``KilledWorker``: they died running it, after Dask's
    own retries) is yielded as failed runs (:func:`lost_chunk_result`, ``infrastructure``). A
    plug-in's chunk runs in a child process of its worker where it can (:func:`dask_task`).
    """
    dist = _distributed()
    conn = connection if connection is not None else connect_dask(address, n_workers)
    try:
        futures = {conn.client.submit(dask_task, t, pure=False): t for t in tasks}
        try:
            for fut in dist.as_completed(list(futures)):
                try:
                    yield fut.result()
                except dist.KilledWorker:
                    yield futures[fut].chunk_id, lost_chunk_result(
                        futures[fut], "worker process died (Dask KilledWorker) while running "
                        "this chunk")
        finally:
            conn.client.cancel(list(futures))
    finally:
        if connection is None:
            conn.close()
