"""NTSMC: nonsingular terminal sliding-mode control (Feng, Yu, Man 2002), nominal model.

    S = e + β sig^(p/q)(ė),      1 < p/q < 2                       (rad)
    u = rnea_nominal(q, v, ẍd − (q / (p β)) sig^(2 − p/q)(ė) − k φ(S))
    φ(S) = sign(S)              (boundary_layer = 0, the reference's law)
    φ(S) = sat(S / Φ)           (boundary_layer = Φ > 0 rad: Slotine's boundary layer)

Y. Feng, X. Yu, Z. Man, "Non-singular terminal sliding mode control of rigid manipulators",
Automatica 38(12), 2002. The paper writes ``s = e + (1/β') ė^(p/q)`` with odd integers
``p > q``; here ``β = 1/β'`` and ``sig`` replaces the odd-integer powers (same values). The
exponent ``2 − p/q`` lies in ``(0, 1)``, so no term is singular at ``e = 0`` or ``ė = 0`` —
the point of the design. With ``q̈ = a_cmd + η``:
``Ṡ = −β (p/q) |ė|^(p/q − 1) (k φ(S) − η)``, so ``k > |η|`` (rad/s²) makes ``S`` reach 0 in
finite time (``ė = 0`` off ``S = 0`` is not an attractor); on ``S = 0``,
``ė = −sig^(q/p)(e/β)`` brings ``e`` to 0 in finite time
``β^(q/p) |e(0)|^(1 − q/p) / (1 − q/p)``. With a boundary layer, ``S`` stays in ``|S| ≤ Φ``
instead (the error in a band of the order of ``Φ``) and the torque does not chatter.

Defaults ``β = 0.1``, ``p = 5``, ``q = 3`` (``p/q = 5/3``, the paper's ``p1/q1``), ``k = 30``
rad/s² (about 10 times the ``max |η| ≈ 3`` rad/s² measured under this law on the paper's
scenario and on ur5), ``boundary_layer = 0`` (the reference's ``sign``). ``β = 0.1`` reaches
``e = 0`` 0.74 s after the surface from ``|e| = 1.5`` rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fxst.blocks.sliding import sig
from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.errors import ControllerError
from fxst.robots.dynamics import Dynamics

__all__ = ["NTSMC", "NTSMCParams"]

@dataclass(frozen=True)
class NTSMCParams:
    """Gains and options of NTSMC: ``beta`` (rad^(1 − p/q) s^(p/q)), ``p``, ``q`` (``1 < p/q <
    2``), ``k`` rad/s² (scalar or one per joint), ``boundary_layer`` Φ rad (0: ``sign``).
    Search ranges (log scale): ``beta`` 0.01–1, ``k`` 1–300."""

    beta: Gain = tunable(0.1, 0.01, 1.0)
    p: float = 5.0
    q: float = 3.0
    k: Gain = tunable(30.0, 1.0, 300.0)
    boundary_layer: float = 0.0

    def __post_init__(self) -> None:
        check_positive(self, ("beta", "k"))
        if not (self.p > 0 and self.q > 0 and 1.0 < self.p / self.q < 2.0):
            raise ControllerError(f"NTSMC needs p, q > 0 with 1 < p/q < 2; got p={self.p}, "
                             f"q={self.q}")
        if not self.boundary_layer >= 0:
            raise ControllerError(f"boundary_layer={self.boundary_layer!r} must be >= 0 rad "
                             "(0 for sign(S))")


@register
class NTSMC(ControllerBase):
    """Nonsingular terminal SMC, S = e + β sig^(p/q)(ė) (Feng, Yu, Man 2002); no state
    (``x`` is ``(0, N)``)."""

    name: ClassVar[str] = "ntsmc"
    Params: ClassVar[type] = NTSMCParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        p = self.params
        self.nominal = nominal
        self.r = p.p / p.q
        self.beta = self.gain("beta", nominal.nv)
        self.k = self.gain("k", nominal.nv)
        return np.zeros((0, q.shape[1]))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        r, phi = self.r, self.params.boundary_layer
        s = e + self.beta * sig(de, r)
        reach = np.sign(s) if phi == 0 else np.clip(s / phi, -1.0, 1.0)
        a_cmd = a_ref - sig(de, 2.0 - r) / (r * self.beta) - self.k * reach
        return ControlOutput(u=self.nominal.rnea(q, v, a_cmd), s=s, a_cmd=a_cmd)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        return x
