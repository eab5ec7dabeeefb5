"""The plant integrator: classical RK4 under a zero-order hold.

Over one control period the torque ``u`` is held while the plant is advanced by ``m`` RK4 steps
of ``dt``; the acceleration is evaluated at each stage's time (stage index ``h``, see
:mod:`fxst.clock`) and configurations are advanced with ``integrate`` (``pin.integrate``; plain
addition on a vector space).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["Accel", "Integrate", "RK4Plant", "rk4_zoh"]

#: ``accel(h, q, v, tau) -> a``: the plant's acceleration (rad/s², ``(nv, N)``) at stage ``h``.
Accel = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
#: ``integrate(q, dv) -> q ⊕ dv``, ``(nq, N)``, ``(nv, N)`` → ``(nq, N)``.
Integrate = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RK4Plant:
    """A plant as :func:`rk4_zoh` integrates it, built once per plant.

    Attributes:
        accel: the acceleration at a stage (:data:`Accel`).
        integrate: ``q ⊕ dv`` on its configuration space (:data:`Integrate`); None: a vector
            space (``q ⊕ dv = q + dv``, computed inline: the hot path).
        dt: the RK4 step (s).
    """

    accel: Accel
    integrate: Integrate | None
    dt: float


def rk4_zoh(plant: RK4Plant, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
            a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``(q, v)`` (``(nq, N)``, ``(nv, N)``) by ``m`` RK4 steps of ``plant.dt`` (s) from
    stage ``h0`` under the held torque ``u`` (N·m, ``(nv, N)``).

    ``a_first``, when given, is ``plant.accel(h0, q, v, u)`` already computed by the caller
    (the loop needs it for the recorded ``η``). Returns the new ``(q, v)``.
    """
    accel, integrate, dt = plant.accel, plant.integrate, plant.dt
    h2, h6 = dt / 2.0, dt / 6.0
    if integrate is None:
        for j in range(m):
            h = h0 + 2 * j
            a1 = a_first if (j == 0 and a_first is not None) else accel(h, q, v, u)
            v2 = v + h2 * a1
            a2 = accel(h + 1, q + h2 * v, v2, u)
            v3 = v + h2 * a2
            a3 = accel(h + 1, q + h2 * v2, v3, u)
            v4 = v + dt * a3
            a4 = accel(h + 2, q + dt * v3, v4, u)
            q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
            v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        return q, v
    for j in range(m):
        h = h0 + 2 * j
        a1 = a_first if (j == 0 and a_first is not None) else accel(h, q, v, u)
        v2 = v + h2 * a1
        a2 = accel(h + 1, integrate(q, h2 * v), v2, u)
        v3 = v + h2 * a2
        a3 = accel(h + 1, integrate(q, h2 * v2), v3, u)
        v4 = v + dt * a3
        a4 = accel(h + 2, integrate(q, dt * v3), v4, u)
        q = integrate(q, h6 * (v + 2.0 * (v2 + v3) + v4))
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v
