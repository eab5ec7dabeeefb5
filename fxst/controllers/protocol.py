"""The controller protocol and its output (a leaf of :mod:`fxst.controllers`).

A controller sees only the *nominal* model (a :class:`fxst.dynamics.Dynamics`), the measured
state and the reference. The loop calls, with every array column-batched (``(nv, N)``):

1. ``reset(nominal, q, v, e, de)`` once → the controller's own initial state ``x`` (``(m, N)``);
2. each control period, ``law(t, q, v, e, de, a_ref, x)`` → a :class:`ControlOutput`;
3. then ``derivative(t, q, v, e, de, u, x, out)`` → ``ẋ`` (``(m, N)``), with ``u`` the torque
   actually applied (it differs from ``out.u`` only under saturation); the loop advances
   ``x ← x + T_c ẋ`` on the control clock (zero-order hold).

Here ``e = q ⊖ q_ref`` (rad, via ``pin.difference``), ``de = v − v_ref`` (rad/s), ``a_ref`` is
the reference acceleration (rad/s²), ``t`` in s and torques in N·m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from fxst.dynamics import Dynamics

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
