"""Aggregates over tasks and their intervals: pure functions of runs × tasks cost matrices
(in the manner of rliable's ``metrics.py``/``library.py``), vectorised over entries (the
controllers of the board) and bootstrap resamples.

- suite score: the plain mean over tasks of the task scores
  (:func:`fxst.bench.verdict.scores.task_score`), :func:`suite_scores`: no task is trimmed, so a
  wholly failed task always costs its share (robustness to one extreme task comes from the
  bounded run score); :func:`board_score` is the same aggregate of one entry's costs (what the
  tuned track optimises on its training tasks);
- intervals: a paired, stratified, rescaled bootstrap (:func:`resampling_units`,
  :func:`bootstrap_scores`). Within each task (the stratum) the independent units are
  resampled with replacement: the plant draws where the task has ≥ 2 of them (every state of a
  drawn plant comes with it), else the runs (initial states). The SAME resampled units are
  applied to every entry of the board (differences between entries are paired: common random
  numbers). Each task's bootstrap deviation ``T*_t − T_t`` is multiplied by
  ``sqrt(n_t / (n_t − 1))`` (``n_t`` units; 0 with one unit), the bootstrap's small-sample bias
  of the variance undone, before the suite sample ``S* = S + mean_t(deviation)`` is formed;
- percentile 95 % intervals (:func:`percentile_interval`: ``low ≤ high`` always);
- each task's influence: :func:`leave_one_task_out`;
- the distribution of an entry's run scores: :func:`performance_profile`.

Costs are unit-free (:func:`fxst.measures.cost.run_cost`), ``+inf`` for a failed run and NaN for a
run that is missing (not run, or an infrastructure failure: never scored).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fxst.bench.verdict.scores import COST_FLOOR, run_log_scores, task_score

__all__ = ["CONFIDENCE", "BootstrapScores", "resampling_units", "unit_indices",
           "suite_scores", "board_score", "percentile_interval", "leave_one_task_out",
           "performance_profile", "bootstrap_scores"]

#: the confidence level of every interval on the board
CONFIDENCE = 0.95


def resampling_units(groups: np.ndarray) -> np.ndarray:
    """The independent unit of each of one task's ``m`` run slots.

    Args:
        groups: ``(m,)`` the plant draw of each run slot.

    Returns:
        ``(m,)`` int unit ids ``0..n−1``: the plant draw (in order of first appearance) when
        the slots span ≥ 2 plant draws, else the slot itself (each run its own unit).
    """
    g = np.asarray(groups)
    _, first, inv = np.unique(g, return_index=True, return_inverse=True)
    if len(first) >= 2:
        rank = np.argsort(np.argsort(first))  # ids in order of first appearance
        return rank[inv.reshape(-1)].astype(np.int64)
    return np.arange(len(g), dtype=np.int64)


def unit_indices(n_units: int, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """``(B, n)`` units drawn uniformly with replacement (``B`` = ``resamples``), from
    ``rng`` (drawn from in a fixed order: deterministic)."""
    if n_units == 0:
        return np.zeros((resamples, 0), dtype=np.int64)
    return rng.integers(0, n_units, size=(resamples, n_units)).astype(np.int64)


def suite_scores(task_scores: np.ndarray) -> np.ndarray:
    """Suite scores: the mean over the last axis (tasks) of ``task_scores`` ``(..., T)``, NaN
    (missing) tasks left out; NaN where no task is."""
    ts = np.asarray(task_scores, dtype=float)
    n = np.sum(~np.isnan(ts), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.nansum(ts, axis=-1) / np.maximum(n, 1), np.nan)


def board_score(costs: Sequence[np.ndarray]) -> float:
    """One entry's suite score from its runs: :func:`suite_scores` of the task scores.

    Args:
        costs: per task, ``(m_t,)`` unit-free run costs (``+inf`` failed, NaN missing).

    Returns:
        The mean over tasks of :func:`fxst.bench.verdict.scores.task_score` (higher is better; NaN
        when no task has a run).
    """
    if not costs:
        return math.nan
    return float(suite_scores(np.array([float(task_score(np.asarray(c, dtype=float)))
                                        for c in costs])))


def percentile_interval(samples: np.ndarray, confidence: float = CONFIDENCE
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The percentile interval over the last axis (resamples) of ``samples``; NaN resamples
    are left out. ``low ≤ high`` always (quantiles are monotone); the point estimate is not
    guaranteed to lie inside."""
    a = (1.0 - confidence) / 2.0
    s = np.asarray(samples, dtype=float)
    ok = ~np.isnan(s).all(axis=-1)
    lo = np.full(s.shape[:-1], np.nan)
    hi = np.full(s.shape[:-1], np.nan)
    if ok.any():
        q = np.nanquantile(s[ok], [a, 1.0 - a], axis=-1)
        lo[ok], hi[ok] = q[0], q[1]
    return lo, hi


def leave_one_task_out(task_scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each entry's largest change of suite score when any one task is removed.

    Args:
        task_scores: ``(E, T)``.

    Returns:
        ``(E,)`` the largest ``|S − S_without_t|`` over tasks ``t`` (0 with fewer than two
        tasks), and ``(E,)`` the index of that task (−1 if none).
    """
    ts = np.asarray(task_scores, dtype=float)
    n_e, n_t = ts.shape
    full = suite_scores(ts)
    if n_t < 2:
        return np.zeros(n_e), np.full(n_e, -1)
    keep = ~np.eye(n_t, dtype=bool)  # (T, T): row t keeps every task but t
    without = suite_scores(np.stack([ts[:, k] for k in keep], axis=1))  # (E, T)
    change = np.abs(without - full[:, None])
    change = np.where(np.isnan(change), -np.inf, change)
    which = np.argmax(change, axis=1)
    best = change[np.arange(n_e), which]
    return np.where(np.isfinite(best), best, 0.0), np.where(np.isfinite(best), which, -1)


def performance_profile(run_scores: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The performance profile of one entry's run scores: for each threshold of ``tau``
    ``(K,)`` the fraction of its runs ``run_scores`` ``(N,)`` (scores ``r``, failed runs at
    ``−2L``; ``N ≥ 1``) that score above it, ``(K,)``."""
    return np.array([(run_scores > x).mean() for x in tau])


@dataclass(frozen=True)
class BootstrapScores:
    """The scores of ``E`` entries on ``T`` tasks, with their bootstrap samples (``B``).

    Attributes:
        task: ``(E, T)`` task scores (NaN: the entry has no run of the task).
        task_samples: ``(E, T, B)`` (each task's deviation rescaled, module docstring).
        suite: ``(E,)`` suite scores; ``suite_samples`` ``(E, B)``.
        gm_cost: ``(E, T)`` geometric mean of the successful runs' costs (unit-free; NaN:
            none succeeded); ``gm_cost_samples`` ``(E, T, B)``.
        success: ``(E, T)`` fraction of the scored runs that succeeded.
        n_runs: ``(E, T)`` runs scored (missing ones excluded).
        n_units: ``(T,)`` the independent units resampled per task (plant draws or runs).
    """

    task: np.ndarray
    task_samples: np.ndarray
    suite: np.ndarray
    suite_samples: np.ndarray
    gm_cost: np.ndarray
    gm_cost_samples: np.ndarray
    success: np.ndarray
    n_runs: np.ndarray
    n_units: np.ndarray


def _unit_sums(values: np.ndarray, units: np.ndarray, n_units: int) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """Per entry and unit: the sum of the non-NaN ``values`` ``(E, m)`` and their count."""
    ok = ~np.isnan(values)
    onehot = (units[:, None] == np.arange(n_units)[None, :]).astype(float)  # (m, n)
    return (np.einsum("em,mn->en", np.where(ok, values, 0.0), onehot),
            np.einsum("em,mn->en", ok.astype(float), onehot))


def _multiplicities(idx: np.ndarray, n_units: int) -> np.ndarray:
    """``(B, n)``: how many times each unit is drawn in each resample ``idx`` ``(B, n)``."""
    w = np.zeros((idx.shape[0], n_units))
    np.add.at(w, (np.arange(idx.shape[0])[:, None], idx), 1.0)
    return w


def _resampled_mean(sums: np.ndarray, counts: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``(E, B)``: the mean over the runs of the resampled units (``weights`` ``(B, n)``, the
    multiplicity of each unit in each resample)."""
    s = np.einsum("en,bn->eb", sums, weights)  # no BLAS: the same sums on any thread count
    if (counts == counts[:1]).all():  # every entry has the same runs (the usual case)
        k = np.einsum("n,bn->b", counts[0], weights)[None, :]
    else:
        k = np.einsum("en,bn->eb", counts, weights)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(k > 0, s / np.maximum(k, 1), np.nan)


def _rescaled(point: np.ndarray, samples: np.ndarray, n_units: int) -> np.ndarray:
    """``point + sqrt(n/(n−1)) · (samples − point)`` (``point`` where a resample is NaN; the
    point alone with one unit)."""
    if n_units < 2:
        return np.repeat(point[:, None], samples.shape[1], axis=1)
    dev = samples - point[:, None]
    dev[np.isnan(dev)] = 0.0
    return point[:, None] + math.sqrt(n_units / (n_units - 1)) * dev


def bootstrap_scores(costs: Sequence[np.ndarray], groups: Sequence[np.ndarray], *,
                     resamples: int, seed: int, per_task: bool = True,
                     n_entries: int | None = None) -> BootstrapScores:
    """Task and suite scores of every entry with their paired, stratified bootstrap samples
    (the design of the module docstring).

    Args:
        costs: per task ``t``, ``(E, m_t)`` unit-free costs of every entry on the task's run
            slots (``+inf`` failed, NaN missing), the slots the same (plant draw, state) for
            every entry.
        groups: per task, ``(m_t,)`` the plant draw of each slot.
        resamples: ``B`` ≥ 1; seed: the bootstrap's seed (tasks drawn in order).
        per_task: also keep the per-task samples (``task_samples``, ``gm_cost_samples``);
            without, they are ``(E, T, 0)`` and only the suite samples are formed (the same
            numbers: the same resamples).
        n_entries: ``E`` (needed when there is no task: a board of unscored tasks only).
    """
    n_t = len(costs)
    n_e = np.asarray(costs[0]).shape[0] if n_t else (n_entries or 0)
    rng = np.random.default_rng(seed)
    shape = (n_e, n_t)
    task, gm, success, n_runs = (np.full(shape, np.nan) for _ in range(4))
    kept = resamples if per_task else 0
    task_s = np.full(shape + (kept,), np.nan)
    gm_s = np.full(shape + (kept,), np.nan)
    suite_sum = np.zeros((n_e, resamples))
    suite_n = np.zeros((n_e, 1))
    n_units = np.zeros(n_t, dtype=np.int64)
    for t, (c, grp) in enumerate(zip(costs, groups, strict=True)):
        c = np.asarray(c, dtype=float)
        units = resampling_units(grp)
        n = int(units.max()) + 1 if len(units) else 0
        n_units[t] = n
        w = _multiplicities(unit_indices(n, resamples, rng), n)  # (B, n)
        task[:, t] = task_score(c)
        ok = np.isfinite(c)
        logs = np.where(ok, np.log(np.maximum(np.where(ok, c, 1.0), COST_FLOOR)), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            log_gm = np.where(ok.any(axis=1), np.nansum(logs, axis=1)
                              / np.maximum(ok.sum(axis=1), 1), np.nan)
        gm[:, t] = np.exp(log_gm)
        valid = ~np.isnan(c)
        n_runs[:, t] = valid.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            success[:, t] = np.where(valid.any(axis=1), ok.sum(axis=1)
                                     / np.maximum(valid.sum(axis=1), 1), np.nan)
        if n == 0:
            continue
        sums, counts = _unit_sums(run_log_scores(c), units, n)
        ts = _rescaled(task[:, t], _resampled_mean(sums, counts, w), n)  # (E, B)
        has = ~np.isnan(task[:, t])  # NaN point: NaN samples, the task left out
        if has.all():
            suite_sum += ts
            suite_n += 1
        else:
            suite_sum[has] += ts[has]
            suite_n[has] += 1
        if per_task:
            task_s[:, t] = ts
            lsums, lcounts = _unit_sums(logs, units, n)
            gm_s[:, t] = np.exp(_rescaled(log_gm, _resampled_mean(lsums, lcounts, w), n))
    suite = suite_scores(task)
    with np.errstate(invalid="ignore", divide="ignore"):
        suite_s = np.where(suite_n > 0, suite_sum / np.maximum(suite_n, 1), np.nan)  # (E, B)
    return BootstrapScores(task, task_s, suite, suite_s, gm, gm_s, success, n_runs, n_units)
