"""What the viewer plays: a robot, the recorded ``q(t)`` and the reference ``q_ref(t)``.

Read from a run directory (``trajectory.npz`` + ``config.json``) or from a
:class:`~fxst.simulation.RunResult`; checked against the robot; down-sampled to the frames of a
playback (:func:`frame_indices`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fxst.errors import MotionError
from fxst.robots.catalog import load_robot
from fxst.robots.robot import Robot
from fxst.rundir import read_run
from fxst.simulation import RunResult

__all__ = ["Motion", "MotionError", "make_motion", "load_motion", "motion_from_result",
           "frame_indices", "DEFAULT_FPS"]

DEFAULT_FPS = 60.0
"""Frames per second of playback (the plant step is down-sampled to this)."""



@dataclass(frozen=True)
class Motion:
    """A recorded run to play.

    Attributes:
        robot: the arm (its nominal model and geometry).
        t: ``(K,)`` time, s, strictly increasing.
        q: ``(K, nq)`` joint positions of the plant, rad (m for prismatic joints).
        q_ref: ``(K, nq)`` reference ``q_ref(t)``, same units.
        label: where it came from (run folder or scenario), for messages.
        truncated_at_s: time of the first non-finite sample (the run failed there and the
            motion stops just before it), or ``None``.
    """

    robot: Robot
    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    label: str = ""
    truncated_at_s: float | None = None

    @property
    def duration_s(self) -> float:
        """Time span of the motion, s."""
        return float(self.t[-1] - self.t[0])


def make_motion(robot: Robot, t: np.ndarray, q: np.ndarray, q_ref: np.ndarray,
                label: str = "") -> Motion:
    """Check the arrays against ``robot`` and build a :class:`Motion`.

    A run that failed part-way (non-finite ``q`` from some sample on) is kept up to its last
    finite sample, and :attr:`Motion.truncated_at_s` says where it stopped.

    Raises:
        MotionError: wrong shapes, a joint count that is not the robot's ``nq``, a time that does
            not increase, or no finite sample at all.
    """
    where = f" in {label}" if label else ""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise MotionError(f"t{where} must be a non-empty 1-D array of times (s); it has shape "
                          f"{t.shape}")
    nq = robot.nq
    for name, arr in (("q", q), ("q_ref", q_ref)):
        if arr.ndim != 2 or arr.shape[0] != t.size:
            raise MotionError(f"{name}{where} has shape {arr.shape}; expected ({t.size}, {nq}): "
                              "one row per sample of t")
        if arr.shape[1] != nq:
            raise MotionError(f"{name}{where} has {arr.shape[1]} joint columns but robot "
                              f"{robot.name!r} has nq = {nq}; the trajectory is not of this "
                              "robot")
    ok = np.isfinite(t) & np.isfinite(q).all(axis=1) & np.isfinite(q_ref).all(axis=1)
    truncated = None
    if not ok.all():
        first_bad = int(np.argmin(ok))
        if first_bad == 0:
            raise MotionError(f"the trajectory{where} has no finite sample to show")
        truncated = float(t[first_bad]) if math.isfinite(t[first_bad]) else None
        t, q, q_ref = t[:first_bad], q[:first_bad], q_ref[:first_bad]
    if t.size > 1 and not (np.diff(t) > 0).all():
        raise MotionError(f"t{where} must increase strictly")
    return Motion(robot, t, q, q_ref, label, truncated)


def load_motion(run_dir: str | Path, robot: Robot | None = None) -> Motion:
    """The motion of a run directory (the robot named in its ``config.json`` unless given).

    Raises:
        OutDirError: no ``trajectory.npz`` or ``config.json`` (both ``ValueError``).
        MotionError: ``trajectory.npz`` lacks ``t``, ``q`` or ``q_ref``, or does not fit the
            robot.
    """
    scenario, arrays = read_run(run_dir)
    missing = [k for k in ("t", "q", "q_ref") if k not in arrays]
    if missing:
        raise MotionError(f"{Path(run_dir) / 'trajectory.npz'} has no {', '.join(missing)} "
                          f"array (it holds {', '.join(sorted(arrays)) or 'nothing'})")
    robot = robot or load_robot(scenario.robot, scenario.package_dirs, scenario.joints)
    return make_motion(robot, arrays["t"], arrays["q"], arrays["q_ref"],
                       label=str(Path(run_dir) / "trajectory.npz"))


def motion_from_result(result: RunResult, robot: Robot | None = None) -> Motion:
    """The motion of a finished run (``robot`` defaults to the scenario's robot)."""
    s = result.scenario
    robot = robot or load_robot(s.robot, s.package_dirs, s.joints)
    tr = result.trajectory
    return make_motion(robot, tr.t, tr.q, tr.q_ref, label=f"{s.robot} · {s.controller}")


def frame_indices(t: np.ndarray, speed: float = 1.0, fps: float = DEFAULT_FPS) -> np.ndarray:
    """Indices of the samples shown when ``t`` (s) is played at ``speed`` × real time, ``fps``
    frames per second: the sample nearest each frame time, first and last sample included,
    no index repeated.

    Returns:
        ``(F,)`` increasing int indices into ``t``.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise MotionError(f"speed {speed!r} must be a positive finite number (1 = real time)")
    if not (math.isfinite(fps) and fps > 0):
        raise MotionError(f"fps {fps!r} must be a positive finite number")
    t = np.asarray(t, dtype=float)
    if t.size <= 1:
        return np.zeros(t.size, dtype=int)
    step = speed / fps  # simulated seconds between two frames
    n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    wanted = t[0] + step * np.arange(n)
    idx = np.clip(np.searchsorted(t, wanted), 0, t.size - 1)
    prev = np.clip(idx - 1, 0, t.size - 1)
    idx = np.where(np.abs(t[prev] - wanted) <= np.abs(t[idx] - wanted), prev, idx)
    idx = np.unique(np.append(idx, t.size - 1))
    return idx
