"""The actuator stage: the controller's torque command → the torque applied to the plant.

An :class:`Actuator` is a chain of stages applied in order at every control tick; each stage
maps ``(k, u)`` to a torque, ``(nv, N)`` in N·m, and may keep its own state (reset per run).
The command a controller returns is checked by the loop first (shape, finiteness); the applied
torque is what the plant integrates, what the metrics and the recorded ``u`` see, and what the
controller's ``derivative`` is told.

Today's stage: :class:`Saturation` (clip at the URDF effort limits, time clipped counted).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ActuatorStage", "Actuator", "Saturation"]


@runtime_checkable
class ActuatorStage(Protocol):
    """One stage of the actuator (see the module docstring)."""

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Start a run of ``n_runs`` columns with control period ``control_period`` (s)."""
        ...

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """The torque this stage passes on at control tick ``k`` (N·m, ``(nv, N)``)."""
        ...


class Saturation:
    """Clip the torque at ``±limit`` (N·m, ``(nv,)``: the URDF effort limits; a limit ≤ 0, as
    urdfdom reads a URDF that sets none, is no limit) and count, per joint and column, the time
    (s) spent clipped (:attr:`saturated_s`, ``(nv, N)``).

    A tick counts as saturated for the period it is held; the final tick (after which nothing
    is held) is not counted.
    """

    def __init__(self, limit: Sequence[float] | np.ndarray, n_ticks: int) -> None:
        lim = np.asarray(limit, dtype=float).reshape(-1, 1)
        self.limit = np.where(lim > 0, lim, np.inf)
        self.n_ticks = n_ticks
        self.saturated_s = np.zeros((len(self.limit), 1))
        self._period = 0.0

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Zero the saturated time of ``n_runs`` columns."""
        self.saturated_s = np.zeros((nv, n_runs))
        self._period = control_period

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        clipped = np.abs(u) > self.limit
        if not clipped.any():
            return u
        if k < self.n_ticks:
            self.saturated_s += self._period * clipped
        return np.clip(u, -self.limit, self.limit)


class Actuator:
    """Stages applied in order: ``u_applied = stage_n(… stage_1(k, u) …)``; no stage is the
    ideal actuator (the command is applied as is)."""

    def __init__(self, stages: Sequence[ActuatorStage] = ()) -> None:
        self.stages = tuple(stages)

    @property
    def ideal(self) -> bool:
        """True when the command is applied unchanged."""
        return not self.stages

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Reset every stage for a run."""
        for stage in self.stages:
            stage.reset(nv, n_runs, control_period)

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        for stage in self.stages:
            u = stage(k, u)
        return u

    def saturated_s(self) -> np.ndarray | None:
        """``(nv, N)``: time clipped (s) of the saturation stage, or None without one."""
        for stage in self.stages:
            if isinstance(stage, Saturation):
                return stage.saturated_s
        return None
