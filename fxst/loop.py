"""The fixed-step closed loop, as a short driver over named parts.

At each control tick ``k`` (time ``t_k = k T_c``, :class:`fxst.clock.Clock`):

1. the reference gives ``(q_ref, v_ref, a_ref)(t_k)``; the true error is ``e = q ⊖ q_ref``;
2. the sensor (:mod:`fxst.sensors`, optional) gives the measured state the controller sees;
3. the controller (:mod:`fxst.controllers`) returns its command ``u`` (reset at ``k = 0``);
4. the actuator (:mod:`fxst.actuator`) turns the command into the applied torque;
5. the metrics (:mod:`fxst.running_metrics`) take ``(e, u)``, the recorder
   (:mod:`fxst.recorder`) keeps the tick if asked;
6. the controller's state advances by explicit Euler, ``x ← x + T_c ẋ``, and the plant
   (:mod:`fxst.plant`) by ``m`` RK4 steps under the held torque (:mod:`fxst.integrator`);
7. the failure tracker (:mod:`fxst.failures`) freezes a column whose controller failed or whose
   state diverged (non-finite, or ``|v| > v_max``); the others go on.

Everything is column-batched: ``N`` runs advance in lock-step (``N = 1`` for one run). The
recorded ``η = a_true(q, v, u) − aba_nominal(q, v, u)`` is the lumped uncertainty of (2).
The entry that builds these parts from a scenario is :func:`fxst.engine.run_batch`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from fxst.actuator import Actuator
from fxst.clock import Clock
from fxst.controllers.base import Controller, ControlOutput
from fxst.dynamics import Dynamics
from fxst.errors import FxstError
from fxst.failures import CONTROLLER_ERROR, DIVERGED, TIMED_OUT, FailureTracker
from fxst.plant import Plant
from fxst.recorder import Recorder
from fxst.reference import Reference
from fxst.running_metrics import RunningMetrics
from fxst.sensors import Sensor
from fxst.timeout import RunTimeout

__all__ = ["LoopOutcome", "run_loop", "REFERENCE_BLOCK_TICKS"]

#: Control ticks of the reference sampled at once.
REFERENCE_BLOCK_TICKS = 2048


@dataclass(frozen=True)
class LoopOutcome:
    """What :func:`run_loop` leaves besides the recorder and the metrics it was given.

    ``failed[j]`` is why column ``j`` failed (``""``: it did not), ``kinds[j]`` the kind
    (:data:`fxst.failures.FAILURE_KINDS`), ``t_fail[j]`` when (s, NaN if it did not); ``e0``
    ``(nv, N)`` the initial true error (rad; NaN if the controller's reset failed).
    """

    failed: tuple[str, ...]
    t_fail: np.ndarray
    e0: np.ndarray
    kinds: tuple[str, ...]


class _ReferenceSamples:
    """``(q_ref, v_ref, a_ref)`` at the control ticks, sampled a block of ticks at a time."""

    def __init__(self, reference: Reference, clock: Clock, nominal: Dynamics) -> None:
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
             sensor: Sensor | None, reference: Reference, clock: Clock, q0: np.ndarray,
             v0: np.ndarray, recorder: Recorder, metrics: RunningMetrics, v_max: float,
             on_tick: Callable[[int, float, np.ndarray, np.ndarray], None] | None = None
             ) -> LoopOutcome:
    """Simulate ``N`` closed-loop runs in lock-step from ``(q0, v0)`` (``(nq, N)``, ``(nv, N)``).

    Args:
        nominal: the controller's model (what ``controller.reset`` is given).
        controller, plant, actuator, sensor: the parts (see the module docstring).
        reference, clock: the reference trajectory and the run's clock.
        recorder, metrics: filled in place (the metrics at every tick).
        v_max: a column with ``max |v|`` above this (rad/s) is marked diverged.
        on_tick: called at every tick ``k`` (time ``t`` s) as ``on_tick(k, t, e, u)``, with the
            true error ``e`` (rad) and the applied torque ``u`` (N·m), ``(nv, N)`` each.

    Raises:
        FxstError: a setting the controller rejects in ``reset`` (bad input, not a failed run).
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _run(nominal, controller, plant, actuator, sensor, reference, clock, q0, v0,
                    recorder, metrics, v_max, on_tick)


def _run(nominal: Dynamics, controller: Controller, plant: Plant, actuator: Actuator,
         sensor: Sensor | None, reference: Reference, clock: Clock, q: np.ndarray,
         v: np.ndarray, recorder: Recorder, metrics: RunningMetrics, v_max: float,
         on_tick: Callable[[int, float, np.ndarray, np.ndarray], None] | None) -> LoopOutcome:
    nv, n_runs = v.shape
    m, n_ticks, period = clock.m, clock.n_ticks, clock.control_period
    ref = _ReferenceSamples(reference, clock, nominal)
    failures = FailureTracker(n_runs)
    name = getattr(controller, "name", type(controller).__name__)
    zeros = np.zeros((nv, n_runs))  # the torque of a failed law; the signal a law lacks
    ideal = actuator.ideal
    actuator.reset(nv, n_runs, period)
    difference = nominal.difference
    e0 = np.full((nv, n_runs), np.nan)
    q_good, v_good = q, v
    x = zeros
    half_dt, ref_at, record = clock.dt / 2.0, ref.at, recorder.record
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
            try:
                x = controller.reset(nominal, qm, vm, em, dem)
            except FxstError:
                raise  # a gain or setting this robot does not accept: bad input
            except RunTimeout as exc:  # fxst.timeout's alarm: the call did not return in time
                return LoopOutcome((f"controller {name!r} did not return: {exc}",) * n_runs,
                                   np.zeros(n_runs), e0, (TIMED_OUT,) * n_runs)
            except (Exception, SystemExit) as exc:  # user code may raise anything: all fail
                reason = f"controller {name!r} raised {type(exc).__name__} in reset: {exc}"
                return LoopOutcome((reason,) * n_runs, np.zeros(n_runs), e0,
                                   (CONTROLLER_ERROR,) * n_runs)
        try:
            out = controller.law(t, qm, vm, em, dem, ar, x)
            u = out.u
            if getattr(u, "shape", None) != (nv, n_runs):
                raise ValueError(f"torque has shape {getattr(u, 'shape', None)}, expected "
                                 f"{(nv, n_runs)}")
        except RunTimeout as exc:  # fxst.timeout's alarm: the call did not return in time
            failures.fail(failures.alive, f"controller {name!r} did not return: {exc}", t,
                          q_good, v_good, TIMED_OUT)
            out = ControlOutput(u=zeros)
            u = zeros
        except (Exception, SystemExit) as exc:  # user code may raise anything: runs fail
            failures.fail(failures.alive, f"controller {name!r} raised {type(exc).__name__}: "
                          f"{exc}", t, q_good, v_good, CONTROLLER_ERROR)
            out = ControlOutput(u=zeros)
            u = zeros
        if not ideal:
            bad = ~np.isfinite(u).all(axis=0)
            if bad.any():  # an actuator would hide it: a non-finite torque fails its column
                failures.fail(bad, f"controller {name!r} returned a non-finite torque", t,
                              q_good, v_good, CONTROLLER_ERROR)
                u = np.where(bad, 0.0, u)
            u = actuator(k, u)
        a1 = plant.accel(h0, q, v, u)
        metrics.update(k, t, e, u)
        if on_tick is not None:
            on_tick(k, t, e, u)
        if recorder.wants(k):
            a_nom = (out.a_cmd if out.a_cmd is not None and u is out.u
                     else nominal.aba(q, v, u))
            record(t, q, v, qr, vr, e, u, zeros if out.s is None else out.s,
                            zeros if out.eta_hat is None else out.eta_hat, a1 - a_nom)
        if k == n_ticks:
            break
        q_good, v_good = q, v
        try:
            x = x + period * controller.derivative(t, qm, vm, em, dem, u, x, out)
        except RunTimeout as exc:  # fxst.timeout's alarm: the call did not return in time
            failures.fail(failures.alive, f"controller {name!r} did not return: {exc}", t,
                          q_good, v_good, TIMED_OUT)
        except (Exception, SystemExit) as exc:
            failures.fail(failures.alive, f"controller {name!r} raised {type(exc).__name__}: "
                          f"{exc}", t, q_good, v_good, CONTROLLER_ERROR)
        q, v = plant.advance(q, v, u, h0, m, a1)
        if not np.abs(v).max() < v_max and (
                diverged := ~(np.abs(v).max(axis=0) < v_max) & failures.alive).any():
            bad_u = diverged & ~np.isfinite(u).all(axis=0)
            if bad_u.any():
                failures.fail(bad_u, f"controller {name!r} returned a non-finite torque", t,
                              q_good, v_good, CONTROLLER_ERROR)
            failures.fail(diverged, f"state diverged (|v| > {v_max:g} rad/s or not finite)",
                          clock.stage_time(h0 + 2 * m), q_good, v_good, DIVERGED)
        if failures.any_failed:
            failures.restore(q, v)
            if not failures.alive.any():
                break  # every column failed: keep what was recorded so far
    metrics.finish()
    return LoopOutcome(tuple(failures.reasons), failures.t_fail, e0, tuple(failures.kinds))
