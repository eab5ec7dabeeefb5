"""Joint limits in the coordinates the loop uses, and a default reference that stays inside them.

The loop's states and references are tangent vectors ``θ`` at the model's neutral configuration
(``q = neutral ⊕ θ``): ``θ = q`` for revolute and prismatic joints, the angle for a continuous
joint (``nq = 2``, no position limit). Limits here are per velocity coordinate, ``(nv,)``:
position bounds ``lower, upper`` (rad or m, ``±inf`` where the URDF sets none) and
``velocity`` (rad/s or m/s, ``inf`` where none).

Default reference (:func:`default_reference`), per joint ``i``: ``θ_i(t) = h_i + A_i sin(w_i t)``
around the home configuration ``h`` with

- ``A_i = min(A_max, ½ · distance from h_i to its nearer position limit)``, ``A_max`` = 0.3 rad
  (revolute, continuous) or 0.02 m (prismatic);
- ``w_i = min(1 rad/s, ½ v_max,i / A_i)``,

so ``θ`` stays in the middle half of the room on either side of home and ``|θ̇| ≤ ½ v_max``.
The default initial error (:func:`default_initial_offset`) is ``min(0.2 rad, ½ room)`` (0.01 m
for prismatic joints), also inside the limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.reference import Reference
from fxst.schedule import Sinusoid

__all__ = ["TangentLimits", "tangent_limits", "home_tangent", "default_reference",
           "default_initial_offset", "reference_violations", "with_sinusoids"]

AMPLITUDE_MAX = {"revolute": 0.3, "prismatic": 0.02}        # rad, m
OFFSET_MAX = {"revolute": 0.2, "prismatic": 0.01}           # rad, m
FREQUENCY_MAX_RAD_S = 1.0
ROOM_FRACTION = 0.5
VELOCITY_FRACTION = 0.5


@dataclass(frozen=True)
class TangentLimits:
    """Per velocity coordinate ``(nv,)``: ``lower``/``upper`` (rad or m), ``velocity``
    (rad/s or m/s), and ``kind`` (``"revolute"`` or ``"prismatic"``; continuous joints are
    revolute with infinite bounds)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    kind: tuple[str, ...]


def tangent_limits(model: pin.Model) -> TangentLimits:
    """The limits of ``model`` per velocity coordinate (see the module docstring)."""
    nv = model.nv
    lo, hi = np.full(nv, -np.inf), np.full(nv, np.inf)
    kind = ["revolute"] * nv
    for j in model.joints[1:]:
        short = j.shortname()
        prismatic = short.startswith("JointModelP") and "Planar" not in short
        for k in range(j.nv):
            kind[j.idx_v + k] = "prismatic" if prismatic else "revolute"
        if j.nq == 1 and j.nv == 1:
            lo[j.idx_v] = model.lowerPositionLimit[j.idx_q]
            hi[j.idx_v] = model.upperPositionLimit[j.idx_q]
    vel = np.array(model.velocityLimit, dtype=float)
    vel[~(vel > 0)] = np.inf
    return TangentLimits(lo, hi, vel, tuple(kind))


def home_tangent(model: pin.Model, q_home: np.ndarray) -> np.ndarray:
    """``θ_home = q_home ⊖ neutral`` (``pin.difference``), ``(nv,)``."""
    return pin.difference(model, pin.neutral(model), np.asarray(q_home, dtype=float))


def _room(limits: TangentLimits, home: np.ndarray) -> np.ndarray:
    """Distance from home to the nearer position limit, per coordinate (``inf`` if none)."""
    return np.maximum(np.minimum(home - limits.lower, limits.upper - home), 0.0)


def default_reference(model: pin.Model, q_home: np.ndarray, name: str = "home_sinusoids"
                      ) -> Reference:
    """Per-joint sinusoids around ``q_home`` inside the position and velocity limits."""
    lim = tangent_limits(model)
    home = home_tangent(model, q_home)
    room = _room(lim, home)
    joints = []
    for i in range(model.nv):
        amp = float(min(AMPLITUDE_MAX[lim.kind[i]], ROOM_FRACTION * room[i]))
        w = FREQUENCY_MAX_RAD_S
        if amp > 0:
            w = float(min(w, VELOCITY_FRACTION * lim.velocity[i] / amp))
        joints.append(Sinusoid(amp, w, 0.0, float(home[i])))
    return Reference(tuple(joints), name)


def default_initial_offset(model: pin.Model, q_home: np.ndarray) -> np.ndarray:
    """The default initial error ``θ(0) − θ_ref(0)`` per coordinate, inside the limits."""
    lim = tangent_limits(model)
    room = _room(lim, home_tangent(model, q_home))
    cap = np.array([OFFSET_MAX[k] for k in lim.kind])
    return np.minimum(cap, ROOM_FRACTION * room)


def reference_violations(reference: Reference, model: pin.Model, duration_s: float,
                         tol: float = 1e-12) -> list[str]:
    """Where a reference leaves the position or velocity limits over ``[0, duration_s]``:
    one message per offending joint (empty when it stays inside). Sampled at 1 ms and at the
    sinusoids' extremes."""
    lim = tangent_limits(model)
    if reference.nv != model.nv:
        return [f"reference has {reference.nv} joints; the robot has {model.nv}"]
    t = np.arange(0.0, duration_s + 1e-3, 1e-3)
    th, dth, _ = reference.sample(t)
    out = []
    names = list(model.names[1:])
    for i, s in enumerate(reference.joints):
        name = names[i] if len(names) == model.nv else f"#{i}"
        top = s.offset + abs(s.amplitude)
        bottom = s.offset - abs(s.amplitude)
        # the extremes are reached within the run once it is longer than a half period
        if duration_s * s.frequency_rad_s < np.pi:
            top, bottom = th[:, i].max(), th[:, i].min()
        if top > lim.upper[i] + tol or bottom < lim.lower[i] - tol:
            out.append(f"joint {name}: reference spans [{bottom:.4g}, {top:.4g}], limits "
                       f"[{lim.lower[i]:.4g}, {lim.upper[i]:.4g}]")
        vpeak = max(abs(s.amplitude * s.frequency_rad_s) if duration_s * s.frequency_rad_s
                    >= np.pi / 2 else 0.0, float(np.abs(dth[:, i]).max()))
        if vpeak > lim.velocity[i] + tol:
            out.append(f"joint {name}: reference speed reaches {vpeak:.4g}, limit "
                       f"{lim.velocity[i]:.4g}")
    return out


def with_sinusoids(reference: Reference, amplitude: tuple[float, ...] | None = None,
                   frequency_rad_s: tuple[float, ...] | None = None) -> Reference:
    """``reference`` with its amplitudes (rad or m) and/or frequencies (rad/s) replaced: one
    value for every joint, or one per joint. Offsets (home) and phases are kept.

    Raises:
        ScenarioError: a wrong count, a negative amplitude or a non-positive frequency.
    """
    n = reference.nv

    def per_joint(vals: tuple[float, ...] | None, what: str) -> list[float | None]:
        if vals is None:
            return [None] * n
        if len(vals) not in (1, n):
            raise ScenarioError(f"{what} has {len(vals)} values; give 1 or {n} (one per joint)")
        out: list[float | None] = [float(v) for v in vals]
        return out * (n if len(vals) == 1 else 1)

    amps = per_joint(amplitude, "--ref-amplitude")
    freqs = per_joint(frequency_rad_s, "--ref-frequency")
    if any(a is not None and not (np.isfinite(a) and a >= 0) for a in amps):
        raise ScenarioError(f"--ref-amplitude {list(amplitude or ())} must be >= 0 (rad or m)")
    if any(w is not None and not (np.isfinite(w) and w > 0) for w in freqs):
        raise ScenarioError(f"--ref-frequency {list(frequency_rad_s or ())} must be > 0 rad/s")
    joints = tuple(Sinusoid(s.amplitude if a is None else a, s.frequency_rad_s if w is None else w,
                            s.phase_rad, s.offset)
                   for s, a, w in zip(reference.joints, amps, freqs, strict=True))
    return Reference(joints, f"{reference.name}*custom")
