"""A controller's calls in the loop, guarded: ``reset``, ``law`` and ``derivative`` on any
columns of the batch, their outputs checked, the columns that raise found by bisection.

The calls are column-wise (:mod:`fxst.controllers.protocol`): a controller's result on some
columns does not depend on the others. When a call raises (or returns a bad shape), it is called
again on halves of its columns until the columns that raise alone are found; only those fail,
and the call's result on the others is kept (:func:`call_guarded`). A ``reset`` raising an
:class:`fxst.errors.FxstError` on every state alone is a refusal
(:class:`fxst.loop.failures.ControllerRefusal`). The driver (:mod:`fxst.loop.driver`) makes
these calls for each controller of its batch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from fxst.controllers.base import Controller, ControlOutput
from fxst.errors import FxstError
from fxst.loop.failures import ControllerRefusal
from fxst.robots.dynamics import Dynamics

__all__ = ["ALL_COLUMNS", "Columns", "Raising", "Guarded", "ControllerCalls", "call_guarded",
           "reset_controller", "tell_limits", "put_columns", "take_columns", "take_each"]

#: Every column of the batch, the one value that means it (``a[:, ALL_COLUMNS]`` is all of
#: ``a``; the loop passes ``a`` itself).
ALL_COLUMNS = slice(None)
#: Columns of a batch: an int index array, or :data:`ALL_COLUMNS`.
Columns = np.ndarray | slice
#: The columns a controller call raised on alone, each with its exception.
Raising = tuple[tuple[int, BaseException], ...]

R = TypeVar("R")
#: A guarded controller call (:func:`call_guarded`): ``(value, columns, raising)``, its result
#: on ``columns`` (None: on no column) and the columns on which it raised alone. A plain tuple:
#: two are built at every tick of the hot path.
Guarded = tuple[R | None, Columns, Raising]


def tell_limits(controller: Controller, effort_limit_Nm: np.ndarray | None, nv: int
                 ) -> np.ndarray | None:
    """Set the controller's ``effort_limit_Nm`` (``(nv,)`` N·m, read-only; None: no limit)
    before its reset (a plug-in that takes no attribute is told nothing); the ``(nv, 1)``
    limit its command is clipped at when told (None: none)."""
    told = limit = None
    if effort_limit_Nm is not None:
        told = np.array(effort_limit_Nm, dtype=float).reshape(nv)
        told.setflags(write=False)
        limit = told.reshape(nv, 1)
    try:
        controller.effort_limit_Nm = told  # type: ignore[attr-defined]
    except AttributeError:  # a plug-in object that takes no attribute (slots, frozen)
        pass
    return limit


def _columns_that_raise(call: Callable[[np.ndarray], object], cols: np.ndarray,
                        exc: BaseException) -> list[tuple[int, BaseException]]:
    """The columns of ``cols`` on which ``call`` raises alone, each with its exception, found by
    bisection (``call(cols)`` raised ``exc``): at most ``2 f log2 N`` calls for ``f`` raising
    columns among ``N``."""
    if len(cols) == 1:
        return [(int(cols[0]), exc)]
    found: list[tuple[int, BaseException]] = []
    mid = len(cols) // 2
    for half in (cols[:mid], cols[mid:]):
        try:
            call(half)
        except (Exception, SystemExit) as sub:  # user code may raise anything
            found += _columns_that_raise(call, half, sub)
    return found


def call_guarded(call: Callable[[Columns], R], cols: Columns, n_runs: int) -> Guarded[R]:
    """``call(cols)``, a controller call on the columns ``cols`` of ``n_runs``, guarded. On an
    exception: the columns that raise alone (:func:`_columns_that_raise`) with their
    exceptions, and the result of ``call`` on the others (none when the calls are not
    column-wise and the others raise too)."""
    try:
        return call(cols), cols, ()
    except (Exception, SystemExit) as exc:  # user code may raise anything
        return _after_raise(call, cols, n_runs, exc)


def _after_raise(call: Callable[[Columns], R], cols: Columns, n_runs: int,
                 first: BaseException) -> Guarded[R]:
    """What :func:`call_guarded` gives once ``call(cols)`` has raised ``first``."""
    cand = cols if isinstance(cols, np.ndarray) else np.arange(n_runs)
    raising = _columns_that_raise(call, cand, first)
    good = np.setdiff1d(cand, np.array([j for j, _ in raising], dtype=int))
    if good.size:
        try:
            return call(good), good, tuple(raising)
        except (Exception, SystemExit) as exc:  # not column-wise: every column fails
            raising += [(int(j), exc) for j in good]
    return None, good[:0], tuple(raising)


def reset_controller(controller: Controller, nominal: Dynamics, measured: tuple[np.ndarray, ...],
           name: str) -> tuple[np.ndarray, Raising]:
    """The controller's ``reset`` on the ``N`` measured initial states ``(q, v, e, ė)``
    (``(nq, N)``, ``(nv, N)``...): ``(x, raising)``, its state ``x`` ``(m, N)`` (zero in the
    columns that raised) and the columns on which it raises alone, each with its exception,
    found by bisection as for ``law`` (any exception, :class:`fxst.errors.FxstError` included:
    one bad state fails its run only).

    Raises:
        ControllerRefusal: every column alone raised an FxstError (the controller refuses this
            robot or setting: bad input, one line).
    """
    n_runs = measured[1].shape[1]

    def call(cols: Columns) -> np.ndarray:
        return np.asarray(controller.reset(nominal, *take_each(measured, cols)))

    x, done, raising = call_guarded(call, ALL_COLUMNS, n_runs)
    if not raising:
        assert x is not None
        return x, raising
    if len(raising) == n_runs and all(isinstance(exc, FxstError) for _, exc in raising):
        first = raising[0][1]
        raise ControllerRefusal(f"controller {name!r} cannot run: {first}") from first
    if x is None or not isinstance(done, np.ndarray) or not done.size:
        return np.zeros((0, n_runs)), raising
    return put_columns(np.zeros((x.shape[0], n_runs)), done, x), raising


class ControllerCalls:
    """The controller's ``law`` and ``derivative`` at one tick, on any :data:`Columns`, their
    outputs checked and every call guarded (:func:`call_guarded`)."""

    def __init__(self, controller: Controller, nv: int, n_runs: int, limit: np.ndarray | None,
                 told_is_applied: bool) -> None:
        self.controller, self.nv, self.n_runs, self.limit = controller, nv, n_runs, limit
        self.told_is_applied = told_is_applied  # the applied torque is the command as told
        self.measured: tuple[np.ndarray, ...] = ()
        self.out: ControlOutput | None = None   # the law's output on the columns `called`
        self.called: Columns = ALL_COLUMNS
        self.u = np.zeros((nv, n_runs))        # the applied torque (N·m, (nv, N))
        self.bad: np.ndarray | None = None      # (1, N): the columns whose torque was not finite

    def law_on(self, cols: Columns, t: float, measured: tuple[np.ndarray, ...],
               a_ref: np.ndarray, x: np.ndarray) -> Guarded[ControlOutput]:
        """``law`` at ``t`` (s) on the columns ``cols`` of the tick's measured ``(q, v, e, ė)``
        (``(nq, N)``, ``(nv, N)``...), ``a_ref`` (rad/s²) and the state ``x`` ``(m, N)``."""
        self.t, self.measured, self.a_ref, self.x = t, measured, a_ref, x
        try:  # call_guarded, without its frame: the hot path
            return self.law(cols), cols, ()
        except (Exception, SystemExit) as exc:  # user code may raise anything
            return _after_raise(self.law, cols, self.n_runs, exc)

    def derivative_on(self, law: Guarded[ControlOutput], u: np.ndarray, bad: np.ndarray | None
                      ) -> Guarded[np.ndarray]:
        """``derivative`` on the columns of ``law`` (the tick's, :meth:`law_on`), told the
        command: ``u`` the applied torque (N·m, ``(nv, N)``), ``bad`` the ``(1, N)`` mask of
        the columns whose command was not finite (None: none)."""
        self.out, self.called, _ = law
        self.u, self.bad = u, bad
        try:  # call_guarded, without its frame: the hot path
            return self.derivative(self.called), self.called, ()
        except (Exception, SystemExit) as exc:  # user code may raise anything
            return _after_raise(self.derivative, self.called, self.n_runs, exc)

    def law(self, cols: Columns) -> ControlOutput:
        """``law`` on the columns ``cols``; ValueError for a torque of another shape."""
        if cols is ALL_COLUMNS:  # the hot path: the arrays themselves
            q, v, e, de = self.measured
            out = self.controller.law(self.t, q, v, e, de, self.a_ref, self.x)
            _check_torque(out, self.nv, self.n_runs)
            return out
        assert isinstance(cols, np.ndarray)
        q, v, e, de = (a[:, cols] for a in self.measured)
        out = self.controller.law(self.t, q, v, e, de, self.a_ref, self.x[:, cols])
        _check_torque(out, self.nv, len(cols))
        return out

    def derivative(self, cols: Columns) -> np.ndarray:
        """``derivative`` on the columns ``cols`` (the law is called again on another set of
        columns than the tick's); ValueError for an ``ẋ`` of another shape than ``x``."""
        o = self.out if cols is self.called and self.out is not None else self.law(cols)
        if cols is ALL_COLUMNS:  # the hot path: the arrays themselves
            q, v, e, de = self.measured
            x = self.x
            told = (o.u if self.limit is None and self.bad is None
                    else self.u if self.told_is_applied else _told(o.u, cols, self.bad, self.limit))
        else:
            q, v, e, de = (a[:, cols] for a in self.measured)
            x = self.x[:, cols]
            told = _told(o.u, cols, self.bad, self.limit)
        x_dot = self.controller.derivative(self.t, q, v, e, de, told, x, o)
        _check_x_dot(x_dot, x)
        return x_dot


def _check_torque(out: ControlOutput, nv: int, n: int) -> None:
    """ValueError unless the law's torque is ``(nv, n)``."""
    if getattr(out.u, "shape", None) != (nv, n):
        raise ValueError(f"torque has shape {getattr(out.u, 'shape', None)}, expected "
                         f"{(nv, n)}")


def _check_x_dot(x_dot: np.ndarray, x: np.ndarray) -> None:
    """ValueError unless ``ẋ`` has the shape of ``x``."""
    if getattr(x_dot, "shape", None) != x.shape:
        raise ValueError(f"derivative has shape {getattr(x_dot, 'shape', None)}, expected "
                         f"{x.shape}")


def _told(u: np.ndarray, cols: Columns, bad: np.ndarray | None, limit: np.ndarray | None
          ) -> np.ndarray:
    """The command ``u`` (N·m) of the columns ``cols`` as the controller may know it: zero in
    the columns of the ``(1, N)`` mask ``bad`` (not finite), clipped at the ``(nv, 1)`` limits
    it was told; ``u`` itself if neither changes it."""
    if bad is not None:
        u = np.where(take_columns(bad, cols), 0.0, u)
    if limit is not None and (np.abs(u) > limit).any():
        u = np.clip(u, -limit, limit)
    return u


def take_columns(a: np.ndarray, cols: Columns) -> np.ndarray:
    """The columns ``cols`` of ``a`` (``a`` itself for :data:`ALL_COLUMNS`)."""
    return a if cols is ALL_COLUMNS else a[:, cols]


def take_each(arrays: tuple[np.ndarray, ...], cols: Columns) -> tuple[np.ndarray, ...]:
    """The columns ``cols`` of each of ``arrays`` (``arrays`` itself for :data:`ALL_COLUMNS`)."""
    return arrays if cols is ALL_COLUMNS else tuple(a[:, cols] for a in arrays)


def put_columns(full: np.ndarray, cols: Columns, part: np.ndarray | None) -> np.ndarray:
    """``full`` (not changed) with its columns ``cols`` replaced by ``part`` (None: zeros)."""
    if cols is ALL_COLUMNS:
        return full if part is None else part
    out = np.array(full)
    out[:, cols] = 0.0 if part is None else part
    return out
