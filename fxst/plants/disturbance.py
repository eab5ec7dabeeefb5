"""External disturbance torque ``d(t)`` of (1), per joint.

``d_i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i) + rise_i (1 − exp(−rate_i t))``
in N·m. ``table1()`` is the paper's: ``d1 = 3 sin(0.1 t)``, ``d2 = 1 − exp(−0.1 t)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Disturbance", "table1", "zero"]


@dataclass(frozen=True)
class DisturbanceTerm:
    """One joint's ``d_i(t)`` (N·m)."""

    amplitude: float = 0.0
    frequency_rad_s: float = 0.0
    phase_rad: float = 0.0
    offset: float = 0.0
    rise: float = 0.0
    rate_per_s: float = 0.0


@dataclass(frozen=True)
class Disturbance:
    """The vector ``d(t)`` (N·m), one :class:`DisturbanceTerm` per joint."""

    terms: tuple[DisturbanceTerm, ...] = ()
    name: str = "custom"

    def __call__(self, t: float) -> np.ndarray:
        """``d(t)`` (N·m), ``(nv,)``."""
        return self.sample(np.array([t]))[0]

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``d`` at the times ``t`` (s, ``(T,)``), as a ``(T, nv)`` array (N·m)."""
        t = np.asarray(t, dtype=float)[:, None]
        p = np.array([[x.offset, x.amplitude, x.frequency_rad_s, x.phase_rad, x.rise,
                       x.rate_per_s] for x in self.terms], dtype=float).reshape(-1, 6).T
        off, amp, w, ph, rise, rate = (row[None, :] for row in p)
        return off + amp * np.sin(w * t + ph) + rise * (1.0 - np.exp(-rate * t))

    @property
    def is_zero(self) -> bool:
        """True when d ≡ 0."""
        return all(x.amplitude == 0 and x.offset == 0 and x.rise == 0 for x in self.terms)

    def scaled(self, factor: float) -> Disturbance:
        """The same disturbance with every magnitude multiplied by ``factor``."""
        return Disturbance(tuple(DisturbanceTerm(x.amplitude * factor, x.frequency_rad_s,
                                                 x.phase_rad, x.offset * factor,
                                                 x.rise * factor, x.rate_per_s)
                                 for x in self.terms), f"{self.name}*{factor:g}")

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {"name": self.name, "terms": [vars(x).copy() for x in self.terms]}

    @classmethod
    def from_dict(cls, d: dict) -> Disturbance:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(DisturbanceTerm(**x) for x in d.get("terms", [])),
                   d.get("name", "custom"))


def table1() -> Disturbance:
    """Table 1: ``d1 = 3 sin(0.1 t)`` N·m, ``d2 = 1 − exp(−0.1 t)`` N·m."""
    return Disturbance((DisturbanceTerm(amplitude=3.0, frequency_rad_s=0.1),
                        DisturbanceTerm(rise=1.0, rate_per_s=0.1)), "table1")


def zero(nv: int) -> Disturbance:
    """``d ≡ 0`` for ``nv`` joints."""
    return Disturbance(tuple(DisturbanceTerm() for _ in range(nv)), "none")
