"""The I&I disturbance observer, equations (15)–(21).

``η̂ = z + kII x2`` and ``ż = −kII (aba_nominal(q, v, u) + η̂)``; for constant ``η`` the error
obeys ``d/dt η̃ = −kII η̃`` (20). ``η`` is in rad/s² (an acceleration: ``M0⁻¹`` times the
torques the nominal model misses). Arrays are ``(nv, N)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["IIObserver"]


@dataclass(frozen=True)
class IIObserver:
    """Immersion-and-invariance observer of the lumped uncertainty ``η`` of (2).

    Attributes:
        kII: observer gain (1/s), scalar or one value per joint (broadcastable to ``(nv, 1)``).
    """

    kII: float | np.ndarray = 10.0

    def initial_z(self, v: np.ndarray, eta_hat0: np.ndarray | float = 0.0) -> np.ndarray:
        """``z(0) = η̂(0) − kII x2(0)``; by default ``η̂(0) = 0``."""
        return eta_hat0 - self.kII * v

    def eta_hat(self, z: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Equation (15): ``η̂ = z + kII x2`` (rad/s²)."""
        return z + self.kII * v

    def z_dot(self, a_nominal: np.ndarray, eta_hat: np.ndarray) -> np.ndarray:
        """Equation (21): ``ż = −kII (−M0⁻¹N0 x2 − M0⁻¹G0 + M0⁻¹u + η̂)``.

        Args:
            a_nominal: ``aba_nominal(q, v, u)`` (rad/s²); when ``u = rnea_nominal(q, v, a)`` this
                is ``a`` itself, no extra ABA call needed.
        """
        return -self.kII * (a_nominal + eta_hat)
