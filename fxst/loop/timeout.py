"""A wall-time limit on a run: an alarm that interrupts a controller call that never returns.

:func:`time_limit` arms a ``SIGALRM`` timer (``signal.setitimer``) for the code in its
``with`` block. When it expires, :class:`RunTimeout` is raised in whatever Python code is
running, a plug-in's ``law`` / ``derivative`` / ``reset`` or fxst's own code. It is a
``BaseException``: neither a plug-in's ``except Exception`` nor the loop's guards of the user's
calls stop it, so it leaves the batch, and the caller
(:func:`fxst.sweep.execute.simulate_limited`) reruns the batch's runs one by one within the
limit, failing those that pass it again with kind ``timed_out``
(:data:`fxst.loop.failures.TIMED_OUT`). A ``time.sleep``, a busy Python
loop and a wait on a lock or socket are all interrupted; a C call that never returns to Python
(a deadlock inside an extension) is not: in a worker process the supervisor kills it after a
hard limit (:func:`fxst.sweep.execute.hard_limit_s`).

Signals reach the main thread only, so the limit is enforced where a run or a chunk runs in its
process's main thread: ``fxst run``, a sweep/bench in this process, in its local worker
processes or in a plug-in's child process (:func:`fxst.sweep.execute.simulate_chunk`). In any
other thread (a Dask worker runs its tasks in threads) :func:`time_limit` enforces nothing and
says so (it yields False).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["RunTimeout", "RUN_TIMEOUT_S", "can_limit", "time_limit"]

#: The default per-run limit of ``fxst sweep`` and ``fxst bench``, s (``fxst run``: none).
RUN_TIMEOUT_S = 600.0


class RunTimeout(BaseException):
    """A run passed its wall-time limit (raised by :func:`time_limit`'s alarm).

    A ``BaseException``, like ``KeyboardInterrupt``: a plug-in's ``except Exception`` does not
    swallow it, and fxst's guards around user code catch it by name (failure kind
    ``timed_out``). Its message: ``"the run time limit of S s passed"``.
    """


def can_limit() -> bool:
    """True where :func:`time_limit` can enforce a limit (the main thread, a POSIX alarm)."""
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()


@contextmanager
def time_limit(seconds: float | None) -> Iterator[bool]:
    """Raise :class:`RunTimeout` in the code of the ``with`` block once it has run ``seconds``
    s of wall time (None: no limit). Yields whether the limit is enforced (False outside the
    main thread: see the module docstring). The alarm fires once; the previous ``SIGALRM``
    handler is restored on exit, and a timer that was running (another limit, a test
    harness's) is re-armed with the time it had left (at once if that passed meanwhile).

    Raises:
        ValueError: ``seconds`` is not a positive number (a bug of the caller: the CLI checks).
    """
    if seconds is None or not can_limit():
        yield False
        return
    if not seconds > 0:
        raise ValueError(f"time_limit({seconds!r}): the limit must be > 0 s")
    armed = [True]

    def on_alarm(signum: int, frame: FrameType | None) -> None:
        if armed[0]:
            armed[0] = False
            raise RunTimeout(f"the run time limit of {seconds:g} s passed")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    t0 = time.monotonic()
    left, interval = signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield True
    finally:
        armed[0] = False  # an alarm arriving now is ignored
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if left > 0:
            signal.setitimer(signal.ITIMER_REAL, max(1e-6, left - (time.monotonic() - t0)),
                             interval)
