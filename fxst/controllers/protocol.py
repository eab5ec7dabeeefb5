"""The controller protocol and its output (a leaf of :mod:`fxst.controllers`).

A controller sees only the *nominal* model (a :class:`fxst.robots.dynamics.Dynamics`), the measured
state and the reference. The loop calls, with every array column-batched (``(nv, N)``):

0. before ``reset``, it sets the attribute ``effort_limit_Nm``: the torque limits the
   controller is given, ``(nv,)`` in N·m (``inf`` for a joint without one), read-only, or None
   when the run does not saturate (so an anti-windup law can use them);
1. ``reset(nominal, q, v, e, de)`` once → the controller's own initial state ``x`` (``(m, N)``);
2. each control period, ``law(t, q, v, e, de, a_ref, x)`` → a :class:`ControlOutput`;
3. then ``derivative(t, q, v, e, de, u, x, out)`` → ``ẋ`` (``(m, N)``, the shape of ``x``),
   with ``u`` the controller's own command ``out.u`` clipped at ``effort_limit_Nm`` (``out.u``
   itself when nothing is clipped) — never the torque after the actuator's delay or lag, which
   a controller cannot know; the loop advances ``x ← x + T_c ẋ`` on the control clock
   (zero-order hold).

What the controller sees is the *measured* state (:mod:`fxst.plants.sensors`). Here
``e = q ⊖ q_ref`` (rad, via ``pin.difference``), ``de = v − v_ref`` (rad/s), ``a_ref`` is the
reference acceleration (rad/s², ``(nv, 1)``), ``t`` in s and torques in N·m.

``law`` and ``derivative`` are *column-wise* and depend on their arguments only: column ``j`` of
what they return depends on column ``j`` of ``q, v, e, de, x`` (and ``out``) alone, and any
state lives in ``x``. When a call raises, the loop calls it again on subsets of the columns (a
bisection) to fail only the columns that raise; the others go on, and later calls get only
their columns (``N`` smaller than at ``reset``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from fxst.robots.dynamics import Dynamics

__all__ = ["ControlOutput", "Controller", "PROTOCOL_METHODS"]

#: The methods a controller class must have.
PROTOCOL_METHODS = ("reset", "law", "derivative")


class ControlOutput(NamedTuple):
    """What a control law returns for one control period (an immutable named tuple).

    Attributes:
        u: torque (N·m), ``(nv, N)``, without the disturbance.
        s: sliding variable (rad/s), ``(nv, N)``, or None where the controller has none.
        eta_hat: the observer's estimate of ``η`` (rad/s²), or None.
        a_cmd: the acceleration (rad/s²) with ``u = rnea_nominal(q, v, a_cmd)``, or None when
            the law is not of that form; the loop then computes ``aba_nominal(q, v, u)``.
        aux: anything the law hands on to its own ``derivative`` (not recorded).
    """

    u: np.ndarray
    s: np.ndarray | None = None
    eta_hat: np.ndarray | None = None
    a_cmd: np.ndarray | None = None
    aux: Any = None


@runtime_checkable
class Controller(Protocol):
    """What the loop needs from a controller (see the module docstring)."""

    name: str

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray: ...

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput: ...

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray: ...
