"""Measurement models: what the controller sees of the true state.

A :class:`Sensor` (a part of the loop, :mod:`fxst.loop.driver`) turns the true ``(q, v)`` into the
measured ``(q_m, v_m)`` at every control tick: the joint positions quantised like an incremental
encoder, then white Gaussian noise on positions and velocities. The controller computes with
the measured state (its error is ``e_m = q_m ⊖ q_ref``, ``ė_m = v_m − v_ref``); the plant,
the metrics and the recorded ``e`` use the true state. On a continuous joint (``nq ≠ nv``,
(cos, sin) in Pinocchio) quantisation and noise act on its angle, the tangent coordinate at
neutral.

Seeded, so runs are deterministic. One draw per tick is shared by the columns of a batch, so a
run gives the same numbers alone or in a batch (the columns of a batch share the seed). A batch
whose blocks of runs are measured differently (a bench's ``sensors`` task in the batch of its
robot's tracking tasks) measures each block by its own sensor, or not at all:
:class:`SensorStack`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.errors import ScenarioError
from fxst.robots.dynamics import Dynamics

__all__ = ["SensorModel", "Sensor", "SensorStack"]


@dataclass(frozen=True)
class SensorModel:
    """Encoder quantisation and white noise.

    Attributes:
        encoder_counts_per_rev: counts per revolution (e.g. ``2**16``); 0 for none. The
            resolution is ``2π / counts`` rad.
        q_noise_rad: standard deviation of the white noise on ``q`` (rad), ≥ 0.
        v_noise_rad_s: standard deviation of the white noise on ``v`` (rad/s), ≥ 0.
        seed: seed of the noise generator, an integer ≥ 0.
    """

    encoder_counts_per_rev: int = 0
    q_noise_rad: float = 0.0
    v_noise_rad_s: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("encoder_counts_per_rev", "seed"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 0:
                raise ScenarioError(f"sensors {name}={val!r} must be an integer >= 0")
        for name in ("q_noise_rad", "v_noise_rad_s"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | float) or \
                    not (math.isfinite(val) and val >= 0):
                raise ScenarioError(f"sensors {name}={val!r} must be a finite number >= 0")

    @property
    def resolution_rad(self) -> float:
        """One encoder count in rad (0 without quantisation)."""
        c = self.encoder_counts_per_rev
        return 2.0 * math.pi / c if c else 0.0

    @property
    def is_ideal(self) -> bool:
        """True when the controller sees the true state."""
        return not (self.encoder_counts_per_rev or self.q_noise_rad or self.v_noise_rad_s)


class Sensor:
    """The measurement of one run (or batch): :meth:`measure` at every control tick.

    Args:
        model: what is measured (counts and noise levels).
        dynamics: the configuration space (``integrate`` / ``difference`` and ``euclidean``).
    """

    def __init__(self, model: SensorModel, dynamics: Dynamics) -> None:
        self.model = model
        self.dynamics = dynamics
        self._rng = np.random.default_rng(model.seed)
        self._neutral: np.ndarray | None = None
        if not dynamics.euclidean:
            import pinocchio as pin

            self._neutral = pin.neutral(dynamics.model)[:, None]

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured ``(q_m, v_m)`` of the true ``(q, v)`` (``(nq, N)``, ``(nv, N)``)."""
        s, rng, nv = self.model, self._rng, v.shape[0]
        theta = q if self._neutral is None else self.dynamics.difference(
            np.repeat(self._neutral, q.shape[1], axis=1), q)
        if s.resolution_rad:
            theta = np.round(theta / s.resolution_rad) * s.resolution_rad
        if s.q_noise_rad:
            theta = theta + rng.normal(0.0, s.q_noise_rad, (nv, 1))
        vm = v + rng.normal(0.0, s.v_noise_rad_s, (nv, 1)) if s.v_noise_rad_s else v
        if self._neutral is None:
            return theta, vm
        return self.dynamics.integrate(np.repeat(self._neutral, q.shape[1], axis=1), theta), vm


class SensorStack:
    """Several measurements side by side, each on its own block of consecutive columns of one
    batch: a block's :class:`Sensor` measures its columns as it would alone (its own noise
    generator, one draw per tick for its columns), a block without one (``None``) passes the
    true state through.

    Args:
        sensors: each block's sensor (None: the block's controller sees the true state), in
            column order.
        counts: the columns of each block (``counts[i] >= 1``).

    Attributes:
        true_columns: ``(N,)`` bool, the columns measured by no sensor.
    """

    def __init__(self, sensors: list[Sensor | None], counts: list[int]) -> None:
        if len(sensors) != len(counts) or not sensors or min(counts) < 1:
            raise ValueError(f"a sensor stack needs one count >= 1 per sensor, got {counts}")
        edges = np.cumsum([0] + list(counts))
        self.blocks = [(sensor, slice(int(a), int(b)))
                       for sensor, a, b in zip(sensors, edges[:-1], edges[1:], strict=True)]
        self.true_columns = np.zeros(int(edges[-1]), dtype=bool)
        for sensor, cols in self.blocks:
            self.true_columns[cols] = sensor is None

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured ``(q_m, v_m)`` of the true ``(q, v)`` (``(nq, N)``, ``(nv, N)``), each
        block by its sensor."""
        qm, vm = q.copy(), v.copy()
        for sensor, cols in self.blocks:
            if sensor is not None:
                qm[:, cols], vm[:, cols] = sensor.measure(np.ascontiguousarray(q[:, cols]),
                                                          np.ascontiguousarray(v[:, cols]))
        return qm, vm
