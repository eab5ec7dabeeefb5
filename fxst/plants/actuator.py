"""The actuator stage: the controller's torque command → the torque applied to the plant.

An :class:`Actuator` is a chain of stages applied in order at every control tick; each stage
maps ``(k, u)`` to a torque, ``(nv, N)`` in N·m, and may keep its own state (reset per run).
The command a controller returns is checked by the loop first (shape, finiteness); the applied
torque is what the plant integrates, what the metrics and the recorded ``u`` see, and what the
controller's ``derivative`` is told.

Stages, in the order the engine chains them (:func:`fxst.engine.run_batch`): a transport
:class:`TransportDelay` of whole ticks (communication), then the motor's :class:`FirstOrderLag`,
then the motor's :class:`TorqueNoiseStage` (torque ripple and current noise on what the motor
delivers, ``TorqueNoise``), then :class:`Saturation` (clip at the URDF effort limits, time
clipped counted): the torque limit acts on what the motor delivers, noise included, so no
applied torque exceeds it. The torque a stage returns is held over the control period
(zero-order hold, like the command). Before the first command the actuator is taken to have been
holding it (the delay's buffer and the lag's state start at the command of tick 0): the run's
start adds no zero-torque drop of its own.

- :class:`TransportDelay` of ``K`` ticks: the torque applied over period ``k`` is the command of
  tick ``k − K`` (a ring buffer of ``K`` commands). ``K = 0`` is the identity.
- :class:`FirstOrderLag` of bandwidth ``f`` (Hz): ``τ̇ = 2π f (u − τ)`` driven by the held
  command, solved exactly over each period ``T_c``: ``τ(t_k + s) = u_k + (τ_k − u_k) e^{−2π f s}``,
  so ``τ_{k+1} = a τ_k + (1 − a) u_k`` with ``a = e^{−2π f T_c}`` (:attr:`FirstOrderLag.state`
  is ``τ_k``). The torque held over period ``k`` is the lag's mean over it,
  ``u_k + (τ_k − u_k)(1 − a) / (2π f T_c)``: the plant gets the exact impulse ``∫τ dt`` of every
  period, and ``f → ∞`` gives back the command itself (not the command one tick late).
- :class:`TorqueNoiseStage` of a :class:`TorqueNoise` ``(σ_m, σ_a, seed)``: the torque held over
  period ``k`` is ``(1 + σ_m ξ_m) τ + σ_a ξ_a`` with ``ξ_m, ξ_a ~ N(0, 1)`` drawn per joint per
  control tick (``(nv, 1)`` each, shared by the columns of a batch, like
  :class:`fxst.plants.sensors.Sensor`'s noise: a run gives the same numbers alone or in a batch),
  from ``numpy.random.default_rng(seed)`` restarted at every :meth:`~TorqueNoiseStage.reset`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from fxst.errors import ScenarioError

__all__ = ["ActuatorStage", "Actuator", "ActuatorStack", "Saturation", "TransportDelay",
           "FirstOrderLag", "TorqueNoise", "TorqueNoiseStage"]


@runtime_checkable
class ActuatorStage(Protocol):
    """One stage of the actuator (see the module docstring)."""

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Start a run of ``n_runs`` columns with control period ``control_period`` (s)."""
        ...

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """The torque this stage passes on at control tick ``k`` (N·m, ``(nv, N)``)."""
        ...


class Saturation:
    """Clip the torque at ``±limit`` (N·m, ``(nv,)``: the URDF effort limits; a limit ≤ 0, as
    urdfdom reads a URDF that sets none, is no limit) and count, per joint and column, the time
    (s) spent clipped (:attr:`saturated_s`, ``(nv, N)``).

    A tick counts as saturated for the period it is held; the final tick (after which nothing
    is held) is not counted.
    """

    def __init__(self, limit: Sequence[float] | np.ndarray, n_ticks: int) -> None:
        lim = np.asarray(limit, dtype=float).reshape(-1, 1)
        self.limit = np.where(lim > 0, lim, np.inf)
        self._minus = -self.limit
        self.n_ticks = n_ticks
        self.saturated_s = np.zeros((len(self.limit), 1))
        self._period = 0.0

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Zero the saturated time of ``n_runs`` columns."""
        self.saturated_s = np.zeros((nv, n_runs))
        self._period = control_period

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        limit = self.limit
        clipped = np.abs(u) > limit
        if not clipped.any():
            return u
        if k < self.n_ticks:  # += period where clipped (+ 0.0 elsewhere: the same bits)
            np.add(self.saturated_s, self._period, out=self.saturated_s, where=clipped)
        return np.minimum(np.maximum(u, self._minus), limit)  # np.clip's values, cheaper


class Actuator:
    """Stages applied in order: ``u_applied = stage_n(… stage_1(k, u) …)``; no stage is the
    ideal actuator (the command is applied as is)."""

    def __init__(self, stages: Sequence[ActuatorStage] = ()) -> None:
        self.stages = tuple(stages)

    @property
    def ideal(self) -> bool:
        """True when the command is applied unchanged."""
        return not self.stages

    @property
    def clips_only(self) -> bool:
        """True when every stage is a :class:`Saturation`: a column it does not clip is the
        command itself, bit for bit."""
        return all(isinstance(stage, Saturation) for stage in self.stages)

    @property
    def clip_limit(self) -> np.ndarray | None:
        """The ``(nv, 1)`` limit (N·m) when the actuator is one :class:`Saturation` and
        nothing else (its torque is then the command clipped at it), else None."""
        if len(self.stages) == 1 and isinstance(self.stages[0], Saturation):
            return self.stages[0].limit
        return None

    @property
    def clip_columns(self) -> np.ndarray | None:
        """Where the torque is the command clipped and nothing else: ``True`` (every column)
        when :attr:`clips_only`, else None (no column)."""
        return np.ones((), dtype=bool) if self.clips_only else None

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Reset every stage for a run."""
        for stage in self.stages:
            stage.reset(nv, n_runs, control_period)

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        for stage in self.stages:
            u = stage(k, u)
        return u

    def saturated_s(self) -> np.ndarray | None:
        """``(nv, N)``: time clipped (s) of the saturation stage, or None without one."""
        for stage in self.stages:
            if isinstance(stage, Saturation):
                return stage.saturated_s
        return None


class ActuatorStack(Actuator):
    """Several actuators side by side, each on its own block of consecutive columns of one batch
    (runs that differ in their actuator's delay, lag or torque noise), each computing its
    columns as it would alone (given contiguous copies of them). Every actuator is ideal, or
    none (ValueError otherwise: the loop checks a non-ideal actuator's command for non-finite
    torques, an ideal one's not).

    Args:
        actuators: the actuators, in column order.
        counts: the columns of each (``>= 1``).
    """

    def __init__(self, actuators: Sequence[Actuator], counts: Sequence[int]) -> None:
        if len(actuators) != len(counts) or not actuators or min(counts) < 1:
            raise ValueError(f"an actuator stack needs one count >= 1 per actuator, got "
                             f"{list(counts)}")
        if len({a.ideal for a in actuators}) > 1:
            raise ValueError("an actuator stack holds ideal actuators or none")
        super().__init__(())
        self.actuators, self.counts = list(actuators), [int(c) for c in counts]
        edges = np.cumsum([0] + self.counts)
        self.blocks = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
        mask = np.concatenate([np.full(c, a.clips_only) for a, c
                               in zip(self.actuators, self.counts, strict=True)])
        self._clip_columns = mask if mask.any() else None

    @property
    def ideal(self) -> bool:
        """True when every actuator is ideal."""
        return self.actuators[0].ideal

    @property
    def clips_only(self) -> bool:
        """True when every actuator is one saturation or none."""
        return all(a.clips_only for a in self.actuators)

    @property
    def clip_limit(self) -> np.ndarray | None:
        """None: the blocks' actuators differ."""
        return None

    @property
    def clip_columns(self) -> np.ndarray | None:
        """``(N,)``: the columns whose actuator is a saturation alone (None: none)."""
        return self._clip_columns

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Reset every actuator for its columns of a run of ``n_runs``."""
        if n_runs != sum(self.counts):
            raise ValueError(f"the actuator stack has {sum(self.counts)} columns, not {n_runs}")
        for a, c in zip(self.actuators, self.counts, strict=True):
            a.reset(nv, c, control_period)

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        out = np.empty_like(u)
        for a, b in zip(self.actuators, self.blocks, strict=True):
            out[:, b] = a(k, np.ascontiguousarray(u[:, b]))
        return out

    def saturated_s(self) -> np.ndarray | None:
        """``(nv, N)``: time clipped (s) of each block's saturation; None without any (an
        actuator without one among some with: NaN in its columns)."""
        parts = [a.saturated_s() for a in self.actuators]
        if all(p is None for p in parts):
            return None
        nv = next(p for p in parts if p is not None).shape[0]
        return np.concatenate([p if p is not None else np.full((nv, c), np.nan)
                               for p, c in zip(parts, self.counts, strict=True)], axis=1)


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

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Start a run: the buffer fills with the command of tick 0 at the first call."""
        self._buf = None
        self._i = 0

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """Push the command ``u`` ``(nv, N)`` of tick ``k``, return that of tick ``k − K``."""
        if self.ticks == 0:
            return u
        if self._buf is None:
            self._buf = np.repeat(np.asarray(u, dtype=float)[None], self.ticks, axis=0)
        buf = self._buf
        out = buf[self._i].copy()
        buf[self._i] = u
        self._i = (self._i + 1) % self.ticks
        return out


class FirstOrderLag:
    """The exact first-order lag ``τ̇ = 2π f (u − τ)`` of a command held over each period.

    Args:
        bandwidth_hz: ``f`` > 0 (Hz), the −3 dB frequency.
    """

    def __init__(self, bandwidth_hz: float) -> None:
        f = float(bandwidth_hz)
        if not (math.isfinite(f) and f > 0):
            raise ScenarioError(f"actuator bandwidth {bandwidth_hz!r} Hz must be a finite "
                                "number > 0")
        self.bandwidth_hz = f
        self.a = 1.0  # e^{−2π f T_c}, set by reset
        self._mean = 0.0  # (1 − a) / (2π f T_c)
        self._y: np.ndarray | None = None

    def reset(self, nv: int, n_runs: int, control_period: float, *,
              y0: np.ndarray | None = None) -> None:
        """Start a run with control period ``control_period`` (s); the lag's torque at tick 0 is
        ``y0`` ``(nv, N)`` (N·m), default the first command."""
        tc = float(control_period)
        if not (math.isfinite(tc) and tc > 0):
            raise ScenarioError(f"control period {control_period!r} s must be > 0")
        x = 2.0 * math.pi * self.bandwidth_hz * tc
        self.a = math.exp(-x)
        self._mean = -math.expm1(-x) / x
        self._y = None if y0 is None else np.array(y0, dtype=float)

    @property
    def state(self) -> np.ndarray | None:
        """The lag's torque ``τ_k`` at the next tick ``(nv, N)`` (N·m), None before the first."""
        return self._y

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """The torque held over period ``k`` under the command ``u`` ``(nv, N)`` (its mean over
        the period); the state advances to the period's end."""
        y = self._y if self._y is not None else u
        out = u + (y - u) * self._mean
        self._y = self.a * y + (1.0 - self.a) * u
        return out


@dataclass(frozen=True)
class TorqueNoise:
    """Multiplicative and additive white noise on the applied torque (``Scenario.torque_noise``):
    ``τ_applied = (1 + σ_m ξ_m) τ + σ_a ξ_a``, ``ξ ~ N(0, 1)`` per joint per control tick.

    Attributes:
        multiplicative: ``σ_m`` ≥ 0, the standard deviation of the relative torque error
            (dimensionless: 0.05 is 5 % of the torque).
        additive_Nm: ``σ_a`` ≥ 0, the standard deviation of the additive torque noise (N·m).
        seed: seed of the noise generator, an integer ≥ 0.
    """

    multiplicative: float = 0.0
    additive_Nm: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("multiplicative", "additive_Nm"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int | float) or \
                    not (math.isfinite(val) and val >= 0):
                raise ScenarioError(f"torque_noise {name}={val!r} must be a finite number >= 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) \
                or self.seed < 0:
            raise ScenarioError(f"torque_noise seed={self.seed!r} must be an integer >= 0")

    @property
    def is_zero(self) -> bool:
        """True when the torque is applied unchanged."""
        return not (self.multiplicative or self.additive_Nm)

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (its ``config.json`` form)."""
        return {"multiplicative": float(self.multiplicative),
                "additive_Nm": float(self.additive_Nm), "seed": int(self.seed)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TorqueNoise:
        """Inverse of :meth:`to_dict` (ScenarioError on an unknown key)."""
        keys = ("multiplicative", "additive_Nm", "seed")
        unknown = sorted(set(d) - set(keys))
        if unknown:
            raise ScenarioError(f"torque_noise key(s) {', '.join(unknown)} unknown; accepted: "
                                f"{', '.join(keys)}")
        return cls(**d)


class TorqueNoiseStage:
    """The stage of a :class:`TorqueNoise` (see the module docstring): ``(nv, N)`` N·m in, out.

    Args:
        noise: the noise levels and seed.
    """

    def __init__(self, noise: TorqueNoise) -> None:
        self.noise = noise
        self._rng = np.random.default_rng(noise.seed)

    def reset(self, nv: int, n_runs: int, control_period: float) -> None:
        """Start a run: the generator restarts from the seed."""
        self._rng = np.random.default_rng(self.noise.seed)

    def __call__(self, k: int, u: np.ndarray) -> np.ndarray:
        """The torque ``(1 + σ_m ξ_m) u + σ_a ξ_a`` held over period ``k``."""
        n, nv = self.noise, u.shape[0]
        out = u
        if n.multiplicative:
            out = out * (1.0 + n.multiplicative * self._rng.standard_normal((nv, 1)))
        if n.additive_Nm:
            out = out + n.additive_Nm * self._rng.standard_normal((nv, 1))
        return out
