"""Run a :class:`~fxst.scenario.Scenario`: the loop, its trajectory and metrics as results."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fxst.controllers.base import get_controller
from fxst.loop import run_loop
from fxst.metrics import Metrics, compute_metrics
from fxst.robot import Robot
from fxst.scenario import Scenario, resolve
from fxst.sensors import Measured

__all__ = ["Trajectory", "RunResult", "simulate"]


@dataclass(frozen=True)
class Trajectory:
    """A recorded run: ``t`` ``(K,)`` in s and ``(K, n)`` arrays (``q``/``q_ref`` ``(K, nq)``).

    ``q, q_ref`` rad; ``v, v_ref, e`` rad/s and rad (``e = q ⊖ q_ref``); ``u`` N·m (without
    the disturbance); ``s`` rad/s (zeros where the controller has none); ``eta_hat`` and ``eta``
    rad/s² (the observer's estimate, zeros where none, and the true lumped uncertainty).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    e: np.ndarray
    u: np.ndarray
    s: np.ndarray
    eta_hat: np.ndarray
    eta: np.ndarray
    joint_names: tuple[str, ...]
    failure: str = ""

    ARRAYS = ("t", "q", "v", "q_ref", "v_ref", "e", "u", "s", "eta_hat", "eta")

    @property
    def ok(self) -> bool:
        """True when the run did not fail."""
        return not self.failure

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name (what ``trajectory.npz`` holds)."""
        return {k: getattr(self, k) for k in self.ARRAYS}


@dataclass(frozen=True)
class RunResult:
    """A finished run: the resolved scenario, its trajectory and metrics, the wall time (s)."""

    scenario: Scenario
    trajectory: Trajectory
    metrics: Metrics
    wall_time_s: float

    @property
    def ok(self) -> bool:
        """True when the run did not fail."""
        return self.trajectory.ok


def simulate(scenario: Scenario | None = None, robot: Robot | None = None) -> RunResult:
    """Simulate one scenario (default: the paper's section 5.1 with FixTC).

    Args:
        scenario: what to run; ``None`` fields take the robot's defaults.
        robot: an already loaded robot (skips loading ``scenario.robot``).
    """
    run = resolve(scenario or Scenario(), robot)
    s, robot = run.scenario, run.robot
    controller = get_controller(s.controller)(**s.gains)
    if s.sensors is not None:
        controller = Measured(controller, s.sensors)
    t0 = time.perf_counter()
    raw = run_loop(robot.model, controller, s.reference, s.perturbation, s.disturbance,
                   np.array(s.x0)[:, None], np.array(s.v0)[:, None], s.duration_s, s.dt_s,
                   s.control_period_s, record_every=s.record_every, v_max=s.v_max_rad_s,
                   effort_limit=np.array(robot.model.effortLimit) if s.saturate else None)
    wall = time.perf_counter() - t0
    arr = {k: v[:, :, 0] for k, v in raw.arrays.items()}
    traj = Trajectory(t=raw.t, joint_names=robot.joint_names, failure=raw.failed[0], **arr)
    saturated = raw.saturated_s[:, 0] if raw.saturated_s is not None else None
    if len(traj.t) >= 2:
        metrics = compute_metrics(traj.t, traj.e, traj.u, s.convergence_tol_rad,
                                  s.accuracy_window_fraction, saturated)
    else:
        nan = tuple([float("nan")] * robot.nv)
        metrics = Metrics(nan, nan, nan, nan, nan, s.convergence_tol_rad,
                          s.accuracy_window_fraction)
    return RunResult(s, traj, metrics, wall)
