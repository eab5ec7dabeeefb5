"""Reference trajectories ``(q_ref, v_ref, a_ref)(t)``: one sinusoid per joint.

``θ_i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i)`` (rad), with its exact first and
second derivatives. ``θ`` is a tangent vector at the model's neutral configuration; the
configuration is ``q_ref = neutral ⊕ θ`` (``pin.integrate``), which is ``θ`` itself for revolute
and prismatic joints and ``(cos θ, sin θ)`` for continuous ones.
``section51()`` is the paper's ``xd = [sin 3t, cos 3t]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from fxst.schedule import Sinusoid

__all__ = ["Reference", "JointReference", "section51"]


class JointReference(Protocol):
    """What the loop needs of any joint reference (the sinusoids here, the kinds of
    :mod:`fxst.families.registry`): ``(θ, θ̇, θ̈)`` (rad, rad/s, rad/s²) at times (s)."""

    @property
    def nv(self) -> int:
        """Number of joints."""
        ...

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at ``t`` (s), each ``(nv,)``."""
        ...

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at the times ``t`` (s, ``(T,)``), each ``(T, nv)``."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (with a ``kind`` key, except the sinusoids')."""
        ...


@dataclass(frozen=True)
class Reference:
    """Per-joint sinusoidal reference (rad, rad/s, rad/s²)."""

    joints: tuple[Sinusoid, ...]
    name: str = "custom"
    _p: np.ndarray = field(init=False, repr=False, compare=False)  # (nv, 4) parameters

    def __post_init__(self) -> None:
        p = np.array([[s.offset, s.amplitude, s.frequency_rad_s, s.phase_rad]
                      for s in self.joints], dtype=float).reshape(-1, 4)
        object.__setattr__(self, "_p", p)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.joints)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at ``t`` (s), each ``(nv,)``."""
        th, dth, ddth = self.sample(np.array([t]))
        return th[0], dth[0], ddth[0]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at the times ``t`` (s, ``(T,)``), each ``(T, nv)``."""
        off, amp, w, ph = (row[None, :] for row in self._p.T)
        arg = w * np.asarray(t, dtype=float)[:, None] + ph
        sn = np.sin(arg)
        return off + amp * sn, amp * w * np.cos(arg), -amp * w * w * sn

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        return {"name": self.name, "joints": [s.to_dict() for s in self.joints]}

    @classmethod
    def from_dict(cls, d: dict) -> Reference:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(Sinusoid(**x) for x in d["joints"]), d.get("name", "custom"))


def section51() -> Reference:
    """Section 5.1: ``xd = [sin 3t, cos 3t]`` rad (so ``xd(0) = [0, 1]``)."""
    return Reference((Sinusoid(1.0, 3.0), Sinusoid(1.0, 3.0, math.pi / 2)), "section51")
