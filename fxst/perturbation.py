"""The true plant's parameter error: link inertials scaled by a schedule in time.

The true plant is a copy of the nominal Pinocchio model whose link inertials (mass, and the
rotational inertia about the centre of mass) are scaled at each time by ``1 + schedule(t)``; the
centre of mass stays where the nominal model has it. The controllers never see this copy.

``table1()`` is the paper's Table 1 perturbation. Expressed relative to the Table 1 arm it is
exactly the paper's offsets: ``Δm1 = 0.5 sin t`` kg is ``m1 · 0.05 sin t``,
``ΔI2 = 0.03 cos t`` kg·m² is ``I2 · (0.03/0.83) cos t`` about the joint axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from fxst.schedule import Sinusoid

__all__ = ["LinkPerturbation", "Perturbation", "PerturbedModel", "table1", "NO_PERTURBATION"]


@dataclass(frozen=True)
class LinkPerturbation:
    """Relative change of one link's inertials: ``m(t) = m0 (1 + mass(t))``,
    ``I_c(t) = I_c0 (1 + inertia(t))`` (3×3 about the COM).

    Attributes:
        joint: name of the joint that carries the link (the body Pinocchio attaches to it).
        mass, inertia: dimensionless schedules (``Sinusoid``).
    """

    joint: str
    mass: Sinusoid = Sinusoid()
    inertia: Sinusoid = Sinusoid()

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {"joint": self.joint, "mass": self.mass.to_dict(),
                "inertia": self.inertia.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> LinkPerturbation:
        """Inverse of :meth:`to_dict`."""
        return cls(d["joint"], Sinusoid(**d.get("mass", {})), Sinusoid(**d.get("inertia", {})))


@dataclass(frozen=True)
class Perturbation:
    """A set of link perturbations (empty: the true plant is the nominal model)."""

    links: tuple[LinkPerturbation, ...] = ()
    name: str = "none"

    @property
    def is_zero(self) -> bool:
        """True when no inertial changes at any time."""
        return all(lp.mass.is_zero and lp.inertia.is_zero for lp in self.links)

    def scaled(self, factor: float) -> Perturbation:
        """The same schedules with amplitudes and offsets multiplied by ``factor``."""
        def sc(s: Sinusoid) -> Sinusoid:
            return Sinusoid(s.amplitude * factor, s.frequency_rad_s, s.phase_rad,
                            s.offset * factor)
        return Perturbation(tuple(LinkPerturbation(lp.joint, sc(lp.mass), sc(lp.inertia))
                                  for lp in self.links), f"{self.name}*{factor:g}")

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {"name": self.name, "links": [lp.to_dict() for lp in self.links]}

    @classmethod
    def from_dict(cls, d: dict) -> Perturbation:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(LinkPerturbation.from_dict(x) for x in d.get("links", [])),
                   d.get("name", "custom"))


NO_PERTURBATION = Perturbation()


def _sample(s: Sinusoid, t: np.ndarray) -> np.ndarray:
    """A schedule at many times at once."""
    return s.offset + s.amplitude * np.sin(s.frequency_rad_s * t + s.phase_rad)


def table1(joints: tuple[str, str] = ("joint1", "joint2")) -> Perturbation:
    """Table 1: ``Δm1 = 0.5 sin t``, ``Δm2 = 0.25 sin t``, ``ΔI1 = 0.083 sin t``,
    ``ΔI2 = 0.03 cos t`` — as relative schedules of the Table 1 arm (m1 = 10, m2 = 5,
    I1 = I2 = 0.83)."""
    j1, j2 = joints
    return Perturbation((
        LinkPerturbation(j1, Sinusoid(0.5 / 10.0), Sinusoid(0.083 / 0.83)),
        LinkPerturbation(j2, Sinusoid(0.25 / 5.0), Sinusoid.cosine(0.03 / 0.83)),
    ), "table1")


class PerturbedModel:
    """A private copy of a Pinocchio model whose inertials follow a :class:`Perturbation`.

    ``at(t)`` sets the copy's ``inertias`` for time ``t`` (s) and returns the model; it does
    nothing when ``t`` repeats (RK4's two mid-point stages).
    """

    def __init__(self, model: pin.Model, perturbation: Perturbation) -> None:
        self.model = pin.Model(model)
        self.perturbation = perturbation
        self._t: float | None = None
        self._items = []
        for lp in perturbation.links:
            if not self.model.existJointName(lp.joint):
                raise ValueError(f"perturbation names joint {lp.joint!r}, which the robot does "
                                 f"not have; joints: {', '.join(list(model.names)[1:])}")
            jid = self.model.getJointId(lp.joint)
            # a live reference into the copy's inertias: edited in place below
            live = self.model.inertias[jid]
            self._items.append((jid, live, lp.mass, lp.inertia, float(live.mass),
                                live.inertia.copy()))

    def at(self, t: float) -> pin.Model:
        """The model with its inertials at time ``t`` (s)."""
        if t != self._t:
            for _, live, mass, inertia, m0, i0 in self._items:
                live.mass = m0 * (1.0 + mass(t))
                live.inertia = i0 * (1.0 + inertia(t))
            self._t = t
        return self.model

    def precompute(self, t: np.ndarray) -> None:
        """Sample the schedules at the times ``t`` (s) once, for :meth:`at_index`."""
        t = np.asarray(t, dtype=float)
        self._sampled = [(live, m0 * (1.0 + _sample(mass, t)),
                          i0[None] * (1.0 + _sample(inertia, t))[:, None, None])
                         for _, live, mass, inertia, m0, i0 in self._items]
        self._h = -1

    def at_index(self, h: int) -> pin.Model:
        """The model at the ``h``-th time given to :meth:`precompute`."""
        if h != self._h:
            for live, masses, inertias in self._sampled:
                live.mass = masses[h]
                live.inertia = inertias[h]
            self._h = h
        return self.model

    def inertials(self, t: float) -> dict[str, tuple[float, np.ndarray]]:
        """Mass (kg) and rotational inertia about the COM (kg·m², 3×3) of each perturbed link."""
        m = self.at(t)
        names = m.names
        return {names[jid]: (float(m.inertias[jid].mass), m.inertias[jid].inertia.copy())
                for jid, *_ in self._items}
