"""Pairwise verdicts between the entries of a board: the probability of improvement, the
paired difference of suite scores with its interval, its Holm-corrected decision, and
ranks that agree with those decisions.

- :func:`probability_of_improvement` (rliable's, Agarwal et al. 2021): per task,
  ``P(X < Y) = (1 / (n m)) Σ_i Σ_j [x_i < y_j] + ½ [x_i = y_j]`` over the runs of X and Y
  (lower cost is better; failed runs are ``+inf``: worse than any success, two failures tie),
  averaged over the tasks both ran;
- :func:`paired_differences`: ``S_X − S_Y`` and its percentile interval from the SAME
  bootstrap resamples (paired: common states and plants);
- :func:`pairwise_p_values`, :func:`holm_significant`, :func:`significantly_better`: a
  two-sided bootstrap p-value per pair, Holm-corrected over every pair at ``α`` =
  :data:`ALPHA`;
- :func:`holm_ranks`: entries sorted by point score, cut into tiers only where every entry
  above is significantly better than every entry below; rank = 1 + the entries in better
  tiers (so a better rank always agrees with the pairwise table, and there is a rank 1).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fxst.bench.verdict.aggregate import percentile_interval

__all__ = ["ALPHA", "probability_of_improvement", "paired_differences", "pairwise_p_values",
           "holm_significant", "significantly_better", "holm_ranks", "rank_labels",
           "rank_rule"]

#: the family-wise error level of the pairwise decisions (Holm over every pair)
ALPHA = 0.05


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


def pairwise_p_values(samples: np.ndarray) -> np.ndarray:
    """``P[x, y]``: the two-sided bootstrap p-value of ``S_x − S_y = 0``,
    ``min(1, 2 · min(frac(d* ≤ 0), frac(d* ≥ 0)))`` over the paired resamples ``d*`` of the
    difference (NaN resamples left out; NaN where none is; the diagonal 1).

    Args:
        samples: ``(E, B)`` suite-score samples, the same resamples for every entry.
    """
    s = np.asarray(samples, dtype=float)
    d = s[:, None, :] - s[None, :, :]  # (E, E, B)
    ok = ~np.isnan(d)
    n = ok.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        le = np.where(ok, d <= 0, False).sum(axis=-1) / np.maximum(n, 1)
        ge = np.where(ok, d >= 0, False).sum(axis=-1) / np.maximum(n, 1)
    p = np.minimum(1.0, 2.0 * np.minimum(le, ge))
    p = np.where(n > 0, p, np.nan)
    np.fill_diagonal(p, 1.0)
    return p


def holm_significant(p_values: np.ndarray, alpha: float = ALPHA) -> np.ndarray:
    """Holm's step-down decisions at family-wise level ``alpha`` over every unordered pair.

    Args:
        p_values: ``(E, E)`` symmetric p-values (:func:`pairwise_p_values`; NaN: untestable,
            never significant).

    Returns:
        ``(E, E)`` bool, symmetric, False on the diagonal: the pair's null hypothesis (equal
        suite scores) is rejected. The ``m = E(E−1)/2`` p-values are sorted ascending and the
        ``j``-th smallest (``j`` from 1) is rejected while every one up to it has
        ``p ≤ alpha / (m − j + 1)``.
    """
    p = np.asarray(p_values, dtype=float)
    n_e = p.shape[0]
    iu = np.triu_indices(n_e, k=1)
    pv = np.where(np.isnan(p[iu]), np.inf, p[iu])
    m = len(pv)
    order = np.argsort(pv, kind="stable")
    thresholds = alpha / (m - np.arange(m))
    passed = pv[order] <= thresholds
    n_reject = m if passed.all() else int(np.argmin(passed))
    rej = np.zeros(m, dtype=bool)
    rej[order[:n_reject]] = True
    out = np.zeros((n_e, n_e), dtype=bool)
    out[iu] = rej
    return out | out.T


def significantly_better(samples: np.ndarray, alpha: float = ALPHA
                         ) -> tuple[np.ndarray, np.ndarray]:
    """``better[x, y]``: ``x`` is Holm-significantly better than ``y``, and the p-values.

    ``better[x, y]`` holds when Holm rejects the pair at ``alpha`` (:func:`holm_significant`
    of :func:`pairwise_p_values`) and the percentile interval (level ``1 − alpha``) of
    ``S_x − S_y`` lies entirely above 0.

    Args:
        samples: ``(E, B)`` suite-score samples, the same resamples for every entry.

    Returns:
        ``better`` ``(E, E)`` bool, and ``p`` ``(E, E)``.
    """
    s = np.asarray(samples, dtype=float)
    p = pairwise_p_values(s)
    rej = holm_significant(p, alpha)
    lo, _ = percentile_interval(s[:, None, :] - s[None, :, :], 1.0 - alpha)
    with np.errstate(invalid="ignore"):
        better = rej & (np.nan_to_num(lo, nan=-np.inf) > 0)
    return better, p


def holm_ranks(suite: np.ndarray, better: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The order of the entries (best first by point score; NaN scores last) and their ranks.

    The entries sorted by point score are cut into tiers: a boundary goes between sorted
    positions ``p`` and ``p + 1`` only if every entry above it is significantly better
    (``better``) than every entry below it. An entry's rank is 1 + the number of entries in
    the tiers above its own, so the first tier has rank 1 (there always is a rank 1) and
    ``rank_x < rank_y`` implies ``better[x, y]``. Entries with a NaN score rank after every
    other, together.

    Args:
        suite: ``(E,)`` suite scores; better: ``(E, E)`` bool, ``better[x, y]``: x beats y
            (:func:`significantly_better`).

    Returns:
        ``order`` ``(E,)`` entry indices best first, and ``rank`` ``(E,)`` per entry.
    """
    s = np.asarray(suite, dtype=float)
    key = np.where(np.isnan(s), np.inf, -s)
    order = np.argsort(key, kind="stable")
    n_scored = int(np.sum(~np.isnan(s)))
    b = np.asarray(better, dtype=bool)[np.ix_(order, order)]  # sorted
    out = np.zeros(len(s), dtype=np.int64)
    start = 0
    for pos in range(n_scored):
        if pos > 0 and b[:pos, pos:n_scored].all():
            start = pos  # a boundary before sorted position pos
        out[order[pos]] = start + 1
    out[order[n_scored:]] = n_scored + 1
    return order, out


def rank_labels(rank: np.ndarray) -> list[str]:
    """``"2="`` for a rank shared by several entries, ``"3"`` otherwise."""
    r = [int(x) for x in rank]
    return [f"{x}=" if r.count(x) > 1 else str(x) for x in r]


def rank_rule(n_entries: int, alpha: float = ALPHA) -> str:
    """The ranking rule, as printed in the page's definitions (md, html, json)."""
    m = n_entries * (n_entries - 1) // 2
    return (f"entries sorted by suite score; a rank boundary between two consecutive entries "
            f"only where every entry above it is significantly better than every entry below "
            f"it: the bootstrap p-value p = min(1, 2·min(frac(d* ≤ 0), frac(d* ≥ 0))) of the "
            f"paired difference d* of suite scores is Holm-corrected over all {m} pairs at "
            f"α = {alpha:g}, and the {100 * (1 - alpha):g} % interval of the difference "
            f"excludes 0; rank = 1 + the number of entries in better tiers (\"2=\": shared); "
            f"there is always a rank 1")
