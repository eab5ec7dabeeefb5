"""Scores: per run (from the run's :class:`fxst.metrics.Metrics`, accumulated at every control
tick), per task (interquartile mean with a bootstrap
95 % CI, failure rate, CVaR of the worst 10 %), normalised between two reference controllers,
over the suite (mean of the task scores, stratified-bootstrap CI), and robustness margins.

Per run (all on the error norm ``‖e(t)‖₂`` over ``[0, T]``, ``T`` the run's duration):

- ``iae_norm_rad_s`` ``∫‖e‖dt``, ``ise_norm_rad2_s`` ``∫‖e‖²dt``, ``itae_norm_rad_s2``
  ``∫t‖e‖dt``, ``rmse_norm_rad`` (RMS of ``‖e‖`` over the control ticks): the Metrics fields;
- ``settling_time_s``: ``max_i convergence_time_s_i`` with the suite's tolerance (inf: not
  settled); ``peak_torque_Nm`` ``max_i``; ``energy_N2m2s`` ``Σ_i ∫u_i²dt``;
- ``total_variation_Nm``: ``Σ_i total_variation_Nm_i`` (``Σ|Δu|`` at the control period);
- failure kind: ``diverged`` (the state left ``v_max`` or became non-finite), ``controller``
  (it raised, or returned a bad torque), ``lost`` (saturated and lost: with torques clipped at
  the effort limits, ``max_i accuracy_rad_i`` over the final window above ``lost_band_rad``),
  or "".

The *cost* ranked is the suite's ``primary`` score; a failed run costs
``max(its value, 2 ‖e(0)‖ T)`` (twice the IAE of holding the initial error for the whole run;
NaN values count as 0 there), so failures weigh, finitely. Task score:
``100 (J_worst − J) / (J_worst − J_best)`` with ``J`` the IQM of the costs, ``J_best`` /
``J_worst`` those of the two reference controllers on the same task (100 = ``ctc``, 0 = PD +
gravity by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from fxst.metrics import Metrics

__all__ = ["RUN_SCORES", "PRIMARY_COSTS", "run_scores", "failure_kind", "run_cost", "iqm",
           "cvar", "TaskStats", "task_stats", "normalise", "SuiteScore", "suite_score",
           "margin"]

#: per-run scores, lower is better, with their units
RUN_SCORES = {
    "iae_norm_rad_s": "∫‖e‖dt (rad·s)", "ise_norm_rad2_s": "∫‖e‖²dt (rad²·s)",
    "itae_norm_rad_s2": "∫t‖e‖dt (rad·s²)", "rmse_norm_rad": "RMS of ‖e‖ over the ticks (rad)",
    "settling_time_s": "max_i settling time (s)", "peak_torque_Nm": "max_i |u_i| (N·m)",
    "energy_N2m2s": "Σ_i ∫u_i²dt (N²·m²·s)", "total_variation_Nm": "Σ_i Σ|Δu_i| (N·m)",
}
#: the scores a suite may rank by (``primary``)
PRIMARY_COSTS = ("iae_norm_rad_s", "ise_norm_rad2_s", "itae_norm_rad_s2", "rmse_norm_rad")
CVAR_FRACTION = 0.10


def run_scores(metrics: Metrics) -> dict[str, float]:
    """The per-run scores of :data:`RUN_SCORES` from a run's metrics (NaN for a failed run)."""
    out = {name: float(getattr(metrics, name)) for name in PRIMARY_COSTS}
    out["settling_time_s"] = float(np.max(metrics.convergence_time_s))
    out["peak_torque_Nm"] = float(np.max(metrics.peak_torque_Nm))
    out["energy_N2m2s"] = float(np.sum(metrics.energy_N2m2s))
    out["total_variation_Nm"] = float(np.sum(metrics.total_variation_Nm))
    return out


def failure_kind(failure: str, metrics: Metrics, lost_band_rad: float) -> str:
    """``"diverged"``, ``"controller"``, ``"lost"`` (saturated runs only) or "" (see the module
    docstring)."""
    if failure:
        return "controller" if failure.startswith("controller") else "diverged"
    if metrics.saturated_time_s is None:
        return ""  # without saturation a large final error is a cost, not a failure
    acc = np.asarray(metrics.accuracy_rad, dtype=float)
    if not np.isfinite(acc).all() or acc.max() > lost_band_rad:
        return "lost"
    return ""


def run_cost(value: float, failed: bool, e0_norm_rad: float, duration_s: float) -> float:
    """The cost ranked: ``value``, or for a failed run ``max(value, 2 ‖e0‖ T)``."""
    if not failed:
        return float(value)
    v = float(value) if np.isfinite(value) else 0.0
    return max(v, 2.0 * float(e0_norm_rad) * float(duration_s))


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean (the mean of the middle 50 %; ``scipy.stats.trim_mean(x, 0.25)``)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def cvar(x: np.ndarray, fraction: float = CVAR_FRACTION) -> float:
    """Mean of the worst (largest) ``ceil(fraction · n)`` costs."""
    s = np.sort(np.asarray(x, dtype=float))[::-1]
    k = max(1, math.ceil(fraction * len(s)))
    return float(s[:k].mean())


@dataclass(frozen=True)
class TaskStats:
    """One controller on one task: IQM of the cost and its 95 % bootstrap CI, failure and
    converged fractions, CVaR of the worst 10 % (cost units), the number of runs."""

    iqm: float
    ci_low: float
    ci_high: float
    failure_rate: float
    converged_rate: float
    cvar10: float
    n: int


def _bootstrap(samples: list[np.ndarray], statistic, resamples: int, seed: int
               ) -> tuple[float, float]:
    if all(np.ptp(s) == 0 for s in samples):  # degenerate: every resample is the estimate
        v = float(statistic(*[s[None, :] for s in samples], axis=-1)[0])
        return v, v
    res = stats.bootstrap(samples, statistic, n_resamples=resamples, vectorized=True,
                          paired=False, confidence_level=0.95, method="percentile",
                          random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def task_stats(costs: np.ndarray, failed: np.ndarray, converged: np.ndarray, *,
               resamples: int, seed: int) -> TaskStats:
    """Statistics of one task's runs; ``costs`` ``(n,)``, ``failed``/``converged`` bools."""
    c = np.asarray(costs, dtype=float)
    lo, hi = _bootstrap([c], lambda x, axis: iqm(x, axis), resamples, seed)
    return TaskStats(float(iqm(c)), lo, hi, float(np.mean(failed)), float(np.mean(converged)),
                     cvar(c), len(c))


def normalise(j: float, j_best: float, j_worst: float) -> float:
    """``100 (J_worst − J) / (J_worst − J_best)``; NaN when the references tie."""
    span = j_worst - j_best
    if not np.isfinite(span) or span == 0:
        return math.nan
    return 100.0 * (j_worst - j) / span


@dataclass(frozen=True)
class SuiteScore:
    """Mean normalised task score over the scored tasks, its 95 % stratified-bootstrap CI
    (states resampled within each task), and the tasks counted."""

    score: float
    ci_low: float
    ci_high: float
    n_tasks: int


def suite_score(task_costs: list[np.ndarray], refs: list[tuple[float, float]], *,
                resamples: int, seed: int) -> SuiteScore:
    """Suite score from each task's costs and its ``(J_best, J_worst)`` reference IQMs (fixed
    at their point estimates); tasks whose references tie are left out."""
    keep = [(c, r) for c, r in zip(task_costs, refs, strict=True)
            if np.isfinite(r[1] - r[0]) and r[1] != r[0]]
    if not keep:
        return SuiteScore(math.nan, math.nan, math.nan, 0)
    samples = [np.asarray(c, dtype=float) for c, _ in keep]
    best = np.array([r[0] for _, r in keep])
    worst = np.array([r[1] for _, r in keep])

    def statistic(*xs: np.ndarray, axis: int = -1) -> np.ndarray:
        j = np.stack([iqm(x, axis=axis) for x in xs])  # (tasks, ...)
        shape = (-1,) + (1,) * (j.ndim - 1)
        return (100.0 * (worst.reshape(shape) - j) / (worst - best).reshape(shape)).mean(axis=0)

    point = float(statistic(*[s[None, :] for s in samples])[0])
    lo, hi = _bootstrap(samples, statistic, resamples, seed)
    return SuiteScore(point, lo, hi, len(samples))


def margin(factors: list[float], converged_rates: list[float], needed: float) -> float:
    """The largest factor such that it and every smaller one have ``converged ≥ needed``
    (0 if even the smallest fails)."""
    best = 0.0
    for f, r in sorted(zip(factors, converged_rates, strict=True)):
        if r + 1e-12 < needed:
            break
        best = f
    return best
