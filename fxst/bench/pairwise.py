"""Pairwise verdicts between the entries of a board: the probability of improvement, the
paired difference of suite scores with its interval, and ranks that tie when that interval
contains 0.

- :func:`probability_of_improvement` (rliable's, Agarwal et al. 2021): per task,
  ``P(X < Y) = (1 / (n m)) Σ_i Σ_j [x_i < y_j] + ½ [x_i = y_j]`` over the runs of X and Y
  (lower cost is better; failed runs are ``+inf``: worse than any success, two failures tie),
  averaged over the tasks both ran;
- :func:`paired_differences`: ``S_X − S_Y`` and its percentile interval from the SAME
  bootstrap resamples (paired: common states and plants);
- :func:`tied_ranks`: rank = 1 + the number of entries whose difference to it is above 0
  with 95 % confidence (interval entirely above 0), made non-decreasing down the ordering.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fxst.bench.aggregate import percentile_interval

__all__ = ["probability_of_improvement", "paired_differences", "tied_ranks", "rank_labels"]


def probability_of_improvement(costs: Sequence[np.ndarray]) -> np.ndarray:
    """``P[x, y]``: the probability that a run of entry ``x`` costs less than one of ``y``.

    Args:
        costs: per task, ``(E, m_t)`` costs (``+inf`` failed, NaN missing).

    Returns:
        ``(E, E)``, NaN where two entries share no task; the diagonal is 0.5.
    """
    n_e = costs[0].shape[0] if costs else 0
    total = np.zeros((n_e, n_e))
    count = np.zeros((n_e, n_e))
    for c in costs:
        c = np.asarray(c, dtype=float)
        valid = ~np.isnan(c)  # (E, m)
        x, y = c[:, None, :, None], c[None, :, None, :]  # (E, 1, m, 1), (1, E, 1, m)
        vx, vy = valid[:, None, :, None], valid[None, :, None, :]
        both = vx & vy
        with np.errstate(invalid="ignore"):
            win = np.where(both, (x < y) + 0.5 * (x == y), 0.0).sum(axis=(2, 3))
        pairs = both.sum(axis=(2, 3))
        ok = pairs > 0
        total += np.where(ok, win / np.maximum(pairs, 1), 0.0)
        count += ok
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def paired_differences(suite: np.ndarray, samples: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``D[x, y] = S_x − S_y`` with its interval over the paired resamples.

    Args:
        suite: ``(E,)`` suite scores; samples: ``(E, B)`` their bootstrap samples (the same
            resamples for every entry).

    Returns:
        ``(E, E)`` point, low, high (``low ≤ high``).
    """
    d = suite[:, None] - suite[None, :]
    lo, hi = percentile_interval(samples[:, None, :] - samples[None, :, :])
    return d, lo, hi


def tied_ranks(suite: np.ndarray, diff_low: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The order of the entries (best first; NaN scores last) and their ranks.

    Args:
        suite: ``(E,)`` suite scores; diff_low: ``(E, E)`` the lower ends of the intervals of
            ``S_x − S_y``.

    Returns:
        ``order`` ``(E,)`` entry indices best first, and ``rank`` ``(E,)`` per entry:
        1 + the number of entries ``y`` with ``low(S_y − S_x) > 0``, made non-decreasing along
        ``order``; entries with a NaN score rank after every other.
    """
    s = np.asarray(suite, dtype=float)
    key = np.where(np.isnan(s), np.inf, -s)
    order = np.argsort(key, kind="stable")
    with np.errstate(invalid="ignore"):
        better = np.nan_to_num(diff_low, nan=-np.inf) > 0  # better[y, x]: y beats x
    rank = 1 + better.sum(axis=0)
    out = np.zeros(len(s), dtype=np.int64)
    last = 0
    n_scored = int(np.sum(~np.isnan(s)))
    for pos, e in enumerate(order):
        r = int(rank[e]) if pos < n_scored else n_scored + 1
        last = max(last, r)
        out[e] = last
    return order, out


def rank_labels(rank: np.ndarray) -> list[str]:
    """``"2="`` for a rank shared by several entries, ``"3"`` otherwise."""
    r = [int(x) for x in rank]
    return [f"{x}=" if r.count(x) > 1 else str(x) for x in r]
