"""The cost of one run, shared by ``fxst bench`` and ``fxst tune``: tracking plus effort, both
unit-free, so that more gain does not win by itself.

For a run of duration ``T`` (s) on ``nv`` joints with effort scales ``τ_max,i`` (N·m, the URDF
effort limits, or the robot's stated ones):

- tracking ``J_e = ∫‖e‖dt / (max(‖e(0)‖, e0_floor) T)`` — the IAE of the error norm over the
  IAE of holding the initial error for the whole run (1: no progress at all);
- effort ``J_u = (1 / (nv T)) Σ_i ∫ (u_i / τ_max,i)² dt`` — the mean squared fraction of the
  limit used (1: every joint at its limit for the whole run);
- total ``J = J_e + w J_u`` (``w`` the suite's ``effort_weight``).

A failed run has no cost of its own: its components are NaN and ``failed`` is True; every
score ranks it worse than any run that did not fail (:mod:`fxst.bench.verdict.scores`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.measures.metrics import Metrics

__all__ = ["RunCost", "run_cost", "converged", "E0_FLOOR_RAD", "DEFAULT_EFFORT_WEIGHT"]

#: the smallest initial error norm a tracking cost is normalised by (rad)
E0_FLOOR_RAD = 1e-2
#: ``w``: the effort term weighs as much as the tracking term (the bench suite's
#: ``effort_weight`` and ``fxst tune``'s ``--effort-weight`` default)
DEFAULT_EFFORT_WEIGHT = 1.0


def converged(metrics: Metrics, band_rad: float) -> bool:
    """The run ended within ``band_rad`` (rad) of the reference: ``max_i accuracy_rad_i`` over
    the final window finite and ``≤ band_rad``. A run that did not is a failure
    (``not_converged``) for the bench and for ``fxst tune``'s bench objective."""
    acc = np.asarray(metrics.accuracy_rad, dtype=float)
    return bool(np.isfinite(acc).all() and acc.max() <= band_rad)


@dataclass(frozen=True)
class RunCost:
    """One run's cost components (unit-free; NaN when ``failed``)."""

    tracking: float
    effort: float
    total: float
    failed: bool


def run_cost(metrics: Metrics, *, failed: bool, e0_norm_rad: float, duration_s: float,
             effort_scale_Nm: np.ndarray | tuple[float, ...], effort_weight: float
             ) -> RunCost:
    """The cost of one run from its metrics (see the module docstring).

    Args:
        metrics: the run's metrics (``iae_norm_rad_s``, ``energy_N2m2s`` per joint).
        failed: the run failed (any kind): NaN components.
        e0_norm_rad: ``‖e(0)‖₂`` (rad).
        duration_s: the run's horizon ``T`` (s).
        effort_scale_Nm: ``τ_max,i`` per joint ``(nv,)``, finite and > 0 (N·m).
        effort_weight: ``w`` (unit-free, ≥ 0).
    """
    if failed:
        return RunCost(math.nan, math.nan, math.nan, True)
    scale = np.asarray(effort_scale_Nm, dtype=float)
    if not (np.isfinite(scale).all() and (scale > 0).all()):
        raise ValueError(f"effort scales {scale.tolist()} must be finite and > 0 (N·m)")
    tracking = float(metrics.iae_norm_rad_s) / (max(float(e0_norm_rad), E0_FLOOR_RAD)
                                                * duration_s)
    energy = np.asarray(metrics.energy_N2m2s, dtype=float)
    effort = float(np.sum(energy / scale ** 2)) / (len(scale) * duration_s)
    return RunCost(tracking, effort, tracking + effort_weight * effort, False)
