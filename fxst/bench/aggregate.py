"""Aggregates over tasks and their intervals: pure functions of runs × tasks cost matrices
(in the manner of rliable's ``metrics.py``/``library.py``), vectorised over entries (the
controllers of the board) and bootstrap resamples.

- suite score: the plain mean over tasks of the task scores
  (:func:`fxst.bench.scores.task_score`), :func:`suite_scores`: no task is trimmed, so a
  wholly failed task always costs its share (robustness to one extreme task comes from the
  bounded run score); :func:`board_score` is the same aggregate of one entry's costs (what the
  tuned track optimises on its training tasks);
- intervals: a two-level stratified, paired bootstrap (:func:`resample_indices`,
  :func:`bootstrap_scores`): within each task (the stratum) the plant draws are resampled, and
  within each the initial states; the SAME resampled (plant draw, state) indices are applied to
  every entry of the board (differences between entries are paired: common random numbers);
- percentile 95 % intervals (:func:`percentile_interval`: ``low ≤ high`` always);
- each task's influence: :func:`leave_one_task_out`.

Costs are unit-free (:func:`fxst.cost.run_cost`), ``+inf`` for a failed run and NaN for a run
that is missing (not run, or an infrastructure failure: never scored).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fxst.bench.scores import NO_PROGRESS_COST, iqm, task_score

__all__ = ["CONFIDENCE", "BootstrapScores", "resample_indices", "suite_scores", "board_score",
           "percentile_interval", "leave_one_task_out", "bootstrap_scores"]

#: the confidence level of every interval on the board
CONFIDENCE = 0.95


def resample_indices(groups: np.ndarray, resamples: int, rng: np.random.Generator
                     ) -> np.ndarray:
    """Two-level bootstrap indices of one task's ``m`` runs.

    Args:
        groups: ``(m,)`` the plant draw of each run slot, equal ids contiguous (the slots
            sorted by (plant draw, state)).
        resamples: ``B``.
        rng: the generator (drawn from in a fixed order: deterministic).

    Returns:
        ``(B, m)`` int indices into the slots: slot ``j`` of the ``g``-th plant draw's block
        takes a uniformly drawn state of a uniformly drawn plant draw (with replacement at both
        levels; the block sizes are those of the sample, exact when the draws are balanced).
    """
    g = np.asarray(groups)
    m = len(g)
    if m == 0:
        return np.zeros((resamples, 0), dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    sizes = np.diff(np.r_[starts, m])
    block = np.repeat(np.arange(len(starts)), sizes)  # (m,) which block each slot is in
    draws = rng.integers(0, len(starts), size=(resamples, len(starts)))  # (B, P)
    chosen = draws[:, block]  # (B, m): the plant draw slot j resamples from
    u = rng.random((resamples, m))
    return (starts[chosen] + np.floor(u * sizes[chosen]).astype(np.int64)).astype(np.int64)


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
        The mean over tasks of :func:`fxst.bench.scores.task_score` (higher is better; NaN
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


@dataclass(frozen=True)
class BootstrapScores:
    """The scores of ``E`` entries on ``T`` tasks, with their bootstrap samples (``B``).

    Attributes:
        task: ``(E, T)`` task scores (NaN: the entry has no run of the task).
        task_samples: ``(E, T, B)``.
        suite: ``(E,)`` suite scores; ``suite_samples`` ``(E, B)``.
        iqm_ok: ``(E, T)`` IQM of the successful runs' costs (unit-free; NaN: none);
            ``iqm_ok_samples`` ``(E, T, B)``.
        success: ``(E, T)`` fraction of the scored runs that succeeded.
        n_runs: ``(E, T)`` runs scored (missing ones excluded).
        g_ref: ``(E, T)`` the reference cost each entry was scored against.
    """

    task: np.ndarray
    task_samples: np.ndarray
    suite: np.ndarray
    suite_samples: np.ndarray
    iqm_ok: np.ndarray
    iqm_ok_samples: np.ndarray
    success: np.ndarray
    n_runs: np.ndarray
    g_ref: np.ndarray


def _ok(c: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(c), c, np.nan)


def bootstrap_scores(costs: Sequence[np.ndarray], groups: Sequence[np.ndarray],
                     ref_of: np.ndarray, *, resamples: int, seed: int) -> BootstrapScores:
    """Task and suite scores of every entry with their paired, stratified bootstrap samples.

    Args:
        costs: per task ``t``, ``(E, m_t)`` unit-free costs of every entry on the task's run
            slots (``+inf`` failed, NaN missing), the slots the same (plant draw, state) for
            every entry.
        groups: per task, ``(m_t,)`` the plant draw of each slot (contiguous, see
            :func:`resample_indices`).
        ref_of: ``(E,)`` the row (entry) of each entry's reference, −1 for none (then
            ``G_ref`` is :data:`fxst.bench.scores.NO_PROGRESS_COST`).
        resamples: ``B`` ≥ 1; seed: the bootstrap's seed (tasks drawn in order).
    """
    ref_of = np.asarray(ref_of, dtype=np.int64)
    n_e, n_t = len(ref_of), len(costs)
    rng = np.random.default_rng(seed)
    shape = (n_e, n_t)
    task, iqm_ok, success, n_runs, g_ref = (np.full(shape, np.nan) for _ in range(5))
    task_s = np.full(shape + (resamples,), np.nan)
    iqm_s = np.full(shape + (resamples,), np.nan)
    for t, (c, grp) in enumerate(zip(costs, groups, strict=True)):
        c = np.asarray(c, dtype=float)
        idx = resample_indices(grp, resamples, rng)  # (B, m)
        task[:, t] = task_score(c)
        g_ref[:, t] = NO_PROGRESS_COST
        iqm_ok[:, t] = iqm(_ok(c))
        valid = ~np.isnan(c)
        n_runs[:, t] = valid.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            success[:, t] = np.where(valid.any(axis=1), np.isfinite(c).sum(axis=1)
                                     / np.maximum(valid.sum(axis=1), 1), np.nan)
        if c.shape[1] == 0:
            continue
        cb = c[:, idx]  # (E, B, m)
        task_s[:, t] = task_score(cb)
        iqm_s[:, t] = iqm(_ok(cb))
    suite = suite_scores(task)
    suite_s = suite_scores(np.moveaxis(task_s, 2, 1))  # (E, B)
    return BootstrapScores(task, task_s, suite, suite_s, iqm_ok, iqm_s, success, n_runs,
                           g_ref)
