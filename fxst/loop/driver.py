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

Everything is column-batched: ``N`` runs advance in lock-step (``N = 1`` for one run). Several
controllers may step one plant (:class:`ControllerGroups`): each is called on its own columns
only, as in a batch of those columns alone, and the loop's other parts are shared. When a
controller's ``reset``, ``law`` or ``derivative`` raises (or returns a bad shape), the columns
that raise are found by calling it again on halves of the columns (bisection,
:mod:`fxst.loop.calls`; the calls are column-wise, see :mod:`fxst.controllers.protocol`): only
those fail, the others go on with the values computed for them, and the controller is called
on them alone from then on. A ``reset`` raising an :class:`fxst.errors.FxstError` on every
state alone is a refusal (bad input: :class:`fxst.loop.failures.ControllerRefusal`), not
failed runs. Only the controller's own calls are guarded: an exception of fxst's own parts
(sensor, plant, actuator, recorder, metrics) propagates with its traceback. A failed column is
frozen at the state of the tick it failed at and stamped with that tick's time (a divergence
over period ``k`` freezes it at tick ``k``).

The recorded ``η = a_true(q, v, u) − aba_nominal(q, v, u)`` is the lumped uncertainty of (2),
at the true state. The entry that builds these parts from a scenario is
:func:`fxst.engine.run_batch`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from math import isfinite

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.controllers.base import Controller, ControlOutput
from fxst.loop.calls import (
    ALL_COLUMNS,
    Columns,
    ControllerCalls,
    Guarded,
    Raising,
    put_columns,
    reset_controller,
    take_columns,
    take_each,
    tell_limits,
)
from fxst.loop.failures import CONTROLLER_ERROR, DIVERGED, FailureTracker
from fxst.loop.recorder import Recorder
from fxst.measures.running_metrics import RunningMetrics
from fxst.plants.actuator import Actuator
from fxst.plants.plant import Plant
from fxst.plants.sensors import Sensor, SensorStack
from fxst.reference import JointReference
from fxst.robots.dynamics import Dynamics

__all__ = ["LoopParts", "LoopOutcome", "ControllerGroups", "run_loop", "REFERENCE_BLOCK_TICKS",
           "ALL_COLUMNS", "Columns", "OnTick"]

#: Control ticks of the reference sampled at once.
REFERENCE_BLOCK_TICKS = 2048
#: ``on_tick(k, t, e, u)``: tick ``k`` at ``t`` (s), the true error ``e`` (rad) and the applied
#: torque ``u`` (N·m), ``(nv, N)`` each.
OnTick = Callable[[int, float, np.ndarray, np.ndarray], None]
_NO_COLUMN = np.zeros(1, dtype=bool)  # the mask of no column (a finite torque sum)


@dataclass(frozen=True)
class ControllerGroups:
    """Several controllers stepping one plant: controller ``i`` on the columns ``columns[i]``.

    Attributes:
        controllers: the controllers, ``G`` of them.
        columns: per controller, its columns of the batch (increasing ints); together they are
            every column ``0 … N−1`` once.
    """

    controllers: tuple[Controller, ...]
    columns: tuple[tuple[int, ...], ...]

    def check(self, n_runs: int) -> None:
        """ValueError unless the groups are every column of ``n_runs`` once, each increasing."""
        flat = [j for cols in self.columns for j in cols]
        if (len(self.controllers) != len(self.columns) or sorted(flat) != list(range(n_runs))
                or any(list(c) != sorted(c) or not c for c in self.columns)):
            raise ValueError(f"controller groups {[list(c) for c in self.columns]} of "
                             f"{len(self.controllers)} controllers are not the columns "
                             f"0..{n_runs - 1} once each, increasing, none empty")


@dataclass(frozen=True)
class LoopParts:
    """The parts of a closed loop of ``N`` columns (the module docstring), built from a
    scenario by :func:`fxst.engine.run_batch`.

    Attributes:
        nominal: the controller's model (what ``controller.reset`` is given).
        controller: the controller (:mod:`fxst.controllers`), or several, each on its columns
            (:class:`ControllerGroups`).
        plant: the true plant (:class:`fxst.plants.plant.Plant`).
        actuator: the command → the applied torque (:class:`fxst.plants.actuator.Actuator`).
        sensor: the true state → the measured one (None: the controller sees the true state;
            a :class:`fxst.plants.sensors.SensorStack`: each block of columns by its own).
        reference: the reference trajectory.
        clock: the run's clock (ticks and stages).
        recorder: the trajectory record, filled in place.
        metrics: the running metrics, updated in place at every tick.
    """

    nominal: Dynamics
    controller: Controller | ControllerGroups
    plant: Plant
    actuator: Actuator
    sensor: Sensor | SensorStack | None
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
        effort_limit_Nm: ``(nv,)`` the torque limits the controllers are told (N·m, ``inf``
            for a joint without one; None: the run does not saturate). Set as each controller's
            ``effort_limit_Nm`` before ``reset``; its ``derivative`` gets its command clipped at
            them. The actuator applies its own saturation to the plant's torque.

    Raises:
        ControllerRefusal: a controller's ``reset`` raised an FxstError on every initial state
            of its columns alone (a setting it rejects: bad input, not failed runs). A ``reset``
            that raises on some states only fails those runs (``controller_error``, at
            ``t = 0``).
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


class _Group:
    """One controller of the batch on its columns (``cols``: :data:`ALL_COLUMNS` for the only
    one, a ``slice`` for consecutive columns, else their int array ``index``): its guarded
    calls, its state ``x`` ``(m, n)`` and the columns of its own it is still called on
    (``running``)."""

    def __init__(self, controller: Controller, cols: slice | np.ndarray,
                 index: np.ndarray | None, n: int, nv: int, limit: np.ndarray | None,
                 told_is_applied: bool) -> None:
        self.controller, self.cols, self.index, self.n = controller, cols, index, n
        self.whole = cols is ALL_COLUMNS  # the only group: the arrays themselves
        self.name = getattr(controller, "name", type(controller).__name__)
        self.calls = ControllerCalls(controller, nv, n, limit, told_is_applied)
        self.zeros = np.zeros((nv, n))  # the torque of a failed law; the signal a law lacks
        self.zeros.setflags(write=False)
        self.x = self.zeros
        self.running: Columns = ALL_COLUMNS

    def take(self, a: np.ndarray) -> np.ndarray:
        """The group's columns of ``a`` ``(·, N)`` (a view of consecutive columns, else a copy;
        ``a`` itself for the only group)."""
        return take_columns(a, self.cols)

    def column(self, j: int) -> int:
        """The batch's column of the group's column ``j``."""
        return j if self.index is None else int(self.index[j])

    def torque(self, law: Guarded[ControlOutput]) -> np.ndarray:
        """The law's torque on the group's columns (N·m, ``(nv, n)``; zero where the law was
        not computed)."""
        out, cols, _ = law
        return (self.zeros if out is None else out.u if cols is ALL_COLUMNS
                else put_columns(self.zeros, cols, out.u))


def _groups(parts: LoopParts, n_runs: int, nv: int, limit_Nm: np.ndarray | None,
            clip: np.ndarray | None) -> tuple[tuple[_Group, ...], np.ndarray | None]:
    """The controllers' groups, each told the limits ``limit_Nm`` ((nv,) N·m or None), and the
    ``(nv, 1)`` limit their command is clipped at when told (None: none); ``clip`` the
    actuator's own clip limit, if it is one saturation."""
    c = parts.controller
    pairs: Sequence[tuple[Controller, np.ndarray | None]]
    if isinstance(c, ControllerGroups) and len(c.controllers) > 1:
        c.check(n_runs)
        pairs = [(ctrl, np.array(cols, dtype=np.intp))
                 for ctrl, cols in zip(c.controllers, c.columns, strict=True)]
    elif isinstance(c, ControllerGroups):
        c.check(n_runs)
        pairs = [(c.controllers[0], None)]
    else:
        pairs = [(c, None)]
    limit = None
    for ctrl, _ in pairs:
        limit = tell_limits(ctrl, limit_Nm, nv)
    # the applied torque is the command as told (clipped at the limit)
    told_is_applied = limit is not None and clip is not None and np.array_equal(clip, limit)
    groups = tuple(_Group(ctrl, _selector(index), index,
                          n_runs if index is None else len(index), nv, limit, told_is_applied)
                   for ctrl, index in pairs)
    return groups, limit


def _selector(index: np.ndarray | None) -> slice | np.ndarray:
    """How a group takes its columns ``index`` of an array: :data:`ALL_COLUMNS` (None: every
    column), a slice when they are consecutive (a view), else the index (a copy)."""
    if index is None:
        return ALL_COLUMNS
    if index[-1] - index[0] + 1 == len(index):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


class _Loop:
    """``N`` runs of :class:`LoopParts` (:func:`run_loop`): what is fixed over the runs, the
    driver (:meth:`run`) and the steps of a tick."""

    def __init__(self, parts: LoopParts, shape: tuple[int, int], v_max: float,
                 effort_limit_Nm: np.ndarray | None) -> None:
        nv, n_runs = shape
        self.parts, self.nv, self.n_runs, self.v_max = parts, nv, n_runs, v_max
        self.reference = _ReferenceSamples(parts.reference, parts.clock, parts.nominal)
        self.failures = FailureTracker(n_runs)
        actuator = parts.actuator
        self.ideal, self.clip_cols = actuator.ideal, actuator.clip_columns
        actuator.reset(nv, n_runs, parts.clock.control_period)
        self.groups, _ = _groups(parts, n_runs, nv, effort_limit_Nm, actuator.clip_limit)
        self.single = self.groups[0].cols is ALL_COLUMNS
        self.e0 = np.full((nv, n_runs), np.nan)
        # what the steps of every tick call, bound once
        self.ref_at, self.sensor = self.reference.at, parts.sensor
        # the (N,) columns whose controller sees the true state, when a sensor stack's only
        self.true_columns = (parts.sensor.true_columns if isinstance(parts.sensor, SensorStack)
                             else None)
        self.difference, self.nominal_aba = parts.nominal.difference, parts.nominal.aba
        self.plant_advance = parts.plant.advance
        self.period = parts.clock.control_period

    def run(self, q: np.ndarray, v: np.ndarray, on_tick: OnTick | None) -> LoopOutcome:
        """The driver: from ``(q, v)``, the steps of each tick in the module docstring's order."""
        p, groups, failures = self.parts, self.groups, self.failures
        plant, metrics, recorder = p.plant, p.metrics, p.recorder
        m, n_ticks, half_dt = p.clock.m, p.clock.n_ticks, p.clock.dt / 2.0
        v_max, apply, law_of, step, single = (self.v_max, self.apply, self.law, self.step,
                                              self.single)
        ref_at, difference, sensor, plant_advance = (self.ref_at, self.difference, self.sensor,
                                                     self.plant_advance)
        accel, first_accel, keeps_law = plant.accel, plant.first_accel, recorder.keeps_law
        for k in range(n_ticks + 1):
            h0 = 2 * k * m              # clock.tick_stage(k)
            t = h0 * half_dt            # clock.stage_time(h0)
            ref = ref_at(k)             # (q_ref, v_ref, a_ref)(t_k)
            e = difference(ref[0], q)   # the true error, and what the controller sees
            measured = (q, v, e, v - ref[1]) if sensor is None else self.measure(ref, q, v)
            if k == 0:
                self.reset(t, q, v, e, measured)
                if not failures.alive.any():
                    return self.outcome()
            laws = ([law_of(groups[0], t, q, v, measured, ref[2])] if single
                    else [law_of(g, t, q, v, measured, ref[2]) for g in groups])
            u, bad = apply(k, t, q, v, laws)
            # the plant's acceleration: for the record of η, else what advance reuses
            a1 = accel(h0, q, v, u) if keeps_law else first_accel(h0, q, v, u)
            metrics.update(k, t, e, u)
            if on_tick is not None:
                on_tick(k, t, e, u)
            if recorder.wants(k):
                self.record(t, q, v, ref, e, u, laws, a1)
            if k == n_ticks:
                break
            for g, law in zip(groups, laws, strict=True):
                if law[0] is not None:
                    step(g, law, t, q, v, u, bad)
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
              measured: tuple[np.ndarray, ...]) -> None:
        """Tick 0: keep the initial true error ``e``; each controller's ``reset`` on its
        measured states (:func:`fxst.loop.calls.reset_controller`): its state ``x`` ``(m, n)``
        and the columns it is called on from then on (a column whose reset raised fails,
        frozen at ``(q, v)``)."""
        self.e0 = e.copy()
        for g in self.groups:
            g.x, raising = reset_controller(g.controller, self.parts.nominal,
                                            take_each(measured, g.cols), g.name)
            if raising:
                g.running = self.fail_raising(g, raising, t, q, v, " in reset")

    def law(self, g: _Group, t: float, q: np.ndarray, v: np.ndarray,
            measured: tuple[np.ndarray, ...], a_ref: np.ndarray) -> Guarded[ControlOutput]:
        """The group's guarded ``law`` at ``t`` (s) on its running columns; the columns on
        which it raised fail, frozen at ``(q, v)``."""
        law = g.calls.law_on(g.running, t, measured if g.whole else take_each(measured, g.cols),
                             a_ref, g.x)
        if law[2]:
            g.running = self.fail_raising(g, law[2], t, q, v)
        return law

    def step(self, g: _Group, law: Guarded[ControlOutput], t: float, q: np.ndarray,
             v: np.ndarray, u: np.ndarray, bad: np.ndarray | None) -> None:
        """The group's state by explicit Euler over a period, ``ẋ`` from its guarded
        ``derivative`` on the columns of its ``law`` (told the applied torque ``u`` and the
        ``(1, N)`` mask ``bad`` of the columns whose command was not finite)."""
        if not g.whole:
            u, bad = g.take(u), None if bad is None else g.take(bad)
        x_dot, stepped, raising = g.calls.derivative_on(law, u, bad)
        if raising:
            g.running = self.fail_raising(g, raising, t, q, v)
        if x_dot is not None:
            period = self.period
            g.x = (g.x + period * x_dot if stepped is ALL_COLUMNS
                   else put_columns(g.x, stepped, g.x[:, stepped] + period * x_dot))

    def fail_raising(self, g: _Group, raising: Raising, t: float, q: np.ndarray,
                     v: np.ndarray, where: str = "") -> Columns:
        """Fail each column of ``raising`` (the group's) at ``t`` (s), frozen at ``(q, v)``;
        the group's running columns left."""
        keep = np.zeros(g.n, dtype=bool)
        keep[g.running] = True
        for j, exc in raising:
            col = np.zeros(self.n_runs, dtype=bool)
            col[g.column(j)] = True
            keep[j] = False
            self.failures.fail(col, f"controller {g.name!r} raised {type(exc).__name__}"
                               f"{where}: {exc}", t, q, v, CONTROLLER_ERROR)
        return np.flatnonzero(keep)

    def fail_each(self, mask: np.ndarray, what: str, t: float, q: np.ndarray, v: np.ndarray
                  ) -> None:
        """Fail the columns of the ``(N,)`` mask (``controller_error``), each with the message
        ``"controller 'NAME' " + what`` of its group's controller, frozen at ``(q, v)``."""
        for g in self.groups:
            cols = mask if g.index is None else _on(mask, g.cols)
            self.failures.fail(cols, f"controller {g.name!r} {what}", t, q, v, CONTROLLER_ERROR)

    def apply(self, k: int, t: float, q: np.ndarray, v: np.ndarray,
              laws: list[Guarded[ControlOutput]]) -> tuple[np.ndarray, np.ndarray | None]:
        """The torque applied at tick ``k`` (N·m, ``(nv, N)``: zero where a law was not
        computed) and the ``(1, N)`` mask of the columns whose command was not finite (None:
        none, or an ideal actuator); those fail, frozen at ``(q, v)``, their command zeroed
        (an actuator would hide it)."""
        if self.single:
            u_law = self.groups[0].torque(laws[0])
        else:
            u_law = np.empty((self.nv, self.n_runs))
            for g, law in zip(self.groups, laws, strict=True):
                u_law[:, g.cols] = g.torque(law)
        if self.ideal:
            return u_law, None
        # a finite sum: every torque is finite (the mask only when it is not)
        bad = (_NO_COLUMN if isfinite(np.add.reduce(u_law, axis=None))
               else np.asarray(~np.isfinite(u_law).all(axis=0)))
        if not bad.any():
            return self.parts.actuator(k, u_law), None
        self.fail_each(bad, "returned a non-finite torque", t, q, v)
        return self.parts.actuator(k, np.where(bad, 0.0, u_law)), bad[None]

    def record(self, t: float, q: np.ndarray, v: np.ndarray,
               ref: tuple[np.ndarray, np.ndarray, np.ndarray], e: np.ndarray, u: np.ndarray,
               laws: list[Guarded[ControlOutput]], a1: np.ndarray | None) -> None:
        """Keep the tick at ``t`` (s): each law's ``s`` and ``η̂`` (zero where it gives none or
        was not computed) and ``η = a1 − a_nominal`` at the true state (``a1`` the plant's),
        those three only when the recorder keeps any of them."""
        qr, vr, _ = ref
        recorder = self.parts.recorder
        if not recorder.keeps_law:
            recorder.record(t, q, v, qr, vr, e, u, None, None, None)
            return
        assert a1 is not None  # the plant's accel whenever the recorder keeps η
        if self.single:
            s_rec, eta_rec, a_nom = self.recorded(self.groups[0], q, v, u, laws[0],
                                                  u is laws[0][0].u if laws[0][0] else False)
        else:
            s_rec, eta_rec, a_nom = (np.empty((self.nv, self.n_runs)) for _ in range(3))
            for g, law in zip(self.groups, laws, strict=True):
                s_rec[:, g.cols], eta_rec[:, g.cols], a_nom[:, g.cols] = self.recorded(
                    g, g.take(q), g.take(v), g.take(u), law, self.ideal)
        recorder.record(t, q, v, qr, vr, e, u, s_rec, eta_rec, a1 - a_nom)

    def recorded(self, g: _Group, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                 law: Guarded[ControlOutput], applied_is_command: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The group's ``(s, η̂, a_nominal)`` on its columns of the true ``(q, v)`` and the
        applied ``u``; ``applied_is_command``: ``u`` is the law's command as it is."""
        (out, cols, _), zeros = law, g.zeros
        s_rec = eta_rec = zeros
        a_nom = None
        if out is not None and cols is ALL_COLUMNS:  # the hot path: no copy
            s_rec = zeros if out.s is None else out.s
            eta_rec = zeros if out.eta_hat is None else out.eta_hat
            true = self.true_columns
            if self.sensor is None or true is not None:  # the law saw the true state
                a_nom = (out.a_cmd if applied_is_command
                         else self.commanded_accel(g, q, v, u, out))
                if a_nom is not None and true is not None:  # a sensor stack's: there only
                    a_nom = np.where(true if g.cols is ALL_COLUMNS else true[g.cols], a_nom,
                                     self.nominal_aba(q, v, u))
        elif out is not None:
            s_rec = put_columns(zeros, cols, out.s)
            eta_rec = put_columns(zeros, cols, out.eta_hat)
        if a_nom is None:
            a_nom = self.nominal_aba(q, v, u)
        return s_rec, eta_rec, a_nom

    def commanded_accel(self, g: _Group, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                        out: ControlOutput) -> np.ndarray | None:
        """``aba_nominal(q, v, u)`` (rad/s²) from the law's ``a_cmd`` where it is that (``u =
        rnea_nominal(q, v, a_cmd)`` at the true state) and ``u`` is not the command itself:
        per column, as alone, where a saturation left the command as is; None: not known."""
        clip = self.clip_cols
        if clip is not None and out.a_cmd is not None:
            if clip.ndim and g.cols is not ALL_COLUMNS:
                clip = clip[g.cols]
            return np.where((u == out.u).all(axis=0) & clip, out.a_cmd,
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
            self.fail_each(bad_u, "returned a non-finite torque", t, q, v)
        failures.fail(diverged, f"state diverged (|v| > {v_max:g} rad/s or not finite)", t, q,
                      v, DIVERGED)

    def outcome(self) -> LoopOutcome:
        """The runs' failures and initial errors."""
        f = self.failures
        return LoopOutcome(tuple(f.reasons), f.t_fail, self.e0, tuple(f.kinds))


def _on(mask: np.ndarray, cols: slice | np.ndarray) -> np.ndarray:
    """The ``(N,)`` mask restricted to the columns ``cols``."""
    out = np.zeros_like(mask)
    out[cols] = mask[cols]
    return out
