"""The generalized super-twisting functions f1, f2 of Lemma 1 / (22)–(25).

``f1(S) = γ1 sig^(1/2)(S) + γ2 sig^α1(S) + γ3 sig^α2(S)`` and
``f2(S) = f1'(S) f1(S)``, written out term by term in EQUATIONS.md. ``S`` in rad/s, any shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["GeneralizedSuperTwisting"]

# Σ_k a[..., k] b[k] row by row, the same bits whatever the number of rows (``a @ b`` goes
# through BLAS gemv, whose rounding depends on the row count: a batch of runs would then not
# reproduce each run alone). numpy < 2 has no vecdot: einsum's loop is row-wise too.
_vecdot = getattr(np, "vecdot", lambda a, b: np.einsum("...k,k->...", a, b))


@dataclass(frozen=True)
class GeneralizedSuperTwisting:
    """f1 and f2 for given ``γ1, γ2, γ3 > 0`` and ``½ ≤ α1 < 1 < α2``."""

    gamma1: float = 0.5
    gamma2: float = 1.0
    gamma3: float = 1.0
    alpha1: float = 0.7
    alpha2: float = 1.6
    # derived in __post_init__ (exponents and coefficients of the sums below)
    _p1: np.ndarray = field(init=False, repr=False, compare=False)
    _c1: np.ndarray = field(init=False, repr=False, compare=False)
    _p2: np.ndarray = field(init=False, repr=False, compare=False)
    _c2: np.ndarray = field(init=False, repr=False, compare=False)
    _p12: np.ndarray = field(init=False, repr=False, compare=False)
    _c1_9: np.ndarray = field(init=False, repr=False, compare=False)
    _c2_9: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        g1, g2, g3, a1, a2 = self.gamma1, self.gamma2, self.gamma3, self.alpha1, self.alpha2
        if not (g1 > 0 and g2 > 0 and g3 > 0):
            raise ValueError(f"gamma1, gamma2, gamma3 must be > 0; got {g1}, {g2}, {g3}")
        if not (0.5 <= a1 < 1.0 < a2):
            raise ValueError(f"need 1/2 <= alpha1 < 1 < alpha2; got alpha1={a1}, alpha2={a2}")
        # f1 = sign(S) Σ c_k |S|^p_k ; f2 = sign(S) Σ d_k |S|^r_k  (all exponents ≥ 0)
        object.__setattr__(self, "_p1", np.array([0.5, a1, a2]))
        object.__setattr__(self, "_c1", np.array([g1, g2, g3]))
        object.__setattr__(self, "_p2", np.array([0.0, a1 - 0.5, 2 * a1 - 1, a2 - 0.5,
                                                  2 * a2 - 1, a1 + a2 - 1]))
        object.__setattr__(self, "_c2", np.array([0.5 * g1 ** 2, (0.5 + a1) * g1 * g2,
                                                  a1 * g2 ** 2, (0.5 + a2) * g1 * g3,
                                                  a2 * g3 ** 2, (a1 + a2) * g2 * g3]))
        # both at once: one power over the 9 exponents, then two dot products
        object.__setattr__(self, "_p12", np.concatenate([self._p1, self._p2]))
        object.__setattr__(self, "_c1_9", np.concatenate([self._c1, np.zeros(6)]))
        object.__setattr__(self, "_c2_9", np.concatenate([np.zeros(3), self._c2]))

    def f1(self, s: np.ndarray) -> np.ndarray:
        """``f1(S)`` (Lemma 1), same shape as ``s``."""
        return np.sign(s) * _vecdot(np.abs(s)[..., None] ** self._p1, self._c1)

    def f2(self, s: np.ndarray) -> np.ndarray:
        """``f2(S) = f1'(S) f1(S)`` (Lemma 1), same shape as ``s``; ``f2(0) = 0``."""
        return np.sign(s) * _vecdot(np.abs(s)[..., None] ** self._p2, self._c2)

    def f1_f2(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both functions, sharing ``|S|`` and ``sign(S)``."""
        powers = np.abs(s)[..., None] ** self._p12
        sg = np.sign(s)
        return sg * _vecdot(powers, self._c1_9), sg * _vecdot(powers, self._c2_9)
