"""A payload the arm picks up: a rigid body fixed to a frame of the plant, never of the nominal
model.

``Payload(mass_kg, frame, offset_m, inertia_kgm2, t0_s, t1_s)``: a body of ``mass_kg`` whose
centre of mass sits at ``offset_m`` (m, in the frame's axes) from the frame's origin, with the
rotational inertia ``inertia_kgm2`` (3×3, kg·m², about its COM, in the frame's axes; zero: a
point mass). Its spatial inertia is expressed in the frame, moved into the frame's parent joint
(``frame.placement.act``) and added to that joint's body (``model.inertias[joint]``), which is
exactly what Pinocchio's URDF parser does with a link fixed to the frame. The frame defaults to
the end-effector (:func:`end_effector_frame`).

Schedule: the mass is ``mass_kg · σ(t)`` with ``σ = 0`` before ``t0_s`` and ``1`` after; a step
at ``t0_s`` when ``t1_s`` is None (the default ``t0_s = 0``: carried from the start), else a
linear ramp over ``[t0_s, t1_s]``. Scaling the mass scales the whole body (``σ·m``, ``σ·I_c``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.plants.perturbation import Perturbation, PerturbedModel

__all__ = ["Payload", "PayloadModel", "ScheduledInertials", "end_effector_frame",
           "payload_from_spec", "EE_FRAME_PATTERNS"]

#: frame names taken as the end-effector, by priority (case-insensitive search)
EE_FRAME_PATTERNS = ("tcp", "tool", "end_effector", "endpoint", "eef", "gripper_frame",
                     "ee_link", "tip")


def end_effector_frame(model: pin.Model) -> str:
    """The name of ``model``'s end-effector frame: on the one joint that ends the chain (no child
    joint), the last frame whose name matches the first pattern of :data:`EE_FRAME_PATTERNS`
    that any matches (``tool`` on two_link, ``tool0`` on ur5, ``panda_hand_tcp``), else that
    joint's own link. ScenarioError when the kinematic tree has several ends (no single
    end-effector)."""
    parents = list(model.parents)
    leaves = [j for j in range(1, model.njoints) if j not in parents[1:]]
    if len(leaves) != 1:
        names = ", ".join(model.names[j] for j in leaves)
        raise ScenarioError(f"the robot has no single end-effector frame (its chain ends at "
                            f"joints {names}): name the payload's frame (MASS@FRAME)")
    leaf = leaves[0]
    frames = [f for f in model.frames if f.parentJoint == leaf
              and f.type in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT)]
    for pattern in EE_FRAME_PATTERNS:
        hits = [f.name for f in frames if re.search(pattern, f.name, re.IGNORECASE)]
        if hits:
            return hits[-1]
    body = [f.name for f in frames if f.type == pin.FrameType.BODY]
    if not body:
        raise ScenarioError(f"the robot has no end-effector frame on its last joint "
                            f"{model.names[leaf]!r}: name the payload's frame (MASS@FRAME)")
    return body[0]


def _finite(x: float, what: str) -> float:
    v = float(x)
    if not math.isfinite(v):
        raise ScenarioError(f"payload {what} {x!r} must be a finite number")
    return v


@dataclass(frozen=True)
class Payload:
    """A payload on the plant (see the module docstring).

    Attributes:
        mass_kg: the payload's mass (kg), ≥ 0.
        frame: name of the frame it is fixed to; None: :func:`end_effector_frame`.
        offset_m: its centre of mass in the frame (m), ``(3,)``.
        inertia_kgm2: rotational inertia about its COM in the frame's axes (kg·m²), 3×3 as a
            row-major 9-tuple; zeros: a point mass.
        t0_s, t1_s: schedule: a step at ``t0_s`` (``t1_s`` None) or a ramp over ``[t0_s, t1_s]``.
    """

    mass_kg: float
    frame: str | None = None
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_kgm2: tuple[float, ...] = field(default=(0.0,) * 9)
    t0_s: float = 0.0
    t1_s: float | None = None

    def __post_init__(self) -> None:
        m = _finite(self.mass_kg, "mass")
        if m < 0:
            raise ScenarioError(f"payload mass {self.mass_kg!r} kg must be >= 0")
        off = np.asarray(self.offset_m, dtype=float).reshape(-1)
        if off.size != 3 or not np.all(np.isfinite(off)):
            raise ScenarioError(f"payload offset {self.offset_m!r} must be 3 finite numbers (m)")
        inertia = np.asarray(self.inertia_kgm2, dtype=float).reshape(-1)
        if inertia.size != 9 or not np.all(np.isfinite(inertia)):
            raise ScenarioError(f"payload inertia {self.inertia_kgm2!r} must be 9 finite numbers "
                                "(a 3x3 matrix, kg·m²)")
        ic = inertia.reshape(3, 3)
        if not np.allclose(ic, ic.T, atol=1e-12) or np.linalg.eigvalsh(ic).min() < -1e-12:
            raise ScenarioError(f"payload inertia {ic.tolist()} must be symmetric positive "
                                "semi-definite (kg·m²)")
        t0 = _finite(self.t0_s, "start time")
        if t0 < 0:
            raise ScenarioError(f"payload start time {self.t0_s!r} s must be >= 0")
        t1 = None if self.t1_s is None else _finite(self.t1_s, "ramp end time")
        if t1 is not None and t1 <= t0:
            raise ScenarioError(f"payload ramp [{t0:g}, {t1:g}] s must end after it starts")
        object.__setattr__(self, "mass_kg", m)
        object.__setattr__(self, "offset_m", tuple(map(float, off)))
        object.__setattr__(self, "inertia_kgm2", tuple(map(float, inertia)))
        object.__setattr__(self, "t0_s", t0)
        object.__setattr__(self, "t1_s", t1)

    @property
    def is_zero(self) -> bool:
        """True when the payload adds nothing (zero mass)."""
        return self.mass_kg == 0.0

    @property
    def constant(self) -> bool:
        """True when the payload is carried, unchanged, for all ``t ≥ 0``."""
        return self.t1_s is None and self.t0_s == 0.0

    def fraction(self, t: np.ndarray | float) -> np.ndarray:
        """``σ(t)`` ∈ [0, 1] at the times ``t`` (s), the shape of ``t``."""
        t = np.asarray(t, dtype=float)
        if self.t1_s is None:
            return (t >= self.t0_s).astype(float)
        return np.clip((t - self.t0_s) / (self.t1_s - self.t0_s), 0.0, 1.0)

    def frame_name(self, model: pin.Model) -> str:
        """The frame it is fixed to on ``model`` (checked); ScenarioError for an unknown one."""
        name = self.frame if self.frame is not None else end_effector_frame(model)
        if not model.existFrame(name):
            frames = ", ".join(dict.fromkeys(f.name for f in model.frames[1:]))
            raise ScenarioError(f"payload frame {name!r} is not a frame of the robot; frames: "
                                f"{frames}")
        return name

    def joint_inertia(self, model: pin.Model) -> tuple[int, pin.Inertia]:
        """The parent joint id of its frame and its full spatial inertia expressed in that
        joint's frame (``σ = 1``)."""
        frame = model.frames[model.getFrameId(self.frame_name(model))]
        local = pin.Inertia(self.mass_kg, np.array(self.offset_m),
                            np.array(self.inertia_kgm2).reshape(3, 3))
        return int(frame.parentJoint), frame.placement.act(local)

    def applied(self, model: pin.Model) -> pin.Model:
        """A copy of ``model`` carrying the full payload (``σ = 1``); ``model`` is unchanged."""
        jid, inertia = self.joint_inertia(model)
        out = pin.Model(model)
        out.inertias[jid] = out.inertias[jid] + inertia
        return out

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {"mass_kg": self.mass_kg, "frame": self.frame, "offset_m": list(self.offset_m),
                "inertia_kgm2": list(self.inertia_kgm2), "t0_s": self.t0_s, "t1_s": self.t1_s}

    @classmethod
    def from_dict(cls, d: dict) -> Payload:
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["mass_kg"]), d.get("frame"), tuple(d.get("offset_m", (0, 0, 0))),
                   tuple(d.get("inertia_kgm2", (0.0,) * 9)), float(d.get("t0_s", 0.0)),
                   d.get("t1_s"))


def payload_from_spec(spec: str) -> Payload | None:
    """``fxst run --payload MASS[@FRAME]`` (kg; ``0`` or ``none``: None). A negative or
    non-numeric mass is a ScenarioError; the frame is checked against the robot later."""
    text = spec.strip()
    if text.lower() in ("none", ""):
        return None
    mass_text, _, frame = text.partition("@")
    try:
        mass = float(mass_text)
    except ValueError:
        raise ScenarioError(f"payload {spec!r}: mass {mass_text!r} is not a number (give "
                            "MASS[@FRAME], MASS in kg)") from None
    if frame == "" and "@" in text:
        raise ScenarioError(f"payload {spec!r}: empty frame after '@' (give MASS[@FRAME])")
    p = Payload(mass, frame or None)
    return None if p.is_zero else p


class PayloadModel:
    """Applies a scheduled :class:`Payload` to a model in place (the plant's private copy).

    ``at(t, base)`` sets ``model.inertias[joint] = base + σ(t) · payload`` where ``base`` is the
    joint's inertia without the payload (the nominal one, or the perturbed one at ``t``).
    """

    def __init__(self, model: pin.Model, payload: Payload) -> None:
        self.model = model
        self.payload = payload
        self.joint_id, self._inertia = payload.joint_inertia(model)
        self.base = pin.Inertia(model.inertias[self.joint_id])

    def at(self, t: float, base: pin.Inertia | None = None) -> pin.Model:
        """The model with the payload at time ``t`` (s) on ``base`` (default: the joint's
        inertia when this object was made)."""
        s = float(self.payload.fraction(t))
        b = self.base if base is None else base
        inc = self._inertia
        self.model.inertias[self.joint_id] = b + pin.Inertia(
            s * inc.mass, inc.lever, s * inc.inertia)
        return self.model


class ScheduledInertials:
    """A private copy of a model whose inertials follow a
    :class:`fxst.plants.perturbation.Perturbation` of the links *and* a scheduled :class:`Payload`
    (the payload is not perturbed): the interface of
    :class:`fxst.plants.perturbation.PerturbedModel` (``model``, ``at``, ``precompute``,
    ``at_index``), so a plant uses either.

    At each time the payload's joint body is the perturbed link plus ``σ(t)`` times the payload
    (``pin.Inertia`` sum: masses add, the COM moves, the parallel-axis terms follow).

    Attributes:
        joint_ids: the joints whose inertia changes (to copy into a ``ModelPool``).
    """

    def __init__(self, model: pin.Model, perturbation: Perturbation, payload: Payload) -> None:
        self._links = PerturbedModel(model, perturbation)  # samples the links' schedules
        self.model = pin.Model(model)
        self.payload = payload
        self.payload_joint, payload_inertia = payload.joint_inertia(model)
        self._payload_inertia = payload_inertia
        self.joint_ids = tuple(sorted(set(self._links.joint_ids) | {self.payload_joint}))
        # per joint: its link's COM (the perturbation keeps it)
        self._levers = [np.array(model.inertias[j].lever) for j in self.joint_ids]
        self._mp = float(payload_inertia.mass)
        self._cp = np.array(payload_inertia.lever)
        self._ip = payload_inertia.inertia.copy()
        self._live = [self.model.inertias[j] for j in self.joint_ids]  # edited in place
        self._h = -1
        self._sampled: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def at(self, t: float) -> pin.Model:
        """The model with its inertials at time ``t`` (s)."""
        self.precompute(np.array([float(t)]))
        return self.at_index(0)

    def precompute(self, t: np.ndarray) -> None:
        """Sample the schedules at the times ``t`` (s) once, for :meth:`at_index`: each
        changing joint's mass ``(S,)``, COM ``(S, 3)`` and inertia about it ``(S, 3, 3)``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        sigma = self.payload.fraction(t)
        eye = np.eye(3)
        self._links.precompute(t)
        self._sampled = []
        for j, c0 in zip(self.joint_ids, self._levers, strict=True):
            m, inertia = self._links.sampled(j)
            c = np.repeat(c0[None], t.size, axis=0)
            if j == self.payload_joint:  # the link plus σ · payload, about their joint COM
                mp = sigma * self._mp
                total = m + mp
                # a massless link without its payload yet (total 0) keeps its own COM
                massive = total > 0.0
                com = np.where(massive[:, None], m[:, None] * c + mp[:, None] * self._cp[None],
                               c) / np.where(massive, total, 1.0)[:, None]
                dl, dp = c - com, self._cp[None] - com
                inertia = (inertia + sigma[:, None, None] * self._ip[None]
                           + m[:, None, None] * _shift(dl, eye)
                           + mp[:, None, None] * _shift(dp, eye))
                m, c = total, com
            self._sampled.append((m, c, inertia))
        self._h = -1

    def lightest(self) -> pin.Model:
        """A new copy of the model at its smallest inertials over ``t ≥ 0``: the links at
        :meth:`fxst.plants.perturbation.PerturbedModel.lightest`, the payload at ``σ(0)`` (``σ``
        never decreases)."""
        out = self._links.lightest()
        s = float(self.payload.fraction(0.0))
        if s > 0.0:
            y = self._payload_inertia
            j = self.payload_joint
            out.inertias[j] = out.inertias[j] + pin.Inertia(s * y.mass, y.lever, s * y.inertia)
        return out

    def at_index(self, h: int) -> pin.Model:
        """The model at the ``h``-th time given to :meth:`precompute`."""
        if h != self._h:
            for live, (m, c, inertia) in zip(self._live, self._sampled, strict=True):
                live.mass = m[h]
                live.lever = c[h]
                live.inertia = inertia[h]
            self._h = h
        return self.model


def _shift(d: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Parallel-axis term ``|d|² E − d dᵀ`` per row of ``d`` ``(S, 3)`` → ``(S, 3, 3)``."""
    return (np.einsum("si,si->s", d, d)[:, None, None] * eye[None]
            - d[:, :, None] * d[:, None, :])
