"""Scores: per run (from the run's :class:`fxst.measures.metrics.Metrics`, accumulated at every
control tick) and the task score of one controller on one task (the definitions of
:data:`SCORING_VERSION`); the aggregates over tasks and the bootstrap are in
:mod:`fxst.bench.verdict.aggregate`, the pairwise verdicts in :mod:`fxst.bench.verdict.pairwise`.

Per run (all on the error norm ``‖e(t)‖₂`` over ``[0, T]``, ``T`` the run's duration):

- ``iae_norm_rad_s`` ``∫‖e‖dt``, ``ise_norm_rad2_s`` ``∫‖e‖²dt``, ``itae_norm_rad_s2``
  ``∫t‖e‖dt``, ``rmse_norm_rad`` (RMS of ``‖e‖`` over the control ticks): the Metrics fields;
- ``settling_time_s``: ``max_i convergence_time_s_i`` with the suite's tolerance (inf: not
  settled); ``peak_torque_Nm`` ``max_i``; ``energy_N2m2s`` ``Σ_i ∫u_i²dt``;
- ``total_variation_Nm``: ``Σ_i total_variation_Nm_i`` (``Σ|Δu|`` at the control period).

Task score (version :data:`SCORING_VERSION`; docs/bench.md states the reasons): with ``c_k``
the unit-free cost of run ``k`` (:func:`fxst.measures.cost.run_cost`, ``+inf`` for a failed run) and
the fixed, reference-free cost scale ``C = NO_PROGRESS_COST = 1`` (the unit-free cost of holding
the initial error for the whole run, with no effort),

    r_k = clip(ln(C / c_k), −L, L)   (successful run),   r_k = FAIL_SCORE = −2L (failed),

and the task score is the mean of ``r_k`` over the task's runs (:func:`task_score`), failures
included: never trimmed. ``L`` = :data:`CLIP_L` = ln 100. A run's score depends on that run's
cost alone: no entry's score depends on another entry's runs (version 2 divided by the
reference controller's successful costs, a yardstick that moved with the reference's failures).
"""

from __future__ import annotations

import math

import numpy as np

from fxst.bench.tasks.suite import PRIMARY_COSTS
from fxst.bench.tasks.version import SCORING_VERSION  # the version of these definitions (hashed)
from fxst.measures.metrics import Metrics

__all__ = ["RUN_SCORES", "PRIMARY_COSTS", "SCORING_VERSION", "CLIP_L", "FAIL_SCORE",
           "NO_PROGRESS_COST", "COST_FLOOR", "run_scores", "iqm",
           "cvar", "geometric_mean", "run_log_scores", "task_score",
           "margin"]

#: a successful run's log score is clipped to [−CLIP_L, CLIP_L]: a cost 100× below or above
#: the no-progress cost is as good, or as bad, as a run can score
CLIP_L = math.log(100.0)
#: the score of a failed run: below anything a successful run can score
FAIL_SCORE = -2.0 * CLIP_L
#: the fixed cost scale of every run score: the unit-free cost of holding the initial error
#: for the whole run (no progress, no effort); a run at this cost scores 0
NO_PROGRESS_COST = 1.0
#: costs are floored here before taking logarithms (unit-free)
COST_FLOOR = 1e-9

#: per-run scores, lower is better, with their units
RUN_SCORES = {
    "iae_norm_rad_s": "∫‖e‖dt (rad·s)", "ise_norm_rad2_s": "∫‖e‖²dt (rad²·s)",
    "itae_norm_rad_s2": "∫t‖e‖dt (rad·s²)", "rmse_norm_rad": "RMS of ‖e‖ over the ticks (rad)",
    "settling_time_s": "max_i settling time (s)", "peak_torque_Nm": "max_i |u_i| (N·m)",
    "energy_N2m2s": "Σ_i ∫u_i²dt (N²·m²·s)", "total_variation_Nm": "Σ_i Σ|Δu_i| (N·m)",
}
CVAR_FRACTION = 0.10


def run_scores(metrics: Metrics) -> dict[str, float]:
    """The per-run scores of :data:`RUN_SCORES` from a run's metrics (NaN for a failed run)."""
    out = {name: float(getattr(metrics, name)) for name in PRIMARY_COSTS}
    out["settling_time_s"] = float(np.max(metrics.convergence_time_s))
    out["peak_torque_Nm"] = float(np.max(metrics.peak_torque_Nm))
    out["energy_N2m2s"] = float(np.sum(metrics.energy_N2m2s))
    out["total_variation_Nm"] = float(np.sum(metrics.total_variation_Nm))
    return out


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean along ``axis`` of the non-NaN values (the mean of the middle 50 %:
    ``int(n / 4)`` cut at each end, as ``scipy.stats.trim_mean(x, 0.25)``); NaN where no
    value is. ``+inf`` values rank last (trimmed away only while they are ≤ 25 %)."""
    a = np.moveaxis(np.asarray(x, dtype=float), axis, -1)
    srt = np.sort(a, axis=-1)  # NaN last
    n = np.sum(~np.isnan(srt), axis=-1)
    g = n // 4
    padded = np.concatenate([np.zeros(srt.shape[:-1] + (1,)), srt], axis=-1)
    finite = np.where(np.isfinite(padded), padded, 0.0)
    cs = np.cumsum(finite, axis=-1)
    infs = np.cumsum(np.isposinf(padded), axis=-1)
    hi, lo = (n - g)[..., None], g[..., None]
    total = (np.take_along_axis(cs, hi, -1) - np.take_along_axis(cs, lo, -1))[..., 0]
    n_inf: np.ndarray = (np.take_along_axis(infs, hi, -1)
                         - np.take_along_axis(infs, lo, -1))[..., 0]
    count = n - 2 * g
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n_inf > 0, np.inf, total / np.maximum(count, 1))
    return np.where(n > 0, out, np.nan)


def cvar(x: np.ndarray, fraction: float = CVAR_FRACTION) -> float:
    """Mean of the worst (largest) ``ceil(fraction · n)`` costs."""
    s = np.sort(np.asarray(x, dtype=float))[::-1]
    k = max(1, math.ceil(fraction * len(s)))
    return float(s[:k].mean())


def geometric_mean(costs: np.ndarray, axis: int = -1) -> np.ndarray:
    """Geometric mean along ``axis`` of the finite costs (each floored at
    :data:`COST_FLOOR`); NaN where none is finite. ``+inf`` (failed) and NaN (missing) are
    left out."""
    c = np.asarray(costs, dtype=float)
    ok = np.isfinite(c)
    logs = np.where(ok, np.log(np.maximum(np.where(ok, c, 1.0), COST_FLOOR)), 0.0)
    n = ok.sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.exp(logs.sum(axis=axis) / np.maximum(n, 1)), np.nan)


def run_log_scores(costs: np.ndarray) -> np.ndarray:
    """Per-run scores ``r_k`` (module docstring): ``costs`` any shape, unit-free (``+inf``
    failed, NaN missing: stays NaN); the same shape."""
    c = np.asarray(costs, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.clip(np.log(NO_PROGRESS_COST / np.maximum(c, COST_FLOOR)), -CLIP_L, CLIP_L)
    r = np.where(np.isposinf(c), FAIL_SCORE, r)
    return np.where(np.isnan(c), np.nan, r)


def task_score(costs: np.ndarray, axis: int = -1) -> np.ndarray:
    """The task score: the mean of :func:`run_log_scores` along ``axis`` (the runs), NaN
    (missing) runs left out; NaN where no run is. Bounded in [FAIL_SCORE, CLIP_L], and
    non-decreasing as any run's cost falls."""
    r = run_log_scores(costs)
    n = np.sum(~np.isnan(r), axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.nansum(r, axis=axis) / np.maximum(n, 1), np.nan)


def margin(factors: list[float], converged_rates: list[float], needed: float) -> float:
    """The largest factor such that it and every smaller one have ``converged ≥ needed``
    (0 if even the smallest fails)."""
    best = 0.0
    for f, r in sorted(zip(factors, converged_rates, strict=True)):
        if r + 1e-12 < needed:
            break
        best = f
    return best
