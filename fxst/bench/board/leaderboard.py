"""The leaderboard of one or more bench folders: ``leaderboard.md``, one self-contained
``leaderboard.html`` (its Markdown rendered, PNG charts inlined as data URIs: it opens offline
and requests nothing) and the machine-readable ``leaderboard.json``
(:mod:`fxst.bench.board.as_json`).

Entries are (folder, track, controller): the same controller with tuned gains (track
``"tuned"``) is its own entry, shown beside its default-gains one. No entry's score depends on
another entry's runs (a fixed cost scale); the suite's ``reference_best`` is only the entry the
headline paired difference "Δ vs" is shown against. The definitions are those of
:mod:`fxst.bench.verdict.scores` (task score), :mod:`fxst.bench.verdict.aggregate` (suite score,
intervals, leave-one-task-out) and :mod:`fxst.bench.verdict.pairwise` (verdicts, Holm ranks);
docs/bench.md states them. Other parts of fxst add sections through :data:`SECTION_PROVIDERS`.
"""

from __future__ import annotations

import base64
import dataclasses
import importlib
import importlib.util
import io
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from fxst.bench.board.data import (
    Board,
    BoardSection,
    Entry,
    EntryScore,
    Interval,
    PairVerdict,
    ParetoPoint,
    TaskCell,
)
from fxst.bench.board.families import family_scores, task_families
from fxst.bench.board.markup import markdown_html, md_table
from fxst.bench.runs.store import read_bench_folders
from fxst.bench.tasks.suite import BenchError
from fxst.bench.verdict.aggregate import (
    CONFIDENCE,
    BootstrapScores,
    bootstrap_scores,
    leave_one_task_out,
    percentile_interval,
)
from fxst.bench.verdict.pairwise import (
    ALPHA,
    holm_ranks,
    paired_differences,
    probability_of_improvement,
    rank_labels,
    rank_rule,
    significantly_better,
)
from fxst.bench.verdict.scores import CLIP_L, FAIL_SCORE, SCORING_VERSION, margin, run_log_scores
from fxst.loop.failures import INFRASTRUCTURE
from fxst.rundir import atomic_write_text

__all__ = ["Interval", "Entry", "EntryScore", "TaskCell", "PairVerdict", "ParetoPoint",
           "BoardSection", "Board", "SECTION_PROVIDERS", "load_results", "board_rows",
           "build_board", "markdown", "html_page", "write_leaderboard"]

#: ``"module:function"`` of the functions that add a section to the board, each called as
#: ``f(board, rows) -> BoardSection | None`` when its module exists (the robustness ladders'
#: section); :func:`write_leaderboard` also takes more.
SECTION_PROVIDERS: tuple[str, ...] = ("fxst.bench.board.families:leaderboard_section",
                                      "fxst.bench.board.robustness:leaderboard_section")


def load_results(dirs: Sequence[str | Path], *, stream: TextIO | None = None
                 ):  # -> tuple[pandas.DataFrame, dict]
    """The rows of every folder, concatenated with a ``source`` column (the folder), and the
    first folder's ``bench.json``. A controller (and track) present in several folders is
    taken from the first. Folders of another suite hash or mode are refused, and other
    library versions warned about on ``stream`` (:func:`fxst.bench.runs.store.read_bench_folders`);
    folders of other task sets are refused too (BenchError naming both)."""
    import pandas as pd

    rows, metas = read_bench_folders(dirs, stream=stream)
    first_dir, first = str(dirs[0]), metas[0]
    for d, m in zip(map(str, dirs[1:]), metas[1:], strict=True):
        if m.get("tasks") != first.get("tasks"):
            only = sorted(set(m.get("tasks", [])) ^ set(first.get("tasks", [])))
            raise BenchError(f"{d!r} and {first_dir!r} ran different tasks of the same suite "
                             f"({', '.join(only[:4])}{' ...' if len(only) > 4 else ''} in one "
                             "only: --task, or a condition this fxst skipped); their suite "
                             "scores cannot be ranked together")
    frames: list = []
    seen: set[tuple[str, str]] = set()
    for d in map(str, dirs):
        df = rows[rows["source"] == d]
        if not len(df):
            continue
        df = board_rows(df)
        pairs = list(zip(df["controller_spec"], df["track"], strict=True))
        dup = np.array([k in seen for k in pairs], dtype=bool)
        df = df[~dup].copy()
        seen |= set(pairs)
        df["source"] = d
        frames.append(df)
    if not frames:
        raise BenchError(f"no finished runs in {', '.join(map(str, dirs))}")
    return pd.concat(frames, ignore_index=True), first


def board_rows(df):  # (pandas.DataFrame) -> pandas.DataFrame
    """The rows with the columns the board reads, defaults filled in for rows written before
    them: ``source`` "", ``track`` "default", ``plant_draw`` 0, ``kind_of_task`` from
    ``scored`` ("scored"/"margin"), ``cost_tracking``/``cost_effort`` NaN, ``converged``
    (succeeded and settled)."""
    df = df.copy()
    defaults: dict[str, Any] = {"source": "", "track": "default", "plant_draw": 0,
                                "cost_tracking": math.nan, "cost_effort": math.nan,
                                "score_total_variation_Nm": math.nan, "failure_kind": ""}
    for col, val in defaults.items():
        if col not in df.columns:
            df[col] = val
    if "kind_of_task" not in df.columns:
        df["kind_of_task"] = np.where(df["scored"].astype(bool), "scored", "margin")
    if "converged" not in df.columns:
        df["converged"] = (df["status"] == "ok") & np.isfinite(
            df.get("score_settling_time_s", math.nan))
    df["failure_kind"] = df["failure_kind"].fillna("").astype(str)
    df["plant_draw"] = df["plant_draw"].fillna(0).astype(np.int64)
    df["track"] = df["track"].fillna("default").astype(str)
    df["source"] = df["source"].fillna("").astype(str)
    return df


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


def build_board(df, meta: dict[str, Any], sources: Sequence[str], *, resamples: int = 2000,
                primary: str = "iae_norm_rad_s", converged_needed: float = 0.95,
                seed: int = 0) -> Board:
    """Compute the leaderboard from the rows ``df`` (the row contract of docs/bench.md; columns
    written before it get the defaults of :func:`board_rows`).

    Args:
        meta: the first folder's ``bench.json`` (suite, hash, mode, ``reference_best``).
        sources: the folders, as shown.
        resamples: bootstrap resamples ``B``; seed: the bootstrap's seed.
        converged_needed: the converged fraction a margin factor needs.
    """
    rows = board_rows(df)
    reference = meta["reference_best"]
    infra_mask = (rows["failure_kind"] == INFRASTRUCTURE).to_numpy()
    infra = rows[infra_mask]
    rows = rows[~infra_mask]
    notes: list[str] = []
    all_keys, entries = _entries(rows)
    full_index = {k: i for i, k in enumerate(all_keys)}
    n_all = len(all_keys)
    scored = rows[rows["kind_of_task"] == "scored"]
    tasks = tuple(sorted(dict.fromkeys(scored["task"])))
    costs, groups = [], []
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
    bs = bootstrap_scores(costs, groups, resamples=resamples, seed=seed, n_entries=n_all)
    sel_e = np.array([full_index[e.source, e.track, e.spec] for e in entries], dtype=np.int64)
    bs = BootstrapScores(*(getattr(bs, f.name)[sel_e] if f.name != "n_units" else bs.n_units
                           for f in dataclasses.fields(bs)))
    return _assemble(meta, sources, rows, scored, infra, entries, tasks, costs, bs,
                     sel_e, resamples, seed, primary, converged_needed, reference, notes)


def _assemble(meta: dict[str, Any], sources: Sequence[str], rows, scored, infra,
              entries: list[Entry], tasks: tuple[str, ...], costs: list[np.ndarray],
              bs: BootstrapScores, sel_e: np.ndarray, resamples: int, seed: int,
              primary: str, converged_needed: float, reference: str,
              notes: list[str]) -> Board:
    task_s, suite_pt, suite_samples = bs.task, bs.suite, bs.suite_samples
    s_lo, s_hi = percentile_interval(suite_samples)
    t_lo, t_hi = percentile_interval(bs.task_samples)
    g_lo, g_hi = percentile_interval(bs.gm_cost_samples)
    d, d_lo, d_hi = paired_differences(suite_pt, suite_samples)
    p_imp = probability_of_improvement([c[sel_e] for c in costs]) if costs else \
        np.full((len(sel_e), len(sel_e)), np.nan)
    better, p_val = significantly_better(suite_samples)
    order, rank = holm_ranks(suite_pt, better)
    ref_e = next((e for e, en in enumerate(entries)
                  if en.spec == reference and en.track == "default"), None)
    labels = rank_labels(rank)
    loto, loto_which = leave_one_task_out(task_s) if tasks else (
        np.zeros(len(sel_e)), np.full(len(sel_e), -1))
    kinds_by = _failure_kinds(scored)
    cells: dict[tuple[str, str], TaskCell] = {}
    for e, en in enumerate(entries):
        for j, t in enumerate(tasks):
            if bs.n_runs[e, j] == 0:
                continue
            cells[en.key, t] = TaskCell(
                Interval(float(task_s[e, j]), float(t_lo[e, j]), float(t_hi[e, j])),
                Interval(float(bs.gm_cost[e, j]), float(g_lo[e, j]), float(g_hi[e, j])),
                float(bs.success[e, j]), int(bs.n_runs[e, j]),
                kinds_by.get((en.source, en.track, en.spec, t), {}))
        missing = [t for j, t in enumerate(tasks) if bs.n_runs[e, j] == 0]
        if missing:
            notes.append(f"{en.key}: no scored run of {', '.join(missing[:4])}"
                         f"{' ...' if len(missing) > 4 else ''} (its suite score is over the "
                         "other tasks)")
    ranking = []
    for e in order:
        en = entries[e]
        mine = scored[(scored["source"] == en.source) & (scored["track"] == en.track)
                      & (scored["controller_spec"] == en.spec)]
        succ = float((mine["status"] == "ok").mean()) if len(mine) else math.nan
        ranking.append(EntryScore(
            en, Interval(float(suite_pt[e]), float(s_lo[e]), float(s_hi[e])), int(rank[e]),
            labels[e], succ, int(np.sum(bs.n_runs[e] > 0)), float(loto[e]),
            tasks[loto_which[e]] if loto_which[e] >= 0 else "",
            _margins(rows, en, converged_needed),
            Interval(float(d[e, ref_e]), float(d_lo[e, ref_e]), float(d_hi[e, ref_e]))
            if ref_e is not None else Interval(math.nan, math.nan, math.nan)))
    for line in ranking:
        if line.loto_max_change > line.suite.half_width:
            notes.append(f"{line.entry.key}: leaving out {line.loto_task} moves its suite "
                         f"score by {line.loto_max_change:.3f}, more than its interval's "
                         f"half-width {line.suite.half_width:.3f}")
    pairs = {}
    for x, ex in enumerate(entries):
        for y, ey in enumerate(entries):
            if x != y:
                iv = Interval(float(d[x, y]), float(d_lo[x, y]), float(d_hi[x, y]))
                verdict = "better" if better[x, y] else "worse" if better[y, x] else "tie"
                pairs[ex.key, ey.key] = PairVerdict(float(p_imp[x, y]), iv,
                                                    float(p_val[x, y]), verdict)
    tracks: dict[str, dict[str, Interval]] = {}
    if {"default", "tuned"} <= {en.track for en in entries}:
        for e, en in enumerate(entries):
            name = en.label if len(sources) < 2 else f"{en.label} [{Path(en.source).name}]"
            tracks.setdefault(name, {})[en.track] = Interval(
                float(suite_pt[e]), float(s_lo[e]), float(s_hi[e]))
        for e, en in enumerate(entries):
            if en.track != "tuned":
                continue
            base = [k for k, o in enumerate(entries) if o.track == "default"
                    and o.spec == en.spec and o.source == en.source]
            if base:
                name = en.label if len(sources) < 2 else f"{en.label} [{Path(en.source).name}]"
                b = base[0]
                tracks[name]["tuned − default"] = Interval(
                    float(d[e, b]), float(d_lo[e, b]), float(d_hi[e, b]))
    run_sc: dict[str, np.ndarray] = {}
    for e, en in enumerate(entries):
        parts = [run_log_scores(c[sel_e[e]]) for c in costs]
        allr = np.concatenate(parts) if parts else np.zeros(0)
        run_sc[en.key] = allr[~np.isnan(allr)]
    infra_list = tuple(
        {"run_id": int(r.run_id), "source": str(r.source), "controller": str(r.controller),
         "track": str(r.track), "task": str(r.task), "state": int(r.state),
         "failure": str(r.failure)} for r in infra.itertuples())
    skipped = tuple((s["task"], s["reason"]) for s in meta.get("skipped", []))
    fams = tuple(
        (f.family, f.tasks, {en.key: Interval(float(f.score[e]), float(f.low[e]),
                                              float(f.high[e])) for e, en in enumerate(entries)})
        for f in family_scores(bs, tasks, task_families(scored))) if tasks else ()
    return Board(meta.get("suite", "?"), str(meta.get("suite_version", "?")),
                 meta.get("suite_hash", "?"), meta.get("mode", "?"), SCORING_VERSION,
                 reference, resamples, seed, tuple(ranking), tasks, cells, pairs, tracks,
                 _pareto(scored, entries), infra_list, skipped, tuple(map(str, sources)),
                 primary, tuple(dict.fromkeys(notes)), run_sc,
                 str(meta.get("suite_source", "")), fams)


def _failure_kinds(scored) -> dict[tuple[str, str, str, str], dict[str, int]]:
    failed = scored[scored["status"] != "ok"]
    out: dict[tuple[str, str, str, str], dict[str, int]] = {}
    for (src, track, spec, task, kind), g in failed.groupby(
            ["source", "track", "controller_spec", "task", "failure_kind"], sort=True):
        out.setdefault((src, track, spec, task), {})[kind or "failed"] = len(g)
    return out


def _margins(rows, en: Entry, needed: float) -> dict[str, float]:
    import pandas as pd

    if "factor" not in rows.columns:
        return {}
    mine = rows[(rows["source"] == en.source) & (rows["track"] == en.track)
                & (rows["controller_spec"] == en.spec)]
    out: dict[str, float] = {}
    for robot, g in mine[mine["kind_of_task"] == "margin"].groupby("robot", sort=False):
        base = mine[(mine["kind_of_task"] == "scored") & (mine["robot"] == robot)
                    & (mine["condition"] == g["condition"].iloc[0])]
        both = pd.concat([p for p in (base, g) if len(p)])
        rates = both.groupby("factor")["converged"].mean()
        out[str(robot)] = margin(list(rates.index), list(rates.values), needed)
    return out


def _pareto(scored, entries: list[Entry]) -> tuple[ParetoPoint, ...]:
    from fxst.bench.verdict.scores import iqm

    ok = scored[scored["status"] == "ok"]
    out = []
    for robot in sorted(dict.fromkeys(ok["robot"])):
        r = ok[ok["robot"] == robot]
        for en in entries:
            g = r[(r["source"] == en.source) & (r["track"] == en.track)
                  & (r["controller_spec"] == en.spec)]
            if not len(g):
                continue
            vals = [float(iqm(g[c].to_numpy(float))) for c in
                    ("cost_tracking", "cost_effort", "score_total_variation_Nm")]
            if np.isfinite(vals[:2]).any():  # rows without the cost components: no point
                out.append(ParetoPoint(str(robot), en.key, *vals))
    return tuple(out)


# --- text -----------------------------------------------------------------------------------

def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None or not np.isfinite(x):
        return "—"
    v = round(float(x), digits)
    return f"{v if v != 0 else 0.0:.{digits}f}"  # no "-0.00"


def _iv(iv: Interval, digits: int = 2) -> str:
    if not np.isfinite(iv.point):
        return "—"
    return f"{_fmt(iv.point, digits)} [{_fmt(iv.low, digits)}, {_fmt(iv.high, digits)}]"


def _g(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{x:.3g}"


def _pct(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{100 * x:.0f} %"


def _margin_text(m: dict[str, float]) -> str:
    if not m:
        return "—"
    return f"{min(m.values()):g} (" + ", ".join(f"{k} {v:g}" for k, v in m.items()) + ")"


def _definitions(board: Board) -> str:
    pct = f"{100 * CONFIDENCE:g} %"
    return (
        f"Scoring version {board.scoring_version}. Per run: `r = clip(ln(1 / c), −L, L)` "
        "with `c` the run's unit-free cost (tracking + effort; 1 = holding the initial error "
        "for the whole run with no effort: a fixed scale, so no controller's score depends on "
        f"another's runs), `L = ln 100`; a failed run scores `{FAIL_SCORE:.2f}` (−2L), below "
        "any success. **Task score**: the mean of `r` over the task's runs (failures never "
        "trimmed; 0 = the no-progress cost, +1 ≈ 2.7× cheaper); the cost shown beside it is "
        "the geometric mean of the successful runs' costs. **Suite score**: the plain mean "
        f"over the scored tasks (no task trimmed). {pct} intervals: percentile, from "
        f"{board.resamples} bootstrap resamples, within each task of its plant draws (where it "
        "has ≥ 2; every state of a drawn plant with it) else of its runs, the same resampled "
        "runs for every controller (paired), each task's deviation scaled by √(n/(n−1)) for "
        f"its n units, seed {board.seed}. **Ranks**: {rank_rule(len(board.ranking))}. "
        f"**Δ vs {board.reference}**: the paired difference of suite scores against "
        f"{board.reference} (shown for reference; no score depends on it). Infrastructure "
        "failures are left out of every statistic.")


def _track_text(en: Entry) -> str:
    if en.track == "tuned" and en.searched_gains is not None:
        return f"tuned ({en.searched_gains} gains searched)"
    return en.track


def _sections_md(board: Board, sections: Sequence[BoardSection]) -> list[tuple[str, str]]:
    """(title, Markdown body) of every section of the page, in order; ``"Charts"`` is where
    the HTML puts its figures."""
    keys = [r.entry.key for r in board.ranking]
    head = ["rank", "controller", "track", f"suite score [{100 * CONFIDENCE:g} % CI]",
            f"Δ vs {board.reference} [{100 * CONFIDENCE:g} % CI]", "success rate", "tasks",
            "max leave-one-task-out change (task)", "margin (min; per robot)"]
    rows = [[r.rank_label, r.entry.key, _track_text(r.entry), _iv(r.suite), _iv(r.vs_reference),
             _pct(r.success_rate), str(r.n_tasks),
             f"{_fmt(r.loto_max_change, 3)} ({r.loto_task or '—'})",
             _margin_text(r.margins)] for r in board.ranking]
    out = [("Ranking", md_table(head, rows))]
    if board.tracks:
        cols = ["default", "tuned", "tuned − default"]
        out.append(("Default and tuned gains", md_table(
            ["controller"] + cols,
            [[name] + [_iv(v[c]) if c in v else "—" for c in cols]
             for name, v in board.tracks.items()])))
    out.append(("Charts", ""))
    trows = [[t] + [f"{_iv(board.cells[k, t].score)} · {_pct(board.cells[k, t].success_rate)}"
                    if (k, t) in board.cells else "—" for k in keys] for t in board.tasks]
    out.append(("Task scores [95 % CI] · success rate", md_table(["task"] + keys, trows)))
    crows = [[t] + [f"{_iv(board.cells[k, t].gm_cost, 3)} · "
                    f"{_pct(board.cells[k, t].success_rate)}"
                    if (k, t) in board.cells else "—" for k in keys] for t in board.tasks]
    out.append(("Geometric mean cost of the successful runs [95 % CI] · success rate",
                md_table(["task"] + keys, crows)))
    kinds = sorted({k for c in board.cells.values() for k in c.failure_kinds})
    frows = [[t, k] + [str(board.cells[k, t].failure_kinds.get(kind, 0)) for kind in kinds]
             + [str(board.cells[k, t].n_runs)]
             for t in board.tasks for k in keys
             if (k, t) in board.cells and board.cells[k, t].failure_kinds]
    out.append(("Failures per task and kind",
                md_table(["task", "controller"] + kinds + ["runs"], frows) if frows
                else "No scored run failed."))
    prow = [[x] + ["·" if x == y else _fmt(board.pairs[x, y].prob_improvement)
                   for y in keys] for x in keys]
    out.append(("Probability of improvement P(row < column)", md_table(["X \\ Y"] + keys, prow)))
    drow = [[x] + ["·" if x == y else f"{_iv(board.pairs[x, y].difference)} · p "
                   f"{_fmt(board.pairs[x, y].p_value, 3)} · {board.pairs[x, y].verdict}"
                   for y in keys] for x in keys]
    out.append(("Paired difference of suite scores S(row) − S(column) [95 % CI] · p · Holm "
                f"decision at α = {ALPHA:g} (better / worse / tie)",
                md_table(["X \\ Y"] + keys, drow)))
    if board.pareto:
        out.append(("Tracking, effort and smoothness per robot (IQM over successful runs)",
                    md_table(["robot", "controller", "tracking", "effort",
                            "total variation (N·m)"],
                           [[p.robot, p.key, _g(p.tracking), _g(p.effort),
                             _g(p.total_variation_Nm)] for p in board.pareto])))
    for s in sections:
        out.append((s.title, s.markdown))
    if board.infrastructure:
        out.append((f"Infrastructure failures ({len(board.infrastructure)}, not scored)",
                    "\n".join(f"- run {r['run_id']} ({r['controller']}, `{r['task']}`, "
                              f"state {r['state']}): {r['failure']}"
                              for r in board.infrastructure)))
    if board.skipped:
        out.append(("Skipped tasks", "\n".join(f"- `{t}`: {r}" for t, r in board.skipped)))
    if board.notes:
        out.append(("Notes", "\n".join(f"- {n}" for n in board.notes)))
    return out


def _intro(board: Board) -> list[str]:
    return [f"# Leaderboard: {board.suite} v{board.suite_version} ({board.mode})", "",
            f"Suite hash `{board.suite_hash}`; results from "
            f"{', '.join(f'`{s}`' for s in board.sources)}.", "", _definitions(board), ""]


def markdown(board: Board, sections: Sequence[BoardSection] = ()) -> str:
    """The leaderboard as Markdown."""
    out = _intro(board)
    for title, body in _sections_md(board, sections):
        if title == "Charts":
            continue
        out += [f"## {title}", "", body, ""]
    return "\n".join(out)


# --- charts and the page --------------------------------------------------------------------

def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _charts(board: Board, df) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    colors = [plt.get_cmap("tab20")(i) for i in range(20)]
    keys = [r.entry.key for r in board.ranking]
    fig, ax = plt.subplots(figsize=(7, 0.4 * len(keys) + 1.2))
    y = np.arange(len(keys))[::-1]
    sc = np.array([r.suite.point for r in board.ranking])
    lo = np.array([r.suite.low for r in board.ranking])
    hi = np.array([r.suite.high for r in board.ranking])
    ax.barh(y, np.nan_to_num(sc), color="#4c78a8")
    ax.errorbar(np.nan_to_num(sc), y, xerr=[np.maximum(np.nan_to_num(sc - lo), 0),
                                            np.maximum(np.nan_to_num(hi - sc), 0)],
                fmt="none", ecolor="k", capsize=3)
    ax.set_yticks(y, [f"{r.rank_label}  {r.entry.key}" for r in board.ranking])
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_xlabel(f"suite score ({100 * CONFIDENCE:g} % CI; 0 = the no-progress cost)")
    out.append(("Suite score", _png(fig)))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    tau = np.linspace(FAIL_SCORE - 0.5, CLIP_L + 0.5, 400)
    drawn = 0
    for i, k in enumerate(keys):
        r = board.run_scores.get(k, np.zeros(0))
        if len(r):
            ax.step(tau, [(r > x).mean() for x in tau], where="post", label=k,
                    color=colors[i % len(colors)], ls=("-", "--", ":")[(i // len(colors)) % 3])
            drawn += 1
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_xlabel("τ (per-run score; failed runs at −2L)")
    ax.set_ylabel("fraction of runs with score > τ")
    ax.set_ylim(0, 1.02)
    if drawn:
        ax.legend(fontsize=7, ncol=2)
    out.append(("Performance profiles (score distributions over every scored run)", _png(fig)))
    plt.close(fig)

    robots = list(dict.fromkeys(p.robot for p in board.pareto))
    if robots:
        ncol = min(3, len(robots))
        nrow = math.ceil(len(robots) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
        tv = np.array([p.total_variation_Nm for p in board.pareto], dtype=float)
        for a, robot in zip(axes.flat, robots, strict=False):
            pts = [p for p in board.pareto if p.robot == robot]
            rtv = np.array([p.total_variation_Nm for p in pts], dtype=float)
            top = np.nanmax(rtv) if np.isfinite(rtv).any() else 1.0
            for p in pts:
                i = keys.index(p.key) if p.key in keys else 0
                size = 20 + 180 * (p.total_variation_Nm / top if np.isfinite(
                    p.total_variation_Nm) and top > 0 else 0.0)
                a.scatter([p.effort], [p.tracking], s=size, color=colors[i % len(colors)],
                          label=p.key, alpha=0.8)
            a.set_title(robot)
            a.set_xlabel("effort (IQM)")
            a.set_ylabel("tracking (IQM)")
        for a in list(axes.flat)[len(robots):]:
            a.axis("off")
        if np.isfinite(tv).any():
            axes.flat[0].legend(fontsize=6)
        fig.tight_layout()
        out.append(("Tracking against effort per robot (marker area: total variation of the "
                    "torque)", _png(fig)))
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    sd = df[df["kind_of_task"] == "scored"] if "kind_of_task" in df else df[df["scored"]]
    plotted = 0
    for i, line in enumerate(board.ranking):
        en = line.entry
        g = sd[(sd["controller_spec"] == en.spec) & (sd["track"] == en.track)
               & (sd["source"] == en.source) & np.isfinite(sd["score_settling_time_s"])]
        if len(g):
            ax.scatter(g["e0_norm_rad"], g["score_settling_time_s"], s=8, label=en.key,
                       alpha=0.7, color=colors[i % len(colors)],
                       marker="os^v"[(i // len(colors)) % 4])
            plotted += 1
    ax.set_xlabel("‖e(0)‖ (rad)")
    ax.set_ylabel("settling time (s)")
    if plotted:
        ax.legend(fontsize=7, ncol=2, markerscale=2)
    else:
        ax.text(0.5, 0.5, "no run settled into the band", ha="center", transform=ax.transAxes)
    out.append(("Settling time against initial error (settled runs)", _png(fig)))
    plt.close(fig)
    return out


def html_page(board: Board, df, sections: Sequence[BoardSection] = ()) -> str:
    """The leaderboard as one self-contained HTML page (no external resource): the Markdown of
    :func:`markdown` rendered, and the charts."""
    import html

    rows = board_rows(df)
    body = [markdown_html("\n".join(_intro(board)))]
    for title, md in _sections_md(board, sections):
        if title == "Charts":
            figs = _charts(board, rows)
        else:
            figs = []
        sec = [s for s in sections if s.title == title]
        if sec:
            figs += list(sec[0].figures)
        body.append(markdown_html(f"## {title}\n\n{md}"))
        body += [f"<figure><img alt='{html.escape(t)}' src='{src}'><figcaption>"
                 f"{html.escape(t)}</figcaption></figure>" for t, src in figs]
    style = ("body{font-family:sans-serif;margin:2em;max-width:90em}table{border-collapse:"
             "collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;"
             "text-align:right}td:first-child,th:first-child{text-align:left}img{max-width:100%}"
             "figure{display:inline-block;margin:0 1em 1em 0}code{background:#f3f3f3}")
    title = f"Leaderboard: {board.suite} v{board.suite_version} ({board.mode})"
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n")


def _providers(extra: Sequence[Callable[..., BoardSection | None]]
               ) -> list[Callable[..., BoardSection | None]]:
    out: list[Callable[..., BoardSection | None]] = []
    for ref in SECTION_PROVIDERS:
        mod, _, fn = ref.partition(":")
        try:
            found = importlib.util.find_spec(mod) is not None
        except ModuleNotFoundError:
            found = False
        if found:
            f = getattr(importlib.import_module(mod), fn, None)
            if f is not None:
                out.append(f)
    return out + list(extra)


def write_leaderboard(dirs: Sequence[str | Path], out: str | Path, *,
                      sections: Sequence[Callable[..., BoardSection | None]] = ()
                      ) -> tuple[Path, Path, Path]:
    """Rank the results of ``dirs`` together and write ``leaderboard.md``, ``leaderboard.html``
    and ``leaderboard.json`` into ``out`` (atomically).

    Args:
        sections: more section providers ``f(board, rows) -> BoardSection | None``, after
            those of :data:`SECTION_PROVIDERS`.
    """
    from fxst.bench.board.as_json import board_json
    from fxst.bench.tasks.suite import suite_of

    df, meta = load_results(dirs)
    resamples, primary, needed = 2000, "iae_norm_rad_s", 0.95
    seed = meta.get("seed")
    st = suite_of(meta.get("suite_source"), str(meta.get("suite_hash")),
                  [int(seed)] if seed is not None else [])
    if st is not None:  # else the suite file moved: the defaults above
        resamples, primary = st.bootstrap_resamples, st.primary
        needed = st.margin.converged_fraction if st.margin else needed
    board = build_board(df, meta, [str(d) for d in dirs], resamples=resamples,
                        primary=primary, converged_needed=needed)
    secs = [s for s in (f(board, df) for f in _providers(sections)) if s is not None]
    p = Path(out)
    md, page, js = p / "leaderboard.md", p / "leaderboard.html", p / "leaderboard.json"
    atomic_write_text(md, markdown(board, secs))
    atomic_write_text(page, html_page(board, df, secs))
    atomic_write_text(js, board_json(board, secs))
    return md, page, js
