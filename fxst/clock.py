"""The loop's clock: plant steps, control ticks and RK4 stage times.

One plant step is ``dt`` (s); the control period is ``T_c = m dt`` for a whole ``m ≥ 1``; the
horizon is ``n_ticks`` control periods. Stage times are indexed by half steps: stage ``h`` is at
``t = h · dt/2`` (s), so plant step ``i`` has its RK4 stages at ``h = 2i`` (start), ``2i + 1``
(both mid-points) and ``2i + 2`` (end), and control tick ``k`` is at ``h = 2 k m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.errors import ScenarioError

__all__ = ["Clock", "steps_per_period", "control_ticks"]


def steps_per_period(dt: float, control_period: float) -> int:
    """The whole ``m`` with ``control_period = m · dt``; ScenarioError when there is none."""
    if not (math.isfinite(dt) and dt > 0):
        raise ScenarioError(f"plant step dt={dt!r} must be a positive number of seconds")
    if not (math.isfinite(control_period) and control_period > 0):
        raise ScenarioError(f"control period {control_period!r} must be a positive number of "
                            "seconds")
    m = int(round(control_period / dt))
    if m < 1 or abs(m * dt - control_period) > 1e-9 * control_period:
        raise ScenarioError(f"control period {control_period:g} s is not a whole multiple of "
                            f"the plant step {dt:g} s")
    return m


def control_ticks(duration: float, control_period: float) -> int:
    """The number of control periods in ``duration`` (s); ScenarioError unless it is whole."""
    if not (math.isfinite(duration) and duration > 0):
        raise ScenarioError(f"duration {duration!r} must be a positive number of seconds")
    n = int(round(duration / control_period))
    if n < 1 or abs(n * control_period - duration) > 1e-9 * max(duration, 1.0):
        raise ScenarioError(f"duration {duration!r} s must be a positive whole multiple of the "
                            f"control period {control_period:g} s")
    return n


@dataclass(frozen=True)
class Clock:
    """Plant step ``dt`` (s), ``m`` plant steps per control period, ``n_ticks`` periods.

    The loop visits control ticks ``k = 0 … n_ticks`` (``n_ticks + 1`` of them, the last one
    only measured) and plant steps ``i = 0 … n_ticks·m − 1``.
    """

    dt: float
    m: int
    n_ticks: int

    @classmethod
    def of(cls, dt: float, control_period: float, duration: float) -> Clock:
        """The clock of a run, checked (ScenarioError names a bad value)."""
        m = steps_per_period(dt, control_period)
        return cls(float(dt), m, control_ticks(duration, control_period))

    @property
    def control_period(self) -> float:
        """``T_c = m dt`` (s)."""
        return self.m * self.dt

    @property
    def n_steps(self) -> int:
        """Plant steps in the horizon."""
        return self.n_ticks * self.m

    @property
    def n_stages(self) -> int:
        """Stage times in the horizon, ``2 n_steps + 1`` (both ends included)."""
        return 2 * self.n_steps + 1

    def stage_times(self, lo: int, hi: int) -> np.ndarray:
        """Times (s) of the stages ``h = lo … hi − 1``: ``h · dt/2``, ``(hi − lo,)``."""
        return np.arange(lo, hi) * (self.dt / 2.0)

    def stage_time(self, h: int) -> float:
        """Time (s) of stage ``h``; equal to ``stage_times(h, h + 1)[0]``."""
        return float(h * (self.dt / 2.0))

    def tick_stage(self, k: int) -> int:
        """The stage index of control tick ``k``."""
        return 2 * k * self.m
