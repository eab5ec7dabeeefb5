"""A model's configuration space over a batch of columns: ``q ⊕ dv`` (``pin.integrate``) and
``q1 ⊖ q0`` (``pin.difference``) of every column in a few numpy operations instead of one
Pinocchio call per column.

Covered joints (Pinocchio's Lie groups, written as Pinocchio computes them, operation for
operation, in ``special-orthogonal.hxx`` and ``vector-space.hxx``):

- **vector spaces** (revolute and prismatic joints with limits, ``JointModelR*``,
  ``JointModelP*``, their unaligned forms, ``JointModelTranslation``): ``q + dv`` and
  ``q1 − q0``;
- **SO(2)** (continuous joints, ``JointModelRUB*`` and ``JointModelRevoluteUnboundedUnaligned``;
  ``q = (cos θ, sin θ)``): ``integrate`` rotates ``(c, s)`` by ``ω = dv`` then applies the
  first-order renormalisation ``(3 − |·|²)/2``; ``difference`` is the angle of
  ``R0ᵀ R1`` by Pinocchio's ``SO2::log`` (0 above trace 2, ±π below −2, ``asin`` within
  1e-2 of 2, else ``±acos``).

A model with any other joint (spherical, free-flyer, planar, …) has no
:class:`ConfigurationSpace` (:meth:`ConfigurationSpace.of` gives None): its callers keep
Pinocchio's per-column calls.

The operations are numpy's elementwise ones in Pinocchio's order; the elementary functions
(``sin``, ``cos``, ``asin``, ``acos``) numpy's. Each column is then Pinocchio's own result
within a few ulp on every machine (``tests/test_configuration.py``), and bit for bit where
numpy's functions are the C library's and Pinocchio's build rounds each operation as written
(no fused multiply-add): this project's machine. :func:`space_like_pinocchio` gives a model's
space only where it checks the latter on a probe set, so that the loop's numbers do not depend
on whether a column is computed alone (Pinocchio's call) or among others (here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["ConfigurationSpace", "space_like_pinocchio", "VECTOR_JOINTS", "SO2_JOINTS"]

#: Pinocchio joints whose configuration space is a vector space (``q ⊕ dv = q + dv``).
VECTOR_JOINTS = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ",
                           "JointModelRevoluteUnaligned", "JointModelPX", "JointModelPY",
                           "JointModelPZ", "JointModelPrismaticUnaligned",
                           "JointModelTranslation"})
#: Pinocchio joints whose configuration space is SO(2), ``q = (cos θ, sin θ)``.
SO2_JOINTS = frozenset({"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                        "JointModelRevoluteUnboundedUnaligned"})


Rows = slice | np.ndarray


@dataclass(frozen=True, eq=False)
class ConfigurationSpace:
    """The configuration space of a model whose joints are all in :data:`VECTOR_JOINTS` or
    :data:`SO2_JOINTS`, as rows (a slice where they are evenly spaced, else an index array).

    Attributes:
        nq, nv: the model's configuration and tangent sizes.
        vec_q, vec_v: the rows of the vector-space joints in ``q`` and in ``v`` (as many).
        cos_q, sin_q, so2_v: the SO(2) joints' ``cos`` and ``sin`` rows in ``q`` and their rows
            in ``v``.
        layout: per joint, its Pinocchio name and first rows in ``q`` and ``v`` (what the
            operations depend on).
    """

    nq: int
    nv: int
    vec_q: Rows
    vec_v: Rows
    cos_q: Rows
    sin_q: Rows
    so2_v: Rows
    layout: tuple[tuple[str, int, int], ...]

    @classmethod
    def of(cls, model: pin.Model) -> ConfigurationSpace | None:
        """The model's configuration space, or None when a joint is neither a vector space nor
        SO(2) (its callers then call Pinocchio per column)."""
        vec: list[tuple[int, int]] = []
        so2: list[tuple[int, int]] = []
        for joint in model.joints[1:]:
            kind = joint.shortname()
            if kind in VECTOR_JOINTS:
                vec += zip(range(joint.idx_q, joint.idx_q + joint.nq),
                           range(joint.idx_v, joint.idx_v + joint.nv), strict=True)
            elif kind in SO2_JOINTS:
                so2.append((joint.idx_q, joint.idx_v))
            else:
                return None
        layout = tuple((j.shortname(), int(j.idx_q), int(j.idx_v)) for j in model.joints[1:])
        return cls(int(model.nq), int(model.nv), _rows([a for a, _ in vec]),
                   _rows([b for _, b in vec]), _rows([a for a, _ in so2]),
                   _rows([a + 1 for a, _ in so2]), _rows([b for _, b in so2]), layout)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` of every column: ``q`` ``(nq, N)`` (or ``(nq, 1)``), ``dv`` ``(nv, N)``
        → ``(nq, N)``."""
        n = max(q.shape[1], dv.shape[1])
        out = np.empty((self.nq, n))
        out[self.vec_q] = q[self.vec_q] + dv[self.vec_v]
        ca, sa, omega = q[self.cos_q], q[self.sin_q], dv[self.so2_v]
        cos, sin = np.cos(omega), np.sin(omega)
        c = cos * ca - sin * sa
        s = sin * ca + cos * sa
        renorm = (3.0 - (c * c + s * s)) / 2.0  # first-order renormalisation
        out[self.cos_q] = c * renorm
        out[self.sin_q] = s * renorm
        return out

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 ⊖ q0`` of every column: ``(nq, N)`` each (either may be ``(nq, 1)``) →
        ``(nv, N)``."""
        n = max(q0.shape[1], q1.shape[1])
        out = np.empty((self.nv, n))
        out[self.vec_v] = q1[self.vec_q] - q0[self.vec_q]
        c0, s0, c1, s1 = q0[self.cos_q], q0[self.sin_q], q1[self.cos_q], q1[self.sin_q]
        cos = c0 * c1 + s0 * s1  # R(0, 0) = R(1, 1) of R0ᵀ R1
        sin = c0 * s1 - s0 * c1  # R(1, 0) = −R(0, 1)
        trace = cos + cos
        # SO2::log: acos off the ends (an argument outside [−1, 1] is in a branch not taken)
        acos = np.arccos(np.minimum(np.maximum(trace / 2.0, -1.0), 1.0))
        theta = np.where(sin >= 0.0, acos, -acos)
        band = trace > 2.0 - 1e-2
        if band.any():  # asin((R10 − R01) / 2), and (sin − (−sin)) / 2 is sin exactly
            asin = np.arcsin(np.minimum(np.maximum(sin, -1.0), 1.0))
            theta = np.where(band, asin, theta)
        theta = np.where(trace < -2.0, np.where(sin >= 0.0, math.pi, -math.pi), theta)
        out[self.so2_v] = np.where(trace > 2.0, 0.0, theta)
        return out


def _rows(rows: list[int]) -> Rows:
    """``rows`` as a slice when evenly spaced and increasing (a view, no copy), else as an
    index array."""
    steps = {b - a for a, b in zip(rows, rows[1:], strict=False)}
    if len(rows) == 1 or (len(steps) == 1 and min(steps) > 0):
        step = rows[1] - rows[0] if len(rows) > 1 else 1
        return slice(rows[0], rows[-1] + 1, step)
    return np.array(rows, dtype=int)


#: the verdict of :func:`space_like_pinocchio` per joint layout, in this process
_CHECKED: dict[tuple[tuple[str, int, int], ...], bool] = {}
#: the probe's columns
_PROBE_COLUMNS = 64


def space_like_pinocchio(model: pin.Model) -> ConfigurationSpace | None:
    """The model's :class:`ConfigurationSpace` where, on a probe set, it gives every column
    exactly what ``pin.integrate`` / ``pin.difference`` give it (every branch of SO(2)'s log,
    steps from 1e-7 to 3 rad), else None: then a column computed alone (Pinocchio) and among
    others (the space) get the same bits. Checked once per joint layout in a process."""
    space = ConfigurationSpace.of(model)
    if space is None or space.nq == space.nv:
        return space
    if space.layout not in _CHECKED:
        _CHECKED[space.layout] = _agrees(space, model)
    return space if _CHECKED[space.layout] else None


def _agrees(space: ConfigurationSpace, model: pin.Model) -> bool:
    """True when ``space`` gives Pinocchio's bits on the probe set (seeded: the same probe
    everywhere)."""
    rng = np.random.default_rng(20261224)
    n = _PROBE_COLUMNS
    neutral = pin.neutral(model)
    q0 = np.stack([pin.integrate(model, neutral, rng.uniform(-4.0, 4.0, space.nv))
                   for _ in range(n)], axis=1)
    dv = rng.normal(size=(space.nv, n)) * 10.0 ** rng.integers(-7, 1, size=(1, n))
    q1 = np.stack([pin.integrate(model, q0[:, j], dv[:, j]) for j in range(n)], axis=1)
    if not np.array_equal(space.integrate(q0, dv), q1):
        return False
    far = np.roll(q0, 1, axis=1)
    flipped = q0.copy()
    flipped[space.cos_q], flipped[space.sin_q] = -q0[space.cos_q], -q0[space.sin_q]
    for q in (q1, far, flipped, q0):
        want = np.stack([pin.difference(model, q0[:, j], q[:, j]) for j in range(n)], axis=1)
        if not np.array_equal(space.difference(q0, q), want):
            return False
    return True
