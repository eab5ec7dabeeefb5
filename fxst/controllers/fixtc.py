"""FixTC: fixed-time surface (13) + I&I observer (15)–(21) + generalized super-twisting (22)–(25).

    S = ė + ke1 sig^(p1/q1)(e) + ke2 sig^(q2/p2)(e)                                   (13)
    η̂ = z + kII x2,  ż = −kII (aba_nominal(q, v, u) + η̂)                               (15), (21)
    u = rnea_nominal(q, v, ẍd − Ψ ė − ks1 f1(S) + χ − η̂),   χ̇ = −ks2 f2(S)             (22)

Default gains are Table 2 of the paper. The ablations of the reproduction are options of the
same law (not copies): ``observer=false`` (η̂ ≡ 0), ``surface="linear"`` (``S = ė + ke1 e``),
``reaching="super_twisting"`` (``f1 = sig^(1/2)``, ``f2 = ½ sign``, the conventional algorithm)
or ``reaching="sign"`` (``−ks1 sign(S)``, no χ).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from fxst.blocks.observer import IIObserver
from fxst.blocks.sliding import surface_and_psi, surface_exponents
from fxst.blocks.super_twisting import GeneralizedSuperTwisting
from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.errors import ControllerError
from fxst.robots.dynamics import Dynamics

__all__ = ["FixTC", "FixTCParams"]

@dataclass(frozen=True)
class FixTCParams:
    """Gains (Table 2) and options of FixTC. Units: ``kII`` 1/s; ``ks1`` rad/s² per unit f1;
    ``ks2`` rad/s³ per unit f2; ``epsilon`` rad. Search ranges (``fxst tune``, log scale):
    ``kII`` 1–200, ``ke1``/``ke2`` 0.5–50, ``ks1``/``ks2`` 10–5000."""

    kII: Gain = tunable(10.0, 1.0, 200.0)
    ke1: Gain = tunable(5.0, 0.5, 50.0)
    ke2: Gain = tunable(5.0, 0.5, 50.0)
    p1: float = 5.0
    q1: float = 3.0
    p2: float = 5.0
    q2: float = 3.0
    ks1: Gain = tunable(500.0, 10.0, 5000.0)
    ks2: Gain = tunable(500.0, 10.0, 5000.0)
    gamma1: float = 0.5
    gamma2: float = 1.0
    gamma3: float = 1.0
    alpha1: float = 0.7
    alpha2: float = 1.6
    epsilon: float = 1e-3
    psi_switch: str = field(default="per_joint", metadata={"choices": ("per_joint", "all_joints")})
    observer: bool = True
    surface: str = field(default="fixed_time", metadata={"choices": ("fixed_time", "linear")})
    reaching: str = field(default="generalized_super_twisting", metadata={
        "choices": ("generalized_super_twisting", "super_twisting", "sign")})

    def __post_init__(self) -> None:
        check_positive(self, ("kII", "ke1", "ke2", "ks1", "ks2", "epsilon"))
        try:
            surface_exponents(self.p1, self.q1, self.p2, self.q2)
            GeneralizedSuperTwisting(self.gamma1, self.gamma2, self.gamma3, self.alpha1,
                                     self.alpha2)
        except ValueError as exc:
            raise ControllerError(str(exc)) from None


@register
class FixTC(ControllerBase):
    """The paper's fixed-time super-twisting controller with I&I observer (22).

    State ``x = [z; χ]``, ``(2 nv, N)``: observer state z (rad/s²) and super-twisting
    integral χ (rad/s²). ``z(0) = −kII v(0)`` so that ``η̂(0) = 0``; ``χ(0) = 0``.
    """

    name: ClassVar[str] = "fixtc"
    Params: ClassVar[type] = FixTCParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        p = self.params
        nv = nominal.nv
        self.nominal = nominal
        self.nv = nv
        self.r1, self.r2 = surface_exponents(p.p1, p.q1, p.p2, p.q2)
        self.ke1 = self.gain("ke1", nv)
        self.ke2 = self.gain("ke2", nv)
        self.ks1 = self.gain("ks1", nv)
        self.ks2 = self.gain("ks2", nv)
        self.observer = IIObserver(self.gain("kII", nv))
        if p.reaching == "super_twisting":
            # conventional super-twisting: f1 = sig^(1/2)(S), f2 = f1' f1 = ½ sign(S)
            self._f1_f2 = lambda s: (np.sign(s) * np.sqrt(np.abs(s)), 0.5 * np.sign(s))
        elif p.reaching == "sign":
            self._f1_f2 = lambda s: (np.sign(s), np.zeros_like(s))
        else:
            self._f1_f2 = GeneralizedSuperTwisting(p.gamma1, p.gamma2, p.gamma3,
                                                   p.alpha1, p.alpha2).f1_f2
        x = np.zeros((2 * nv, q.shape[1]))
        x[:nv] = self.observer.initial_z(v) if p.observer else 0.0
        return x

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        p, nv = self.params, self.nv
        z, chi = x[:nv], x[nv:]
        if p.surface == "fixed_time":
            s, psi_diag = surface_and_psi(e, de, self.ke1, self.ke2, self.r1, self.r2,
                                          p.epsilon, p.psi_switch)                # (13), Ψ
            psi_de = psi_diag * de
        else:
            s = de + self.ke1 * e
            psi_de = self.ke1 * de
        f1, f2 = self._f1_f2(s)
        eta_hat = self.observer.eta_hat(z, v) if p.observer else np.zeros_like(v)
        a_cmd = a_ref - psi_de - self.ks1 * f1 + chi - eta_hat                  # (22)
        u = self.nominal.rnea(q, v, a_cmd)
        return ControlOutput(u, s, eta_hat, a_cmd, f2)

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        if self.params.observer:
            assert out.a_cmd is not None and out.eta_hat is not None  # law returns both
            if u is out.u:
                a_nom = out.a_cmd
            else:  # per column: one whose torque the actuator left as commanded keeps a_cmd,
                # so that a column does not depend on whether another one was clipped
                kept = (u == out.u).all(axis=0)
                a_nom = self.nominal.aba(q, v, u)
                if kept.any():
                    a_nom = np.where(kept, out.a_cmd, a_nom)
            z_dot = self.observer.z_dot(a_nom, out.eta_hat)                     # (21)
        else:
            z_dot = np.zeros_like(v)
        return np.concatenate((z_dot, -self.ks2 * out.aux))                     # (22): χ̇
