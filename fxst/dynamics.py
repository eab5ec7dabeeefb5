"""Pinocchio's rigid-body algorithms over a batch of states.

Every array here is *column-batched*: a configuration is ``(nq, N)``, a velocity,
acceleration or torque ``(nv, N)``; ``N = 1`` is a single run. Units are SI
(rad, rad/s, rad/s², N·m; m and N for prismatic joints).

In the paper's notation (EQUATIONS.md, (1)–(2)):
``M0 a + N0 v + G0 = rnea(q, v, a)`` and ``M0⁻¹ (u − N0 v − G0) = aba(q, v, u)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["Dynamics"]


class Dynamics:
    """The dynamics of one Pinocchio model, evaluated column by column.

    Args:
        model: the Pinocchio model (not copied: a perturbed plant edits its own copy).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        self.nq = model.nq
        self.nv = model.nv
        #: True when the configuration space is a vector space (``q ⊕ δ = q + δ``).
        self.euclidean = model.nq == model.nv

    # -- Lie-group operations --------------------------------------------------------------
    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` (``pin.integrate``), shapes ``(nq, N)``, ``(nv, N)`` → ``(nq, N)``."""
        if self.euclidean:
            return q + dv
        out = np.empty_like(q)
        for j in range(q.shape[1]):
            out[:, j] = pin.integrate(self.model, q[:, j], dv[:, j])
        return out

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 ⊖ q0`` (``pin.difference``): velocity taking q0 to q1 in unit time, ``(nv, N)``."""
        if self.euclidean:
            return q1 - q0
        out = np.empty((self.nv, q0.shape[1]))
        for j in range(q0.shape[1]):
            out[:, j] = pin.difference(self.model, q0[:, j], q1[:, j])
        return out

    # -- inverse and forward dynamics --------------------------------------------------------
    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics ``M(q) a + N(q, v) v + G(q)`` in N·m, ``(nv, N)``."""
        m, d = self.model, self.data
        if q.shape[1] == 1:
            return pin.rnea(m, d, q, v, a)[:, None]
        out = np.empty_like(a)
        for j in range(q.shape[1]):
            out[:, j] = pin.rnea(m, d, q[:, j], v[:, j], a[:, j])
        return out

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics ``M⁻¹ (tau − N v − G)`` in rad/s², ``(nv, N)``."""
        m, d = self.model, self.data
        if q.shape[1] == 1:
            return pin.aba(m, d, q, v, tau)[:, None]
        out = np.empty_like(tau)
        for j in range(q.shape[1]):
            out[:, j] = pin.aba(m, d, q[:, j], v[:, j], tau[:, j])
        return out

    # -- the terms of (1), one state at a time ----------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` from ``pin.crba``, symmetrised, ``(nv, nv)`` for one ``(nq,)`` configuration."""
        upper = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``N(q, v)`` from ``pin.computeCoriolisMatrix``, ``(nv, nv)``; ``N v`` in N·m."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, dtype=float),
                                         np.asarray(v, dtype=float)).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)`` from ``pin.computeGeneralizedGravity`` in N·m, ``(nv,)``."""
        return pin.computeGeneralizedGravity(self.model, self.data,
                                             np.asarray(q, dtype=float)).copy()
