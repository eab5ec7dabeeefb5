"""Which columns of a batch failed, why and when; the state they are frozen at.

A column fails when its controller raises or returns a bad torque, or when its state diverges;
it is then frozen at its last good state (so it cannot poison a batch call) and marked with the
reason and the time of that state (the convention of :func:`fxst.loop.driver.run_loop`: ``t_fail``
is the time of the state a failed column stays frozen at). The other columns go on.
"""

from __future__ import annotations

import numpy as np

from fxst.errors import ControllerError

__all__ = ["FailureTracker", "FAILURE_KINDS", "DIVERGED", "CONTROLLER_ERROR", "TIMED_OUT",
           "CRASHED", "INFRASTRUCTURE", "ControllerRefusal"]

#: the state left ``v_max`` or became non-finite
DIVERGED = "diverged"
#: the controller raised, or returned a torque of the wrong shape or not finite
CONTROLLER_ERROR = "controller_error"
#: the run exceeded its wall-time limit (a controller that does not return)
TIMED_OUT = "timed_out"
#: the run killed its process each time it was computed alone (twice: a plug-in's
#: ``os._exit``, a segfault in its extension; :func:`fxst.sweep.execute.run_local`): the
#: controller's failure, scored as one and never computed again on resume
CRASHED = "crashed"
#: the run could not be computed (a Dask task was lost, a process death that did not repeat
#: when the run was computed again): not the controller's doing; a bench reruns it on resume
#: and never scores it
INFRASTRUCTURE = "infrastructure"
#: every kind a column of the engine may fail with (``""``: it did not fail)
FAILURE_KINDS = ("", DIVERGED, CONTROLLER_ERROR, TIMED_OUT, CRASHED, INFRASTRUCTURE)


class ControllerRefusal(ControllerError):
    """The controller refused every run of a batch in ``reset``: each state alone raised an
    :class:`fxst.errors.FxstError` (a gain or setting this robot does not accept). Bad input
    for ``fxst run`` and ``fxst sweep`` (one line, exit status 2); ``fxst bench`` writes the
    chunk's runs as failed (``controller_error``, "cannot run") and goes on. Its message:
    ``"controller 'NAME' cannot run: <the controller's message>"``."""


class FailureTracker:
    """The failures of ``n_runs`` columns.

    Attributes:
        alive: ``(N,)`` bool, the columns still running.
        reasons: per column, ``""`` or why it failed.
        kinds: per column, ``""`` or one of :data:`FAILURE_KINDS`.
        t_fail: ``(N,)`` time of the failure (s), NaN for a column that did not fail.
        frozen: ``(q, v)`` (``(nq, N)``, ``(nv, N)``), the state each failed column is frozen
            at (the columns still alive hold nothing meaningful); None until a column fails.
    """

    def __init__(self, n_runs: int) -> None:
        self.alive = np.ones(n_runs, dtype=bool)
        self.reasons = [""] * n_runs
        self.kinds = [""] * n_runs
        self.t_fail = np.full(n_runs, np.nan)
        self.frozen: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def any_failed(self) -> bool:
        """True once some column has failed."""
        return self.frozen is not None

    def fail(self, cols: np.ndarray, reason: str, t: float, q_good: np.ndarray,
             v_good: np.ndarray, kind: str) -> None:
        """Mark the columns ``cols`` (``(N,)`` bool) that are still alive as failed at ``t`` (s)
        with ``reason`` and ``kind`` (one of :data:`FAILURE_KINDS`), frozen at their columns of
        ``(q_good, v_good)`` (``(nq, N)``, ``(nv, N)``). A column that failed before keeps its
        reason, time and frozen state."""
        assert kind in FAILURE_KINDS and kind, kind
        new = np.asarray(cols, dtype=bool) & self.alive
        if not new.any():
            return
        for j in np.flatnonzero(new):
            self.reasons[j] = reason
            self.kinds[j] = kind
            self.t_fail[j] = t
        self.alive[new] = False
        if self.frozen is None:
            self.frozen = (np.zeros_like(q_good), np.zeros_like(v_good))
        self.frozen[0][:, new] = q_good[:, new]
        self.frozen[1][:, new] = v_good[:, new]

    def restore(self, q: np.ndarray, v: np.ndarray) -> None:
        """Put the failed columns of ``q, v`` back to their frozen state (in place)."""
        if self.frozen is not None:
            dead = ~self.alive
            q[:, dead] = self.frozen[0][:, dead]
            v[:, dead] = self.frozen[1][:, dead]
