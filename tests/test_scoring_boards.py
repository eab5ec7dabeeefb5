"""The scoring rules of version 3 on synthetic boards whose right answers are known by hand
(issue 22): the intervals' coverage of a known true score (suite score and paired difference,
quick and full designs, with and without a plant effect), Holm ranks that agree with the
pairwise table, the twin that fails k of n tasks, monotonicity, and a reference whose failures
change nobody else's scores. docs/bench.md ("What the scoring rules do on synthetic boards")
prints what these tests find."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxst.bench.verdict.aggregate import (
    board_score,
    bootstrap_scores,
    percentile_interval,
    suite_scores,
)
from fxst.bench.verdict.pairwise import (
    holm_ranks,
    holm_significant,
    pairwise_p_values,
    rank_labels,
    significantly_better,
)
from fxst.bench.verdict.scores import CLIP_L, FAIL_SCORE, task_score

N_TASKS = 48
SIGMA_STATE = 0.3  # the spread of ln(cost) between the states of one plant draw


def synthetic_boards(rng: np.random.Generator, k: int, draws: int, states: int,
                     sigma_plant: float, shift: np.ndarray | None = None
                     ) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """``k`` independent boards of ``N_TASKS`` tasks, ``draws`` plant draws × ``states``
    states each, as ``k`` rows (entries) of one cost matrix per task; ``shift`` ``(T,)``:
    a second set of ``k`` rows, the same plants and states with ln(cost) lowered by
    ``shift[t]`` (a paired competitor). The run score is ``μ_t + plant + state`` with
    ``μ_t`` in [−1, 1] (never clipped: 6σ inside ±L), so the true suite score is
    ``mean(μ)``, and the competitor's true difference ``mean(shift)``.

    Returns:
        costs (per task ``(k or 2k, m)``), groups (per task ``(m,)``), and μ ``(T,)``.
    """
    mu = np.linspace(-1.0, 1.0, N_TASKS)
    m = draws * states
    grp = np.repeat(np.arange(draws), states)
    costs, groups = [], []
    for t in range(N_TASKS):
        plant = sigma_plant * rng.standard_normal((k, draws))
        r = mu[t] + plant[:, grp] + SIGMA_STATE * rng.standard_normal((k, m))
        if shift is not None:
            r = np.concatenate([r, r + shift[t] + 0.1 * rng.standard_normal((k, m))])
        costs.append(np.exp(-r))
        groups.append(grp)
    return costs, groups, mu


DESIGNS = [pytest.param(2, 2, 0.0, id="quick-2x2-no-plant-effect"),
           pytest.param(2, 2, 0.5, id="quick-2x2-plant-effect"),
           pytest.param(4, 4, 0.0, id="full-4x4-no-plant-effect"),
           pytest.param(4, 4, 0.5, id="full-4x4-plant-effect")]


def coverage(draws: int, states: int, sigma_plant: float, boards: int = 2000,
             batch: int = 250, resamples: int = 1000) -> tuple[float, float]:
    """The fraction of ``boards`` synthetic boards whose 95 % interval holds the true suite
    score of entry A, and the true paired difference ``S_A − S_B`` (one bootstrap per batch
    of boards, its own seed)."""
    rng = np.random.default_rng(100 * draws + int(10 * sigma_plant))
    shift = np.linspace(-0.3, 0.5, N_TASKS)
    hits_s = hits_d = 0
    for g in range(boards // batch):
        costs, groups, mu = synthetic_boards(rng, batch, draws, states, sigma_plant, shift)
        bs = bootstrap_scores(costs, groups, resamples=resamples, seed=g, per_task=False)
        lo, hi = percentile_interval(bs.suite_samples[:batch])
        hits_s += int(((lo <= mu.mean()) & (mu.mean() <= hi)).sum())
        lo, hi = percentile_interval(bs.suite_samples[:batch] - bs.suite_samples[batch:])
        true = -shift.mean()
        hits_d += int(((lo <= true) & (true <= hi)).sum())
    n = batch * (boards // batch)
    return hits_s / n, hits_d / n


@pytest.mark.parametrize(("draws", "states", "sigma_plant"), DESIGNS)
def test_intervals_cover_the_true_score_and_difference(draws, states, sigma_plant):
    """2000 boards of 48 tasks drawn afresh: the 95 % interval of the suite score holds the
    true score on 93–97 % of them (the old two-level bootstrap: 85 % accepted), and that of
    the paired difference of two entries (the same plants and states, B's ln-cost lower by a
    task-dependent shift) the true difference."""
    cov_s, cov_d = coverage(draws, states, sigma_plant)
    assert 0.93 <= cov_s <= 0.97, cov_s
    assert 0.93 <= cov_d <= 0.97, cov_d


def test_per_task_samples_do_not_change_the_suite_samples():
    rng = np.random.default_rng(1)
    costs, groups, _ = synthetic_boards(rng, 3, 2, 2, 0.5)
    costs[0][1, :] = np.nan  # an entry with no run of a task
    a = bootstrap_scores(costs, groups, resamples=50, seed=3)
    b = bootstrap_scores(costs, groups, resamples=50, seed=3, per_task=False)
    assert np.allclose(a.suite_samples, b.suite_samples, rtol=0, atol=1e-12)
    assert np.allclose(a.suite_samples, suite_scores(np.moveaxis(a.task_samples, 2, 1)),
                       rtol=0, atol=1e-12)
    assert b.task_samples.shape == (3, N_TASKS, 0)


# --- ranks --------------------------------------------------------------------------------------

def test_ranks_by_hand():
    """Points [1, 0.9, 0.8], only A–B significant: no boundary has every entry above better
    than every entry below, so all three share rank 1 (the old rule: 1, 2=, 2=). A lower
    entry significant over the top one: there is still a rank 1."""
    better = np.zeros((3, 3), bool)
    better[0, 1] = True
    _, rank = holm_ranks(np.array([1.0, 0.9, 0.8]), better)
    assert rank_labels(rank) == ["1=", "1=", "1="]
    better[0, 2] = True  # A beats B and C: A alone on top, B and C tie
    _, rank = holm_ranks(np.array([1.0, 0.9, 0.8]), better)
    assert rank_labels(rank) == ["1", "2=", "2="]
    better = np.zeros((2, 2), bool)
    better[1, 0] = True  # the lower entry "better" than the top one
    order, rank = holm_ranks(np.array([1.0, 0.9]), better)
    assert list(order) == [0, 1] and rank_labels(rank) == ["1=", "1="]


def test_holm_by_hand():
    """Holm over 3 pairs at 0.05: p = 0.01 ≤ 0.05/3 rejected, 0.03 ≤ 0.05/2 … no (0.03 >
    0.025): it and every larger p kept, though 0.03 < 0.05."""
    p = np.ones((3, 3))
    p[0, 1] = p[1, 0] = 0.01
    p[0, 2] = p[2, 0] = 0.03
    p[1, 2] = p[2, 1] = 0.04
    rej = holm_significant(p)
    assert rej[0, 1] and rej[1, 0] and not rej[0, 2] and not rej[1, 2] and not rej.diagonal().any()
    p[0, 2] = p[2, 0] = 0.02  # now ≤ 0.025, and then 0.04 ≤ 0.05
    assert holm_significant(p)[np.triu_indices(3, 1)].all()
    # bootstrap p-values: d* all > 0 → 0; half and half → 1
    s = np.array([[1.0, 2.0, 3.0, 4.0], [0.0, 0.5, 1.0, 1.5], [1.5, 0.0, 4.0, 1.0]])
    pv = pairwise_p_values(s)
    assert pv[0, 1] == 0.0 and pv[0, 2] == 1.0 and pv[1, 1] == 1.0


def test_ranks_agree_with_the_pairwise_table_on_random_boards():
    """Property over 60 random boards of 6 entries: rank_i < rank_k ⇒ i is Holm-significantly
    better than k and the percentile interval of S_i − S_k excludes 0; there is a rank 1."""
    rng = np.random.default_rng(3)
    seen_boundary = seen_tie = 0
    for b in range(60):
        n_e = 6
        level = rng.normal(0, 0.3, n_e)[:, None]
        costs = [np.exp(-(level + rng.normal(0, 0.3) + rng.normal(0, 0.8, (n_e, 4))))
                 for _ in range(12)]
        for c in costs:
            c[rng.random(c.shape) < 0.05] = np.inf
        bs = bootstrap_scores(costs, [np.array([0, 0, 1, 1])] * 12, resamples=400, seed=b)
        better, _ = significantly_better(bs.suite_samples)
        _, rank = holm_ranks(bs.suite, better)
        lo, hi = percentile_interval(bs.suite_samples[:, None] - bs.suite_samples[None, :])
        assert rank.min() == 1
        for i in range(n_e):
            for k in range(n_e):
                if rank[i] < rank[k]:
                    assert better[i, k] and lo[i, k] > 0
                    seen_boundary += 1
                elif i != k and rank[i] == rank[k]:
                    seen_tie += 1
    assert seen_boundary > 0 and seen_tie > 0  # both cases exercised


# --- the boards of issue 22 ----------------------------------------------------------------------

def _quick_entry(rng: np.random.Generator) -> tuple[list[np.ndarray], list[np.ndarray]]:
    costs = [np.exp(-(rng.normal(0, 0.5) + 0.3 * rng.standard_normal(4)))[None, :]
             for _ in range(N_TASKS)]
    return costs, [np.array([0, 0, 1, 1])] * N_TASKS


def test_twin_failing_k_of_n_tasks_ranks_strictly_below():
    """ctc's twin, identical but failing every run of 8 of the 48 quick tasks (so101 on
    issue 22's board, ranked 1= with ctc under the IQM over tasks): strictly below, suite
    scores apart by ≥ (8/48)·ln 100."""
    rng = np.random.default_rng(22)
    costs, groups = _quick_entry(rng)
    twin = [np.concatenate([c, np.full_like(c, np.inf) if t < 8 else c])
            for t, c in enumerate(costs)]
    bs = bootstrap_scores(twin, groups, resamples=2000, seed=0)
    gap = bs.suite[0] - bs.suite[1]
    assert gap >= 8 / 48 * CLIP_L
    better, _ = significantly_better(bs.suite_samples)
    _, rank = holm_ranks(bs.suite, better)
    assert rank.tolist() == [1, 2]
    lo, _ = percentile_interval(bs.suite_samples[0] - bs.suite_samples[1])
    assert lo > 0


def test_suite_score_monotone_in_every_run():
    """A cheaper run never lowers an entry's suite score; a failure instead of a success
    always lowers it (strictly)."""
    rng = np.random.default_rng(9)
    for _ in range(300):
        costs = [np.exp(rng.normal(0, 2.0, 4)) for _ in range(6)]
        for c in costs:
            c[rng.random(4) < 0.2] = np.inf
        s = board_score(costs)
        t, j = rng.integers(6), rng.integers(4)
        cheaper = [c.copy() for c in costs]
        base = cheaper[t][j] if np.isfinite(cheaper[t][j]) else float(np.exp(rng.normal(0, 3)))
        cheaper[t][j] = base * rng.uniform(0.0, 1.0)
        assert board_score(cheaper) >= s
        ok = np.flatnonzero(np.isfinite(costs[t]))
        if len(ok):
            failed = [c.copy() for c in costs]
            failed[t][ok[0]] = np.inf
            assert board_score(failed) < s


def test_reference_failures_change_no_other_entry():
    """ctc failing 0, 8 and 16 of 16 runs of a task (6 of issue 22's quick tasks: none
    succeeded) leaves every other entry's task scores, suite scores and intervals exactly as
    they were; ctc's own task score is monotone in its cost ([1, 1, 1, c], c = 464, 1e3, 1e6:
    0, 0.14, 1.44 under version 2)."""
    rng = np.random.default_rng(4)
    others = [np.exp(rng.normal(0, 0.5, (3, 16))) for _ in range(5)]
    groups = [np.repeat(np.arange(4), 4)] * 5
    ctc = np.exp(rng.normal(0, 0.5, 16))
    seen = []
    for n_fail in (0, 8, 16):
        c_ref = ctc.copy()
        c_ref[:n_fail] = np.inf
        costs = [np.vstack([c_ref[None, :], o]) for o in others]
        bs = bootstrap_scores(costs, groups, resamples=500, seed=0)
        seen.append((bs.task[1:], bs.suite[1:], bs.suite_samples[1:], bs.task_samples[1:]))
        assert bs.success[0, 0] == 1 - n_fail / 16
    for later in seen[1:]:
        for a, b in zip(seen[0], later, strict=True):
            assert np.array_equal(a, b)
    own = [float(task_score(np.array([1.0, 1.0, 1.0, c]))) for c in (10.0, 464.0, 1e3, 1e6)]
    assert all(a >= b for a, b in zip(own, own[1:], strict=False))
    assert own[0] == pytest.approx(-math.log(10) / 4) and own[-1] == pytest.approx(-CLIP_L / 4)
    assert float(task_score(np.array([1.0, 1.0, 1.0, np.inf]))) == pytest.approx(FAIL_SCORE / 4)


def test_suite_scores_is_the_plain_mean():
    ts = np.array([[0.0, 1.0, 2.0, np.nan], [FAIL_SCORE, 0.0, 0.0, 0.0]])
    assert suite_scores(ts).tolist() == pytest.approx([1.0, FAIL_SCORE / 4])
