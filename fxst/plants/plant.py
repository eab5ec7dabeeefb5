"""The true plant: what the loop integrates, which the controller never sees.

A plant gives the true acceleration at a stage (:meth:`Plant.accel`) and advances the state over
one control period under a held torque (:meth:`Plant.advance`). :class:`PinocchioPlant` is a
perturbed copy of the nominal Pinocchio model (link inertials scaled by a schedule,
:mod:`fxst.plants.perturbation`) driven by the applied torque plus the disturbance ``d(t)``
(:mod:`fxst.plants.disturbance`), integrated by RK4 under a zero-order hold
(:mod:`fxst.plants.integrator`):

    a = aba_true(q, v, τ + d(t) + τ_f(v))

and, when the scenario asks (:mod:`fxst.plants.joint_friction`, :mod:`fxst.plants.payload`): the
joint friction ``τ_f(v)`` (none by default), rotor inertia (``model.armature`` of the copy) and a
payload fixed to a frame (a constant one is added to the copy once; a scheduled one, or one with
a perturbation, through :class:`fxst.plants.payload.ScheduledInertials` at each stage).

Everything that depends on time alone (the perturbed inertials, ``d``) is sampled in blocks of
:data:`BLOCK_STAGES` stage times by a :class:`PlantSchedule`, so memory does not grow with the
horizon; :class:`PinocchioPlant` and :class:`fxst.plants.mujoco_plant.MujocoPlant` share it, the
joint friction law (:meth:`fxst.plants.joint_friction.JointFriction.torque`, applied as ``τ + d +
τ_f`` by both) and the RK4 stiffness check (:func:`check_friction_step`).

Backends, chosen once at construction (:attr:`PinocchioPlant.stage_accel`): one run calls
``pin.aba`` directly (the hot path); a batch (``N > 1``) calls ``pin.abaInParallel`` over a
``pin.ModelPool`` (the perturbed inertials of a stage are copied into every model of the pool
and serve all ``N`` columns), or ``pin.aba`` column by column without a pool. All use the
``WORLD`` convention and the same expressions, so a column computes the same bits alone or in a
batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.errors import ScenarioError
from fxst.plants.disturbance import Disturbance
from fxst.plants.integrator import Accel, RK4Plant, rk4_zoh
from fxst.plants.joint_friction import JointFriction, check_rk4_step, with_armature
from fxst.plants.payload import Payload, ScheduledInertials
from fxst.plants.perturbation import Perturbation, PerturbedModel
from fxst.robots.dynamics import ABA_CONVENTION, Dynamics, PoolDynamics

__all__ = ["Plant", "PlantParts", "PinocchioPlant", "PlantStack", "PlantSchedule", "BLOCK_STAGES",
           "plant_inertials", "check_friction_step", "staged_accel", "ForwardDynamics",
           "ExternalTorque"]

#: Stage times sampled at once for the time-dependent parts of a plant.
BLOCK_STAGES = 4096

#: the inertials of a plant that change in time (None: constant)
Inertials = PerturbedModel | ScheduledInertials
#: ``forward(q, v, tau) -> a``: forward dynamics of ``N`` columns (rad/s², ``(nv, N)``)
ForwardDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class ExternalTorque(Protocol):
    """A joint torque from outside the arm, ``τ_ext(t, q)`` (N·m, ``(nv, N)``), nonzero only
    while :meth:`active` (e.g. :class:`fxst.families.push.PushTorque`, ``Jᵀ F``)."""

    def active(self, t: float) -> bool:
        """True when the torque may be nonzero at ``t`` (s)."""
        ...

    def __call__(self, t: float, q: np.ndarray) -> np.ndarray:
        """``τ_ext`` at ``t`` (s) and the configurations ``q`` ``(nq, N)``."""
        ...


@runtime_checkable
class Plant(Protocol):
    """What the loop needs from a plant (arrays column-batched, ``(nv, N)`` / ``(nq, N)``)."""

    nq: int
    nv: int

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s²) at stage ``h`` under the applied torque ``tau`` (N·m)."""
        ...

    def first_accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                    ) -> np.ndarray | None:
        """What :meth:`advance` reuses as ``a_first`` from stage ``h``: :meth:`accel` (NaN in
        the columns that reuse none), or None when no column reuses it (MuJoCo's integrator)."""
        ...

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` plant steps from stage ``h0`` under the held torque ``u``; the new ``(q, v)``."""
        ...


def plant_inertials(model: pin.Model, perturbation: Perturbation, payload: Payload | None
                    ) -> tuple[pin.Model, Inertials | None]:
    """The plant's private model and, when its inertials change in time, their schedule.

    A constant payload without a perturbation is added to the copy once (no cost per stage);
    a scheduled one, or one with a perturbation, is a
    :class:`fxst.plants.payload.ScheduledInertials`; a perturbation alone a
    :class:`fxst.plants.perturbation.PerturbedModel` (a constant one, every amplitude 0, is set on
    the copy once: the values its schedule would set at every stage).
    Returns ``(model, inertials)`` with ``model`` the copy the schedule edits
    (``inertials.model``) or, with nothing scheduled, a plain copy.
    """
    perturbed = not perturbation.is_zero
    if payload is not None and payload.constant and not perturbed:
        return payload.applied(model), None
    if payload is not None:
        inertials: Inertials = ScheduledInertials(model, perturbation, payload)
        return inertials.model, inertials
    if perturbed:
        inertials = PerturbedModel(model, perturbation)
        if all(sch.amplitude == 0.0 for lp in perturbation.links
               for sch in (lp.mass, lp.inertia)):  # constant in time: set once, the same bits
            inertials.precompute(np.zeros(1))
            inertials.at_index(0)
            return inertials.model, None
        return inertials.model, inertials
    PerturbedModel(model, perturbation)  # checks the perturbation's joint names
    return pin.Model(model), None


def check_friction_step(model: pin.Model, inertials: Inertials | None,
                        friction: JointFriction, q0: np.ndarray, dt_s: float) -> None:
    """ScenarioError when joint friction is too stiff for RK4 at the plant step ``dt_s`` (s)
    (:func:`fxst.plants.joint_friction.check_rk4_step`) at any of the initial configurations ``q0``
    ``(nq, N)``, with the plant at its lightest inertials over the run (the worst case:
    ``inertials.lightest()``, else ``model``)."""
    worst = inertials.lightest() if inertials is not None else model
    check_rk4_step(worst, q0, friction, dt_s, "the plant", "the initial state")


class PlantSchedule:
    """The time-dependent parts of a plant, sampled in blocks of :data:`BLOCK_STAGES` stage
    times: the disturbance ``d`` (N·m, :attr:`d` ``(S, nv, 1)`` for the block's ``S`` stages)
    and the scheduled inertials.

    :meth:`stage` brings both to a stage: it refills the block when the stage is outside it and
    sets the inertials' model to the stage (``inertials.at_index``), then calls
    ``on_inertials`` (a plant copying them elsewhere: a ``ModelPool``, MuJoCo's bodies) once
    per stage — RK4's two mid-point evaluations share one.

    Args:
        clock: the run's clock (stage times).
        disturbance: ``d(t)``, one term per joint (ScenarioError otherwise).
        nv: joints.
        inertials: the scheduled inertials, None when constant.
        on_inertials: called after the inertials changed (None: nothing to copy).
    """

    def __init__(self, clock: Clock, disturbance: Disturbance, nv: int,
                 inertials: Inertials | None = None,
                 on_inertials: Callable[[], None] | None = None) -> None:
        if len(disturbance.terms) != nv:
            raise ScenarioError(f"disturbance has {len(disturbance.terms)} terms; the robot has "
                                f"{nv} joints")
        self.clock, self.disturbance, self.nv = clock, disturbance, nv
        self.inertials, self.on_inertials = inertials, on_inertials
        self.disturbed = not disturbance.is_zero
        #: the block's first stage and length
        self.lo, self.length = 0, 0
        #: ``d`` at the block's stages (N·m), ``(S, nv, 1)``
        self.d = np.zeros((0, nv, 1))
        self._synced = -1

    def refill(self, h: int) -> None:
        """Sample the time-dependent parts for the block of stages starting at ``h``."""
        lo, hi = h, min(h + BLOCK_STAGES, self.clock.n_stages)
        if hi <= lo:
            raise IndexError(f"stage {h} is past the horizon ({self.clock.n_stages} stages)")
        t = self.clock.stage_times(lo, hi)
        self.d = (self.disturbance.sample(t) if self.disturbed
                  else np.zeros((hi - lo, self.nv)))[:, :, None]
        if self.inertials is not None:
            self.inertials.precompute(t)
        self.lo, self.length, self._synced = lo, hi - lo, -1

    def stage(self, h: int) -> int:
        """Bring the time-dependent parts to stage ``h`` (time ``h dt/2``); the index of ``h``
        in :attr:`d`."""
        i = h - self.lo
        if not 0 <= i < self.length:
            self.refill(h)
            i = 0
        if h != self._synced and self.inertials is not None:
            self.inertials.at_index(i)
            if self.on_inertials is not None:
                self.on_inertials()
            self._synced = h
        return i


def staged_accel(schedule: PlantSchedule, forward: ForwardDynamics,
                 friction: JointFriction | None, external: ExternalTorque | None = None
                 ) -> Accel:
    """The plant's :data:`fxst.plants.integrator.Accel`: at stage ``h``,
    ``forward(q, v, τ + d(t_h) + τ_f(v) + τ_ext(t_h, q))`` after ``schedule.stage(h)`` — the
    one expression of the torque a plant applies, for every plant and backend (so a column gets
    the same bits alone or in a batch). ``friction`` None: no ``τ_f``; ``external`` None: no
    ``τ_ext`` (added only while it is active)."""
    stage = schedule.stage
    torque = friction.torque if friction is not None else None
    stage_time = schedule.clock.stage_time

    def accel(h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        i = stage(h)  # first: a refill replaces schedule.d
        applied = tau + schedule.d[i]
        if torque is not None:
            applied = applied + torque(v)
        if external is not None:
            t = stage_time(h)
            if external.active(t):
                applied = applied + external(t, q)
        return forward(q, v, applied)

    return accel


@dataclass(frozen=True)
class PlantParts:
    """What makes a plant differ from its model (``docs/plants.md``), the same for
    :class:`PinocchioPlant` and :class:`fxst.plants.mujoco_plant.MujocoPlant`.

    Attributes:
        perturbation: link inertial schedules (:class:`fxst.plants.perturbation.Perturbation`).
        disturbance: ``d(t)`` (N·m), one term per joint.
        friction: joint friction ``τ_f(v)`` added to the applied torque (None: none).
        armature_kgm2: rotor inertia per joint ``(nv,)`` (kg·m², None: the model's).
        payload: a payload on the plant (None: none).
        external: an external joint torque ``τ_ext(t, q)`` (:class:`ExternalTorque`, e.g. a
            push at the end-effector; the Pinocchio plant only), None: none.
    """

    perturbation: Perturbation
    disturbance: Disturbance
    friction: JointFriction | None = None
    armature_kgm2: np.ndarray | None = None
    payload: Payload | None = None
    external: ExternalTorque | None = None

    @property
    def acting_friction(self) -> JointFriction | None:
        """:attr:`friction`, None when it is zero."""
        f = self.friction
        return f if f is not None and not f.is_zero else None


class PinocchioPlant:
    """The nominal Pinocchio model with its inertials perturbed and the disturbance added.

    Args:
        model: the nominal model (copied; the copy's inertials follow ``parts.perturbation``).
        parts: what the plant adds to the model (:class:`PlantParts`).
        clock: the run's clock (stage times).
        n_runs: columns ``N``.
        pool: True for the ``ModelPool`` backend (``N > 1``), False for ``pin.aba`` per column.
        threads: OpenMP threads of the pool backend.
        q0: the initial configurations ``(nq, N)``; with a friction, the RK4 stiffness check
            (:func:`check_friction_step`) runs at them (None: no check).

    Attributes:
        stage_accel: the backend's :data:`fxst.plants.integrator.Accel`, chosen once here; what
            :meth:`accel` calls and :meth:`advance` integrates.
        rk4: what :meth:`advance` integrates (:class:`fxst.plants.integrator.RK4Plant`).
    """

    def __init__(self, model: pin.Model, parts: PlantParts, clock: Clock, *, n_runs: int,
                 pool: bool, threads: int = 1, q0: np.ndarray | None = None) -> None:
        nv = model.nv
        self.nq, self.nv, self.clock = model.nq, nv, clock
        if parts.armature_kgm2 is not None:
            model = with_armature(model, parts.armature_kgm2)
        self.model, inertials = plant_inertials(model, parts.perturbation, parts.payload)
        self.friction = parts.acting_friction
        if self.friction is not None and q0 is not None:
            check_friction_step(self.model, inertials, self.friction, q0, clock.dt)
        self.dynamics: Dynamics = (PoolDynamics(self.model, threads) if pool
                                   else Dynamics(self.model))
        self.euclidean = self.dynamics.euclidean
        sync = None
        if pool and inertials is not None:
            dynamics, ids = self.dynamics, inertials.joint_ids

            def sync() -> None:
                dynamics.sync_inertias(ids)  # type: ignore[attr-defined]
        self.schedule = PlantSchedule(clock, parts.disturbance, nv, inertials, sync)
        forward = self._forward_one() if n_runs == 1 and not pool else self.dynamics.aba
        self.stage_accel: Accel = staged_accel(self.schedule, forward, self.friction,
                                               parts.external)
        self.rk4 = RK4Plant(self.stage_accel, None if self.euclidean else self.dynamics.integrate,
                            clock.dt)

    def _forward_one(self) -> ForwardDynamics:
        """The hot path of one run: ``pin.aba`` on the ``(nv, 1)`` column with everything it
        needs bound locally."""
        aba, model, data, world = pin.aba, self.model, self.dynamics.data, ABA_CONVENTION

        def forward(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
            return aba(model, data, q, v, tau, world)[:, None]

        return forward

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s², ``(nv, N)``) at stage ``h`` (time ``h dt/2``) under the
        applied torque ``tau`` (N·m)."""
        return self.stage_accel(h, q, v, tau)

    def first_accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                    ) -> np.ndarray | None:
        """:meth:`accel`: the first RK4 stage of :meth:`advance`."""
        return self.stage_accel(h, q, v, tau)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` on the plant's configuration space."""
        return self.dynamics.integrate(q, dv)

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` RK4 steps from stage ``h0`` under the held torque ``u`` (N·m)."""
        return rk4_zoh(self.rk4, q, v, u, h0, m, a_first)


class PlantStack:
    """Several plants side by side, each on its own block of consecutive columns of one batch
    (a batch whose runs differ in their plant: the plant draws of a bench task, or tasks of one
    robot that differ only in perturbation, disturbance or payload).

    Every plant computes its own columns exactly as it would alone, in a batch of its own
    columns only: it is given views of them (elementwise arithmetic and Pinocchio's calls give
    each column the same bits in any layout: tested).
    When every plant is a :class:`PinocchioPlant`, :meth:`advance` runs one RK4 over all the
    columns (elementwise, so each column's bits are those of its plant's own RK4) whose stage
    accelerations are the plants' :attr:`PinocchioPlant.stage_accel` on their blocks; otherwise
    each run of consecutive Pinocchio plants is such a stack (one RK4) and every other plant (a
    MuJoCo one) advances its own block.

    Args:
        plants: the plants, in column order.
        counts: the columns of each plant (``counts[i] >= 1``), summing to ``N``.
    """

    def __init__(self, plants: list[Plant], counts: list[int]) -> None:
        if len(plants) != len(counts) or not plants or min(counts) < 1:
            raise ValueError(f"a plant stack needs one count >= 1 per plant, got {counts}")
        self.plants, self.counts = list(plants), list(counts)
        self.nq, self.nv = plants[0].nq, plants[0].nv
        edges = np.cumsum([0] + self.counts)
        self.blocks = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        self.n_runs = int(edges[-1])
        pin_plants = [p for p in plants if isinstance(p, PinocchioPlant)]
        self._one_rk4 = len(pin_plants) == len(plants)
        if self._one_rk4:
            first = pin_plants[0]
            self.clock = first.clock
            pairs = list(zip((p.stage_accel for p in pin_plants), self.blocks, strict=True))
            nv, n = self.nv, self.n_runs

            def accel(h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
                out = np.empty((nv, n))
                for stage_accel, b in pairs:
                    out[:, b] = stage_accel(h, q[:, b], v[:, b], tau[:, b])
                return out

            self.stage_accel: Accel = accel
            self._rk4 = RK4Plant(accel, first.rk4.integrate, first.clock.dt)
        else:  # each run of consecutive Pinocchio plants one stack (one RK4), the others alone
            self._parts = _runs_of_pinocchio_plants(self.plants, self.blocks)

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s², ``(nv, N)``) at stage ``h``, each block by its plant."""
        if self._one_rk4:
            return self.stage_accel(h, q, v, tau)
        out = np.empty((self.nv, self.n_runs))
        for p, b in self._parts:
            out[:, b] = p.accel(h, np.ascontiguousarray(q[:, b]), np.ascontiguousarray(v[:, b]),
                                np.ascontiguousarray(tau[:, b]))
        return out

    def first_accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                    ) -> np.ndarray | None:
        """:meth:`accel` where a block's plant reuses it in :meth:`advance` (NaN elsewhere);
        None when none does."""
        if self._one_rk4:
            return self.stage_accel(h, q, v, tau)
        out = None
        c = np.ascontiguousarray
        for p, b in self._parts:
            a = p.first_accel(h, c(q[:, b]), c(v[:, b]), c(tau[:, b]))
            if a is not None:
                if out is None:
                    out = np.full((self.nv, self.n_runs), np.nan)
                out[:, b] = a
        return out

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` plant steps from stage ``h0`` under the held torque ``u`` (N·m), every block
        by its plant."""
        if self._one_rk4:
            return rk4_zoh(self._rk4, q, v, u, h0, m, a_first)
        q_out, v_out = np.empty_like(q), np.empty_like(v)
        c = np.ascontiguousarray
        for p, b in self._parts:
            q_out[:, b], v_out[:, b] = p.advance(
                c(q[:, b]), c(v[:, b]), c(u[:, b]), h0, m,
                None if a_first is None else c(a_first[:, b]))
        return q_out, v_out


def _runs_of_pinocchio_plants(plants: list[Plant], blocks: list[slice]
                              ) -> list[tuple[Plant, slice]]:
    """The plants of a stack as ``(plant, columns)`` parts: each run of two or more consecutive
    :class:`PinocchioPlant` one :class:`PlantStack` over their columns, every other plant its
    own block."""
    parts: list[tuple[Plant, slice]] = []
    j = 0
    while j < len(plants):
        end = j + 1
        if isinstance(plants[j], PinocchioPlant):
            while end < len(plants) and isinstance(plants[end], PinocchioPlant):
                end += 1
        cols = slice(blocks[j].start, blocks[end - 1].stop)
        if end - j == 1:
            parts.append((plants[j], cols))
        else:
            parts.append((PlantStack(plants[j:end], [b.stop - b.start for b in blocks[j:end]]),
                          cols))
        j = end
    return parts
