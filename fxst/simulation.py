"""Run a :class:`~fxst.scenario.Scenario`: one column of the engine, its trajectory and metrics."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fxst.engine import run_batch
from fxst.measures.metrics import Metrics
from fxst.robots.robot import Robot
from fxst.scenario import ResolvedRun, Scenario, resolve

__all__ = ["Trajectory", "RunResult", "simulate"]


@dataclass(frozen=True)
class Trajectory:
    """A recorded run: ``t`` ``(K,)`` in s and ``(K, n)`` arrays (``q``/``q_ref`` ``(K, nq)``).

    ``q, q_ref`` rad; ``v, v_ref, e`` rad/s and rad (``e = q ⊖ q_ref``); ``u`` N·m (the applied
    torque, without the disturbance); ``s`` rad/s (zeros where the controller has none);
    ``eta_hat`` and ``eta`` rad/s² (the observer's estimate, zeros where none, and the true
    lumped uncertainty). Every ``record_every``-th control tick.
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
    """A finished run: the resolved scenario, its trajectory and metrics, the wall time (s).

    The metrics are accumulated at every control tick, whatever ``record_every`` kept of the
    trajectory; a failed run's metrics are NaN.
    """

    scenario: Scenario
    trajectory: Trajectory
    metrics: Metrics
    wall_time_s: float

    @property
    def ok(self) -> bool:
        """True when the run did not fail."""
        return self.trajectory.ok


def simulate(scenario: Scenario | ResolvedRun | None = None, robot: Robot | None = None
             ) -> RunResult:
    """Simulate one scenario (default: the paper's section 5.1 with FixTC).

    Args:
        scenario: what to run (``None`` fields take the robot's defaults), or an already
            resolved run.
        robot: an already loaded robot (skips loading ``scenario.robot``).
    """
    run = scenario if isinstance(scenario, ResolvedRun) else resolve(
        scenario or Scenario(), robot, check_record=True)
    s = run.scenario
    t0 = time.perf_counter()
    res = run_batch(run, record_every=s.record_every)
    wall = time.perf_counter() - t0
    arr = {k: v[:, :, 0] for k, v in res.arrays.items()}
    traj = Trajectory(t=res.t, joint_names=run.robot.joint_names, failure=res.failure[0], **arr)
    return RunResult(s, traj, res.metrics[0], wall)
