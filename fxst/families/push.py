"""The ``push`` family: an external force pulse at the end-effector mid-motion, applied through
the plant (never the controller).

:class:`Push` is a force of fixed direction whose magnitude is a half-sine pulse

    F(t) = F_peak sin(π (t − t0) / T)   for t ∈ [t0, t0 + T], 0 elsewhere,

with ``F_peak = π J / (2 T)`` so that its impulse ``∫ F dt`` is ``impulse_Ns`` (N·s). It acts at
the origin of a frame (default: the end-effector, :func:`fxst.plants.payload.end_effector_frame`)
and enters the plant's forward dynamics as the joint torque ``τ_ext = J(q)ᵀ F`` (``J`` the frame's
linear Jacobian in the world's axes, ``LOCAL_WORLD_ALIGNED``), evaluated per column at every
RK4 stage (:class:`PushTorque`): a column gets the same bits alone or in a batch.

:func:`push_for` gives the family's push on any arm: a horizontal push (the world's ``x`` axis,
or ``y`` for a planar arm that cannot move along ``x``) mid-way through the tracking reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.plants.payload import end_effector_frame

__all__ = ["Push", "PushTorque", "push_for", "effective_mass_kg", "VELOCITY_CHANGE_M_S",
           "PULSE_S"]

#: the family's impulse: what would give the free end-effector this speed (m/s) along the push
VELOCITY_CHANGE_M_S = 0.2
#: the family's pulse duration (s)
PULSE_S = 0.05


@dataclass(frozen=True)
class Push:
    """A half-sine force pulse at a frame (see the module docstring).

    Attributes:
        impulse_Ns: the pulse's impulse ``∫ F dt`` (N·s), ≥ 0.
        direction: the force's direction in the world's axes, ``(3,)`` (normalised here).
        t0_s: its start time (s), ≥ 0.
        duration_s: its duration ``T`` (s), > 0.
        frame: the frame it acts at; None: the end-effector.
    """

    impulse_Ns: float
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    t0_s: float = 0.5
    duration_s: float = PULSE_S
    frame: str | None = None

    def __post_init__(self) -> None:
        d = np.asarray(self.direction, dtype=float).reshape(-1)
        vals = (self.impulse_Ns, self.t0_s, self.duration_s)
        if d.size != 3 or not np.isfinite(d).all() or np.linalg.norm(d) == 0 \
                or not all(math.isfinite(float(x)) for x in vals):
            raise ScenarioError(f"push direction {self.direction!r} must be 3 finite numbers, "
                                "not all 0; impulse, start and duration finite numbers")
        if self.impulse_Ns < 0 or self.t0_s < 0 or not self.duration_s > 0:
            raise ScenarioError(f"push impulse {self.impulse_Ns!r} N·s and start "
                                f"{self.t0_s!r} s must be >= 0, duration "
                                f"{self.duration_s!r} s > 0")
        object.__setattr__(self, "direction", tuple(float(x) for x in d / np.linalg.norm(d)))
        for k in ("impulse_Ns", "t0_s", "duration_s"):
            object.__setattr__(self, k, float(getattr(self, k)))

    @property
    def peak_force_N(self) -> float:
        """``F_peak = π J / (2 T)`` (N)."""
        return math.pi * self.impulse_Ns / (2.0 * self.duration_s)

    @property
    def t1_s(self) -> float:
        """The pulse's end (s)."""
        return self.t0_s + self.duration_s

    def force(self, t: float) -> np.ndarray:
        """The force (N) at time ``t`` (s), ``(3,)``."""
        if not self.t0_s < t < self.t1_s:
            return np.zeros(3)
        mag = self.peak_force_N * math.sin(math.pi * (t - self.t0_s) / self.duration_s)
        return mag * np.array(self.direction)

    def frame_name(self, model: pin.Model) -> str:
        """The frame it acts at on ``model``; ScenarioError for an unknown one."""
        name = self.frame if self.frame is not None else end_effector_frame(model)
        if not model.existFrame(name):
            raise ScenarioError(f"push frame {name!r} is not a frame of the robot")
        return name

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict."""
        return {"impulse_Ns": self.impulse_Ns, "direction": list(self.direction),
                "t0_s": self.t0_s, "duration_s": self.duration_s, "frame": self.frame}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Push:
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["impulse_Ns"]), tuple(d.get("direction", (1.0, 0.0, 0.0))),
                   float(d.get("t0_s", 0.5)), float(d.get("duration_s", PULSE_S)),
                   d.get("frame"))


class PushTorque:
    """``τ_ext(t, q) = J(q)ᵀ F(t)`` (N·m, ``(nv, N)``) of a :class:`Push` on ``model`` (its
    kinematics: the plant's inertials do not change it), column by column."""

    def __init__(self, model: pin.Model, push: Push) -> None:
        self.model, self.push = model, push
        self.data = model.createData()
        self.frame_id = model.getFrameId(push.frame_name(model))

    def active(self, t: float) -> bool:
        """True while the pulse acts (``t0 < t < t0 + T``)."""
        return self.push.t0_s < t < self.push.t1_s

    def __call__(self, t: float, q: np.ndarray) -> np.ndarray:
        """The joint torques at time ``t`` (s) and the configurations ``q`` ``(nq, N)``."""
        f = self.push.force(t)
        out = np.zeros((self.model.nv, q.shape[1]))
        for j in range(q.shape[1]):
            jac = pin.computeFrameJacobian(self.model, self.data, q[:, j], self.frame_id,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[:, j] = jac[:3].T @ f
        return out


def effective_mass_kg(model: pin.Model, q: np.ndarray, frame: str,
                      direction: np.ndarray) -> float:
    """The end-effector's apparent mass along ``direction`` at ``q`` ``(nq,)`` (kg):
    ``1 / (dᵀ J M⁻¹ Jᵀ d)``, ``J`` the frame's linear Jacobian (world axes), ``M`` the mass
    matrix: an impulse ``P`` along ``d`` changes the free end-effector's speed by ``P / m``."""
    data = model.createData()
    fid = model.getFrameId(frame)
    jac = pin.computeFrameJacobian(model, data, q, fid,
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    d = np.asarray(direction, dtype=float)
    mobility = float(d @ jac @ np.linalg.solve(mass, jac.T @ d))
    return 1.0 / mobility


def push_for(model: pin.Model, q: np.ndarray, t0_s: float) -> Push:
    """The family's push on ``model`` at ``t0_s`` (s) with the arm at ``q`` ``(nq,)``:
    horizontal, along the world's ``x`` axis, or its ``y`` axis when the end-effector can move
    less along ``x`` (a planar arm); its impulse the effective mass along it times
    :data:`VELOCITY_CHANGE_M_S` (N·s, rounded to 1 mN·s)."""
    frame = end_effector_frame(model)
    data = model.createData()
    fid = model.getFrameId(frame)
    jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    gains = np.linalg.norm(jac[:2], axis=1)
    direction = np.array([1.0, 0.0, 0.0] if gains[0] >= gains[1] else [0.0, 1.0, 0.0])
    impulse = VELOCITY_CHANGE_M_S * effective_mass_kg(model, q, frame, direction)
    return Push(round(impulse, 3), (float(direction[0]), float(direction[1]), float(direction[2])),
                t0_s, PULSE_S)
