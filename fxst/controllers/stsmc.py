"""STSMC: conventional (finite-time) super-twisting on a linear sliding surface.

    S = ė + λ e                                                  (linear surface, rad/s)
    u = rnea_nominal(q, v, ẍd − λ ė − k1 sig^(1/2)(S) + w)
    ẇ = −k2 sign(S)

The super-twisting algorithm of Levant (1993, "Sliding order and sliding accuracy in sliding
mode control", Int. J. Control 58(6)), written per joint on the acceleration level. With
``q̈ = a_cmd + η`` (η the lumped uncertainty of (2)) the closed loop is
``Ṡ = −k1 sig^(1/2)(S) + w + η``, ``ẇ = −k2 sign(S)``: ``S`` and ``Ṡ`` reach 0 in finite time
when ``|η̇| ≤ L`` and the gains satisfy a Levant/Moreno condition, e.g. ``k1 = 1.5 √L``,
``k2 = 1.1 L``; then ``e`` decays as ``exp(−λ t)`` on ``S = 0``.

Defaults ``λ = 5`` 1/s (the paper's ``ke1``), ``k1 = 15`` (rad/s²)/(rad/s)^½, ``k2 = 100``
rad/s³: Levant's rule for ``L ≈ 90`` rad/s³, about 7 times the ``max |η̇| ≈ 12`` rad/s³
measured under this law on the paper's scenario after its first second (during the reaching
transient ``η``, which depends on the torque through the perturbed inertia, moves faster).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fxst.blocks.sliding import sig
from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.robots.dynamics import Dynamics

__all__ = ["STSMC", "STSMCParams"]

@dataclass(frozen=True)
class STSMCParams:
    """Gains of STSMC: ``lam`` 1/s, ``k1`` (rad/s²)/(rad/s)^½, ``k2`` rad/s³ (scalar or one
    value per joint). Search ranges (log scale): ``lam`` 0.5–50, ``k1`` 1–300, ``k2`` 1–5000."""

    lam: Gain = tunable(5.0, 0.5, 50.0)
    k1: Gain = tunable(15.0, 1.0, 300.0)
    k2: Gain = tunable(100.0, 1.0, 5000.0)

    def __post_init__(self) -> None:
        check_positive(self, ("lam", "k1", "k2"))


@register
class STSMC(ControllerBase):
    """Conventional super-twisting SMC on S = ė + λe (Levant 1993), nominal model.

    State ``x = w`` (rad/s²), ``(nv, N)``, the super-twisting integral, starting at 0.
    """

    name: ClassVar[str] = "stsmc"
    Params: ClassVar[type] = STSMCParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        self.nominal = nominal
        self.lam, self.k1, self.k2 = (self.gain(n, nominal.nv) for n in ("lam", "k1", "k2"))
        return np.zeros((nominal.nv, q.shape[1]))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        s = de + self.lam * e
        a_cmd = a_ref - self.lam * de - self.k1 * sig(s, 0.5) + x
        return ControlOutput(u=self.nominal.rnea(q, v, a_cmd), s=s, a_cmd=a_cmd)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        assert out.s is not None  # law always returns S
        return -self.k2 * np.sign(out.s)
