"""The ``point_to_point`` family: rest-to-rest moves between poses with a minimum-jerk profile,
then a hold.

Each move ``i`` goes from pose ``θ_i`` to ``θ_{i+1}`` (rad, tangent coordinates at neutral)
over ``[t_i, t_i + T_i]`` along the quintic minimum-jerk profile (Flash & Hogan 1985)

    s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵,   τ = (t − t_i) / T_i ∈ [0, 1],

which starts and ends at rest with zero acceleration (``s(0) = 0``, ``s(1) = 1``,
``ṡ = s̈ = 0`` at both ends). Between and after the moves the reference holds its pose.

:func:`point_to_point_reference` builds the family's moves on any arm: from the robot's default
reference start pose, three moves of growing distance whose last duration is the shortest for
which the nominal inverse dynamics along it stays at :data:`LAST_MOVE_TORQUE_FRACTION` of the
URDF effort limits (near the limits, where the torque saturation starts to bind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.robots.joint_limits import tangent_limits

__all__ = ["PointToPoint", "minimum_jerk", "point_to_point_reference", "KIND",
           "MOVE_DISTANCES_RAD", "MOVE_DURATIONS_S", "LAST_MOVE_TORQUE_FRACTION",
           "REST_BEFORE_S", "HOLD_S", "total_duration_s"]

#: the ``kind`` of its reference dict
KIND = "point_to_point"
#: the largest joint displacement of each move (rad); the last move's duration is found
MOVE_DISTANCES_RAD = (0.15, 0.3, 0.6)
#: the durations of the moves before the last (s)
MOVE_DURATIONS_S = (0.25, 0.3)
#: the last move's peak nominal torque as a fraction of the effort limit
LAST_MOVE_TORQUE_FRACTION = 0.8
#: rest at the start pose before the first move, and the hold after the last (s)
REST_BEFORE_S = 0.3
HOLD_S = 0.3


def minimum_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, ds/dτ, d²s/dτ²)`` of the quintic profile at ``τ`` (clipped to [0, 1]), each the
    shape of ``tau``: 0 before, 1 after, at rest at both ends."""
    x = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    x2 = x * x
    s = x2 * x * (10.0 + x * (-15.0 + 6.0 * x))
    ds = x2 * (30.0 + x * (-60.0 + 30.0 * x))
    dds = x * (60.0 + x * (-180.0 + 120.0 * x))
    return s, ds, dds


@dataclass(frozen=True)
class PointToPoint:
    """Rest-to-rest moves (see the module docstring).

    Attributes:
        poses: ``M + 1`` poses (rad), each ``(nv,)``: the start, then each move's target.
        starts_s: each move's start time (s), ``(M,)``, increasing.
        durations_s: each move's duration (s), ``(M,)``; a move ends before the next starts.
        name: a label.
    """

    poses: tuple[tuple[float, ...], ...]
    starts_s: tuple[float, ...]
    durations_s: tuple[float, ...]
    name: str = KIND
    _p: np.ndarray = field(init=False, repr=False, compare=False)  # (M + 1, nv)

    def __post_init__(self) -> None:
        p = np.array(self.poses, dtype=float)
        m = len(self.starts_s)
        if p.ndim != 2 or p.shape[0] != m + 1 or len(self.durations_s) != m or m < 1:
            raise ScenarioError(f"point_to_point reference: {p.shape[0] if p.ndim else 0} "
                                f"poses for {m} moves and {len(self.durations_s)} durations; "
                                "give one more pose than moves, one duration per move")
        t0 = np.array(self.starts_s, dtype=float)
        dur = np.array(self.durations_s, dtype=float)
        if not (np.isfinite(p).all() and np.isfinite(t0).all() and (dur > 0).all()
                and (t0 >= 0).all() and (t0[1:] >= t0[:-1] + dur[:-1]).all()):
            raise ScenarioError(f"point_to_point reference: moves starting at "
                                f"{t0.tolist()} s lasting {dur.tolist()} s must be finite, "
                                "positive and in order, each ending before the next")
        object.__setattr__(self, "_p", p)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self._p.shape[1])

    @property
    def ends_s(self) -> tuple[float, ...]:
        """Each move's end time (s)."""
        return tuple(a + b for a, b in zip(self.starts_s, self.durations_s, strict=True))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at ``t`` (s), each ``(nv,)``."""
        th, dth, ddth = self.sample(np.array([t]))
        return th[0], dth[0], ddth[0]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` (rad, rad/s, rad/s²) at the times ``t`` (s, ``(T,)``), each
        ``(T, nv)``: the start pose plus each move's displacement times its profile."""
        t = np.asarray(t, dtype=float).reshape(-1)
        p = self._p
        th = np.repeat(p[:1], t.size, axis=0)
        dth = np.zeros_like(th)
        ddth = np.zeros_like(th)
        for i, (t0, dur) in enumerate(zip(self.starts_s, self.durations_s, strict=True)):
            delta = (p[i + 1] - p[i])[None, :]
            s, ds, dds = minimum_jerk((t - t0) / dur)
            th = th + s[:, None] * delta
            dth = dth + (ds / dur)[:, None] * delta
            ddth = ddth + (dds / (dur * dur))[:, None] * delta
        return th, dth, ddth

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (with ``kind``)."""
        return {"kind": KIND, "name": self.name, "poses": [list(x) for x in self.poses],
                "starts_s": list(self.starts_s), "durations_s": list(self.durations_s)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PointToPoint:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(tuple(float(v) for v in x) for x in d["poses"]),
                   tuple(float(x) for x in d["starts_s"]),
                   tuple(float(x) for x in d["durations_s"]), d.get("name", KIND))


def _peak_torque_fraction(model: pin.Model, ref: PointToPoint, t0: float, dur: float) -> float:
    """Largest ``|τ_i| / limit_i`` of the nominal inverse dynamics over ``[t0, t0 + dur]``."""
    t = np.linspace(t0, t0 + dur, 101)
    th, dth, ddth = ref.sample(t)
    data = model.createData()
    neutral = pin.neutral(model)
    lim = np.asarray(model.effortLimit, dtype=float)[:model.nv]
    worst = 0.0
    for k in range(t.size):
        q = pin.integrate(model, neutral, th[k])
        tau = pin.rnea(model, data, q, dth[k], ddth[k])
        worst = max(worst, float(np.max(np.abs(tau) / lim)))
    return worst


def _targets(model: pin.Model, start: np.ndarray) -> list[np.ndarray]:
    """The moves' target poses: ``θ_1 = θ_0 + σ d_0``, ``θ_2 = θ_1 − σ d_1``,
    ``θ_3 = θ_2 + σ d_2`` with ``d`` :data:`MOVE_DISTANCES_RAD` and ``σ_i = ±1`` alternating
    over the joints, each joint kept within 80 % of its room from ``θ_0`` to its limits."""
    lim = tangent_limits(model)
    sign = np.where(np.arange(model.nv) % 2 == 0, 1.0, -1.0)
    lo = np.where(np.isfinite(lim.lower), start + 0.8 * (lim.lower - start), -np.inf)
    hi = np.where(np.isfinite(lim.upper), start + 0.8 * (lim.upper - start), np.inf)
    out, pose = [], start
    for k, dist in enumerate(MOVE_DISTANCES_RAD):
        pose = np.clip(pose + (1.0 if k % 2 == 0 else -1.0) * sign * dist, lo, hi)
        out.append(pose)
    return out


def point_to_point_reference(model: pin.Model, start: np.ndarray) -> PointToPoint:
    """The family's moves on ``model`` from the pose ``start`` (rad, ``(nv,)``): rest
    :data:`REST_BEFORE_S`, two moves of :data:`MOVE_DURATIONS_S`, the last (the longest
    distance) as fast as :data:`LAST_MOVE_TORQUE_FRACTION` of the effort limits allows (by
    bisection on its duration in [0.1, 1] s), then :data:`HOLD_S` of hold."""
    start = np.asarray(start, dtype=float).reshape(-1)
    targets = _targets(model, start)
    poses = [start] + targets
    starts = [REST_BEFORE_S, REST_BEFORE_S + MOVE_DURATIONS_S[0]]
    durs = list(MOVE_DURATIONS_S)
    t_last = starts[-1] + durs[-1]

    def ref_with(dur: float) -> PointToPoint:
        return PointToPoint(tuple(tuple(map(float, p)) for p in poses),
                            tuple(starts + [t_last]), tuple(durs + [dur]))

    lo, hi = 0.1, 1.0
    if _peak_torque_fraction(model, ref_with(lo), t_last, lo) > LAST_MOVE_TORQUE_FRACTION:
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            frac = _peak_torque_fraction(model, ref_with(mid), t_last, mid)
            lo, hi = (mid, hi) if frac > LAST_MOVE_TORQUE_FRACTION else (lo, mid)
        dur = math.ceil(hi * 100.0 - 1e-9) / 100.0  # to 10 ms: a multiple of any step
    else:
        dur = lo
    return ref_with(dur)


def total_duration_s(ref: PointToPoint) -> float:
    """The reference's last move end plus :data:`HOLD_S` (s): the family's run duration."""
    return round(float(ref.ends_s[-1] + HOLD_S), 6)
