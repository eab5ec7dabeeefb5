"""Measurement models: what the controller sees of the true state.

:class:`Measured` wraps any controller so that it sees ``q`` quantised like an incremental
encoder and ``q``, ``v`` with white Gaussian noise; the plant is unchanged. Seeded, so runs stay
deterministic. Noise is drawn once per control tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.controllers.base import Controller, ControlOutput
from fxst.dynamics import Dynamics

__all__ = ["SensorModel", "Measured"]


@dataclass(frozen=True)
class SensorModel:
    """Encoder quantisation and white noise.

    Attributes:
        encoder_counts_per_rev: counts per revolution (e.g. ``2**16``); 0 for none. The
            resolution is ``2π / counts`` rad.
        q_noise_rad: standard deviation of the white noise on ``q`` (rad).
        v_noise_rad_s: standard deviation of the white noise on ``v`` (rad/s).
        seed: seed of the noise generator.
    """

    encoder_counts_per_rev: int = 0
    q_noise_rad: float = 0.0
    v_noise_rad_s: float = 0.0
    seed: int = 0

    @property
    def resolution_rad(self) -> float:
        """One encoder count in rad (0 without quantisation)."""
        c = self.encoder_counts_per_rev
        return 2.0 * math.pi / c if c else 0.0


class Measured:
    """A controller that sees measured instead of true states (Euclidean joints only).

    The tracking error it sees is ``e + (q_m − q)`` and ``ė + (v_m − v)``.
    """

    def __init__(self, inner: Controller, sensors: SensorModel) -> None:
        self.inner = inner
        self.sensors = sensors
        self.name = f"{getattr(inner, 'name', type(inner).__name__)}+sensors"
        self.params: Any = getattr(inner, "params", None)

    def _measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s, rng = self.sensors, self._rng
        qm = q
        if s.resolution_rad:
            qm = np.round(q / s.resolution_rad) * s.resolution_rad
        if s.q_noise_rad:
            qm = qm + rng.normal(0.0, s.q_noise_rad, q.shape)
        vm = v + rng.normal(0.0, s.v_noise_rad_s, v.shape) if s.v_noise_rad_s else v
        return qm, vm

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        if not nominal.euclidean:
            raise ValueError("sensor models need a Euclidean configuration space (nq == nv)")
        self._rng = np.random.default_rng(self.sensors.seed)
        self._last: tuple[np.ndarray, ...] | None = None  # q, v, e, ė as measured
        qm, vm = self._measure(q, v)
        return self.inner.reset(nominal, qm, vm, e + (qm - q), de + (vm - v))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        qm, vm = self._measure(q, v)
        self._last = (qm, vm, e + (qm - q), de + (vm - v))
        return self.inner.law(t, qm, vm, self._last[2], self._last[3], a_ref, x)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        qm, vm, em, dem = self._last
        return self.inner.derivative(t, qm, vm, em, dem, u, x, out)
