"""The bench's scoring (version 3) on synthetic boards (rows made here) whose right answers
are known by hand: the task score on the fixed cost scale, failures never trimmed, the plain
mean over tasks and each task's influence, the paired bootstrap's units, pairwise verdicts and
Holm ranks, failure kinds, infrastructure rows, folders, tracks, the JSON board. The coverage
of the intervals and the boards of issue 22 are in tests/test_scoring_boards.py."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fxst.bench.board.as_json import board_dict, board_json
from fxst.bench.board.leaderboard import html_page, markdown
from fxst.bench.board.markup import inline_html, markdown_html
from fxst.bench.verdict.aggregate import (
    bootstrap_scores,
    leave_one_task_out,
    percentile_interval,
    performance_profile,
    resampling_units,
    unit_indices,
)
from fxst.bench.verdict.board import BoardSettings, build_board, split_rows, suite_settings
from fxst.bench.verdict.pairwise import holm_ranks, probability_of_improvement, rank_labels
from fxst.bench.verdict.scores import CLIP_L, FAIL_SCORE, iqm, run_log_scores, task_score

META = {"suite": "syn", "suite_version": "1", "suite_hash": "h", "mode": "quick",
        "reference_best": "ctc", "reference_worst": "pd_gravity"}
F = "F"  # a failed run (diverged) in the tables below


def rows(table: dict[str, dict[str, list]], *, source: str = "", track: str = "default",
         draws: int = 1, kinds: dict[tuple[str, str, int], str] | None = None,
         start: int = 0) -> pd.DataFrame:
    """Rows of the row contract: ``table[controller][task]`` the costs per state (``F``:
    failed); ``draws`` plant draws share the states evenly (state s in draw s % draws)."""
    out = []
    for ctrl, tasks in table.items():
        for task, costs in tasks.items():
            for s, c in enumerate(costs):
                kind = (kinds or {}).get((ctrl, task, s), "diverged" if c == F else "")
                failed = bool(kind)
                out.append({
                    "run_id": start + len(out), "task": task, "robot": task.split("/")[0],
                    "condition": task.split("/")[1], "scored": True,
                    "kind_of_task": "scored", "controller": ctrl, "controller_spec": ctrl,
                    "track": track, "state": s, "plant_draw": s % draws,
                    "status": "failed" if failed else "ok", "failure_kind": kind,
                    "failure": kind, "cost": math.nan if failed else float(c),
                    "cost_tracking": math.nan if failed else 0.8 * float(c),
                    "cost_effort": math.nan if failed else 0.2 * float(c),
                    "score_total_variation_Nm": 10.0, "score_settling_time_s": 0.1,
                    "e0_norm_rad": 0.3, "source": source})
    return pd.DataFrame(out)


def board(df: pd.DataFrame, resamples: int = 300, seed: int = 0, sources=("a",)):
    return build_board(df, META, list(sources), resamples=resamples, seed=seed)


def score(b, key: str, task: str | None = None) -> float:
    if task is not None:
        return b.cells[key, task].score.point
    return next(r.suite.point for r in b.ranking if r.entry.key == key)


# --- the task score --------------------------------------------------------------------------

def test_iqm_is_scipys_and_ranks_failures_last():
    rng = np.random.default_rng(0)
    for n in range(1, 18):
        x = rng.lognormal(size=(3, n))
        assert np.allclose(iqm(x), stats.trim_mean(x, 0.25, axis=-1))
    assert iqm(np.array([1, 2, 3, 4, 5, 6, np.inf, np.inf])) == 4.5  # trimmed while ≤ 25 %
    assert iqm(np.array([1, 2, 3, 4, 5, np.inf, np.inf, np.inf])) == np.inf
    assert math.isnan(iqm(np.array([np.nan, np.nan])))
    assert iqm(np.array([np.nan, 1.0, 3.0])) == 2.0  # NaN: missing, left out


def test_inverted_references_the_best_scores_best():
    """PD better than CTC (kinova/payload on main: FixTC 0.0265, ctc 0.246, PD 0.125 scored
    −81.2 under version 1): on the fixed scale every score is ln(1 / J), the best is the best,
    and "Δ vs ctc" is the paired difference ln(J_ctc / J)."""
    df = rows({"ctc": {"k/payload": [0.246] * 8}, "pd_gravity": {"k/payload": [0.125] * 8},
               "fixtc": {"k/payload": [0.0265] * 8}})
    b = board(df)
    assert score(b, "fixtc") == pytest.approx(-math.log(0.0265))
    assert score(b, "pd_gravity") == pytest.approx(-math.log(0.125))
    assert score(b, "ctc") == pytest.approx(-math.log(0.246))
    assert [r.entry.key for r in b.ranking] == ["fixtc", "pd_gravity", "ctc"]
    vs = {r.entry.key: r.vs_reference for r in b.ranking}
    assert vs["fixtc"].point == pytest.approx(math.log(0.246 / 0.0265))
    assert vs["ctc"].point == vs["ctc"].low == vs["ctc"].high == 0.0
    for r in b.ranking:
        assert r.suite.low <= r.suite.high and np.isfinite(r.suite.point)


def test_tied_and_near_tied_references_drop_no_task():
    """Exactly tied references (two_link/saturation on main: dropped for everyone) and a
    reference gap of 1e-12 (xarm7/friction: unbounded scores on main): finite, every task."""
    df = rows({"ctc": {"a/tie": [1.0] * 8, "a/near": [1.0] * 8},
               "pd_gravity": {"a/tie": [1.0] * 8, "a/near": [1.0 + 1e-12] * 8},
               "fixtc": {"a/tie": [0.5] * 8, "a/near": [0.25] * 8}})
    b = board(df)
    assert b.tasks == ("a/near", "a/tie")
    assert score(b, "fixtc", "a/tie") == pytest.approx(math.log(2))
    assert score(b, "fixtc", "a/near") == pytest.approx(math.log(4))
    assert score(b, "pd_gravity", "a/tie") == pytest.approx(0.0, abs=1e-12)
    assert abs(score(b, "pd_gravity", "a/near")) < 1e-11
    assert all(r.n_tasks == 2 for r in b.ranking)
    assert all(np.isfinite([c.score.point, c.score.low, c.score.high]).all()
               for c in b.cells.values())


def test_task_score_bounded_and_monotone_in_every_run():
    rng = np.random.default_rng(1)
    for _ in range(200):
        c = rng.lognormal(0, 3, size=8)
        c[rng.random(8) < 0.2] = np.inf
        s = float(task_score(c))
        assert FAIL_SCORE <= s <= CLIP_L
        k = rng.integers(8)
        lower = c.copy()
        lower[k] = (lower[k] if np.isfinite(lower[k]) else rng.lognormal(0, 3)) \
            * rng.uniform(0.0, 1.0)
        assert float(task_score(lower)) >= s  # a cheaper run never lowers the score
    # on the board: every cost of fixtc falling, its score never falls
    base = np.array([0.3, 0.5, 0.2, 0.9, 0.4, 0.6, 0.7, 0.35])
    ref = {"ctc": {"a/x": list(base * 1.3)}}
    last = -math.inf
    for f in (2.0, 1.0, 0.5, 0.1, 1e-3, 1e-6):
        b = board(rows({**ref, "fixtc": {"a/x": list(base * f)}}))
        s = score(b, "fixtc")
        assert s >= last and np.isfinite(s)
        last = s
    assert last == pytest.approx(CLIP_L)  # bounded


def test_failures_are_never_trimmed():
    """2 of 8 runs failed scores strictly worse — by at least 2/8 · L — than the same
    controller with those 2 runs succeeding at its worst successful cost; the IQM of the
    successful runs' costs and the success rate are reported beside."""
    ok = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    ref = {"ctc": {"a/x": [0.3] * 8}}
    fails = board(rows({**ref, "mine": {"a/x": ok + [F, F]}}))
    worst = board(rows({**ref, "mine": {"a/x": ok + [0.6, 0.6]}}))
    s_f, s_w = score(fails, "mine", "a/x"), score(worst, "mine", "a/x")
    assert s_f < s_w and s_w - s_f >= 2 / 8 * CLIP_L - 1e-12
    # with IQM of costs (failures trimmed) the two would be equal:
    assert iqm(np.array(ok + [np.inf, np.inf])) == iqm(np.array(ok + [0.6, 0.6]))
    cell = fails.cells["mine", "a/x"]
    assert cell.success_rate == 0.75 and cell.n_runs == 8
    assert cell.gm_cost.point == pytest.approx(float(stats.gmean(ok)))
    assert cell.failure_kinds == {"diverged": 2}
    assert fails.ranking[[r.entry.key for r in fails.ranking].index("mine")].success_rate \
        == 0.75
    # a failure scores below any success, however costly
    assert run_log_scores(np.array([np.inf]))[0] < run_log_scores(np.array([1e30]))[0]


# --- the suite score, its influence, its interval --------------------------------------------

def _noisy_board(extreme: float | None, seed: int = 0, n_tasks: int = 9) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    table: dict[str, dict[str, list]] = {"ctc": {}, "mine": {}}
    for t in range(n_tasks):
        task = f"r/t{t}"
        table["ctc"][task] = list(rng.lognormal(0.0, 0.3, 16))
        f = extreme if (extreme is not None and t == 0) else 0.5
        table["mine"][task] = list(f * rng.lognormal(0.0, 0.3, 16))
    return rows(table)


def test_one_extreme_task_is_bounded_by_the_run_score_and_its_influence_shown():
    """xarm7/friction decided the suite score on main (unbounded task scores): one task at
    cost 1e-6 is clipped to L, so it moves the plain mean over 9 tasks by at most
    (L − its usual score) / 9, and leaderboard.json shows that leave-one-task-out change."""
    b = board(_noisy_board(extreme=1e-6), resamples=500)
    mine = next(r for r in b.ranking if r.entry.key == "mine")
    ts = np.array([b.cells["mine", t].score.point for t in b.tasks])
    assert ts[0] == pytest.approx(CLIP_L)  # the extreme task, clipped
    assert mine.suite.point == pytest.approx(ts.mean())  # the plain mean, nothing trimmed
    assert mine.loto_max_change == pytest.approx(abs(ts.mean() - ts[1:].mean()))
    assert mine.loto_task == b.tasks[0]
    assert mine.loto_max_change <= (CLIP_L - ts[1:].min()) / 8 + 1e-12
    row = next(r for r in board_dict(b)["ranking"] if r["key"] == "mine")
    assert row["loto_max_change"] == pytest.approx(mine.loto_max_change)
    assert row["loto_within_ci"] == (mine.loto_max_change <= mine.suite.half_width)
    ch, which = leave_one_task_out(np.array([[1.0, 2.0, 3.0, 4.0, 100.0]]))
    assert ch[0] == pytest.approx(22.0 - 2.5) and which[0] == 4  # the mean 22, without: 2.5


def test_resampling_units_are_plant_draws_else_runs():
    """A task with ≥ 2 plant draws resamples its draws (a drawn plant brings every state of
    it), one with a single plant its runs; the SAME units for every entry."""
    assert resampling_units(np.array([0, 0, 1, 1])).tolist() == [0, 0, 1, 1]
    assert resampling_units(np.array([3, 3, 1, 1, 1])).tolist() == [0, 0, 1, 1, 1]
    assert resampling_units(np.zeros(4, np.int64)).tolist() == [0, 1, 2, 3]
    idx = unit_indices(3, 400, np.random.default_rng(0))
    assert idx.shape == (400, 3) and set(np.unique(idx)) == {0, 1, 2}
    assert np.array_equal(idx, unit_indices(3, 400, np.random.default_rng(0)))
    # one plant per draw, 2 draws: a resample's task score is the mean of whole draws
    c = np.array([[1.0, 1.0, np.exp(-1.0), np.exp(-1.0)]])  # scores 0, 0, 1, 1
    bs = bootstrap_scores([c, c], [np.array([0, 0, 1, 1])] * 2, resamples=200, seed=0)
    assert bs.n_units.tolist() == [2, 2]
    # draws (0,0), (0,1), (1,1) give 0, 0.5, 1; rescaled by √2 about 0.5
    allowed = 0.5 + math.sqrt(2) * np.array([-0.5, 0.0, 0.5])
    assert np.isin(np.round(bs.task_samples[0, 0], 12), np.round(allowed, 12)).all()
    rng = np.random.default_rng(5)
    lo, hi = percentile_interval(rng.normal(size=(50, 7)))
    assert (lo <= hi).all()


def test_plant_draws_resampled_with_their_states():
    """4 plant draws × 4 states, the cost set by the draw: resampling the draws gives a wider
    interval than resampling the 16 runs as if independent (about ×2 = √4 for perfectly
    correlated states of a draw)."""
    rng = np.random.default_rng(7)
    c = 0.5 * np.repeat(rng.lognormal(0, 1.0, 4), 4) * rng.lognormal(0, 0.01, 16)
    costs = [c[None, :]]
    two = bootstrap_scores(costs, [np.repeat(np.arange(4), 4)], resamples=4000, seed=0)
    one = bootstrap_scores(costs, [np.zeros(16, np.int64)], resamples=4000, seed=0)
    lo2, hi2 = percentile_interval(two.suite_samples[0])
    lo1, hi1 = percentile_interval(one.suite_samples[0])
    assert two.suite[0] == one.suite[0]
    assert hi2 - lo2 > 1.4 * (hi1 - lo1) > 0


# --- pairwise ---------------------------------------------------------------------------------

def test_probability_of_improvement_by_hand():
    t1 = np.array([[1.0, 2.0], [2.0, 3.0]])              # X, Y
    t2 = np.array([[np.inf, np.inf], [1.0, np.inf]])     # X fails both
    p = probability_of_improvement([t1, t2])
    assert p[0, 1] == pytest.approx((3.5 / 4 + 1 / 4) / 2)
    assert p[1, 0] == pytest.approx(1 - p[0, 1]) and p[0, 0] == 0.5


def test_performance_profile_by_hand():
    """The fraction of the runs scoring above each threshold (a failed run at −2L)."""
    r = np.array([1.0, FAIL_SCORE, 3.0])
    got = performance_profile(r, np.array([FAIL_SCORE - 0.5, FAIL_SCORE, 0.0, 3.0]))
    assert got.tolist() == [1.0, 2 / 3, 2 / 3, 0.0]


def test_split_rows_ranks_a_repeated_reference_once_and_indexes_its_costs():
    """Two folders that both ran the reference: it is scored in each (its own cost row) but
    ranked once, and each entry's row of the task's cost matrix is its own."""
    a = rows({"ctc": {"r/n": [1.0, 2.0]}, "x": {"r/n": [4.0, F]}}, source="A")
    b = rows({"ctc": {"r/n": [1.0, 2.0]}, "y": {"r/n": [0.5, 0.25]}}, source="B", start=4)
    split = split_rows(pd.concat([a, b], ignore_index=True))
    assert [e.key for e in split.entries] == ["ctc", "x", "y"]
    assert [e.source for e in split.entries] == ["A", "A", "B"]
    assert split.n_combinations == 4 and split.entry_index.tolist() == [0, 1, 3]
    (c,) = split.costs
    assert c.shape == (4, 2)
    assert c[1].tolist() == [4.0, np.inf] and c[3].tolist() == [0.5, 0.25]
    assert split.tasks == ("r/n",) and split.notes == ()


def test_suite_settings_from_the_suite_file_else_the_defaults():
    from pathlib import Path

    from fxst.bench.tasks.suite import load_suite

    path = Path(__file__).parent / "data" / "bench_tiny_suite.toml"
    meta = {"suite_source": str(path), "suite_hash": load_suite(path).hash}
    assert suite_settings(meta) == BoardSettings(200, "iae_norm_rad_s", 0.95)
    assert suite_settings({**meta, "suite_hash": "another"}) == BoardSettings()
    assert BoardSettings().resamples == 2000


def test_ranks_tie_unless_holm_significant():
    """Two identical controllers share rank 1; ctc (twice their cost) is significantly worse
    than both and ranks 3; a controller failing every run ranks 4; the pairwise table gives
    each pair's Holm decision."""
    rng = np.random.default_rng(2)
    ref = list(rng.lognormal(0, 0.3, 16))
    same = list(0.5 * rng.lognormal(0, 0.3, 16))
    df = rows({"ctc": {"a/x": ref, "a/y": ref}, "a": {"a/x": same, "a/y": same},
               "b": {"a/x": same, "a/y": same}, "c": {"a/x": [F] * 16, "a/y": [F] * 16}})
    b = board(df)
    labels = {r.entry.key: r.rank_label for r in b.ranking}
    assert labels["a"] == labels["b"] == "1=" and labels["ctc"] == "3" and labels["c"] == "4"
    assert b.pairs["a", "b"].tie and b.pairs["a", "b"].p_value == 1.0
    assert b.pairs["a", "ctc"].verdict == "better" and b.pairs["ctc", "a"].verdict == "worse"
    assert b.pairs["a", "c"].prob_improvement == 1.0
    d = b.pairs["a", "ctc"].difference
    assert d.low <= d.high and d.low > 0
    order, rank = holm_ranks(np.array([1.0, 1.0, np.nan]), np.zeros((3, 3), bool))
    assert list(order) == [0, 1, 2] and rank_labels(rank) == ["1=", "1=", "3"]


# --- failure kinds, infrastructure, folders, tracks --------------------------------------------

def test_failure_kinds_counted_and_infrastructure_left_out():
    table = {"ctc": {"a/x": [1.0] * 8}, "mine": {"a/x": [0.5] * 5 + [F, F, F]}}
    kinds = {("mine", "a/x", 5): "diverged", ("mine", "a/x", 6): "not_converged",
             ("mine", "a/x", 7): "infrastructure", ("ctc", "a/x", 0): "infrastructure"}
    b = board(rows(table, kinds=kinds))
    cell = b.cells["mine", "a/x"]
    assert cell.failure_kinds == {"diverged": 1, "not_converged": 1} and cell.n_runs == 7
    assert cell.success_rate == pytest.approx(5 / 7)
    assert cell.score.point == pytest.approx((5 * math.log(2) + 2 * FAIL_SCORE) / 7)
    assert len(b.infrastructure) == 2 and {r["controller"] for r in b.infrastructure} == \
        {"mine", "ctc"}
    assert "Infrastructure failures (2, not scored)" in markdown(b)
    assert "| a/x | mine | 1 | 1 | 7 |" in markdown(b)


def test_folders_scored_on_one_scale_whatever_their_references():
    """Two folders whose ctc differ (cost 1 and 2): every entry is scored on the fixed scale,
    so neither folder's ctc changes the other entries; a controller in both is taken from the
    first folder (B's ctc is not ranked again)."""
    a = rows({"ctc": {"a/x": [1.0] * 8}, "fixtc": {"a/x": [0.5] * 8}}, source="A")
    b_ = rows({"ctc": {"a/x": [2.0] * 8}, "mine": {"a/x": [0.25] * 8}}, source="B", start=100)
    b = board(pd.concat([a, b_], ignore_index=True), sources=("A", "B"))
    assert score(b, "fixtc") == pytest.approx(math.log(2))
    assert score(b, "mine") == pytest.approx(math.log(4))
    assert score(b, "ctc") == pytest.approx(0.0, abs=1e-12)  # A's
    assert [r.entry.key for r in b.ranking] == ["mine", "fixtc", "ctc"]


def test_tracks_side_by_side_and_ladder_rows_not_scored():
    d = rows({"ctc": {"a/x": [1.0] * 8}, "fixtc": {"a/x": [0.5] * 8}})
    t = rows({"fixtc": {"a/x": [0.25] * 8}}, track="tuned", start=50)
    lad = rows({"fixtc": {"a/ladder:payload@2": [F] * 8}}, start=80)
    lad["kind_of_task"], lad["scored"] = "ladder", False
    b = board(pd.concat([d, t, lad], ignore_index=True))
    assert b.tasks == ("a/x",)
    assert score(b, "fixtc (tuned)") == pytest.approx(math.log(4))
    tr = b.tracks["fixtc"]
    assert tr["default"].point == pytest.approx(math.log(2))
    assert tr["tuned − default"].point == pytest.approx(math.log(2))
    assert "## Default and tuned gains" in markdown(b)


# --- the machine-readable board and the page ---------------------------------------------------

def test_json_board_has_every_field():
    b = board(_noisy_board(extreme=None, n_tasks=3), resamples=100)
    js = json.loads(board_json(b))
    assert js["scoring_version"] == b.scoring_version and js["reference"] == "ctc"
    assert {"ranking", "tasks_table", "pairwise", "pareto", "tracks", "infrastructure",
            "definitions", "notes", "sections"} <= set(js)
    r = js["ranking"][0]
    assert {"suite_score", "ci_half_width", "success_rate", "loto_max_change",
            "rank_label"} <= set(r)
    assert {"vs_reference", "rank"} <= set(r)
    cell = js["tasks_table"][0]
    assert {"task_score", "gm_cost", "success_rate", "failure_kinds"} <= set(cell)
    assert "g_ref" not in cell and "iqm_cost" not in cell
    assert len(js["pairwise"]) == 2 and {"prob_improvement", "difference", "p_value",
                                         "verdict", "tie"} <= set(js["pairwise"][0])
    assert "Holm" in js["definitions"]["rank"] and js["alpha"] == 0.05
    assert "g_ref" not in js["definitions"]
    p = js["pareto"][0]
    assert p["tracking"] == pytest.approx(4 * p["effort"])  # 0.8 c vs 0.2 c in the rows


def test_markdown_rendered_in_html():
    assert inline_html("`a<b` **bold** [docs](bench.md) x") == (
        "<code>a&lt;b</code> <b>bold</b> <a href=\"bench.md\">docs</a> x")
    page = markdown_html("# T\n\n| a | `b` |\n|---|---|\n| 1 | **2** |\n\n- `x`\n")
    assert "<td><b>2</b></td>" in page and "<li><code>x</code></li>" in page
    b = board(_noisy_board(extreme=None, n_tasks=2), resamples=50)
    df = _noisy_board(extreme=None, n_tasks=2)
    html = html_page(b, df)
    text = html.split("<body>")[1]
    assert "`" not in text.replace("src='data", "") and "<code>" in text
    assert "Probability of improvement" in text and "success rate" in text


def test_a_full_size_board_builds_fast():
    """~12 controllers × 60 tasks × 16 states, 2000 resamples: well under a minute."""
    rng = np.random.default_rng(0)
    table = {c: {f"r{t // 10}/c{t}": list(rng.lognormal(0, 0.5, 16)) for t in range(60)}
             for c in ["ctc"] + [f"k{i}" for i in range(11)]}
    df = rows(table, draws=2)
    t0 = time.perf_counter()
    b = board(df, resamples=2000)
    assert time.perf_counter() - t0 < 30
    assert len(b.ranking) == 12 and all(r.suite.low <= r.suite.high for r in b.ranking)


# --- the boards of issue 22, end to end (rows → board) -------------------------------------------

def _quick_table(rng: np.random.Generator, n_tasks: int = 48) -> dict[str, list]:
    return {f"r{t // 8}/c{t}": list(np.exp(rng.normal(0, 0.5) + 0.3 * rng.standard_normal(4)))
            for t in range(n_tasks)}


def test_twin_failing_8_of_48_tasks_ranks_below_on_the_board():
    """ctc's twin failing every run of the 8 tasks of one robot: rank 2 under ctc's 1, the
    suite scores apart by ≥ (8/48)·L, its "Δ vs ctc" interval below 0, and the rule and the
    Holm decision printed (md, html, json)."""
    rng = np.random.default_rng(22)
    ctc = _quick_table(rng)
    twin = {t: ([F] * 4 if t.startswith("r0/") else c) for t, c in ctc.items()}
    df = rows({"ctc": ctc, "twin": twin}, draws=2)
    b = board(df, resamples=1000)
    labels = {r.entry.key: r.rank_label for r in b.ranking}
    assert labels == {"ctc": "1", "twin": "2"}
    assert score(b, "ctc") - score(b, "twin") >= 8 / 48 * CLIP_L
    vs = next(r.vs_reference for r in b.ranking if r.entry.key == "twin")
    assert vs.high < 0 and b.pairs["ctc", "twin"].verdict == "better"
    md = markdown(b)
    assert "Holm-corrected over all 1 pairs" in md and "· better" in md and "Δ vs ctc" in md
    assert "Holm-corrected" in html_page(b, df)
    assert "Holm" in board_dict(b)["definitions"]["rank"]


def test_reference_failing_changes_no_other_line_of_the_board():
    """ctc failing 0, 8 and 16 of 16 runs of a task: every other entry's cells (score, cost,
    intervals) and ranking line are unchanged, and no note speaks of a reference."""
    rng = np.random.default_rng(5)
    tasks = {f"a/t{t}": list(np.exp(rng.normal(0, 0.5, 16))) for t in range(3)}
    mine = {t: list(np.exp(rng.normal(-0.5, 0.5, 16))) for t in tasks}
    seen = []
    for n_fail in (0, 8, 16):
        ctc = {t: ([F] * n_fail + c[n_fail:]) if t == "a/t0" else c for t, c in tasks.items()}
        b = board(rows({"ctc": ctc, "mine": mine}, draws=4), resamples=300)
        line = next(r for r in b.ranking if r.entry.key == "mine")
        seen.append(({t: b.cells["mine", t] for t in b.tasks}, line.suite, line.n_tasks))
        assert not any("reference" in n for n in b.notes)
        assert b.cells["ctc", "a/t0"].success_rate == 1 - n_fail / 16
    assert seen[0] == seen[1] == seen[2]


def test_definition_differences_name_the_field_and_both_values(tmp_path):
    """What `--compare` prints: the bench.json fields that differ, else the suite file's keys,
    else what the hash also covers, with the fxst that computed each folder."""
    from fxst.bench.runs.store import definition_differences

    a = {"suite": "s", "seed": 1, "effort_weight": 1.0, "suite_source": "",
         "manifest": {"fxst": "0.9", "git": {"commit": "a" * 40}}}
    b = {**a, "seed": 0, "effort_weight": 0.5}
    assert definition_differences(a, b) == [("seed", 1, 0), ("effort_weight", 1.0, 0.5)]
    assert definition_differences({**a, "scoring_version": "3"},
                                  {**a, "scoring_version": "2"}) == [
        ("scoring_version", "3", "2")]
    one, two = tmp_path / "one.toml", tmp_path / "two.toml"
    one.write_text('[suite]\nseed = 0\ndt_s = 1e-4\n[[robots]]\nname = "ur5"\n')
    two.write_text('[suite]\nseed = 5\ndt_s = 1e-4\n[[robots]]\nname = "panda"\n')
    assert definition_differences({**a, "suite_source": str(one)},
                                  {**a, "suite_source": str(two)}) == [
        ("suite key robots[0].name", "ur5", "panda")]  # the seed is compared as "seed"
    (key, x, y), = definition_differences(a, {**a, "manifest": {"fxst": "1.0", "git": {}}})
    assert "scoring version" in key and "robot defaults" in key
    assert x == "fxst 0.9 (commit aaaaaaaaaaaa)" and y == "fxst 1.0 (commit ?)"
