"""PID of the paper's section 5.3, with the error taken so that it stabilises.

    e_pid = xd − x,   u = kp e_pid + kd ė_pid + ki ∫ e_pid dτ

Defaults ``kp = 5000`` N·m/rad, ``kd = 500`` N·m·s/rad, ``ki = 10`` N·m/(rad·s). No model is
used (gravity is not compensated), which is why its accuracy is far from the sliding-mode laws.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_nonnegative, tunable
from fxst.robots.dynamics import Dynamics

__all__ = ["PID", "PIDParams"]

@dataclass(frozen=True)
class PIDParams:
    """PID gains of section 5.3 (per joint: scalar or one value per joint): ``kp`` N·m/rad,
    ``kd`` N·m·s/rad, ``ki`` N·m/(rad·s). Search ranges (log scale): ``kp`` 10–10⁵, ``kd``
    1–5000, ``ki`` 0.1–10⁴."""

    kp: Gain = tunable(5000.0, 10.0, 1e5)
    kd: Gain = tunable(500.0, 1.0, 5000.0)
    ki: Gain = tunable(10.0, 0.1, 1e4)

    def __post_init__(self) -> None:
        check_nonnegative(self, ("kp", "kd", "ki"))


@register
class PID(ControllerBase):
    """Joint-space PID; state ``x = ∫ e_pid dt`` (rad·s), ``(nv, N)``, starting at 0."""

    name: ClassVar[str] = "pid"
    Params: ClassVar[type] = PIDParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        self.nominal = nominal
        self.kp, self.kd, self.ki = (self.gain(n, nominal.nv) for n in ("kp", "kd", "ki"))
        return np.zeros((nominal.nv, q.shape[1]))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        # e_pid = −e, ė_pid = −ė
        return ControlOutput(u=-(self.kp * e + self.kd * de) + self.ki * x)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        return -e
