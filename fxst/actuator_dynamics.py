"""Actuator dynamics between the controller's command and the torque on the joint: a transport
delay of whole control ticks and a first-order lag.

Both act on column-batched torques ``(nv, N)`` (N·m) once per control tick ``k`` (period
``T_c``, s). Before the first command the actuator is taken to have been holding it (the delay's
buffer and the lag's state start at the first command, :meth:`reset`): the run's start adds no
zero-torque drop of its own.

- :class:`TransportDelay` ``K`` ticks: the torque applied over period ``k`` is the command of
  tick ``k − K`` (a ring buffer of ``K`` commands). ``K = 0`` is the identity.
- :class:`FirstOrderLag` of bandwidth ``f`` (Hz): ``τ̇ = 2π f (u − τ)`` driven by the
  zero-order-held command, solved exactly. Over period ``k`` (``0 ≤ s ≤ T_c``)
  ``τ(t_k + s) = u_k + (τ_k − u_k) e^{−2π f s}`` and ``τ_{k+1} = a τ_k + (1 − a) u_k``,
  ``a = e^{−2π f T_c}``. :meth:`FirstOrderLag.step` returns ``τ`` at the given offsets ``s``
  within the period (the plant's RK4 stage times), so the lag is exact at every stage and
  ``f → ∞`` gives back the held command.
"""

from __future__ import annotations

import math

import numpy as np

from fxst.errors import ScenarioError

__all__ = ["TransportDelay", "FirstOrderLag"]


class TransportDelay:
    """A delay of ``ticks`` control ticks on a ``(nv, N)`` torque.

    Args:
        ticks: ``K`` ≥ 0, whole control periods.
    """

    def __init__(self, ticks: int) -> None:
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 0:
            raise ScenarioError(f"actuator delay {ticks!r} must be a whole number of control "
                                "ticks >= 0")
        self.ticks = int(ticks)
        self._buf: np.ndarray | None = None
        self._i = 0

    def reset(self, u0: np.ndarray) -> None:
        """Fill the buffer with the first command ``u0`` ``(nv, N)`` (N·m)."""
        self._buf = np.repeat(np.asarray(u0, dtype=float)[None], self.ticks, axis=0)
        self._i = 0

    def step(self, u: np.ndarray) -> np.ndarray:
        """Push the command of this tick, return the one of ``K`` ticks ago ``(nv, N)``.
        The first call resets the buffer to ``u`` when :meth:`reset` was not called."""
        if self.ticks == 0:
            return u
        if self._buf is None:
            self.reset(u)
        buf = self._buf
        assert buf is not None
        out = buf[self._i].copy()
        buf[self._i] = u
        self._i = (self._i + 1) % self.ticks
        return out


class FirstOrderLag:
    """The exact first-order lag ``τ̇ = 2π f (u − τ)`` of a command held over each period.

    Args:
        bandwidth_hz: ``f`` > 0 (Hz), the −3 dB frequency.
        control_period_s: ``T_c`` > 0 (s).
        offsets_s: times within a period (s, each in ``[0, T_c]``) at which :meth:`step`
            returns the torque, ``(S,)``; default ``(0,)``: the value at the tick.
    """

    def __init__(self, bandwidth_hz: float, control_period_s: float,
                 offsets_s: np.ndarray | tuple[float, ...] = (0.0,)) -> None:
        f = float(bandwidth_hz)
        if not (math.isfinite(f) and f > 0):
            raise ScenarioError(f"actuator bandwidth {bandwidth_hz!r} Hz must be a finite "
                                "number > 0")
        tc = float(control_period_s)
        if not (math.isfinite(tc) and tc > 0):
            raise ScenarioError(f"control period {control_period_s!r} s must be > 0")
        s = np.asarray(offsets_s, dtype=float).reshape(-1)
        if np.any(s < 0) or np.any(s > tc * (1 + 1e-12)):
            raise ScenarioError(f"lag offsets must lie in [0, {tc:g}] s")
        self.bandwidth_hz = f
        self.control_period_s = tc
        #: ``a = e^{−2π f T_c}``, the state's decay over one period
        self.a = math.exp(-2.0 * math.pi * f * tc)
        self._decay = np.exp(-2.0 * math.pi * f * s)[:, None, None]  # (S, 1, 1)
        self._y: np.ndarray | None = None

    def reset(self, y0: np.ndarray) -> None:
        """Set the applied torque at the next tick to ``y0`` ``(nv, N)`` (N·m)."""
        self._y = np.array(y0, dtype=float)

    @property
    def state(self) -> np.ndarray | None:
        """The applied torque at the next tick ``τ_k`` ``(nv, N)``, None before the first."""
        return self._y

    def step(self, u: np.ndarray) -> np.ndarray:
        """Hold the command ``u`` ``(nv, N)`` over one period: the torque at each offset,
        ``(S, nv, N)``; the state advances to the period's end. The first call starts at ``u``
        when :meth:`reset` was not called."""
        if self._y is None:
            self.reset(u)
        y = self._y
        assert y is not None
        out = u[None] + (y - u)[None] * self._decay
        self._y = self.a * y + (1.0 - self.a) * u
        return out
