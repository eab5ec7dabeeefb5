"""Which end-effector figures a family's run gets: the bench's columns (:data:`FIGURE_COLUMNS`,
units in their names), from a recorded trajectory by :mod:`fxst.families.ee_figures`.

The commanded end-effector pose is the forward kinematics of the recorded ``q_ref`` on the
nominal model (for a Cartesian path, the path itself within the IK's error: see
``docs/families.md``); the attained one that of the recorded ``q``. Per family:

- ``point_to_point``: ``ee_overshoot_mm`` (the largest over the moves, each measured from its
  end to the next move's start), ``ee_settling_time_s`` (from the last move's end, band
  :data:`BAND_MM`), the final pose error and its offset ``ee_final_d{x,y,z}_mm`` (for the ISO
  pose accuracy and repeatability over a task's states, :mod:`fxst.bench.board.families`).
- ``cartesian_path``: ``path_accuracy_mm`` (over the path's time), ``path_velocity_error_mm_s``
  (over its cruise), ``corner_overshoot_mm`` (the line's stop; a circle has no corner: NaN).
- ``pick``: ``pick_deviation_mm`` and ``pick_recovery_time_s`` (from the pick); ``push``:
  ``push_peak_deviation_mm`` and ``push_recovery_time_s`` (from the push's start). Their band
  is :func:`event_band_m`: :data:`BAND_MM`, or twice the deviation the run already had over
  the :data:`BEFORE_EVENT_S` before the event when that is larger (a controller that lags the
  reference by more than the band recovers to its own lag).

Every family but ``tracking`` and ``speed`` also gets the final pose error. A figure that does
not apply is NaN.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from fxst.families import ee_figures as ee
from fxst.families.cartesian_path import CartesianPath, JointSpline
from fxst.families.point_to_point import PointToPoint
from fxst.plants.payload import end_effector_frame

if TYPE_CHECKING:
    from fxst.scenario import Scenario

__all__ = ["FIGURE_COLUMNS", "run_figures", "BAND_MM", "no_figures", "event_band_m",
           "BEFORE_EVENT_S"]

#: the settling / recovery band of the end-effector position (mm)
BAND_MM = 1.0
#: the window before a pick or push whose deviation sets its recovery band (s)
BEFORE_EVENT_S = 0.1
#: the figure columns of a bench row (float, NaN where a figure does not apply)
FIGURE_COLUMNS = (
    "ee_final_position_error_mm", "ee_final_orientation_error_mrad", "ee_final_dx_mm",
    "ee_final_dy_mm", "ee_final_dz_mm", "ee_overshoot_mm", "ee_settling_time_s",
    "path_accuracy_mm", "path_velocity_error_mm_s", "corner_overshoot_mm",
    "pick_deviation_mm", "pick_recovery_time_s", "push_peak_deviation_mm",
    "push_recovery_time_s")


def no_figures() -> dict[str, float]:
    """Every figure column NaN."""
    return dict.fromkeys(FIGURE_COLUMNS, float("nan"))


def event_band_m(t: np.ndarray, dev_m: np.ndarray, t_event: float) -> float:
    """The recovery band (m) of an event at ``t_event`` (s): :data:`BAND_MM` or twice the
    largest deviation ``dev_m`` ``(K,)`` over ``[t_event − BEFORE_EVENT_S, t_event)``."""
    before = (t >= t_event - BEFORE_EVENT_S) & (t < t_event)
    lag = float(dev_m[before].max()) if before.any() else 0.0
    return max(BAND_MM * 1e-3, 2.0 * lag)


#: the commanded poses last computed (:func:`_commanded_poses`), at most _POSES_KEPT of them
_POSES: dict[tuple[int, str, bytes], tuple[pin.Model, np.ndarray, np.ndarray]] = {}
_POSES_KEPT = 8


def _commanded_poses(model: pin.Model, frame: str, q_ref: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fxst.families.ee_figures.ee_poses` of ``q_ref`` ``(K, nq)``, kept for the next
    runs of the same reference (every controller's and state's of a task: one forward
    kinematics pass per task instead of one per run; read-only arrays)."""
    q_ref = np.ascontiguousarray(q_ref, dtype=float)
    key = (id(model), frame, q_ref.shape[0].to_bytes(8, "little") + q_ref.tobytes())
    got = _POSES.get(key)  # the model is kept with its poses: its id is not reused meanwhile
    if got is None:
        if len(_POSES) >= _POSES_KEPT:
            _POSES.pop(next(iter(_POSES)))
        pos, rot = ee.ee_poses(model, frame, q_ref)
        pos.setflags(write=False)
        rot.setflags(write=False)
        got = _POSES[key] = (model, pos, rot)
    return got[1], got[2]


def run_figures(family: str, scenario: Scenario, model: pin.Model, t: np.ndarray,
                q: np.ndarray, q_ref: np.ndarray) -> dict[str, float]:
    """The figure columns of one run of ``family`` (module docstring): ``scenario`` the run's
    (its reference, payload, push), ``model`` the nominal model, the recorded times ``t``
    (s, ``(K,)``), configurations ``q`` and ``q_ref`` ``(K, nq)``. NaN for what does not apply
    and for a trajectory that is not finite."""
    out = no_figures()
    if family in ("tracking", "speed") or len(t) < 2 or not np.isfinite(q).all():
        return out
    frame = end_effector_frame(model)
    p, rot = ee.ee_poses(model, frame, q)
    pc, rc = _commanded_poses(model, frame, q_ref)
    dev = ee.deviation_m(p, pc)
    band = BAND_MM * 1e-3
    pos_err, rot_err = ee.final_pose_error(p, rot, pc, rc)
    out["ee_final_position_error_mm"] = pos_err
    out["ee_final_orientation_error_mrad"] = rot_err
    for axis, name in enumerate("xyz"):
        out[f"ee_final_d{name}_mm"] = 1e3 * float(p[-1, axis] - pc[-1, axis])
    ref = scenario.reference
    if family == "point_to_point" and isinstance(ref, PointToPoint):
        ends, starts = ref.ends_s, ref.starts_s
        worst = 0.0
        for i, t_end in enumerate(ends):
            t_next = starts[i + 1] if i + 1 < len(starts) else np.inf
            window = (t >= t_end) & (t < t_next)
            k0 = int(np.searchsorted(t, starts[i]))
            k1 = min(int(np.searchsorted(t, t_end)), len(t) - 1)
            worst = max(worst, ee.overshoot_mm(p[window], pc[k0], pc[k1]))
        out["ee_overshoot_mm"] = worst
        out["ee_settling_time_s"] = ee.time_outside_band_s(t, dev, band, ends[-1])
    elif family == "cartesian_path" and isinstance(ref, JointSpline) and ref.path is not None:
        path = CartesianPath.from_dict({k: v for k, v in ref.path.items()
                                        if k not in ("t0_s", "frame")})
        t0 = float(ref.path.get("t0_s", 0.0))
        on_path = (t >= t0) & (t <= t0 + path.duration_s)
        out["path_accuracy_mm"] = ee.path_accuracy_mm(p[on_path], pc)
        lo, hi = path.cruise_window_s
        out["path_velocity_error_mm_s"] = ee.path_velocity_error_mm_s(t, p, pc,
                                                                      (t0 + lo, t0 + hi))
        if path.shape == "line":
            t_end = t0 + path.duration_s
            k_end = min(int(np.searchsorted(t, t_end)), len(t) - 1)
            k_start = int(np.searchsorted(t, t0))
            out["corner_overshoot_mm"] = ee.overshoot_mm(p[t >= t_end], pc[k_start],
                                                         pc[k_end])
    elif family == "pick" and scenario.payload is not None:
        t_pick = scenario.payload.t0_s
        out["pick_deviation_mm"] = ee.peak_deviation_mm(t, dev, t_pick)
        out["pick_recovery_time_s"] = ee.time_outside_band_s(
            t, dev, event_band_m(t, dev, t_pick), t_pick)
    elif family == "push" and scenario.push is not None:
        t_push = scenario.push.t0_s
        out["push_peak_deviation_mm"] = ee.peak_deviation_mm(t, dev, t_push)
        out["push_recovery_time_s"] = ee.time_outside_band_s(
            t, dev, event_band_m(t, dev, t_push), t_push)
    return out
