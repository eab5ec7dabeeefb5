"""CTC: computed-torque (inverse-dynamics) PD control on the nominal model.

    u = rnea_nominal(q, v, ẍd − Kd ė − Kp e) = M0 (ẍd − Kd ė − Kp e) + N0 q̇ + G0

The textbook baseline (Siciliano, Sciavicco, Villani, Oriolo, *Robotics: Modelling, Planning and
Control*, 2009, section 8.5.2; Spong, Hutchinson, Vidyasagar, *Robot Modeling and Control*,
chapter 8). On the exact model the error obeys ``ë + Kd ė + Kp e = 0`` (exponential
convergence); with the lumped uncertainty ``η`` of (2) it obeys ``ë + Kd ė + Kp e = η``, so
the error settles in a band of about ``|η| / Kp`` rad instead of reaching zero — nothing in the
law rejects ``η``.

Defaults ``Kp = 100`` 1/s², ``Kd = 20`` 1/s: natural frequency 10 rad/s, critically damped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.robots.dynamics import Dynamics

__all__ = ["CTC", "CTCParams"]

@dataclass(frozen=True)
class CTCParams:
    """Gains of CTC: ``kp`` 1/s² (rad/s² per rad), ``kd`` 1/s (scalar or one per joint).
    Search ranges (log scale): ``kp`` 1–10⁴, ``kd`` 1–200."""

    kp: Gain = tunable(100.0, 1.0, 1e4)
    kd: Gain = tunable(20.0, 1.0, 200.0)

    def __post_init__(self) -> None:
        check_positive(self, ("kp", "kd"))


@register
class CTC(ControllerBase):
    """Computed-torque PD on the nominal model (no state: ``x`` is ``(0, N)``)."""

    name: ClassVar[str] = "ctc"
    Params: ClassVar[type] = CTCParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        self.nominal = nominal
        self.kp, self.kd = self.gain("kp", nominal.nv), self.gain("kd", nominal.nv)
        return np.zeros((0, q.shape[1]))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        a_cmd = a_ref - self.kd * de - self.kp * e
        return ControlOutput(u=self.nominal.rnea(q, v, a_cmd), a_cmd=a_cmd)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        return x
