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

from fxst.errors import ScenarioError
from fxst.schedule import Sinusoid

__all__ = ["LinkPerturbation", "Perturbation", "PerturbedModel", "table1", "NO_PERTURBATION",
           "sinusoidal", "constant", "seeded_random", "from_spec", "PRESETS"]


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


def table1(joints: tuple[str, str] = ("joint1", "joint2")) -> Perturbation:
    """Table 1: ``Δm1 = 0.5 sin t``, ``Δm2 = 0.25 sin t``, ``ΔI1 = 0.083 sin t``,
    ``ΔI2 = 0.03 cos t`` — as relative schedules of the Table 1 arm (m1 = 10, m2 = 5,
    I1 = I2 = 0.83)."""
    j1, j2 = joints
    return Perturbation((
        LinkPerturbation(j1, Sinusoid(0.5 / 10.0), Sinusoid(0.083 / 0.83)),
        LinkPerturbation(j2, Sinusoid(0.25 / 5.0), Sinusoid.cosine(0.03 / 0.83)),
    ), "table1")


def _check_relative(relative: float, what: str) -> float:
    r = float(relative)
    if not (np.isfinite(r) and -1.0 < r < 1.0):
        raise ScenarioError(f"{what} relative change {relative!r} must be a fraction in (-1, 1) "
                            "(0.05 is 5 %)")
    return r


def sinusoidal(joints: tuple[str, ...] | list[str], relative: float = 0.05,
               frequency_rad_s: float = 1.0) -> Perturbation:
    """Every link's mass and inertia scaled by ``1 + relative · sin(frequency · t)``: Table 1's
    schedule (5 % of m1, ``sin t``) for any number of links. The default of the n-DOF arms."""
    r = _check_relative(relative, "sinusoidal")
    if not (np.isfinite(frequency_rad_s) and frequency_rad_s > 0):
        raise ScenarioError(f"sinusoidal frequency {frequency_rad_s!r} must be > 0 rad/s")
    s = Sinusoid(r, float(frequency_rad_s))
    return Perturbation(tuple(LinkPerturbation(j, s, s) for j in joints),
                        f"sinusoidal:{r:g}:{frequency_rad_s:g}")


def constant(joints: tuple[str, ...] | list[str], relative: float) -> Perturbation:
    """Every link's mass and inertia scaled by the constant ``1 + relative``."""
    r = _check_relative(relative, "constant")
    s = Sinusoid(offset=r)
    return Perturbation(tuple(LinkPerturbation(j, s, s) for j in joints), f"constant:{r:g}")


def seeded_random(joints: tuple[str, ...] | list[str], relative: float = 0.05, seed: int = 0
           ) -> Perturbation:
    """Each link's mass and inertia scaled by its own constant factor drawn uniformly in
    ``[1 − relative, 1 + relative]`` (seeded: the same seed gives the same plant), in the spirit
    of roboticstoolbox's ``perturb(p)``. Draw order: link by link, mass then inertia."""
    r = abs(_check_relative(relative, "random"))
    rng = np.random.default_rng(int(seed))
    links = []
    for j in joints:
        dm, di = rng.uniform(-r, r, 2)
        links.append(LinkPerturbation(j, Sinusoid(offset=float(dm)), Sinusoid(offset=float(di))))
    return Perturbation(tuple(links), f"random:{r:g}:{int(seed)}")


#: the presets :func:`from_spec` accepts, with their arguments
PRESETS = {
    "none": "the true plant is the nominal model",
    "table1": "the paper's Table 1 (two_link's joint1, joint2)",
    "sinusoidal[:P[:W]]": "every link's mass and inertia x (1 + P sin(W t)), default P=0.05, W=1",
    "constant:P": "every link's mass and inertia x (1 + P)",
    "random:P[:SEED]": "every link's mass and inertia x its own constant factor in "
                       "[1-P, 1+P], seeded (default SEED=0)",
}


def _number(text: str, spec: str) -> float:
    t = text.strip()
    try:
        return float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
    except ValueError:
        raise ScenarioError(f"perturbation {spec!r}: {text!r} is not a number (give 0.05 or "
                            "5%)") from None


def from_spec(spec: str, joints: tuple[str, ...] | list[str]) -> Perturbation:
    """A perturbation from its text form (``fxst run --perturbation``), for the links carried by
    ``joints``. P may be a fraction (0.05) or a percentage (5%); see :data:`PRESETS`."""
    kind, *args = spec.strip().split(":")
    kind = kind.lower()
    max_args = {"none": 0, "table1": 0, "sinusoidal": 2, "constant": 1, "random": 2}
    if kind not in max_args:
        raise ScenarioError(f"unknown perturbation {spec!r}; accepted: {', '.join(PRESETS)}")
    if len(args) > max_args[kind] or (kind == "constant" and not args):
        raise ScenarioError(f"perturbation {spec!r} does not match "
                            f"{next(k for k in PRESETS if k.startswith(kind))}")
    if kind == "none":
        return NO_PERTURBATION
    if kind == "table1":
        if len(joints) != 2:
            raise ScenarioError(f"perturbation 'table1' is for a 2-joint arm; the robot has "
                                f"{len(joints)} joints")
        return table1((joints[0], joints[1]))
    if kind == "random":
        p = _number(args[0], spec) if args else 0.05
        try:
            seed = int(args[1]) if len(args) > 1 else 0
        except ValueError:
            raise ScenarioError(f"perturbation {spec!r}: seed {args[1]!r} is not an "
                                "integer") from None
        return seeded_random(joints, p, seed)
    if kind == "constant":
        return constant(joints, _number(args[0], spec))
    p = _number(args[0], spec) if args else 0.05
    w = _number(args[1], spec) if len(args) > 1 else 1.0
    return sinusoidal(joints, p, w)


class PerturbedModel:
    """A private copy of a Pinocchio model whose inertials follow a :class:`Perturbation`.

    ``at(t)`` sets the copy's ``inertias`` for time ``t`` (s) and returns the model; it does
    nothing when ``t`` repeats (RK4's two mid-point stages).

    Attributes:
        model: the copy.
        joint_ids: the joints whose inertia changes (to copy into a ``ModelPool``).
    """

    def __init__(self, model: pin.Model, perturbation: Perturbation) -> None:
        self.model = pin.Model(model)
        self.perturbation = perturbation
        self._t: float | None = None
        self._items = []
        for lp in perturbation.links:
            if not self.model.existJointName(lp.joint):
                raise ScenarioError(f"perturbation names joint {lp.joint!r}, which the robot does "
                                    f"not have; joints: {', '.join(list(model.names)[1:])}")
            jid = self.model.getJointId(lp.joint)
            # a live reference into the copy's inertias: edited in place below
            live = self.model.inertias[jid]
            self._items.append((jid, live, lp.mass, lp.inertia, float(live.mass),
                                live.inertia.copy()))
        self.joint_ids = tuple(item[0] for item in self._items)
        self._sampled: list[tuple[pin.Inertia, np.ndarray, np.ndarray]] = []
        self._times = 0
        self._h = -1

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
        self._sampled = [(live, m0 * (1.0 + mass.sample(t)),
                          i0[None] * (1.0 + inertia.sample(t))[:, None, None])
                         for _, live, mass, inertia, m0, i0 in self._items]
        self._times = t.size
        self._h = -1

    def sampled(self, joint_id: int) -> tuple[np.ndarray, np.ndarray]:
        """The mass (kg, ``(S,)``) and rotational inertia about the COM (kg·m², ``(S, 3, 3)``)
        of the link of joint ``joint_id`` at the ``S`` times of the last :meth:`precompute`
        (a link the perturbation leaves alone: its own, repeated)."""
        for jid, (_, masses, inertias) in zip(reversed(self.joint_ids),
                                              reversed(self._sampled), strict=True):
            if jid == joint_id:  # the last schedule of a joint named twice (as at_index)
                return masses, inertias
        y = self.model.inertias[joint_id]
        return (np.full(self._times, float(y.mass)),
                np.repeat(y.inertia.copy()[None], self._times, axis=0))

    def at_index(self, h: int) -> pin.Model:
        """The model at the ``h``-th time given to :meth:`precompute`."""
        if h != self._h:
            for live, masses, inertias in self._sampled:
                live.mass = masses[h]
                live.inertia = inertias[h]
            self._h = h
        return self.model

    def lightest(self) -> pin.Model:
        """A new copy of the model with every link at its smallest inertials over all times
        (each schedule at :attr:`fxst.schedule.Sinusoid.minimum`): the smallest mass matrix
        the plant can have at any configuration, so the fastest rate a damping gives it."""
        out = pin.Model(self.model)
        for jid, _, mass, inertia, m0, i0 in self._items:
            y = out.inertias[jid]
            y.mass = m0 * (1.0 + mass.minimum)
            y.inertia = i0 * (1.0 + inertia.minimum)
        return out

    def inertials(self, t: float) -> dict[str, tuple[float, np.ndarray]]:
        """Mass (kg) and rotational inertia about the COM (kg·m², 3×3) of each perturbed link."""
        m = self.at(t)
        names = m.names
        return {names[jid]: (float(m.inertias[jid].mass), m.inertias[jid].inertia.copy())
                for jid, *_ in self._items}
