"""Pinocchio's rigid-body algorithms over a batch of states.

Every array here is *column-batched*: a configuration is ``(nq, N)``, a velocity,
acceleration or torque ``(nv, N)``; ``N = 1`` is a single run. Units are SI
(rad, rad/s, rad/s², N·m; m and N for prismatic joints).

In the paper's notation (EQUATIONS.md, (1)–(2)):
``M0 a + N0 v + G0 = rnea(q, v, a)`` and ``M0⁻¹ (u − N0 v − G0) = aba(q, v, u)``.

Two backends with the same interface: :class:`Dynamics` calls ``pin.rnea`` / ``pin.aba`` column
by column (the single-run path), :class:`PoolDynamics` evaluates all ``N`` columns in one call to
``pin.rneaInParallel`` / ``pin.abaInParallel`` over a ``pin.ModelPool`` (OpenMP threads, one
model copy per thread). ABA is always run in Pinocchio's ``WORLD`` convention, the one
``abaInParallel`` uses internally, so that both backends compute each column bit for bit alike
(``pin.aba`` defaults to ``LOCAL``, which agrees only to rounding, ~1e-15 relative per call).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fxst.robots.configuration import ConfigurationSpace, space_like_pinocchio
from fxst.threads import available_cores

__all__ = ["Dynamics", "PoolDynamics", "default_threads", "ABA_CONVENTION",
           "SPACE_MIN_COLUMNS_INTEGRATE", "SPACE_MIN_COLUMNS_DIFFERENCE"]

#: The ABA convention of every forward-dynamics call (that of ``pin.abaInParallel``).
ABA_CONVENTION = pin.Convention.WORLD
#: The fewest columns ``integrate`` / ``difference`` take to the configuration space (fewer:
#: Pinocchio's call per column, cheaper there; the same bits either way where it is used:
#: ``benchmarks/bench_configuration.py``).
SPACE_MIN_COLUMNS_INTEGRATE = 16
SPACE_MIN_COLUMNS_DIFFERENCE = 24


def default_threads() -> int:
    """OpenMP threads of a :class:`PoolDynamics` built without a count: the cores this process
    may run on (:func:`fxst.threads.available_cores`)."""
    return available_cores()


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
        #: many columns at once (at least :data:`SPACE_MIN_COLUMNS_INTEGRATE` /
        #: :data:`SPACE_MIN_COLUMNS_DIFFERENCE`; fewer: Pinocchio's call per column) where that
        #: gives Pinocchio's bits, else None
        #: (:func:`fxst.robots.configuration.space_like_pinocchio`)
        self.space: ConfigurationSpace | None = space_like_pinocchio(model)

    # -- Lie-group operations --------------------------------------------------------------
    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` (``pin.integrate``), shapes ``(nq, N)``, ``(nv, N)`` → ``(nq, N)``."""
        if self.euclidean:
            return q + dv
        if self.space is not None and q.shape[1] >= SPACE_MIN_COLUMNS_INTEGRATE:
            return self.space.integrate(q, dv)
        out = np.empty_like(q)
        for j in range(q.shape[1]):
            out[:, j] = pin.integrate(self.model, q[:, j], dv[:, j])
        return out

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 ⊖ q0`` (``pin.difference``): velocity taking q0 to q1 in unit time, ``(nv, N)``."""
        if self.euclidean:
            return q1 - q0
        n0, n1 = q0.shape[1], q1.shape[1]  # one column broadcasts against N (the reference)
        if self.space is not None and max(n0, n1) >= SPACE_MIN_COLUMNS_DIFFERENCE:
            return self.space.difference(q0, q1)
        out = np.empty((self.nv, max(n0, n1)))
        for j in range(out.shape[1]):
            out[:, j] = pin.difference(self.model, q0[:, j if n0 > 1 else 0],
                                       q1[:, j if n1 > 1 else 0])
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
        """Forward dynamics ``M⁻¹ (tau − N v − G)`` in rad/s², ``(nv, N)`` (WORLD convention)."""
        m, d, w = self.model, self.data, ABA_CONVENTION
        if q.shape[1] == 1:
            return pin.aba(m, d, q, v, tau, w)[:, None]
        out = np.empty_like(tau)
        for j in range(q.shape[1]):
            out[:, j] = pin.aba(m, d, q[:, j], v[:, j], tau[:, j], w)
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


class PoolDynamics(Dynamics):
    """The dynamics of one model over ``N`` columns at once, through Pinocchio's OpenMP batch
    calls on a ``pin.ModelPool`` (one model and data per thread).

    ``rnea`` and ``aba`` are ``pin.rneaInParallel`` and ``pin.abaInParallel`` (same shapes and
    units as :class:`Dynamics`; each column gets exactly what ``pin.rnea`` / ``pin.aba`` in the
    ``WORLD`` convention give it). The pool holds *copies* of ``model``: to change inertials
    (a perturbed plant), edit ``model`` and call :meth:`sync_inertias`.

    Args:
        model: the Pinocchio model; the pool copies it once per thread.
        threads: OpenMP threads per call (default :func:`default_threads`). Threads spin-wait
            between calls: on a machine whose cores are busy with other work, 1 is faster.
    """

    def __init__(self, model: pin.Model, threads: int | None = None) -> None:
        super().__init__(model)
        self.threads = default_threads() if threads is None else int(threads)
        if self.threads < 1:
            raise ValueError(f"threads={threads!r} must be an integer >= 1")
        self.pool = pin.ModelPool(model, self.threads)
        self._pool_models = [self.pool.getModel(i) for i in range(self.threads)]

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics of every column in N·m, ``(nv, N)``."""
        return pin.rneaInParallel(self.threads, self.pool, q, v, a).reshape(a.shape)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics of every column in rad/s², ``(nv, N)`` (``WORLD`` convention)."""
        return pin.abaInParallel(self.threads, self.pool, q, v, tau).reshape(tau.shape)

    def sync_inertias(self, joint_ids: tuple[int, ...] | list[int]) -> None:
        """Copy ``model.inertias[j]`` for each joint id ``j`` into every model of the pool
        (a few µs: much cheaper than rebuilding the pool)."""
        src = self.model.inertias
        for pm in self._pool_models:
            dst = pm.inertias
            for j in joint_ids:
                dst[j] = src[j]
