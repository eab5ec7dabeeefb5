"""The fixed-step closed loop, as a short driver over named parts.

At each control tick ``k`` (time ``t_k = k T_c``, :class:`fxst.clock.Clock`):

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
   applied torque (:mod:`fxst.plants.integrator`);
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
:func:`fxst.engine.run_batch`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import isfinite
from typing import TypeVar

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.controllers.base import Controller, ControlOutput
from fxst.errors import FxstError
from fxst.loop.failures import CONTROLLER_ERROR, DIVERGED, ControllerRefusal, FailureTracker
from fxst.loop.recorder import Recorder
from fxst.measures.running_metrics import RunningMetrics
from fxst.plants.actuator import Actuator
from fxst.plants.plant import Plant
from fxst.plants.sensors import Sensor
from fxst.reference import JointReference
from fxst.robots.dynamics import Dynamics

__all__ = ["LoopParts", "LoopOutcome", "run_loop", "REFERENCE_BLOCK_TICKS", "ALL_COLUMNS",
           "Columns", "OnTick"]

#: Control ticks of the reference sampled at once.
REFERENCE_BLOCK_TICKS = 2048
#: Every column of the batch, the one value that means it (``a[:, ALL_COLUMNS]`` is all of
#: ``a``; the loop passes ``a`` itself).
ALL_COLUMNS = slice(None)
#: Columns of a batch: an int index array, or :data:`ALL_COLUMNS`.
Columns = np.ndarray | slice
#: ``on_tick(k, t, e, u)``: tick ``k`` at ``t`` (s), the true error ``e`` (rad) and the applied
#: torque ``u`` (N·m), ``(nv, N)`` each.
OnTick = Callable[[int, float, np.ndarray, np.ndarray], None]
#: The columns a controller call raised on alone, each with its exception.
Raising = tuple[tuple[int, BaseException], ...]
_NO_COLUMN = np.zeros(1, dtype=bool)  # the mask of no column (a finite torque sum)

R = TypeVar("R")
#: A guarded controller call (:func:`_call_guarded`): ``(value, columns, raising)``, its result
#: on ``columns`` (None: on no column) and the columns on which it raised alone. A plain tuple:
#: two are built at every tick of the hot path.
Guarded = tuple[R | None, Columns, Raising]


@dataclass(frozen=True)
class LoopParts:
    """The parts of a closed loop of ``N`` columns (the module docstring), built from a
    scenario by :func:`fxst.engine.run_batch`.

    Attributes:
        nominal: the controller's model (what ``controller.reset`` is given).
        controller: the controller (:mod:`fxst.controllers`).
        plant: the true plant (:class:`fxst.plants.plant.Plant`).
        actuator: the command → the applied torque (:class:`fxst.plants.actuator.Actuator`).
        sensor: the true state → the measured one (None: the controller sees the true state).
        reference: the reference trajectory.
        clock: the run's clock (ticks and stages).
        recorder: the trajectory record, filled in place.
        metrics: the running metrics, updated in place at every tick.
    """

    nominal: Dynamics
    controller: Controller
    plant: Plant
    actuator: Actuator
    sensor: Sensor | None
    reference: JointReference
    clock: Clock
    recorder: Recorder
    metrics: RunningMetrics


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



def run_loop(parts: LoopParts, q0: np.ndarray, v0: np.ndarray, *, v_max: float,
             on_tick: OnTick | None = None, effort_limit_Nm: np.ndarray | None = None
             ) -> LoopOutcome:
    """Simulate ``N`` closed-loop runs of ``parts`` in lock-step from ``(q0, v0)`` (``(nq, N)``,
    ``(nv, N)``).

    Args:
        parts: the loop's parts (:class:`LoopParts`); its recorder and metrics are filled in
            place (the metrics at every tick).
        q0, v0: the initial states (rad, rad/s).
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
        return _Loop(parts, v0.shape, v_max, effort_limit_Nm).run(q0, v0, on_tick)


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


class _Loop:
    """``N`` runs of :class:`LoopParts` (:func:`run_loop`): what is fixed over the runs, the
    driver (:meth:`run`) and the steps of a tick."""

    def __init__(self, parts: LoopParts, shape: tuple[int, int], v_max: float,
                 effort_limit_Nm: np.ndarray | None) -> None:
        nv, n_runs = shape
        self.parts, self.n_runs, self.v_max = parts, n_runs, v_max
        self.reference = _ReferenceSamples(parts.reference, parts.clock, parts.nominal)
        self.failures = FailureTracker(n_runs)
        self.name = getattr(parts.controller, "name", type(parts.controller).__name__)
        self.zeros = np.zeros((nv, n_runs))  # the torque of a failed law; the signal a law lacks
        self.zeros.setflags(write=False)
        actuator = parts.actuator
        self.ideal, self.clip_cols = actuator.ideal, actuator.clip_columns
        actuator.reset(nv, n_runs, parts.clock.control_period)
        limit = _tell_limits(parts.controller, effort_limit_Nm, nv)
        clip = actuator.clip_limit  # the applied torque is the command as told (clipped at limit)
        told_is_applied = limit is not None and clip is not None and np.array_equal(clip, limit)
        self.calls = _ControllerCalls(parts.controller, nv, n_runs, limit, told_is_applied)
        self.e0 = np.full((nv, n_runs), np.nan)
        # what the steps of every tick call, bound once
        self.ref_at, self.sensor = self.reference.at, parts.sensor
        self.difference, self.nominal_aba = parts.nominal.difference, parts.nominal.aba
        self.plant_advance = parts.plant.advance

    def run(self, q: np.ndarray, v: np.ndarray, on_tick: OnTick | None) -> LoopOutcome:
        """The driver: from ``(q, v)``, the steps of each tick in the module docstring's order."""
        p, calls, failures = self.parts, self.calls, self.failures
        plant, metrics, recorder = p.plant, p.metrics, p.recorder
        m, n_ticks, period = p.clock.m, p.clock.n_ticks, p.clock.control_period
        half_dt, v_max, apply = p.clock.dt / 2.0, self.v_max, self.apply
        ref_at, difference, sensor, plant_advance = (self.ref_at, self.difference, self.sensor,
                                                     self.plant_advance)
        # the columns the controller is called on: all but those whose call raised (a frozen
        # column's law is computed, on its frozen state, and not used)
        running: Columns = ALL_COLUMNS
        x = self.zeros
        for k in range(n_ticks + 1):
            h0 = 2 * k * m              # clock.tick_stage(k)
            t = h0 * half_dt            # clock.stage_time(h0)
            ref = ref_at(k)             # (q_ref, v_ref, a_ref)(t_k)
            e = difference(ref[0], q)   # the true error, and what the controller sees
            measured = (q, v, e, v - ref[1]) if sensor is None else self.measure(ref, q, v)
            if k == 0:
                x, running = self.reset(t, q, v, e, measured)
                if not failures.alive.any():
                    return self.outcome()
            law = calls.law_on(running, t, measured, ref[2], x)
            out, _, raising = law
            if raising:
                running = self.fail_raising(raising, running, t, q, v)
            u, bad = apply(k, t, q, v, law)
            a1 = plant.accel(h0, q, v, u)
            metrics.update(k, t, e, u)
            if on_tick is not None:
                on_tick(k, t, e, u)
            if recorder.wants(k):
                self.record(t, q, v, ref, e, u, law, a1)
            if k == n_ticks:
                break
            if out is not None:
                x_dot, stepped, raising = calls.derivative_on(law, u, bad)
                if raising:
                    running = self.fail_raising(raising, running, t, q, v)
                if x_dot is not None:  # explicit Euler on the columns it was computed on
                    x = (x + period * x_dot if stepped is ALL_COLUMNS
                         else _put(x, stepped, x[:, stepped] + period * x_dot))
            q_prev, v_prev = q, v
            q, v = plant_advance(q, v, u, h0, m, a1)  # m RK4 steps under the held torque
            if not np.abs(v).max() < v_max:
                self.fail_diverged(t, q_prev, v_prev, v, u)
            if failures.any_failed:
                failures.restore(q, v)  # every failed column back to its frozen state
                if not failures.alive.any():
                    break  # every column failed: keep what was recorded so far
        metrics.finish()
        return self.outcome()

    def measure(self, ref: tuple[np.ndarray, np.ndarray, np.ndarray], q: np.ndarray,
                v: np.ndarray) -> tuple[np.ndarray, ...]:
        """The measured ``(q, v, e, ė)`` the controller sees through the sensor, ``e = q_m ⊖
        q_ref`` (rad, ``(nv, N)``), from the true ``(q, v)`` and the tick's reference ``ref``
        ``(q_ref, v_ref, a_ref)``."""
        assert self.sensor is not None
        qr, vr, _ = ref
        qm, vm = self.sensor.measure(q, v)
        return qm, vm, self.difference(qr, qm), vm - vr

    def reset(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              measured: tuple[np.ndarray, ...]) -> tuple[np.ndarray, Columns]:
        """Tick 0: keep the initial true error ``e``; the controller's ``reset`` on the measured
        states (:func:`_reset`): its state ``x`` ``(m, N)`` and the columns it is called on from
        then on (a column whose reset raised fails, frozen at ``(q, v)``)."""
        self.e0 = e.copy()
        x, raising = _reset(self.parts.controller, self.parts.nominal, measured, self.name)
        if not raising:
            return x, ALL_COLUMNS
        return x, self.fail_raising(raising, ALL_COLUMNS, t, q, v, " in reset")

    def fail_raising(self, raising: Raising, running: Columns, t: float, q: np.ndarray,
                     v: np.ndarray, where: str = "") -> Columns:
        """Fail each column of ``raising`` at ``t`` (s), frozen at ``(q, v)``; the columns of
        ``running`` left."""
        keep = np.zeros(self.n_runs, dtype=bool)
        keep[running] = True
        for j, exc in raising:
            col = np.zeros(self.n_runs, dtype=bool)
            col[j] = True
            keep[j] = False
            self.failures.fail(col, f"controller {self.name!r} raised {type(exc).__name__}"
                               f"{where}: {exc}", t, q, v, CONTROLLER_ERROR)
        return np.flatnonzero(keep)

    def apply(self, k: int, t: float, q: np.ndarray, v: np.ndarray,
              law: Guarded[ControlOutput]) -> tuple[np.ndarray, np.ndarray | None]:
        """The torque applied at tick ``k`` (N·m, ``(nv, N)``: zero where the law was not
        computed) and the ``(1, N)`` mask of the columns whose command was not finite (None:
        none, or an ideal actuator); those fail, frozen at ``(q, v)``, their command zeroed
        (an actuator would hide it)."""
        out, cols, _ = law
        u_law = (self.zeros if out is None else out.u if cols is ALL_COLUMNS
                 else _put(self.zeros, cols, out.u))
        if self.ideal:
            return u_law, None
        # a finite sum: every torque is finite (the mask only when it is not)
        bad = (_NO_COLUMN if isfinite(np.add.reduce(u_law, axis=None))
               else np.asarray(~np.isfinite(u_law).all(axis=0)))
        if not bad.any():
            return self.parts.actuator(k, u_law), None
        self.failures.fail(bad, f"controller {self.name!r} returned a non-finite torque", t, q,
                           v, CONTROLLER_ERROR)
        return self.parts.actuator(k, np.where(bad, 0.0, u_law)), bad[None]

    def record(self, t: float, q: np.ndarray, v: np.ndarray,
               ref: tuple[np.ndarray, np.ndarray, np.ndarray], e: np.ndarray, u: np.ndarray,
               law: Guarded[ControlOutput], a1: np.ndarray) -> None:
        """Keep the tick at ``t`` (s): the law's ``s`` and ``η̂`` (zero where it gives none or
        was not computed) and ``η = a1 − a_nominal`` at the true state (``a1`` the plant's)."""
        (out, cols, _), zeros = law, self.zeros
        s_rec = eta_rec = zeros
        a_nom = None
        if out is not None and cols is ALL_COLUMNS:  # the hot path: no copy
            s_rec = zeros if out.s is None else out.s
            eta_rec = zeros if out.eta_hat is None else out.eta_hat
            if self.sensor is None:
                a_nom = out.a_cmd if u is out.u else self.commanded_accel(q, v, u, out)
        elif out is not None:
            s_rec, eta_rec = _put(zeros, cols, out.s), _put(zeros, cols, out.eta_hat)
        if a_nom is None:
            a_nom = self.nominal_aba(q, v, u)
        qr, vr, _ = ref
        self.parts.recorder.record(t, q, v, qr, vr, e, u, s_rec, eta_rec, a1 - a_nom)

    def commanded_accel(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, out: ControlOutput
                        ) -> np.ndarray | None:
        """``aba_nominal(q, v, u)`` (rad/s²) from the law's ``a_cmd`` where it is that (``u =
        rnea_nominal(q, v, a_cmd)`` at the true state) and ``u`` is not the command itself:
        per column, as alone, where a saturation left the command as is; None: not known."""
        if self.clip_cols is not None and out.a_cmd is not None:
            return np.where((u == out.u).all(axis=0) & self.clip_cols, out.a_cmd,
                            self.nominal_aba(q, v, u))
        return None

    def fail_diverged(self, t: float, q: np.ndarray, v: np.ndarray, v_new: np.ndarray,
                      u: np.ndarray) -> None:
        """Fail the running columns whose new velocity ``v_new`` left ``v_max`` or is not finite
        (``controller_error`` first when their torque ``u`` was not finite), frozen at ``(q, v)``,
        the state at ``t`` (s)."""
        failures, v_max = self.failures, self.v_max
        diverged = ~(np.abs(v_new).max(axis=0) < v_max) & failures.alive
        if not diverged.any():
            return
        bad_u = diverged & ~np.isfinite(u).all(axis=0)
        if bad_u.any():
            failures.fail(bad_u, f"controller {self.name!r} returned a non-finite torque", t,
                          q, v, CONTROLLER_ERROR)
        failures.fail(diverged, f"state diverged (|v| > {v_max:g} rad/s or not finite)", t, q,
                      v, DIVERGED)

    def outcome(self) -> LoopOutcome:
        """The runs' failures and initial errors."""
        f = self.failures
        return LoopOutcome(tuple(f.reasons), f.t_fail, self.e0, tuple(f.kinds))


def _tell_limits(controller: Controller, effort_limit_Nm: np.ndarray | None, nv: int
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


def _call_guarded(call: Callable[[Columns], R], cols: Columns, n_runs: int) -> Guarded[R]:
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
    """What :func:`_call_guarded` gives once ``call(cols)`` has raised ``first``."""
    cand = cols if isinstance(cols, np.ndarray) else np.arange(n_runs)
    raising = _columns_that_raise(call, cand, first)
    good = np.setdiff1d(cand, np.array([j for j, _ in raising], dtype=int))
    if good.size:
        try:
            return call(good), good, tuple(raising)
        except (Exception, SystemExit) as exc:  # not column-wise: every column fails
            raising += [(int(j), exc) for j in good]
    return None, good[:0], tuple(raising)


def _reset(controller: Controller, nominal: Dynamics, measured: tuple[np.ndarray, ...],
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
        return np.asarray(controller.reset(nominal, *_take_each(measured, cols)))

    x, done, raising = _call_guarded(call, ALL_COLUMNS, n_runs)
    if not raising:
        assert x is not None
        return x, raising
    if len(raising) == n_runs and all(isinstance(exc, FxstError) for _, exc in raising):
        first = raising[0][1]
        raise ControllerRefusal(f"controller {name!r} cannot run: {first}") from first
    if x is None or not isinstance(done, np.ndarray) or not done.size:
        return np.zeros((0, n_runs)), raising
    return _put(np.zeros((x.shape[0], n_runs)), done, x), raising


class _ControllerCalls:
    """The controller's ``law`` and ``derivative`` at one tick, on any :data:`Columns`, their
    outputs checked and every call guarded (:func:`_call_guarded`)."""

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
        try:  # _call_guarded, without its frame: the hot path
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
        try:  # _call_guarded, without its frame: the hot path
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
        u = np.where(_take(bad, cols), 0.0, u)
    if limit is not None and (np.abs(u) > limit).any():
        u = np.clip(u, -limit, limit)
    return u


def _take(a: np.ndarray, cols: Columns) -> np.ndarray:
    """The columns ``cols`` of ``a`` (``a`` itself for :data:`ALL_COLUMNS`)."""
    return a if cols is ALL_COLUMNS else a[:, cols]


def _take_each(arrays: tuple[np.ndarray, ...], cols: Columns) -> tuple[np.ndarray, ...]:
    """The columns ``cols`` of each of ``arrays`` (``arrays`` itself for :data:`ALL_COLUMNS`)."""
    return arrays if cols is ALL_COLUMNS else tuple(a[:, cols] for a in arrays)


def _put(full: np.ndarray, cols: Columns, part: np.ndarray | None) -> np.ndarray:
    """``full`` (not changed) with its columns ``cols`` replaced by ``part`` (None: zeros)."""
    if cols is ALL_COLUMNS:
        return full if part is None else part
    out = np.array(full)
    out[:, cols] = 0.0 if part is None else part
    return out
