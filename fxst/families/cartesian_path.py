"""The ``cartesian_path`` family: the end-effector follows ISO 9283's test paths, a straight line
and a circle, in a plane of the workspace at a stated speed.

The commanded path :class:`CartesianPath` is a point ``p(t)`` (m) moving along the line (from
``a`` to ``b``) or once around the circle (centre ``c``, radius ``r``, from ``c + r u``) with
the orientation of its start. Its arc length ``σ(t)`` starts and ends at rest: the speed rises
from 0 to ``speed_m_s`` over ``ramp_s`` as ``V (3x² − 2x³)`` (``x = t / ramp_s``: acceleration
continuous), cruises, and falls symmetrically, so the path of length ``L`` lasts
``L / V + ramp_s``; it then holds its end. The plane is that of the two best-conditioned
directions of the end-effector's position Jacobian at the path's start configuration (its two
largest singular vectors), the line along the first; the start point is the end-effector at the
robot's start pose drawn :data:`INWARD_FRACTION` of the way toward the first joint (an arm at
its stretched home is at a singularity).

The joint reference comes from inverse kinematics on the **nominal** model with ``pink``
(``pink.Configuration``, ``pink.FrameTask``, ``pink.solve_ik`` over the QP solver ``daqp``),
solved once on a grid of :data:`GRID_S` from the previous knot (a fixed number of iterations:
deterministic), and interpolated by a clamped cubic spline (:class:`JointSpline`, zero
velocity at both ends, exact first and second derivatives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.errors import MissingExtraError, ScenarioError
from fxst.plants.payload import end_effector_frame

__all__ = ["JointSpline", "CartesianPath", "path_reference", "path_geometry", "KIND", "SHAPES",
           "GRID_S", "RAMP_S", "INWARD_FRACTION", "ik_knots"]

#: the ``kind`` of its reference dict
KIND = "joint_spline"
#: the paths of the family
SHAPES = ("line", "circle")
#: the IK grid (s)
GRID_S = 0.01
#: the speed ramps at both ends of a path (s)
RAMP_S = 0.15
#: how far the path's start is drawn from the end-effector at the start pose toward the base
INWARD_FRACTION = 0.15
#: per shape: size as a fraction of the reach (line length, circle radius) and cruise time (s)
SIZE_FRACTION = {"line": 0.25, "circle": 0.08}
CRUISE_S = {"line": 0.5, "circle": 0.7}
#: IK iterations per knot (first knot: more, from the start pose)
IK_ITERATIONS, IK_FIRST_ITERATIONS = 8, 200


@dataclass(frozen=True)
class JointSpline:
    """A clamped cubic spline through joint knots: ``θ(t)`` (rad) with exact ``θ̇``, ``θ̈``;
    before the first knot and after the last it holds the end value at rest.

    Attributes:
        times_s: knot times (s), ``(G,)``, increasing.
        values: knot values (rad), ``(G, nv)``.
        name: a label (``line``, ``circle``, ...).
        path: the commanded Cartesian path it was solved for (:meth:`CartesianPath.to_dict`),
            or None.
    """

    times_s: tuple[float, ...]
    values: tuple[tuple[float, ...], ...]
    name: str = "spline"
    path: dict[str, Any] | None = None
    _spline: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        t = np.array(self.times_s, dtype=float)
        y = np.array(self.values, dtype=float)
        if t.ndim != 1 or t.size < 2 or y.ndim != 2 or y.shape[0] != t.size \
                or not (np.diff(t) > 0).all() or not np.isfinite(y).all():
            raise ScenarioError(f"joint_spline reference: {t.size} increasing knot times and "
                                f"as many finite rows of values are needed (got values "
                                f"{y.shape})")
        object.__setattr__(self, "_spline", CubicSpline(t, y, axis=0, bc_type="clamped"))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.values[0])

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` at ``t`` (s), each ``(nv,)``."""
        th, dth, ddth = self.sample(np.array([t]))
        return th[0], dth[0], ddth[0]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ, θ̇, θ̈)`` (rad, rad/s, rad/s²) at the times ``t`` (s, ``(T,)``), each
        ``(T, nv)``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        lo, hi = self.times_s[0], self.times_s[-1]
        tc = np.clip(t, lo, hi)
        inside = ((t >= lo) & (t <= hi))[:, None]
        sp = self._spline
        return (sp(tc), np.where(inside, sp(tc, 1), 0.0), np.where(inside, sp(tc, 2), 0.0))

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (with ``kind``)."""
        return {"kind": KIND, "name": self.name, "times_s": list(self.times_s),
                "values": [list(v) for v in self.values], "path": self.path}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> JointSpline:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(float(x) for x in d["times_s"]),
                   tuple(tuple(float(v) for v in row) for row in d["values"]),
                   d.get("name", "spline"), d.get("path"))


def _arc_length(t: np.ndarray, length_m: float, speed_m_s: float, ramp_s: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Arc length (m) and speed (m/s) at ``t`` (s) of the smooth trapezoid (module docstring)."""
    total = length_m / speed_m_s + ramp_s
    t = np.clip(np.asarray(t, dtype=float), 0.0, total)

    def ramp(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # distance, speed from rest
        x = np.clip(x / ramp_s, 0.0, 1.0)
        return speed_m_s * ramp_s * (x ** 3 - 0.5 * x ** 4), speed_m_s * (3 * x * x - 2 * x ** 3)

    up_s, up_v = ramp(t)
    cruise = speed_m_s * np.clip(t - ramp_s, 0.0, total - 2 * ramp_s)
    dn_s, dn_v = ramp(t - (total - ramp_s))
    sigma = up_s + cruise + np.where(t > total - ramp_s,
                                     speed_m_s * (t - (total - ramp_s)) - dn_s, 0.0)
    speed = np.where(t < ramp_s, up_v, np.where(t > total - ramp_s, speed_m_s - dn_v,
                                                speed_m_s))
    return sigma, speed


@dataclass(frozen=True)
class CartesianPath:
    """A commanded end-effector path (see the module docstring).

    Attributes:
        shape: ``line`` or ``circle``.
        start_m: the start point (m), ``(3,)``.
        axis_u, axis_v: the plane's orthonormal axes (unit), ``(3,)``; the line runs along
            ``axis_u``; the circle's centre is ``start − r axis_u`` and it turns toward
            ``axis_v``.
        size_m: the line's length or the circle's radius (m).
        speed_m_s: the cruise speed (m/s).
        ramp_s: the speed ramps' duration (s).
        rotation: the commanded orientation (the start's), 3×3 row-major.
    """

    shape: str
    start_m: tuple[float, float, float]
    axis_u: tuple[float, float, float]
    axis_v: tuple[float, float, float]
    size_m: float
    speed_m_s: float
    ramp_s: float
    rotation: tuple[float, ...]

    @property
    def length_m(self) -> float:
        """Path length (m)."""
        return self.size_m if self.shape == "line" else 2 * math.pi * self.size_m

    @property
    def duration_s(self) -> float:
        """Time from rest to rest (s)."""
        return self.length_m / self.speed_m_s + self.ramp_s

    @property
    def cruise_window_s(self) -> tuple[float, float]:
        """The interval at cruise speed (s)."""
        return self.ramp_s, self.duration_s - self.ramp_s

    def position(self, t: np.ndarray) -> np.ndarray:
        """Commanded position (m) at the times ``t`` (s), ``(T, 3)``."""
        sigma, _ = _arc_length(t, self.length_m, self.speed_m_s, self.ramp_s)
        p0, u, v = (np.array(x) for x in (self.start_m, self.axis_u, self.axis_v))
        if self.shape == "line":
            return p0[None] + sigma[:, None] * u[None]
        phi = sigma / self.size_m
        centre = p0 - self.size_m * u
        return centre[None] + self.size_m * (np.cos(phi)[:, None] * u[None]
                                             + np.sin(phi)[:, None] * v[None])

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict."""
        return {"shape": self.shape, "start_m": list(self.start_m), "axis_u": list(self.axis_u),
                "axis_v": list(self.axis_v), "size_m": self.size_m,
                "speed_m_s": self.speed_m_s, "ramp_s": self.ramp_s,
                "rotation": list(self.rotation)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CartesianPath:
        """Inverse of :meth:`to_dict`."""
        return cls(d["shape"], tuple(d["start_m"]), tuple(d["axis_u"]),
                   tuple(d["axis_v"]), float(d["size_m"]),
                   float(d["speed_m_s"]), float(d["ramp_s"]), tuple(d["rotation"]))


def _import_pink() -> Any:
    try:
        import pink
    except ImportError:
        raise MissingExtraError("the cartesian_path family needs pin-pink and daqp "
                                "(pip install pin-pink daqp)") from None
    return pink


def _ik_step(pink: Any, model: pin.Model, q: np.ndarray, frame: str, target: pin.SE3,
             orientation_cost: float, iterations: int) -> np.ndarray:
    """``iterations`` of pink's differential IK toward ``target`` from ``q`` (unit steps)."""
    from pink.limits import ConfigurationLimit

    task = pink.FrameTask(frame, position_cost=1.0, orientation_cost=orientation_cost,
                          lm_damping=1e-6)
    task.set_target(target)
    limits = [ConfigurationLimit(model)]
    for _ in range(iterations):
        conf = pink.Configuration(model, model.createData(), q)
        dq = pink.solve_ik(conf, [task], 1.0, solver="daqp", damping=1e-9, limits=limits,
                           safety_break=False)
        q = pin.integrate(model, q, dq)
    return q


def path_geometry(model: pin.Model, q_start: np.ndarray, shape: str, frame: str
                  ) -> tuple[CartesianPath, np.ndarray]:
    """The family's ``shape`` path for ``model`` from the start configuration ``q_start``
    ``(nq,)`` and the configuration where it starts (after IK to its start point)."""
    pink = _import_pink()
    if shape not in SHAPES:
        raise ScenarioError(f"unknown Cartesian path {shape!r}; accepted: {', '.join(SHAPES)}")
    data = model.createData()
    fid = model.getFrameId(frame)
    pin.framesForwardKinematics(model, data, q_start)
    ee = data.oMf[fid].copy()
    base = data.oMi[1].translation.copy()
    reach = float(np.linalg.norm(ee.translation - base))
    p0 = ee.translation + INWARD_FRACTION * (base - ee.translation)
    orient = 1.0 if model.nv >= 6 else 0.0
    q0 = _ik_step(pink, model, q_start, frame, pin.SE3(ee.rotation, p0), orient,
                  IK_FIRST_ITERATIONS)
    pin.computeJointJacobians(model, data, q0)
    pin.framesForwardKinematics(model, data, q0)
    jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    left, _, _ = np.linalg.svd(jac)
    u, v = left[:, 0], left[:, 1]
    u = u * (1.0 if u[np.argmax(np.abs(u))] > 0 else -1.0)  # a fixed sign: deterministic
    v = v * (1.0 if v[np.argmax(np.abs(v))] > 0 else -1.0)
    size = SIZE_FRACTION[shape] * reach
    length = size if shape == "line" else 2 * math.pi * size
    speed = length / CRUISE_S[shape]
    start = data.oMf[fid].translation.copy()
    path = CartesianPath(shape, tuple(map(float, start)),  # type: ignore[arg-type]
                         tuple(map(float, u)), tuple(map(float, v)),  # type: ignore[arg-type]
                         float(size), float(speed), RAMP_S,
                         tuple(float(x) for x in ee.rotation.reshape(-1)))
    return path, q0


def ik_knots(model: pin.Model, path: CartesianPath, q0: np.ndarray, frame: str
             ) -> tuple[np.ndarray, np.ndarray]:
    """Knot times (s, ``(G,)``) and configurations (``(G, nq)``) along ``path`` every
    :data:`GRID_S`, each solved by pink from the previous one."""
    pink = _import_pink()
    n = int(math.ceil(path.duration_s / GRID_S))
    t = np.arange(n + 1) * (path.duration_s / n)
    pos = path.position(t)
    rot = np.array(path.rotation).reshape(3, 3)
    orient = 1.0 if model.nv >= 6 else 0.0
    qs = [q0]
    q = q0
    for k in range(1, n + 1):
        q = _ik_step(pink, model, q, frame, pin.SE3(rot, pos[k]), orient, IK_ITERATIONS)
        qs.append(q)
    return t, np.array(qs)


#: splines already solved, by (robot, joints, shape, start, offset): the IK runs once per task
_SOLVED: dict[tuple[Any, ...], JointSpline] = {}


def _build(model: pin.Model, q_start: np.ndarray, shape: str, t_offset_s: float
           ) -> JointSpline:
    model = pin.Model(model)  # pink sets attributes on the model it is given
    frame = end_effector_frame(model)
    path, q0 = path_geometry(model, q_start, shape, frame)
    t, qs = ik_knots(model, path, q0, frame)
    # tangent coordinates, unwrapped along the path (a continuous joint crosses ±π smoothly)
    theta = [pin.difference(model, pin.neutral(model), qs[0])]
    for a, b in zip(qs[:-1], qs[1:], strict=True):
        theta.append(theta[-1] + pin.difference(model, a, b))
    d = path.to_dict()
    d["t0_s"] = t_offset_s
    d["frame"] = frame
    return JointSpline(tuple(float(x) for x in t + t_offset_s),
                       tuple(tuple(float(v) for v in row) for row in np.array(theta)), shape, d)


def path_reference(model: pin.Model, q_start: np.ndarray, shape: str, *,
                   t_offset_s: float = 0.0, robot_key: tuple[Any, ...] | None = None
                   ) -> JointSpline:
    """The joint reference of the family's ``shape`` path (``line`` or ``circle``) on the
    nominal ``model`` from ``q_start`` ``(nq,)``, the path starting at ``t_offset_s`` (s; the
    reference holds its first knot before). ``robot_key`` (e.g. the robot's name and joints):
    memoised per robot, shape, start and offset in this process."""
    q_start = np.asarray(q_start, dtype=float)
    if robot_key is None:
        return _build(model, q_start, shape, float(t_offset_s))
    key = (robot_key, shape, tuple(float(x) for x in q_start), float(t_offset_s))
    if key not in _SOLVED:
        _SOLVED[key] = _build(model, q_start, shape, float(t_offset_s))
    return _SOLVED[key]
