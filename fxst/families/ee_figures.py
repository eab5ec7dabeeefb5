"""End-effector figures of a run, in the style of ISO 9283, as pure functions of a recorded
trajectory.

Inputs are the attained and commanded end-effector positions ``p, p_cmd`` (m, ``(K, 3)``) at
the recorded times ``t`` (s, ``(K,)``; the bench records every ~1 ms) and, for the orientation,
rotation matrices ``(K, 3, 3)``; :func:`ee_poses` computes them from recorded configurations by
forward kinematics. Outputs are in mm, mrad and s, as their names say.

- :func:`final_pose_error`: position (mm) and orientation (mrad, the angle of
  ``R_cmdᵀ R``) error at the last sample.
- :func:`pose_accuracy_repeatability`: ISO 9283 §7.2.1 / §7.2.2 over the attained poses of
  ``n`` runs at one commanded pose: accuracy ``AP = |x̄ − x_c|`` and repeatability
  ``RP = l̄ + 3 S_l``, ``l_j = |x_j − x̄|``, ``S_l`` the sample standard deviation of ``l``
  (given as the offsets ``x_j − x_c``).
- :func:`overshoot_mm`: ISO 9283 §7.5's pose overshoot: the largest travel past the target
  along the approach direction (0 if it never passes it).
- :func:`time_outside_band_s`: settling / recovery time, ISO 9283 §7.4's stabilisation time:
  from ``t_from`` to the last sample farther than the band (0 if none; NaN if the last is).
- :func:`path_accuracy_mm`: ISO 9283 §8.2's path accuracy: the largest distance of an attained
  point from the commanded path (the polyline through ``p_cmd``).
- :func:`path_velocity_error_mm_s`: ISO 9283 §8.4's path velocity accuracy, absolute: the
  attained mean speed over a window minus the commanded one (|·|, mm/s).
- :func:`peak_deviation_mm`: the largest ``|p − p_cmd|`` over a window (pick, push).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["ee_poses", "final_pose_error", "pose_accuracy_repeatability", "overshoot_mm",
           "time_outside_band_s", "path_accuracy_mm", "path_velocity_error_mm_s",
           "peak_deviation_mm", "deviation_m"]


def ee_poses(model: pin.Model, frame: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m, ``(K, 3)``) and rotations (``(K, 3, 3)``) of ``frame`` at the
    configurations ``q`` ``(K, nq)``."""
    data = model.createData()
    fid = model.getFrameId(frame)
    q = np.asarray(q, dtype=float)
    pos = np.empty((q.shape[0], 3))
    rot = np.empty((q.shape[0], 3, 3))
    for k in range(q.shape[0]):
        pin.forwardKinematics(model, data, q[k])
        m = pin.updateFramePlacement(model, data, fid)
        pos[k], rot[k] = m.translation, m.rotation
    return pos, rot


def deviation_m(p: np.ndarray, p_cmd: np.ndarray) -> np.ndarray:
    """``|p − p_cmd|`` per sample (m, ``(K,)``)."""
    return np.linalg.norm(np.asarray(p) - np.asarray(p_cmd), axis=-1)


def final_pose_error(p: np.ndarray, rot: np.ndarray, p_cmd: np.ndarray, rot_cmd: np.ndarray
                     ) -> tuple[float, float]:
    """``(position mm, orientation mrad)`` error at the last sample."""
    pos = 1e3 * float(np.linalg.norm(p[-1] - p_cmd[-1]))
    rel = rot_cmd[-1].T @ rot[-1]
    angle = float(np.linalg.norm(pin.log3(rel)))
    return pos, 1e3 * angle


def pose_accuracy_repeatability(offsets_m: np.ndarray) -> tuple[float, float]:
    """``(AP, RP)`` in mm of the attained positions ``x_j = x_c + offsets_m[j]`` (m,
    ``(n, 3)``, ``n ≥ 2``; module docstring). NaN when fewer than 2 finite rows."""
    d = np.asarray(offsets_m, dtype=float).reshape(-1, 3)
    d = d[np.isfinite(d).all(axis=1)]
    if d.shape[0] < 2:
        return float("nan"), float("nan")
    mean = d.mean(axis=0)
    ap = float(np.linalg.norm(mean))
    ell = np.linalg.norm(d - mean, axis=1)
    rp = float(ell.mean() + 3.0 * ell.std(ddof=1))
    return 1e3 * ap, 1e3 * rp


def overshoot_mm(p: np.ndarray, p_start: np.ndarray, p_target: np.ndarray) -> float:
    """The largest travel past ``p_target`` along the approach direction ``p_target − p_start``
    over the samples ``p`` (m, ``(K, 3)``; typically those after the move ends), in mm, ≥ 0."""
    u = np.asarray(p_target, dtype=float) - np.asarray(p_start, dtype=float)
    norm = float(np.linalg.norm(u))
    if norm == 0.0 or len(p) == 0:
        return 0.0
    along = (np.asarray(p) - p_target) @ (u / norm)
    return 1e3 * max(0.0, float(along.max()))


def time_outside_band_s(t: np.ndarray, dist_m: np.ndarray, band_m: float, t_from: float
                        ) -> float:
    """From ``t_from`` (s) to the last sample at ``t ≥ t_from`` with ``dist_m > band_m``
    (s): 0 when none is outside, NaN when the last sample is (not back in the band)."""
    t, dist = np.asarray(t, dtype=float), np.asarray(dist_m, dtype=float)
    after = t >= t_from
    if not after.any():
        return float("nan")
    out = after & ~(dist <= band_m)
    if not out.any():
        return 0.0
    last = int(np.flatnonzero(out)[-1])
    if last == len(t) - 1:
        return float("nan")
    return float(t[last + 1] - t_from)


def _point_to_polyline(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance (m, ``(K,)``) of each point ``p`` ``(K, 3)`` from the polyline ``line``
    ``(M, 3)`` (its segments; a single point if ``M == 1``): for each point, the least of its
    distances to the segments (each computed as :func:`_segment_distances` does) that can be
    nearest (:func:`_candidate_segments`), which is the least over all of them."""
    if len(line) == 1:
        return np.linalg.norm(p - line[0], axis=1)
    a, b = line[:-1], line[1:]
    keep = np.ones(len(a), dtype=bool)  # a run of one repeated segment (a hold) counts once
    keep[1:] = (a[1:] != a[:-1]).any(axis=1) | (b[1:] != b[:-1]).any(axis=1)
    a, b = a[keep], b[keep]
    point, seg = _candidate_segments(p, a, b)
    d = _segment_distances(p[point], a[seg], b[seg])
    best = np.full(len(p), np.inf)
    np.minimum.at(best, point, d)
    return best


def _candidate_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The (point, segment) pairs, as two index arrays, whose segment ``a→b`` may be the
    nearest to the point: those with an end within ``r = d_v + L/2`` of it (``d_v`` its distance
    to the nearest end of any segment, which bounds its distance to the polyline; every point
    of a segment of length ``≤ L`` is within ``L/2`` of one of its ends), ``r`` widened by a
    relative 1e-9 for rounding."""
    from scipy.spatial import cKDTree

    ends = np.concatenate([a, b])
    tree = cKDTree(ends)
    d_v, _ = tree.query(p)
    half = 0.5 * float(np.sqrt(np.einsum("ij,ij->i", b - a, b - a).max()))
    radius = (d_v + half) * (1.0 + 1e-9) + 1e-15
    near = tree.query_ball_point(p, radius)
    counts = np.fromiter((len(n) for n in near), dtype=np.intp, count=len(p))
    point = np.repeat(np.arange(len(p)), counts)
    seg = np.concatenate([np.asarray(n, dtype=np.intp) for n in near]) % len(a)
    return point, seg


def _segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m, ``(n,)``) of each point ``p`` ``(n, 3)`` from its segment ``a→b``
    (``(n, 3)`` each; a segment of length 0 is its point)."""
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    ap = p - a
    s = np.where(len2 > 0, np.einsum("ij,ij->i", ap, ab) / np.where(len2 > 0, len2, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    closest = a + s[:, None] * ab
    return np.linalg.norm(p - closest, axis=1)


def path_accuracy_mm(p: np.ndarray, p_cmd: np.ndarray) -> float:
    """The largest distance (mm) of an attained point ``p`` ``(K, 3)`` from the commanded path,
    the polyline through ``p_cmd`` ``(M, 3)`` (m)."""
    return 1e3 * float(_point_to_polyline(np.asarray(p, float), np.asarray(p_cmd, float)).max())


def path_velocity_error_mm_s(t: np.ndarray, p: np.ndarray, p_cmd: np.ndarray,
                             window_s: tuple[float, float]) -> float:
    """``|mean attained speed − mean commanded speed|`` (mm/s) over the samples in
    ``window_s`` (s): each mean the path length travelled over the window's duration."""
    t = np.asarray(t, dtype=float)
    inside = (t >= window_s[0]) & (t <= window_s[1])
    if inside.sum() < 2:
        return float("nan")
    ti = t[inside]
    span = float(ti[-1] - ti[0])

    def mean_speed(x: np.ndarray) -> float:
        xi = np.asarray(x, dtype=float)[inside]
        return float(np.linalg.norm(np.diff(xi, axis=0), axis=1).sum()) / span

    return 1e3 * abs(mean_speed(p) - mean_speed(p_cmd))


def peak_deviation_mm(t: np.ndarray, dist_m: np.ndarray, t_from: float) -> float:
    """The largest ``dist_m`` (mm) at ``t ≥ t_from`` (s); NaN without samples there."""
    after = np.asarray(t) >= t_from
    if not after.any():
        return float("nan")
    return 1e3 * float(np.asarray(dist_m)[after].max())
