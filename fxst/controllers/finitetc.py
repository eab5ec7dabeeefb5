"""FiniteTC: the adaptive terminal sliding-mode baseline of section 5.3 (nominal model).

    S = ė + ke2 sig^a(e),   a = q2/p2
    u = N0 x2 + G0 − M0 (η̂ − ẍd + ke2 a |e|^(a−1) ė + ks1 sign(S))
      = rnea_nominal(q, v, ẍd − ke2 a |e|^(a−1) ė − ks1 sign(S) − η̂)
    η̂̇ = Q⁻¹ S

Defaults ``ke2 = 5, p2 = 5, q2 = 3, ks1 = 300, Q = 11``. [choice] ``reaching="sign"``
(default: the paper blames this law's chattering on its sign function) or ``"linear"``
(``ks1 S``, as the extracted text shows). ``|e|^(a−1)`` is singular at 0: ``|e|`` is clipped from
below at ``e_floor`` (rad, default 1e-6) in that factor only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from fxst.blocks.sliding import sig
from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.errors import ControllerError
from fxst.robots.dynamics import Dynamics

__all__ = ["FiniteTC", "FiniteTCParams"]

@dataclass(frozen=True)
class FiniteTCParams:
    """FiniteTC gains of section 5.3 and its options. Search ranges (log scale): ``ke2``
    0.5–50, ``ks1`` 10–3000, ``Q`` 0.1–1000."""

    ke2: Gain = tunable(5.0, 0.5, 50.0)
    p2: float = 5.0
    q2: float = 3.0
    ks1: Gain = tunable(300.0, 10.0, 3000.0)
    Q: Gain = tunable(11.0, 0.1, 1000.0)
    e_floor: float = 1e-6
    reaching: str = field(default="sign", metadata={"choices": ("sign", "linear")})

    def __post_init__(self) -> None:
        check_positive(self, ("ke2", "ks1", "Q", "e_floor"))
        if not self.p2 > self.q2 > 0:
            raise ControllerError(f"need p2 > q2 > 0; got p2={self.p2}, q2={self.q2}")


@register
class FiniteTC(ControllerBase):
    """Adaptive terminal SMC; state ``x = η̂`` (rad/s²), ``(nv, N)``, starting at 0."""

    name: ClassVar[str] = "finitetc"
    Params: ClassVar[type] = FiniteTCParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        self.nominal = nominal
        nv = nominal.nv
        self.a = self.params.q2 / self.params.p2
        self.ke2 = self.gain("ke2", nv)
        self.ks1 = self.gain("ks1", nv)
        self.q_inv = 1.0 / self.gain("Q", nv)
        return np.zeros((nv, q.shape[1]))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        p, a = self.params, self.a
        s = de + self.ke2 * sig(e, a)
        reach = np.sign(s) if p.reaching == "sign" else s
        factor = self.ke2 * a * np.maximum(np.abs(e), p.e_floor) ** (a - 1.0)
        a_cmd = a_ref - factor * de - self.ks1 * reach - x
        return ControlOutput(u=self.nominal.rnea(q, v, a_cmd), s=s, eta_hat=x, a_cmd=a_cmd)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        assert out.s is not None  # law always returns S
        return self.q_inv * out.s
