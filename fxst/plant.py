"""The true plant: what the loop integrates, which the controller never sees.

A plant gives the true acceleration at a stage (:meth:`Plant.accel`) and advances the state over
one control period under a held torque (:meth:`Plant.advance`). :class:`PinocchioPlant` is a
perturbed copy of the nominal Pinocchio model (link inertials scaled by a schedule,
:mod:`fxst.perturbation`) driven by the applied torque plus the disturbance ``d(t)``
(:mod:`fxst.disturbance`), integrated by RK4 under a zero-order hold (:mod:`fxst.integrator`):

    a = aba_true(q, v, τ + d(t) + τ_f(v))

and, when the scenario asks (:mod:`fxst.joint_friction`, :mod:`fxst.payload`): the joint
friction ``τ_f(v)`` (none by default), rotor inertia (``model.armature`` of the copy) and a
payload fixed to a frame (a constant one is added to the copy once; a scheduled one, or one with
a perturbation, through :class:`fxst.payload.ScheduledInertials` at each stage).

Everything that depends on time alone (the perturbed inertials, ``d``) is sampled in blocks of
:data:`BLOCK_STAGES` stage times, so memory does not grow with the horizon.

Backends: one run calls ``pin.aba`` directly (the hot path); a batch (``N > 1``) calls
``pin.abaInParallel`` over a ``pin.ModelPool`` (the perturbed inertials of a stage are copied
into every model of the pool and serve all ``N`` columns). Both use the ``WORLD`` convention,
so a column computes the same bits alone or in a batch.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.disturbance import Disturbance
from fxst.dynamics import ABA_CONVENTION, Dynamics, PoolDynamics
from fxst.errors import ScenarioError
from fxst.integrator import Accel, rk4_zoh
from fxst.joint_friction import JointFriction, with_armature
from fxst.payload import Payload, ScheduledInertials
from fxst.perturbation import Perturbation, PerturbedModel

__all__ = ["Plant", "PinocchioPlant", "BLOCK_STAGES"]

#: Stage times sampled at once for the time-dependent parts of a plant.
BLOCK_STAGES = 4096


@runtime_checkable
class Plant(Protocol):
    """What the loop needs from a plant (arrays column-batched, ``(nv, N)`` / ``(nq, N)``)."""

    nq: int
    nv: int

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s²) at stage ``h`` under the applied torque ``tau`` (N·m)."""
        ...

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` plant steps from stage ``h0`` under the held torque ``u``; the new ``(q, v)``."""
        ...


class PinocchioPlant:
    """The nominal Pinocchio model with its inertials perturbed and the disturbance added.

    Args:
        model: the nominal model (copied; the copy's inertials follow ``perturbation``).
        perturbation: link inertial schedules (:class:`fxst.perturbation.Perturbation`).
        disturbance: ``d(t)`` (N·m), one term per joint.
        clock: the run's clock (stage times).
        n_runs: columns ``N``.
        pool: True for the ``ModelPool`` backend (``N > 1``), False for ``pin.aba`` per column.
        threads: OpenMP threads of the pool backend.
        friction: joint friction ``τ_f(v)`` added to the applied torque (None: none).
        armature_kgm2: rotor inertia per joint ``(nv,)`` (kg·m², None: the model's).
        payload: a payload on the plant (None: none).
    """

    def __init__(self, model: pin.Model, perturbation: Perturbation, disturbance: Disturbance,
                 clock: Clock, *, n_runs: int, pool: bool, threads: int = 1,
                 friction: JointFriction | None = None,
                 armature_kgm2: np.ndarray | None = None,
                 payload: Payload | None = None) -> None:
        nv = model.nv
        if len(disturbance.terms) != nv:
            raise ScenarioError(f"disturbance has {len(disturbance.terms)} terms; the robot has "
                                f"{nv} joints")
        self.nq, self.nv, self.clock = model.nq, nv, clock
        self.perturbation, self.disturbance = perturbation, disturbance
        if armature_kgm2 is not None:
            model = with_armature(model, armature_kgm2)
        self.perturbed = not perturbation.is_zero
        if payload is not None and payload.constant and not self.perturbed:
            model = payload.applied(model)  # once, at construction: no cost per stage
            payload = None
        self._perturbed_model: PerturbedModel | ScheduledInertials
        if payload is not None:
            self._perturbed_model = ScheduledInertials(model, perturbation, payload)
            self.perturbed = True
        else:
            self._perturbed_model = PerturbedModel(model, perturbation)
        self.model = self._perturbed_model.model
        self.friction = friction if friction is not None and not friction.is_zero else None
        self.disturbed = not disturbance.is_zero
        self.dynamics: Dynamics = (PoolDynamics(self.model, threads) if pool
                                   else Dynamics(self.model))
        self.euclidean = self.dynamics.euclidean
        self._joint_ids = (self._perturbed_model.joint_ids
                           if isinstance(self._perturbed_model, ScheduledInertials) else
                           tuple(self.model.getJointId(lp.joint) for lp in perturbation.links))
        self._lo, self._hi = 0, 0
        self._d = np.zeros((0, nv, 1))
        self._block: list = [0, 0, self._d]  # lo, length, d: read by the single-run closure
        self._synced = -1
        if pool:
            self.accel = self._accel_pool  # type: ignore[method-assign]
        elif n_runs == 1:
            self.accel = self._single_run_accel(  # type: ignore[method-assign,assignment]
                self.friction)
        else:
            self.accel = self._accel_serial  # type: ignore[method-assign]
        if self.friction is not None and not (n_runs == 1 and not pool):
            rigid, torque = self.accel, self.friction.torque

            def accel(h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
                return rigid(h, q, v, tau + torque(v))
            self.accel = accel  # type: ignore[method-assign]

    def _refill(self, h: int) -> None:
        """Sample the time-dependent parts for the block of stages starting at ``h``."""
        lo, hi = h, min(h + BLOCK_STAGES, self.clock.n_stages)
        if hi <= lo:
            raise IndexError(f"stage {h} is past the horizon ({self.clock.n_stages} stages)")
        t = self.clock.stage_times(lo, hi)
        self._d = (self.disturbance.sample(t) if self.disturbed
                   else np.zeros((hi - lo, self.nv)))[:, :, None]
        if self.perturbed:
            self._perturbed_model.precompute(t)
        self._lo, self._hi, self._synced = lo, hi, -1
        self._block[:] = [lo, hi - lo, self._d]

    def _single_run_accel(self, friction: JointFriction | None = None) -> Accel:
        """The hot path of one run: ``pin.aba`` with everything it needs bound locally, the
        joint friction torque (if any) inlined."""
        aba, model, data, world = pin.aba, self.model, self.dynamics.data, ABA_CONVENTION
        at_index = self._perturbed_model.at_index if self.perturbed else None
        block, refill = self._block, self._refill
        # on a (nv, 1) column, scalar arithmetic beats numpy's per-call overhead (~2x)
        coeffs = (list(zip(friction.viscous_Nms_rad, friction.coulomb_Nm, strict=True))
                  if friction is not None else None)
        inv_vs = 1.0 / friction.v_smooth_rad_s if friction is not None else 0.0
        tanh, array = math.tanh, np.array

        def accel(h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
            i = h - block[0]
            if not 0 <= i < block[1]:
                refill(h)
                i = 0
            if at_index is not None:
                at_index(i)
            if coeffs is None:
                return aba(model, data, q, v, tau + block[2][i], world)[:, None]
            fr = array([b * x + f * tanh(x * inv_vs)
                        for (b, f), x in zip(coeffs, v.ravel().tolist(), strict=True)])
            return aba(model, data, q, v, (tau + block[2][i]).ravel() - fr, world)[:, None]

        return accel

    def _accel_serial(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                      ) -> np.ndarray:
        if not self._lo <= h < self._hi:
            self._refill(h)
        i = h - self._lo
        if self.perturbed:
            self._perturbed_model.at_index(i)
        return self.dynamics.aba(q, v, tau + self._d[i])

    def _accel_pool(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if not self._lo <= h < self._hi:
            self._refill(h)
        i = h - self._lo
        if self.perturbed and h != self._synced:  # RK4's two mid-point stages share h
            self._perturbed_model.at_index(i)
            self.dynamics.sync_inertias(self._joint_ids)  # type: ignore[attr-defined]
            self._synced = h
        return self.dynamics.aba(q, v, tau + self._d[i])

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s², ``(nv, N)``) at stage ``h`` (time ``h dt/2``) under the
        applied torque ``tau`` (N·m); replaced per instance by the backend's version."""
        raise NotImplementedError  # pragma: no cover - bound in __init__

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` on the plant's configuration space."""
        return q + dv if self.euclidean else self.dynamics.integrate(q, dv)

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` RK4 steps from stage ``h0`` under the held torque ``u`` (N·m)."""
        integrate = None if self.euclidean else self.dynamics.integrate
        return rk4_zoh(self.accel, integrate, q, v, u, h0, m, self.clock.dt, a_first)
