"""PD_GRAVITY: PD with gravity compensation, the bench's 0-point reference controller.

    u = G0(q) − D (Kp e + Kd ė),   D = diag M0(q(0))

the classic regulator (Takegaki & Arimoto 1981; Siciliano et al. 2009, section 8.5.1) applied to
tracking without feed-forward: nothing in it follows ``ẍ_d`` or cancels ``N0 q̇``, so it lags a
moving reference. ``D`` (kg·m², the diagonal of the nominal mass matrix at each run's initial
configuration, fixed for the run) makes the same ``Kp`` 1/s², ``Kd`` 1/s fit any arm; each
column uses its own ``D``, so a run's numbers do not depend on its batch.
Defaults ``Kp = 25`` 1/s², ``Kd = 10`` 1/s (critically damped at 5 rad/s, half ``ctc``'s
10 rad/s): the untuned regulator of the textbooks, clearly apart from the 100-point reference
``ctc`` even on short runs, where the initial transient dominates the cost (with ``ctc``'s
gains both would decay from ``e(0)`` alike, and tie). Search ranges (``fxst tune``, the tuned
track; log scale): ``kp`` 1–10⁴ 1/s², ``kd`` 1–200 1/s (``ctc``'s).

Registered as ``pd_gravity``; the bench's suites name it by the spec :data:`SPEC`
(``fxst.bench.pd_gravity:PDGravity``, a re-export of this module), which stored rows carry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fxst.controllers.base import ControllerBase, ControlOutput, register
from fxst.controllers.params import Gain, check_positive, tunable
from fxst.robots.dynamics import Dynamics

__all__ = ["PDGravity", "PDGravityParams", "SPEC"]

#: how a scenario names this controller (importable in every worker process)
SPEC = "fxst.bench.pd_gravity:PDGravity"


@dataclass(frozen=True)
class PDGravityParams:
    """Gains: ``kp`` 1/s², ``kd`` 1/s (scalar or one per joint), scaled by ``diag M0(q0)``.
    Search ranges (log scale): ``kp`` 1–10⁴, ``kd`` 1–200."""

    kp: Gain = tunable(25.0, 1.0, 1e4)
    kd: Gain = tunable(10.0, 1.0, 200.0)

    def __post_init__(self) -> None:
        check_positive(self, ("kp", "kd"))


@register
class PDGravity(ControllerBase):
    """PD + gravity compensation on the nominal model (no state: ``x`` is ``(0, N)``)."""

    name: ClassVar[str] = "pd_gravity"
    Params: ClassVar[type] = PDGravityParams
    column_gains: ClassVar[bool] = True  # every gain read through gain()
    nominal: Dynamics

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray:
        self.nominal = nominal
        nv, n = e.shape
        zeros = np.zeros((nv, n))
        g0 = nominal.rnea(q, zeros, zeros)
        diag = np.empty((nv, n))
        for i in range(nv):  # M e_i = rnea(q, 0, e_i) − G, column by column
            a = zeros.copy()
            a[i] = 1.0
            diag[i] = (nominal.rnea(q, zeros, a) - g0)[i]
        self.scale = diag  # kg·m² (or kg), (nv, N)
        self.kp, self.kd = self.gain("kp", nv), self.gain("kd", nv)
        return np.zeros((0, n))

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput:
        zeros = np.zeros_like(v)
        g = self.nominal.rnea(q, zeros, zeros)
        return ControlOutput(u=g - self.scale * (self.kp * e + self.kd * de))

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray:
        return x
