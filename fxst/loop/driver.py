"""The fixed-step closed loop, as a short driver over named parts.

At each control tick ``k`` (time ``t_k = k T_c``, :class:`fxst.loop.clock.Clock`):

1. the reference gives ``(q_ref, v_ref, a_ref)(t_k)``; the true error is ``e = q ⊖ q_ref``;
2. the sensor (:mod:`fxst.plants.sensors`, optional) gives the measured state the controller sees;
3. the controller (:mod:`fxst.controllers`) returns its command ``u`` (reset at ``k = 0``,
   after it was told its effort limits);
4. the actuator (:mod:`fxst.plants.actuator`) turns the command into the applied torque;
5. the metrics (:mod:`fxst.measures.running_metrics`) take ``(e, u)``, the recorder
   (:mod:`fxst.loop.recorder`) keeps the tick if asked;
6. the controller's state advances by explicit Euler, ``x ← x + T_c ẋ`` (``ẋ`` from its
   ``derivative``, told its own command ``u`` clipped at its effort limits: never the torque
   after delay or lag), and the plant (:mod:`fxst.plants.plant`) by ``m`` RK4 steps under the held
   applied torque (:mod:`fxst.loop.integrator`);
7. the failure tracker (:mod:`fxst.loop.failures`) freezes a column whose controller failed or whose
   state diverged (non-finite, or ``|v| > v_max``); the others go on.

Everything is column-batched: ``N`` runs advance in lock-step (``N = 1`` for one run). When the
controller's ``reset``, ``law`` or ``derivative`` raises (or returns a bad shape), the columns
that raise are found by calling it again on halves of the columns (bisection; the calls are
column-wise, see :mod:`fxst.controllers.protocol`): only those fail, the others go on with the
values computed for them, and the controller is called on them alone from then on. A ``reset``
raising an :class:`fxst.errors.FxstError` on every state alone is a refusal (bad input:
:class:`fxst.loop.failures.ControllerRefusal`), not failed runs. Only the
controller's own calls are guarded: an exception of fxst's own parts (sensor, plant, actuator,
recorder, metrics) propagates with its traceback. A failed column is frozen at the state of the
tick it failed at and stamped with that tick's time (a divergence over period ``k`` freezes it
at tick ``k``).

The recorded ``η = a_true(q, v, u) − aba_nominal(q, v, u)`` is the lumped uncertainty of (2),
at the true state. The entry that builds these parts from a scenario is
:func:`fxst.loop.engine.run_batch`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import isfinite
from typing import TypeVar

import numpy as np
import pinocchio as pin

from fxst.controllers.base import Controller, ControlOutput
from fxst.errors import FxstError
from fxst.loop.clock import Clock
from fxst.loop.failures import CONTROLLER_ERROR, DIVERGED, ControllerRefusal, FailureTracker
from fxst.loop.recorder import Recorder
from fxst.measures.running_metrics import RunningMetrics
from fxst.plants.actuator import Actuator
from fxst.plants.plant import Plant
from fxst.plants.sensors import Sensor
from fxst.reference import JointReference
from fxst.robots.dynamics import Dynamics

__all__ = ["LoopOutcome", "run_loop", "REFERENCE_BLOCK_TICKS"]

#: Control ticks of the reference sampled at once.
REFERENCE_BLOCK_TICKS = 2048
_NO_COLUMN = np.zeros(1, dtype=bool)  # the mask of no column (a finite torque sum)

R = TypeVar("R")


@dataclass(frozen=True)
class LoopOutcome:
    """What :func:`run_loop` leaves besides the recorder and the metrics it was given.

    ``failed[j]`` is why column ``j`` failed (``""``: it did not), ``kinds[j]`` the kind
    (:data:`fxst.loop.failures.FAILURE_KINDS`), ``t_fail[j]`` when (s, NaN if it did not: the time
    of the state the column is frozen at); ``e0`` ``(nv, N)`` the initial true error (rad; NaN
    if the controller's reset failed).
    """

    failed: tuple[str, ...]
    t_fail: np.ndarray
    e0: np.ndarray
    kinds: tuple[str, ...]


class _ReferenceSamples:
    """``(q_ref, v_ref, a_ref)`` at the control ticks, sampled a block of ticks at a time."""

    def __init__(self, reference: JointReference, clock: Clock, nominal: Dynamics) -> None:
        self.reference, self.clock, self.nominal = reference, clock, nominal
        self.neutral = pin.neutral(nominal.model)[:, None]
        self.lo = self.hi = 0

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self.lo <= k < self.hi:
            self.lo, self.hi = k, min(k + REFERENCE_BLOCK_TICKS, self.clock.n_ticks + 1)
            m = self.clock.m
            t = self.clock.stage_times(2 * m * self.lo, 2 * m * (self.hi - 1) + 1)[::2 * m]
            th, dth, ddth = self.reference.sample(t)
            if self.nominal.euclidean:
                self.q = th[:, :, None] + self.neutral[None]
            else:
                self.q = np.stack([self.nominal.integrate(self.neutral, x[:, None]) for x in th])
            self.v, self.a = dth[:, :, None], ddth[:, :, None]
        i = k - self.lo
        return self.q[i], self.v[i], self.a[i]


def run_loop(*, nominal: Dynamics, controller: Controller, plant: Plant, actuator: Actuator,
             sensor: Sensor | None, reference: JointReference, clock: Clock, q0: np.ndarray,
             v0: np.ndarray, recorder: Recorder, metrics: RunningMetrics, v_max: float,
             on_tick: Callable[[int, float, np.ndarray, np.ndarray], None] | None = None,
             effort_limit_Nm: np.ndarray | None = None) -> LoopOutcome:
    """Simulate ``N`` closed-loop runs in lock-step from ``(q0, v0)`` (``(nq, N)``, ``(nv, N)``).

    Args:
        nominal: the controller's model (what ``controller.reset`` is given).
        controller, plant, actuator, sensor: the parts (see the module docstring).
        reference, clock: the reference trajectory and the run's clock.
        recorder, metrics: filled in place (the metrics at every tick).
        v_max: a column with ``max |v|`` above this (rad/s) is marked diverged.
        on_tick: called at every tick ``k`` (time ``t`` s) as ``on_tick(k, t, e, u)``, with the
            true error ``e`` (rad) and the applied torque ``u`` (N·m), ``(nv, N)`` each.
        effort_limit_Nm: ``(nv,)`` the torque limits the controller is told (N·m, ``inf`` for
            a joint without one; None: the run does not saturate). Set as the controller's
            ``effort_limit_Nm`` before ``reset``; its ``derivative`` gets its command clipped at
            them. The actuator applies its own saturation to the plant's torque.

    Raises:
        ControllerRefusal: the controller's ``reset`` raised an FxstError on every initial state
            alone (a setting it rejects: bad input, not failed runs). A ``reset`` that raises on
            some states only fails those runs (``controller_error``, at ``t = 0``).
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _run(nominal, controller, plant, actuator, sensor, reference, clock, q0, v0,
                    recorder, metrics, v_max, on_tick, effort_limit_Nm)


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


def _guarded(call: Callable[[np.ndarray | None], R], cols: np.ndarray | None, n_runs: int
             ) -> tuple[R | None, np.ndarray | None, list[tuple[int, BaseException]]]:
    """``call(cols)``, a controller call on the columns ``cols`` (an int index array; None: all
    ``n_runs``), as ``(result, columns computed, raising)``. On an exception: the columns that
    raise alone (:func:`_columns_that_raise`) with their exceptions, and the result of ``call``
    on the others (none when the calls are not column-wise and the others raise too)."""
    try:
        return call(cols), cols, []
    except (Exception, SystemExit) as exc:  # user code may raise anything
        return _after_raise(call, cols, n_runs, exc)


def _after_raise(call: Callable[[np.ndarray | None], R], cols: np.ndarray | None, n_runs: int,
                 first: BaseException
                 ) -> tuple[R | None, np.ndarray | None, list[tuple[int, BaseException]]]:
    """What :func:`_guarded` gives once ``call(cols)`` has raised ``first``."""
    cand = np.arange(n_runs) if cols is None else cols
    raising = _columns_that_raise(call, cand, first)
    good = np.setdiff1d(cand, np.array([j for j, _ in raising], dtype=int))
    if good.size:
        try:
            return call(good), good, raising
        except (Exception, SystemExit) as exc:  # not column-wise: every column fails
            raising += [(int(j), exc) for j in good]
    return None, good[:0], raising


def _reset(controller: Controller, nominal: Dynamics, q: np.ndarray, v: np.ndarray,
           e: np.ndarray, de: np.ndarray, name: str
           ) -> tuple[np.ndarray, list[tuple[int, BaseException]]]:
    """The controller's ``reset`` on the ``N`` measured initial states (``(nq, N)``, ``(nv, N)``):
    ``(x, raising)``, its state ``x`` ``(m, N)`` (zero in the columns that raised) and the
    columns on which it raises alone, each with its exception, found by bisection as for
    ``law`` (any exception, :class:`fxst.errors.FxstError` included: one bad state fails its
    run only).

    Raises:
        ControllerRefusal: every column alone raised an FxstError (the controller refuses this
            robot or setting: bad input, one line).
    """
    n_runs = v.shape[1]

    def call(cols: np.ndarray | None) -> np.ndarray:
        return np.asarray(controller.reset(nominal, _take(q, cols), _take(v, cols),
                                           _take(e, cols), _take(de, cols)))

    x, done, raising = _guarded(call, None, n_runs)
    if not raising:
        assert x is not None
        return x, raising
    if len(raising) == n_runs and all(isinstance(exc, FxstError) for _, exc in raising):
        first = raising[0][1]
        raise ControllerRefusal(f"controller {name!r} cannot run: {first}") from first
    if x is None or done is None or not done.size:
        return np.zeros((0, n_runs)), raising
    return _put(np.zeros((x.shape[0], n_runs)), done, x), raising


class _ControllerCalls:
    """The controller's ``law`` and ``derivative`` at one tick (set by :meth:`at`), on any
    columns ``cols`` (an int index array; None: all ``n_runs``), their outputs checked."""

    def __init__(self, controller: Controller, nv: int, n_runs: int,
                 limit: np.ndarray | None) -> None:
        self.controller, self.nv, self.n_runs, self.limit = controller, nv, n_runs, limit
        self.out: ControlOutput | None = None   # the law's output on the columns `called`
        self.called: np.ndarray | None = None
        self.bad: np.ndarray | None = None      # (1, N): the columns whose torque was not finite

    def at(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
           a_ref: np.ndarray, x: np.ndarray, out: ControlOutput | None = None,
           called: np.ndarray | None = None, bad: np.ndarray | None = None) -> None:
        """The tick's arguments (the measured state, ``(nq, N)`` / ``(nv, N)``), and once the
        law has run its output on the columns ``called`` and the ``(1, N)`` mask ``bad``."""
        self.t, self.q, self.v, self.e, self.de, self.a_ref, self.x = t, q, v, e, de, a_ref, x
        self.out, self.called, self.bad = out, called, bad

    def law(self, cols: np.ndarray | None) -> ControlOutput:
        """``law`` on the columns ``cols``; ValueError for a torque of another shape."""
        out = self.controller.law(self.t, _take(self.q, cols), _take(self.v, cols),
                                  _take(self.e, cols), _take(self.de, cols), self.a_ref,
                                  _take(self.x, cols))
        _check_torque(out, self.nv, self.n_runs if cols is None else len(cols))
        return out

    def derivative(self, cols: np.ndarray | None) -> np.ndarray:
        """``derivative`` on the columns ``cols`` (the law is called again on another set of
        columns than the tick's); ValueError for an ``ẋ`` of another shape than ``x``."""
        o = self.out if cols is self.called and self.out is not None else self.law(cols)
        x = _take(self.x, cols)
        x_dot = self.controller.derivative(self.t, _take(self.q, cols), _take(self.v, cols),
                                           _take(self.e, cols), _take(self.de, cols),
                                           _told(o.u, cols, self.bad, self.limit), x, o)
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


def _told(u: np.ndarray, cols: np.ndarray | None, bad: np.ndarray | None,
          limit: np.ndarray | None) -> np.ndarray:
    """The command ``u`` (N·m) of the columns ``cols`` as the controller may know it: zero in
    the columns of the ``(1, N)`` mask ``bad`` (not finite), clipped at the ``(nv, 1)`` limits
    it was told; ``u`` itself if neither changes it."""
    if bad is not None:
        u = np.where(_take(bad, cols), 0.0, u)
    if limit is not None and (np.abs(u) > limit).any():
        u = np.clip(u, -limit, limit)
    return u


def _take(a: np.ndarray, cols: np.ndarray | None) -> np.ndarray:
    """The columns ``cols`` of ``a`` (all of them for None: ``a`` itself)."""
    return a if cols is None else a[:, cols]


def _put(full: np.ndarray, cols: np.ndarray | None, part: np.ndarray | None) -> np.ndarray:
    """``full`` (not changed) with its columns ``cols`` replaced by ``part`` (None: zeros)."""
    if cols is None:
        return full if part is None else part
    out = np.array(full)
    out[:, cols] = 0.0 if part is None else part
    return out


def _run(nominal: Dynamics, controller: Controller, plant: Plant, actuator: Actuator,
         sensor: Sensor | None, reference: JointReference, clock: Clock, q: np.ndarray,
         v: np.ndarray, recorder: Recorder, metrics: RunningMetrics, v_max: float,
         on_tick: Callable[[int, float, np.ndarray, np.ndarray], None] | None,
         effort_limit_Nm: np.ndarray | None) -> LoopOutcome:
    nv, n_runs = v.shape
    m, n_ticks, period = clock.m, clock.n_ticks, clock.control_period
    ref = _ReferenceSamples(reference, clock, nominal)
    failures = FailureTracker(n_runs)
    name = getattr(controller, "name", type(controller).__name__)
    zeros = np.zeros((nv, n_runs))  # the torque of a failed law; the signal a law lacks
    zeros.setflags(write=False)
    ideal, clip_cols = actuator.ideal, actuator.clip_columns
    actuator.reset(nv, n_runs, period)
    limit = None
    if effort_limit_Nm is not None:
        told = np.array(effort_limit_Nm, dtype=float).reshape(nv)
        told.setflags(write=False)
        limit = told.reshape(nv, 1)
    else:
        told = None
    clip = actuator.clip_limit  # the applied torque is the command as told (clipped at limit)
    told_is_applied = limit is not None and clip is not None and np.array_equal(clip, limit)
    try:  # what the controller is told before its reset
        controller.effort_limit_Nm = told  # type: ignore[attr-defined]
    except AttributeError:  # a plug-in object that takes no attribute (slots, frozen)
        pass
    difference = nominal.difference
    e0 = np.full((nv, n_runs), np.nan)
    x = zeros
    half_dt, ref_at, record = clock.dt / 2.0, ref.at, recorder.record
    add_reduce = np.add.reduce
    calls = _ControllerCalls(controller, nv, n_runs, limit)

    raised = np.zeros(n_runs, dtype=bool)  # the columns whose controller call raised
    # the columns the controller is called on (None: all of them): all but those whose call
    # raised (a frozen column's law is computed, on its frozen state, and not used)
    running: np.ndarray | None = None
    out: ControlOutput | None        # the law's output on the columns `called` (None: all)
    x_dot: np.ndarray | None         # the derivative's on the columns `stepped` (None: all)
    called: np.ndarray | None
    stepped: np.ndarray | None
    raising: list[tuple[int, BaseException]]

    def fail_each(raising: list[tuple[int, BaseException]], t: float, q: np.ndarray,
                  v: np.ndarray) -> None:
        for j, exc in raising:
            col = np.zeros(n_runs, dtype=bool)
            col[j] = raised[j] = True
            failures.fail(col, f"controller {name!r} raised {type(exc).__name__}: "
                          f"{exc}", t, q, v, CONTROLLER_ERROR)

    for k in range(n_ticks + 1):
        h0 = 2 * k * m              # clock.tick_stage(k)
        t = h0 * half_dt            # clock.stage_time(h0)
        qr, vr, ar = ref_at(k)
        e = difference(qr, q)
        de = v - vr
        if sensor is None:
            qm, vm, em, dem = q, v, e, de
        else:
            qm, vm = sensor.measure(q, v)
            em, dem = difference(qr, qm), vm - vr
        if k == 0:
            e0 = e.copy()
            x, raising = _reset(controller, nominal, qm, vm, em, dem, name)
            if raising:
                for j, exc in raising:
                    raised[j] = True
                    failures.fail(np.arange(n_runs) == j, f"controller {name!r} raised "
                                  f"{type(exc).__name__} in reset: {exc}", t, q, v,
                                  CONTROLLER_ERROR)
                if not failures.alive.any():
                    return LoopOutcome(tuple(failures.reasons), failures.t_fail, e0,
                                       tuple(failures.kinds))
                running = np.flatnonzero(~raised)
        bad_cols = None  # (1, N): the columns whose torque was not finite
        if running is None:  # every column: one call (the hot path)
            try:
                out = controller.law(t, qm, vm, em, dem, ar, x)
                _check_torque(out, nv, n_runs)
                called, raising = None, []
            except (Exception, SystemExit) as exc:  # user code may raise anything
                calls.at(t, qm, vm, em, dem, ar, x)
                out, called, raising = _after_raise(calls.law, None, n_runs, exc)
        else:
            calls.at(t, qm, vm, em, dem, ar, x)
            out, called, raising = _guarded(calls.law, running, n_runs)
        if raising:
            fail_each(raising, t, q, v)
            running = np.flatnonzero(~raised)
        u_law = zeros if out is None else out.u if called is None else _put(zeros, called,
                                                                           out.u)
        if not ideal:
            # a finite sum: every torque is finite (the mask only when it is not)
            bad = (_NO_COLUMN if isfinite(add_reduce(u_law, axis=None))
                   else np.asarray(~np.isfinite(u_law).all(axis=0)))
            if bad.any():  # an actuator would hide it: a non-finite torque fails its column
                failures.fail(bad, f"controller {name!r} returned a non-finite torque", t,
                              q, v, CONTROLLER_ERROR)
                u_law = np.where(bad, 0.0, u_law)
                bad_cols = bad[None]
            u = actuator(k, u_law)
        else:
            u = u_law
        a1 = plant.accel(h0, q, v, u)
        metrics.update(k, t, e, u)
        if on_tick is not None:
            on_tick(k, t, e, u)
        if recorder.wants(k):
            s_rec = eta_rec = zeros
            a_nom = None
            if out is not None and called is None:
                s_rec = zeros if out.s is None else out.s
                eta_rec = zeros if out.eta_hat is None else out.eta_hat
                if sensor is None and u is out.u:
                    a_nom = out.a_cmd  # u = rnea_nominal(q, v, a_cmd) at the true state
                elif sensor is None and clip_cols is not None and out.a_cmd is not None:
                    # per column, as alone: a_cmd where the saturation left the command as is
                    a_nom = np.where((u == out.u).all(axis=0) & clip_cols, out.a_cmd,
                                     nominal.aba(q, v, u))
            elif out is not None:
                s_rec = _put(zeros, called, out.s)
                eta_rec = _put(zeros, called, out.eta_hat)
            if a_nom is None:
                a_nom = nominal.aba(q, v, u)
            record(t, q, v, qr, vr, e, u, s_rec, eta_rec, a1 - a_nom)
        if k == n_ticks:
            break
        if out is not None:
            if called is None:  # every column: one call (the hot path)
                try:
                    x_dot = controller.derivative(
                        t, qm, vm, em, dem, out.u if limit is None and bad_cols is None
                        else u if told_is_applied else _told(out.u, None, bad_cols, limit),
                        x, out)
                    _check_x_dot(x_dot, x)
                    stepped, raising = None, []
                except (Exception, SystemExit) as exc:  # user code may raise anything
                    calls.at(t, qm, vm, em, dem, ar, x, out, None, bad_cols)
                    x_dot, stepped, raising = _after_raise(calls.derivative, None, n_runs, exc)
            else:
                calls.at(t, qm, vm, em, dem, ar, x, out, called, bad_cols)
                x_dot, stepped, raising = _guarded(calls.derivative, called, n_runs)
            if raising:
                fail_each(raising, t, q, v)
                running = np.flatnonzero(~raised)
            if x_dot is not None:
                x = x + period * x_dot if stepped is None else _put(
                    x, stepped, _take(x, stepped) + period * x_dot)
        q_prev, v_prev = q, v
        q, v = plant.advance(q, v, u, h0, m, a1)
        if not np.abs(v).max() < v_max and (
                diverged := ~(np.abs(v).max(axis=0) < v_max) & failures.alive).any():
            bad_u = diverged & ~np.isfinite(u).all(axis=0)
            if bad_u.any():
                failures.fail(bad_u, f"controller {name!r} returned a non-finite torque", t,
                              q_prev, v_prev, CONTROLLER_ERROR)
            failures.fail(diverged, f"state diverged (|v| > {v_max:g} rad/s or not finite)",
                          t, q_prev, v_prev, DIVERGED)
        if failures.any_failed:
            failures.restore(q, v)
            if not failures.alive.any():
                break  # every column failed: keep what was recorded so far
    metrics.finish()
    return LoopOutcome(tuple(failures.reasons), failures.t_fail, e0, tuple(failures.kinds))
