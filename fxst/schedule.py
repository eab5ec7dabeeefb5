"""A scalar schedule in time: ``offset + amplitude · sin(frequency · t + phase)``.

The building block of perturbations, disturbances and references; serialisable to a dict.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Sinusoid"]


@dataclass(frozen=True)
class Sinusoid:
    """``offset + amplitude · sin(frequency_rad_s · t + phase_rad)``; units those of the user."""

    amplitude: float = 0.0
    frequency_rad_s: float = 1.0
    phase_rad: float = 0.0
    offset: float = 0.0

    def __call__(self, t: float) -> float:
        """Value at time ``t`` (s)."""
        return self.offset + self.amplitude * math.sin(self.frequency_rad_s * t + self.phase_rad)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Values at many times ``t`` (s) at once, the shape of ``t`` (the expression every
        block sampler uses: perturbations, payloads)."""
        return self.offset + self.amplitude * np.sin(self.frequency_rad_s * t + self.phase_rad)

    @property
    def minimum(self) -> float:
        """The smallest value over all times, ``offset − |amplitude|``."""
        return self.offset - abs(self.amplitude)

    def derivative(self, t: float, order: int = 1) -> float:
        """The ``order``-th time derivative at ``t`` (units per s^order)."""
        w = self.frequency_rad_s
        return self.amplitude * w ** order * math.sin(w * t + self.phase_rad + order * math.pi / 2)

    @property
    def is_zero(self) -> bool:
        """True when the schedule is identically 0."""
        return self.amplitude == 0.0 and self.offset == 0.0

    def to_dict(self) -> dict[str, float]:
        """The fields as a dict."""
        return asdict(self)

    @classmethod
    def cosine(cls, amplitude: float, frequency_rad_s: float = 1.0, offset: float = 0.0
               ) -> Sinusoid:
        """``offset + amplitude · cos(frequency · t)``."""
        return cls(amplitude, frequency_rad_s, math.pi / 2, offset)
