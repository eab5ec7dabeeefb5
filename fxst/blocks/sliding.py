"""The fixed-time sliding surface (13), its derivative factor Ψ, and the Lemma 3 bound.

Notation (EQUATIONS.md): ``sig^a(x) = |x|^a · sign(x)`` element-wise, ``sig^0(x) = sign(x)``.
Errors ``e`` are in rad (``(nv, N)`` arrays or anything that broadcasts); ``S`` is in rad/s.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["sig", "surface_and_psi", "sliding_surface", "psi", "surface_rhs", "simulate_surface",
           "lemma3_bound", "surface_exponents"]


def sig(x: np.ndarray, a: float | np.ndarray) -> np.ndarray:
    """``sig^a(x) = |x|^a sign(x)``; ``sig^0(x) = sign(x)`` (and 0 at x = 0)."""
    return np.sign(x) * np.abs(x) ** a


def surface_and_psi(e: np.ndarray, de: np.ndarray, ke1: float | np.ndarray,
                    ke2: float | np.ndarray, r1: float, r2: float, epsilon: float,
                    switch: str = "per_joint") -> tuple[np.ndarray, np.ndarray]:
    """The surface (13) and the diagonal of Ψ of (22), sharing the powers of ``|e|``.

    ``S = ė + ke1 sig^(p1/q1)(e) + ke2 sig^(q2/p2)(e)`` (rad/s), written with
    ``sig^r(e) = e |e|^(r−1)``, and ``Ψ`` with
    ``d/dt [ke1 sig^r1(e) + ke2 sig^r2(e)] = Ψ ė``:
    ``Ψ_i = ke1 r1 |e_i|^(r1−1) + ke2 r2 |e_i|^(r2−1)`` while the error is at least
    ``epsilon`` (rad); below it the singular second term (``r2 − 1 < 0``) is dropped.

    Args:
        e, de: tracking error (rad) and its rate (rad/s), same shape (``(nv, N)``).
        ke1, ke2: surface gains, scalars or broadcastable per joint (``(nv, 1)``).
        r1: ``p1/q1 > 1``; r2: ``q2/p2 < 1``.
        epsilon: the Ψ switch (rad).
        switch: ``"per_joint"`` (default [choice]: each joint compares its own ``|e_i|``) or
            ``"all_joints"`` (the paper's ``min_i |e_i| ≥ ε``: one switch per column).
    Returns:
        ``(S, Ψ)``, both shaped like ``e`` (rad/s and 1/s).
    """
    a = np.abs(e)
    w1 = a ** (r1 - 1.0)
    w2 = np.maximum(a, _TINY) ** (r2 - 1.0)  # finite at e = 0, where e · w2 = 0
    s = de + e * (ke1 * w1 + ke2 * w2)
    if switch == "per_joint":
        on = a >= epsilon
    elif switch == "all_joints":
        on = a.min(axis=0, keepdims=True) >= epsilon
    else:
        raise ValueError(f"psi switch {switch!r} is not one of 'per_joint', 'all_joints'")
    return s, r1 * ke1 * w1 + (r2 * ke2) * (w2 * on)


_TINY = 1e-300


def sliding_surface(e: np.ndarray, de: np.ndarray, ke1: float | np.ndarray,
                    ke2: float | np.ndarray, r1: float, r2: float) -> np.ndarray:
    """Equation (13), ``S`` alone (rad/s); see :func:`surface_and_psi`."""
    return surface_and_psi(e, de, ke1, ke2, r1, r2, np.inf)[0]


def psi(e: np.ndarray, ke1: float | np.ndarray, ke2: float | np.ndarray, r1: float, r2: float,
        epsilon: float, switch: str = "per_joint") -> np.ndarray:
    """The diagonal of Ψ of (22) alone (1/s); see :func:`surface_and_psi`."""
    return surface_and_psi(e, np.zeros_like(e), ke1, ke2, r1, r2, epsilon, switch)[1]


def surface_rhs(e: np.ndarray, ke1: float, ke2: float, r1: float, r2: float) -> np.ndarray:
    """Dynamics on ``S = 0`` (Figure 2): ``ė = −ke1 sig^(r1)(e) − ke2 sig^(r2)(e)``, rad/s."""
    a = np.abs(e)
    return -np.sign(e) * (ke1 * a ** r1 + ke2 * a ** r2)


def lemma3_bound(ke1: float, ke2: float, p1: float, q1: float, p2: float, q2: float) -> float:
    """Lemma 3's settling-time bound (s) for one joint on ``S = 0``.

    ``T_s ≤ 1/(μ1 (α − 1)) + 1/(μ2 (1 − β))`` with ``α = (q1 + p1)/(2 q1)``,
    ``β = (q2 + p2)/(2 p2)``, ``μ1 = 2^α ke1``, ``μ2 = 2^β ke2``. Table 2's gains give 0.81 s.
    """
    alpha = (q1 + p1) / (2.0 * q1)
    beta = (q2 + p2) / (2.0 * p2)
    if not (alpha > 1.0 and beta < 1.0):
        raise ValueError(f"Lemma 3 needs p1 > q1 > 0 and p2 > q2 > 0 (got alpha={alpha}, "
                         f"beta={beta})")
    mu1 = 2.0 ** alpha * ke1
    mu2 = 2.0 ** beta * ke2
    return 1.0 / (mu1 * (alpha - 1.0)) + 1.0 / (mu2 * (1.0 - beta))


def surface_exponents(p1: float, q1: float, p2: float, q2: float) -> tuple[float, float]:
    """The exponents ``(p1/q1, q2/p2)`` of surface (13), after checking ``p1 > q1 > 0`` and
    ``p2 > q2 > 0`` (ValueError otherwise)."""
    if not (p1 > q1 > 0 and p2 > q2 > 0) or not all(map(math.isfinite, (p1, q1, p2, q2))):
        raise ValueError(f"surface (13) needs p1 > q1 > 0 and p2 > q2 > 0; got p1={p1}, q1={q1},"
                         f" p2={p2}, q2={q2}")
    return p1 / q1, q2 / p2


def simulate_surface(e0: np.ndarray, ke1: float, ke2: float, r1: float, r2: float,
                     duration: float = 1.0, dt: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the dynamics on ``S = 0`` (Figure 2) by fixed-step RK4.

    Args:
        e0: initial errors (rad), ``(M,)``: all integrated together.
        duration, dt: horizon and step (s). A step well below ``1/(ke1 r1 |e0|^(r1−1))``
            keeps RK4 stable for large ``|e0|`` (1e-5 s is enough for ``|e0| ≤ 2000``).
    Returns:
        ``t`` ``(K,)`` and ``e`` ``(K, M)``.
    """
    e = np.asarray(e0, dtype=float).copy()
    n = int(round(duration / dt))
    out = np.empty((n + 1, e.size))
    out[0] = e
    for k in range(n):
        k1 = surface_rhs(e, ke1, ke2, r1, r2)
        k2 = surface_rhs(e + 0.5 * dt * k1, ke1, ke2, r1, r2)
        k3 = surface_rhs(e + 0.5 * dt * k2, ke1, ke2, r1, r2)
        k4 = surface_rhs(e + dt * k3, ke1, ke2, r1, r2)
        e = e + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        out[k + 1] = e
    return np.arange(n + 1) * dt, out
