"""The board built from the bench rows: every number the leaderboard shows, as a
:class:`~fxst.bench.verdict.data.Board` (:func:`build_board`), in named steps:

1. the rows split (:class:`BoardRows`): infrastructure runs left out, the entries (folder,
   track, controller), the scored tasks and per task the cost matrix entries × units;
2. the paired bootstrap of every entry (:func:`fxst.bench.verdict.aggregate.bootstrap_scores`);
3. the statistics of the entries (:class:`BoardStatistics`): intervals, paired differences,
   probabilities of improvement, Holm verdicts and ranks, leave-one-task-out;
4. the board's parts from them: task cells, ranking, pairs, tracks, run scores, Pareto points,
   per-family scores, notes.

The definitions are those of :mod:`fxst.bench.verdict.scores` (task score),
:mod:`fxst.bench.verdict.aggregate` (suite score, intervals, leave-one-task-out) and
:mod:`fxst.bench.verdict.pairwise` (verdicts, Holm ranks); docs/bench.md states them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.verdict.aggregate import (
    BootstrapScores,
    bootstrap_scores,
    leave_one_task_out,
    percentile_interval,
)
from fxst.bench.verdict.data import (
    Board,
    Entry,
    EntryScore,
    Interval,
    PairVerdict,
    ParetoPoint,
    TaskCell,
)
from fxst.bench.verdict.families import family_scores, task_families
from fxst.bench.verdict.pairwise import (
    holm_ranks,
    paired_differences,
    probability_of_improvement,
    rank_labels,
    significantly_better,
)
from fxst.bench.verdict.rows import board_rows, entry_rows
from fxst.bench.verdict.scores import SCORING_VERSION, iqm, margin, run_log_scores
from fxst.loop.failures import INFRASTRUCTURE

__all__ = ["BoardSettings", "BoardRows", "BoardStatistics", "suite_settings", "build_board",
           "split_rows", "entry_bootstrap", "entry_statistics"]


@dataclass(frozen=True)
class BoardSettings:
    """How a board is computed: the bootstrap's resamples ``B`` and seed, the suite's primary
    cost (shown), and the converged fraction a margin factor needs."""

    resamples: int = 2000
    primary: str = "iae_norm_rad_s"
    converged_needed: float = 0.95
    seed: int = 0


@dataclass(frozen=True)
class BoardRows:
    """The rows split for the board (pandas DataFrames with the columns of
    :func:`fxst.bench.verdict.rows.board_rows`).

    Attributes:
        rows: every row but the infrastructure failures.
        scored: those of the scored tasks.
        infra: the infrastructure failures (left out of every statistic).
        entries: the ``E`` ranked entries, keys unique.
        tasks: the ``T`` scored tasks, sorted.
        costs: per task the unit-free costs ``(C, U_t)`` of every (folder, track, spec) ``C``
            of the rows over the task's units (plant draw, state): ``+inf`` failed, NaN missing.
        groups: per task the plant draw of each unit ``(U_t,)``.
        n_combinations: ``C``, the rows of each cost matrix.
        entry_index: ``(E,)`` the row of ``costs`` of each entry.
        notes: what the split found (a task's successful runs without a cost).
    """

    rows: Any
    scored: Any
    infra: Any
    entries: tuple[Entry, ...]
    tasks: tuple[str, ...]
    costs: tuple[np.ndarray, ...]
    groups: tuple[np.ndarray, ...]
    n_combinations: int
    entry_index: np.ndarray
    notes: tuple[str, ...]


@dataclass(frozen=True)
class BoardStatistics:
    """The entries' statistics from their bootstrap (``E`` entries, ``T`` tasks; intervals at
    :data:`fxst.bench.verdict.aggregate.CONFIDENCE`).

    Attributes:
        suite_low, suite_high: ``(E,)`` the suite score's interval.
        task_low, task_high: ``(E, T)`` the task scores' intervals.
        gm_low, gm_high: ``(E, T)`` the intervals of the geometric mean cost.
        difference, difference_low, difference_high: ``(E, E)`` ``S_x − S_y`` and its paired
            interval.
        prob_improvement: ``(E, E)`` ``P(x < y)``.
        better: ``(E, E)`` x significantly better than y (Holm).
        p_value: ``(E, E)`` the bootstrap p-value of ``S_x = S_y``.
        order: ``(E,)`` the entries best first; rank: ``(E,)`` each entry's rank;
        labels: each entry's rank label (``"2="`` when tied).
        loto: ``(E,)`` the largest leave-one-task-out change; loto_task: ``(E,)`` its task's
            column (−1: none).
    """

    suite_low: np.ndarray
    suite_high: np.ndarray
    task_low: np.ndarray
    task_high: np.ndarray
    gm_low: np.ndarray
    gm_high: np.ndarray
    difference: np.ndarray
    difference_low: np.ndarray
    difference_high: np.ndarray
    prob_improvement: np.ndarray
    better: np.ndarray
    p_value: np.ndarray
    order: np.ndarray
    rank: np.ndarray
    labels: tuple[str, ...]
    loto: np.ndarray
    loto_task: np.ndarray


def suite_settings(meta: dict[str, Any]) -> BoardSettings:
    """The settings of the suite a bench folder ran (its ``bench.json`` ``meta``: the suite's
    file, hash and seed): its bootstrap resamples, primary cost and margin's converged
    fraction; the defaults of :class:`BoardSettings` when the suite file moved."""
    from fxst.bench.tasks.suite import suite_of

    default = BoardSettings()
    seed = meta.get("seed")
    st = suite_of(meta.get("suite_source"), str(meta.get("suite_hash")),
                  [int(seed)] if seed is not None else [])
    if st is None:
        return default
    needed = st.margin.converged_fraction if st.margin else default.converged_needed
    return BoardSettings(st.bootstrap_resamples, st.primary, needed)


def build_board(df, meta: dict[str, Any], sources: Sequence[str], *, resamples: int = 2000,
                primary: str = "iae_norm_rad_s", converged_needed: float = 0.95,
                seed: int = 0) -> Board:
    """Compute the leaderboard from the rows ``df`` (the row contract of docs/bench.md; columns
    written before it get the defaults of :func:`fxst.bench.verdict.rows.board_rows`).

    Args:
        meta: the first folder's ``bench.json`` (suite, hash, mode, ``reference_best``).
        sources: the folders, as shown.
        resamples: bootstrap resamples ``B``; seed: the bootstrap's seed.
        converged_needed: the converged fraction a margin factor needs.
    """
    settings = BoardSettings(resamples, primary, converged_needed, seed)
    split = split_rows(df)
    bs = entry_bootstrap(split, settings)
    return _board(meta, sources, split, bs, entry_statistics(split, bs), settings)


def split_rows(df) -> BoardRows:
    """Step 1: the rows ``df`` split for the board (:class:`BoardRows`)."""
    rows = board_rows(df)
    infra_mask = (rows["failure_kind"] == INFRASTRUCTURE).to_numpy()
    infra = rows[infra_mask]
    rows = rows[~infra_mask]
    all_keys, entries = _entries(rows)
    full_index = {k: i for i, k in enumerate(all_keys)}
    scored = rows[rows["kind_of_task"] == "scored"]
    tasks = tuple(sorted(dict.fromkeys(scored["task"])))
    costs, groups, notes = _task_costs(scored, tasks, full_index, len(all_keys))
    entry_index = np.array([full_index[e.source, e.track, e.spec] for e in entries],
                           dtype=np.int64)
    return BoardRows(rows, scored, infra, tuple(entries), tasks, tuple(costs), tuple(groups),
                     len(all_keys), entry_index, tuple(notes))


def _entries(df) -> tuple[list[tuple[str, str, str]], list[Entry]]:
    """Every (folder, track, spec) of the rows in row order, and the ranked entries with
    unique keys: a combination whose (track, spec) an earlier folder already has (a reference
    controller, which every folder keeps) is scored but not ranked again."""
    combos = list(dict.fromkeys(zip(df["source"], df["track"], df["controller_spec"],
                                    df["controller"], strict=True)))
    out: list[tuple[str, str, str, str]] = []
    seen: set[tuple[str, str]] = set()
    for src, track, spec, label in combos:
        if (track, spec) not in seen:
            out.append((src, track, spec, label))
        seen.add((track, spec))
    names = [lb + (" (tuned)" if tr == "tuned" else "") for _, tr, _, lb in out]
    searched: dict[tuple[str, str, str], int] = {}
    if "searched_gains" in df.columns:
        tuned = df[(df["track"] == "tuned") & df["searched_gains"].notna()]
        for k, g in tuned.groupby(["source", "track", "controller_spec"], sort=False):
            searched[k] = int(g["searched_gains"].max())
    entries = []
    for (src, track, spec, label), name in zip(out, names, strict=True):
        key = name if names.count(name) == 1 else f"{name} [{Path(src).name or src}]"
        entries.append(Entry(key, label, spec, track, src, searched.get((src, track, spec))))
    return [c[:3] for c in combos], entries


def _task_costs(scored, tasks: tuple[str, ...], full_index: dict[tuple[str, str, str], int],
                n_all: int) -> tuple[list[np.ndarray], list[np.ndarray], list[str]]:
    """Per task the costs ``(n_all, U_t)`` of every combination (its row: ``full_index``)
    over the task's units (plant draw, state; sorted), the units' plant draws, and a note per
    task whose successful runs lack a cost."""
    costs, groups, notes = [], [], []
    ent = np.array([full_index[k] for k in zip(
        scored["source"], scored["track"], scored["controller_spec"], strict=True)])
    cost_val = np.where(scored["status"].to_numpy() == "ok",
                        scored["cost"].to_numpy(float), np.inf)
    task_col = scored["task"].to_numpy()
    draw_col = scored["plant_draw"].to_numpy(np.int64)
    state_col = scored["state"].to_numpy(np.int64)
    for t in tasks:
        sel = np.flatnonzero(task_col == t)
        units = sorted(set(zip(draw_col[sel], state_col[sel], strict=True)))
        slot = {u: j for j, u in enumerate(units)}
        c = np.full((n_all, len(units)), np.nan)
        for r in sel:
            c[ent[r], slot[draw_col[r], state_col[r]]] = cost_val[r]
        costs.append(c)
        groups.append(np.array([u[0] for u in units], dtype=np.int64))
        if (np.isnan(scored["cost"].to_numpy(float)[sel])
                & (scored["status"].to_numpy()[sel] == "ok")).any():
            notes.append(f"{t}: successful runs without a cost are left out")
    return costs, groups, notes


def entry_bootstrap(split: BoardRows, settings: BoardSettings) -> BootstrapScores:
    """Step 2: the paired bootstrap of every combination of the rows (the resamples drawn
    for all of them), kept for the ranked entries (``E`` rows, in the entries' order)."""
    bs = bootstrap_scores(list(split.costs), list(split.groups), resamples=settings.resamples,
                          seed=settings.seed, n_entries=split.n_combinations)
    sel_e = split.entry_index
    return BootstrapScores(*(getattr(bs, f.name)[sel_e] if f.name != "n_units" else bs.n_units
                             for f in dataclasses.fields(bs)))


def entry_statistics(split: BoardRows, bs: BootstrapScores) -> BoardStatistics:
    """Step 3: the entries' intervals, paired differences, probabilities of improvement, Holm
    verdicts and ranks, and leave-one-task-out changes (:class:`BoardStatistics`)."""
    n = len(split.entries)
    s_lo, s_hi = percentile_interval(bs.suite_samples)
    t_lo, t_hi = percentile_interval(bs.task_samples)
    g_lo, g_hi = percentile_interval(bs.gm_cost_samples)
    d, d_lo, d_hi = paired_differences(bs.suite, bs.suite_samples)
    sel_e = split.entry_index
    p_imp = probability_of_improvement([c[sel_e] for c in split.costs]) if split.costs else \
        np.full((n, n), np.nan)
    better, p_val = significantly_better(bs.suite_samples)
    order, rank = holm_ranks(bs.suite, better)
    loto, loto_which = leave_one_task_out(bs.task) if split.tasks else (
        np.zeros(n), np.full(n, -1))
    return BoardStatistics(s_lo, s_hi, t_lo, t_hi, g_lo, g_hi, d, d_lo, d_hi, p_imp, better,
                           p_val, order, rank, tuple(rank_labels(rank)), loto, loto_which)


def _interval(point: np.ndarray, low: np.ndarray, high: np.ndarray, at: Any) -> Interval:
    """The interval of the element ``at`` of the arrays ``point``, ``low``, ``high``."""
    return Interval(float(point[at]), float(low[at]), float(high[at]))


def _board(meta: dict[str, Any], sources: Sequence[str], split: BoardRows,
           bs: BootstrapScores, st: BoardStatistics, settings: BoardSettings) -> Board:
    """Step 4: the board from the split rows, the bootstrap and the statistics."""
    cells, missing_notes = _cells(split, bs, st)
    ranking = _ranking(meta["reference_best"], split, bs, st, settings.converged_needed)
    notes = split.notes + missing_notes + _loto_notes(ranking)
    skipped = tuple((s["task"], s["reason"]) for s in meta.get("skipped", []))
    return Board(meta.get("suite", "?"), str(meta.get("suite_version", "?")),
                 meta.get("suite_hash", "?"), meta.get("mode", "?"), SCORING_VERSION,
                 meta["reference_best"], settings.resamples, settings.seed, ranking,
                 split.tasks, cells, _pairs(split.entries, st),
                 _tracks(split.entries, sources, bs, st), _pareto(split.scored, split.entries),
                 _infrastructure(split.infra), skipped, tuple(map(str, sources)),
                 settings.primary, tuple(dict.fromkeys(notes)), _run_scores(split),
                 str(meta.get("suite_source", "")), _families(split, bs))


def _cells(split: BoardRows, bs: BootstrapScores, st: BoardStatistics
           ) -> tuple[dict[tuple[str, str], TaskCell], tuple[str, ...]]:
    """Per (entry key, task) with runs its cell, and a note per entry with tasks of no
    scored run."""
    kinds_by = _failure_kinds(split.scored)
    cells: dict[tuple[str, str], TaskCell] = {}
    notes = []
    for e, en in enumerate(split.entries):
        for j, t in enumerate(split.tasks):
            if bs.n_runs[e, j] == 0:
                continue
            cells[en.key, t] = TaskCell(
                _interval(bs.task, st.task_low, st.task_high, (e, j)),
                _interval(bs.gm_cost, st.gm_low, st.gm_high, (e, j)),
                float(bs.success[e, j]), int(bs.n_runs[e, j]),
                kinds_by.get((en.source, en.track, en.spec, t), {}))
        missing = [t for j, t in enumerate(split.tasks) if bs.n_runs[e, j] == 0]
        if missing:
            notes.append(f"{en.key}: no scored run of {', '.join(missing[:4])}"
                         f"{' ...' if len(missing) > 4 else ''} (its suite score is over the "
                         "other tasks)")
    return cells, tuple(notes)


def _failure_kinds(scored) -> dict[tuple[str, str, str, str], dict[str, int]]:
    """Per (folder, track, spec, task) the count of each failure kind of its failed runs."""
    failed = scored[scored["status"] != "ok"]
    out: dict[tuple[str, str, str, str], dict[str, int]] = {}
    for (src, track, spec, task, kind), g in failed.groupby(
            ["source", "track", "controller_spec", "task", "failure_kind"], sort=True):
        out.setdefault((src, track, spec, task), {})[kind or "failed"] = len(g)
    return out


def _ranking(reference: str, split: BoardRows, bs: BootstrapScores, st: BoardStatistics,
             converged_needed: float) -> tuple[EntryScore, ...]:
    """The entries' lines, best first; ``vs_reference`` against the default-track entry of
    the ``reference`` spec (NaN without one)."""
    ref_e = next((e for e, en in enumerate(split.entries)
                  if en.spec == reference and en.track == "default"), None)
    nan = Interval(math.nan, math.nan, math.nan)
    ranking = []
    for e in st.order:
        en = split.entries[e]
        mine = entry_rows(split.scored, en)
        succ = float((mine["status"] == "ok").mean()) if len(mine) else math.nan
        ranking.append(EntryScore(
            en, _interval(bs.suite, st.suite_low, st.suite_high, e), int(st.rank[e]),
            st.labels[e], succ, int(np.sum(bs.n_runs[e] > 0)), float(st.loto[e]),
            split.tasks[st.loto_task[e]] if st.loto_task[e] >= 0 else "",
            _margins(split.rows, en, converged_needed),
            _interval(st.difference, st.difference_low, st.difference_high, (e, ref_e))
            if ref_e is not None else nan))
    return tuple(ranking)


def _margins(rows, en: Entry, needed: float) -> dict[str, float]:
    """Per robot the entry's margin (:func:`fxst.bench.verdict.scores.margin`) over the
    factors of its margin runs and the scored runs of the same condition, each factor's
    converged fraction against ``needed``; empty without a ``factor`` column."""
    import pandas as pd

    if "factor" not in rows.columns:
        return {}
    mine = entry_rows(rows, en)
    out: dict[str, float] = {}
    for robot, g in mine[mine["kind_of_task"] == "margin"].groupby("robot", sort=False):
        base = mine[(mine["kind_of_task"] == "scored") & (mine["robot"] == robot)
                    & (mine["condition"] == g["condition"].iloc[0])]
        both = pd.concat([p for p in (base, g) if len(p)])
        rates = both.groupby("factor")["converged"].mean()
        out[str(robot)] = margin(list(rates.index), list(rates.values), needed)
    return out


def _loto_notes(ranking: tuple[EntryScore, ...]) -> tuple[str, ...]:
    """A note per entry whose leave-one-task-out change is more than its interval's
    half-width."""
    return tuple(f"{line.entry.key}: leaving out {line.loto_task} moves its suite "
                 f"score by {line.loto_max_change:.3f}, more than its interval's "
                 f"half-width {line.suite.half_width:.3f}"
                 for line in ranking if line.loto_max_change > line.suite.half_width)


def _pairs(entries: tuple[Entry, ...], st: BoardStatistics
           ) -> dict[tuple[str, str], PairVerdict]:
    """Per ordered pair of entry keys the verdict."""
    pairs = {}
    for x, ex in enumerate(entries):
        for y, ey in enumerate(entries):
            if x != y:
                iv = _interval(st.difference, st.difference_low, st.difference_high, (x, y))
                verdict = ("better" if st.better[x, y] else "worse" if st.better[y, x]
                           else "tie")
                pairs[ex.key, ey.key] = PairVerdict(float(st.prob_improvement[x, y]), iv,
                                                    float(st.p_value[x, y]), verdict)
    return pairs


def _tracks(entries: tuple[Entry, ...], sources: Sequence[str], bs: BootstrapScores,
            st: BoardStatistics) -> dict[str, dict[str, Interval]]:
    """Per controller (with its folder's name when there are several) its tracks' suite
    scores and ``tuned − default``; empty unless both tracks are on the board."""
    tracks: dict[str, dict[str, Interval]] = {}
    if not {"default", "tuned"} <= {en.track for en in entries}:
        return tracks
    for e, en in enumerate(entries):
        name = en.label if len(sources) < 2 else f"{en.label} [{Path(en.source).name}]"
        tracks.setdefault(name, {})[en.track] = _interval(bs.suite, st.suite_low,
                                                          st.suite_high, e)
    for e, en in enumerate(entries):
        if en.track != "tuned":
            continue
        base = [k for k, o in enumerate(entries) if o.track == "default"
                and o.spec == en.spec and o.source == en.source]
        if base:
            name = en.label if len(sources) < 2 else f"{en.label} [{Path(en.source).name}]"
            tracks[name]["tuned − default"] = _interval(
                st.difference, st.difference_low, st.difference_high, (e, base[0]))
    return tracks


def _run_scores(split: BoardRows) -> dict[str, np.ndarray]:
    """Per entry key every scored run's score ``r`` (missing runs left out)."""
    run_sc: dict[str, np.ndarray] = {}
    for e, en in enumerate(split.entries):
        parts = [run_log_scores(c[split.entry_index[e]]) for c in split.costs]
        allr = np.concatenate(parts) if parts else np.zeros(0)
        run_sc[en.key] = allr[~np.isnan(allr)]
    return run_sc


def _pareto(scored, entries: tuple[Entry, ...]) -> tuple[ParetoPoint, ...]:
    """Per robot and entry the IQMs of the successful runs' cost components and torque total
    variation (no point for rows without the cost components)."""
    ok = scored[scored["status"] == "ok"]
    out = []
    for robot in sorted(dict.fromkeys(ok["robot"])):
        r = ok[ok["robot"] == robot]
        for en in entries:
            g = entry_rows(r, en)
            if not len(g):
                continue
            vals = [float(iqm(g[c].to_numpy(float))) for c in
                    ("cost_tracking", "cost_effort", "score_total_variation_Nm")]
            if np.isfinite(vals[:2]).any():  # rows without the cost components: no point
                out.append(ParetoPoint(str(robot), en.key, *vals))
    return tuple(out)


def _infrastructure(infra) -> tuple[dict[str, Any], ...]:
    """The infrastructure runs left out, as dicts (run id, folder, controller, track, task,
    state, failure)."""
    return tuple(
        {"run_id": int(r.run_id), "source": str(r.source), "controller": str(r.controller),
         "track": str(r.track), "task": str(r.task), "state": int(r.state),
         "failure": str(r.failure)} for r in infra.itertuples())


def _families(split: BoardRows, bs: BootstrapScores
              ) -> tuple[tuple[str, tuple[str, ...], dict[str, Interval]], ...]:
    """Per task family its tasks and per entry key its score with its interval."""
    if not split.tasks:
        return ()
    return tuple(
        (f.family, f.tasks, {en.key: _interval(f.score, f.low, f.high, e)
                             for e, en in enumerate(split.entries)})
        for f in family_scores(bs, split.tasks, task_families(split.scored)))
