"""The leaderboard of one or more bench folders: ``leaderboard.md`` and one self-contained
``leaderboard.html`` (tables and inline PNG charts as base64 data URIs: it opens offline and
requests nothing).

Contents: the ranking (suite score with its 95 % stratified-bootstrap CI, failure rate, mean
CVaR₁₀ of the cost, robustness margin), the per-task scores with CIs, the
performance profiles (Dolan & Moré 2002: for each controller the fraction of tasks whose IQM
cost is within a factor τ of the best controller's), and settling time against the initial
error. Folders of different suite hashes or modes are refused side by side, with the reason.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.scores import SuiteScore, TaskStats, margin, normalise, suite_score, task_stats
from fxst.bench.store import read_bench, read_bench_runs
from fxst.bench.suite import BenchError
from fxst.rundir import atomic_write_text

__all__ = ["Board", "ControllerRow", "load_results", "build_board", "markdown", "html_page",
           "write_leaderboard"]


@dataclass(frozen=True)
class ControllerRow:
    """One controller's line of the ranking: label, spec, suite score, failure rate over the
    scored runs, mean CVaR₁₀ of the cost over the scored tasks, and margins per robot (the
    largest factor on the margin condition with enough runs converged; NaN if not run)."""

    label: str
    spec: str
    suite: SuiteScore
    failure_rate: float
    cvar10_mean: float
    margins: dict[str, float]


@dataclass(frozen=True)
class Board:
    """Everything the leaderboard shows."""

    suite: str
    suite_version: str
    suite_hash: str
    mode: str
    ranking: tuple[ControllerRow, ...]
    tasks: tuple[str, ...]
    stats: dict[tuple[str, str], TaskStats]           # (spec, task) → stats of the cost
    scores: dict[tuple[str, str], tuple[float, float, float]]  # normalised score, CI
    skipped: tuple[tuple[str, str], ...]
    sources: tuple[str, ...]
    references: tuple[str, str]
    primary: str
    notes: tuple[str, ...]


def load_results(dirs: Sequence[str | Path]):  # -> tuple[pandas.DataFrame, dict]
    """The rows of every folder, concatenated (a controller present in several folders is
    taken from the first), and the first folder's ``bench.json``. Folders of another suite
    hash or mode are refused (BenchError naming both)."""
    import pandas as pd

    metas = [(str(d), read_bench(d)) for d in dirs]
    first_dir, first = metas[0]
    for d, m in metas[1:]:
        for key, what in (("suite_hash", "suite version"), ("mode", "mode")):
            if m.get(key) != first.get(key):
                raise BenchError(
                    f"{d!r} and {first_dir!r} ran different {what}s ({key} "
                    f"{m.get(key)} (suite {m.get('suite')} v{m.get('suite_version')}) vs "
                    f"{first.get(key)} (suite {first.get('suite')} v"
                    f"{first.get('suite_version')})); their scores cannot be ranked together")
        if m.get("tasks") != first.get("tasks"):
            only = sorted(set(m.get("tasks", [])) ^ set(first.get("tasks", [])))
            raise BenchError(f"{d!r} and {first_dir!r} ran different tasks of the same suite "
                             f"({', '.join(only[:4])}{' ...' if len(only) > 4 else ''} in one "
                             "only: --task, or a condition this fxst skipped); their suite "
                             "scores cannot be ranked together")
    frames: list = []
    seen: set[str] = set()
    for d, _ in metas:
        df = read_bench_runs(d)
        if not len(df):
            continue
        df = df[~df["controller_spec"].isin(seen)]
        seen |= set(df["controller_spec"])
        frames.append(df)
    if not frames:
        raise BenchError(f"no finished runs in {', '.join(map(str, dirs))}")
    return pd.concat(frames, ignore_index=True), first


def build_board(df, meta: dict[str, Any], sources: Sequence[str], *, resamples: int = 2000,
                primary: str = "iae_norm_rad_s", converged_needed: float = 0.95,
                seed: int = 0) -> Board:
    """Compute the leaderboard from the rows ``df`` (see :func:`fxst.bench.runner.chunk_rows`)."""
    best, worst = meta["reference_best"], meta["reference_worst"]
    specs = list(dict.fromkeys(df["controller_spec"]))
    labels = dict(zip(df["controller_spec"], df["controller"], strict=False))
    scored = df[df["scored"]]
    tasks = tuple(dict.fromkeys(scored["task"]))
    stats: dict[tuple[str, str], TaskStats] = {}
    costs: dict[tuple[str, str], np.ndarray] = {}
    for (spec, task), g in df.groupby(["controller_spec", "task"], sort=False):
        g = g.sort_values("state")
        c = g["cost"].to_numpy(float)
        costs[spec, task] = c
        stats[spec, task] = task_stats(c, (g["status"] != "ok").to_numpy(),
                                       g["converged"].to_numpy(bool), resamples=resamples,
                                       seed=seed)
    notes: list[str] = []
    refs: dict[str, tuple[float, float]] = {}
    for task in tasks:
        if (best, task) in stats and (worst, task) in stats:
            refs[task] = (stats[best, task].iqm, stats[worst, task].iqm)
            if refs[task][0] >= refs[task][1]:
                notes.append(f"{task}: the 0-point reference {labels.get(worst, worst)} is not "
                             f"worse than the 100-point one {labels.get(best, best)} "
                             f"(IQM {refs[task][1]:.4g} vs {refs[task][0]:.4g})")
    scores: dict[tuple[str, str], tuple[float, float, float]] = {}
    ranking = []
    for spec in specs:
        task_costs, task_refs = [], []
        for task in tasks:
            if (spec, task) not in stats or task not in refs:
                continue
            s, (jb, jw) = stats[spec, task], refs[task]
            lo, hi = normalise(s.ci_high, jb, jw), normalise(s.ci_low, jb, jw)
            scores[spec, task] = (normalise(s.iqm, jb, jw), lo, hi)
            task_costs.append(costs[spec, task])
            task_refs.append(refs[task])
        ss = suite_score(task_costs, task_refs, resamples=resamples, seed=seed)
        mine = scored[scored["controller_spec"] == spec]
        fr = float((mine["status"] != "ok").mean()) if len(mine) else math.nan
        cv = [stats[spec, t].cvar10 for t in tasks if (spec, t) in stats]
        margins: dict[str, float] = {}
        mrows = df[(df["controller_spec"] == spec) & (~df["scored"])]
        for robot, g in mrows.groupby("robot", sort=False):
            base = df[(df["controller_spec"] == spec) & df["scored"] & (df["robot"] == robot)
                      & (df["condition"] == g["condition"].iloc[0])]
            parts = [base, g]
            allr = [p for p in parts if len(p)]
            import pandas as pd

            both = pd.concat(allr)
            rates = both.groupby("factor")["converged"].mean()
            margins[robot] = margin(list(rates.index), list(rates.values), converged_needed)
        ranking.append(ControllerRow(labels.get(spec, spec), spec, ss, fr,
                                     float(np.mean(cv)) if cv else math.nan, margins))
    ranking.sort(key=lambda r: (-r.suite.score if np.isfinite(r.suite.score) else math.inf,
                                r.label))
    skipped = tuple((s["task"], s["reason"]) for s in meta.get("skipped", []))
    return Board(meta.get("suite", "?"), str(meta.get("suite_version", "?")),
                 meta.get("suite_hash", "?"), meta.get("mode", "?"), tuple(ranking), tasks,
                 stats, scores, skipped, tuple(map(str, sources)), (best, worst), primary,
                 tuple(notes))


def _fmt(x: float, digits: int = 1) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def _ci(t: tuple[float, float, float]) -> str:
    return f"{_fmt(t[0])} [{_fmt(t[1])}, {_fmt(t[2])}]"


def _margin_text(m: dict[str, float]) -> str:
    if not m:
        return "—"
    return f"{min(m.values()):g} (" + ", ".join(f"{k} {v:g}" for k, v in m.items()) + ")"


def _label(board: Board, spec: str) -> str:
    for r in board.ranking:
        if r.spec == spec:
            return r.label
    return spec


def _tables(board: Board) -> tuple[list[str], list[list[str]], list[str], list[list[str]]]:
    head = ["rank", "controller", "suite score [95 % CI]", "failure rate", "mean CVaR10 cost",
            "margin (min; per robot)"]
    rows = [[str(i + 1), r.label,
             f"{_fmt(r.suite.score)} [{_fmt(r.suite.ci_low)}, {_fmt(r.suite.ci_high)}]",
             f"{100 * r.failure_rate:.1f} %" if np.isfinite(r.failure_rate) else "—",
             f"{r.cvar10_mean:.4g}" if np.isfinite(r.cvar10_mean) else "—",
             _margin_text(r.margins)] for i, r in enumerate(board.ranking)]
    thead = ["task"] + [r.label for r in board.ranking]
    trows = [[t] + [_ci(board.scores[r.spec, t]) if (r.spec, t) in board.scores else "—"
                    for r in board.ranking] for t in board.tasks]
    return head, rows, thead, trows


def markdown(board: Board) -> str:
    """The leaderboard as Markdown."""
    head, rows, thead, trows = _tables(board)

    def table(h: list[str], rs: list[list[str]]) -> str:
        lines = ["| " + " | ".join(h) + " |", "|" + "---|" * len(h)]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rs]
        return "\n".join(lines)

    best, worst = (_label(board, s) for s in board.references)
    out = [f"# Leaderboard: {board.suite} v{board.suite_version} ({board.mode})", "",
           f"Suite hash `{board.suite_hash}`; results from {', '.join(board.sources)}.", "",
           f"Task score: `100 (J_worst − J) / (J_worst − J_best)`, `J` the interquartile mean "
           f"of the cost `{board.primary}` over the task's initial states (failed runs: "
           f"`max(value, 2‖e0‖T)`), `J_best` = {best} (100), `J_worst` = {worst} (0). Suite "
           "score: the mean over tasks; 95 % CIs by (stratified) bootstrap over the states. "
           "Margin: the largest factor on the margin condition's perturbation with ≥ 95 % of "
           "runs converged.", "", "## Ranking", "", table(head, rows), "",
           "## Scores per task [95 % CI]", "", table(thead, trows), ""]
    if board.skipped:
        out += ["## Skipped tasks", ""] + [f"- `{t}`: {r}" for t, r in board.skipped] + [""]
    if board.notes:
        out += ["## Notes", ""] + [f"- {n}" for n in board.notes] + [""]
    return "\n".join(out)


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _charts(board: Board, df) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    labels = [r.label for r in board.ranking]
    fig, ax = plt.subplots(figsize=(7, 0.4 * len(labels) + 1.2))
    y = np.arange(len(labels))[::-1]
    sc = np.array([r.suite.score for r in board.ranking])
    lo = np.array([r.suite.ci_low for r in board.ranking])
    hi = np.array([r.suite.ci_high for r in board.ranking])
    ax.barh(y, np.nan_to_num(sc), color="#4c78a8")
    ax.errorbar(np.nan_to_num(sc), y, xerr=[np.nan_to_num(sc - lo), np.nan_to_num(hi - sc)],
                fmt="none", ecolor="k", capsize=3)
    ax.set_yticks(y, labels)
    ax.axvline(0, color="grey", lw=0.8)
    ax.axvline(100, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("suite score (95 % CI)")
    out.append(("Suite score", _png(fig)))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    all_ratios: dict[str, np.ndarray] = {}
    for r in board.ranking:
        ratios = []
        for t in board.tasks:
            vals = [board.stats[s.spec, t].iqm for s in board.ranking
                    if (s.spec, t) in board.stats]
            m = min(vals)
            if (r.spec, t) in board.stats and m > 0:
                ratios.append(board.stats[r.spec, t].iqm / m)
        if ratios:
            all_ratios[r.label] = np.array(ratios)
    top = max([10.0] + [1.1 * float(a.max()) for a in all_ratios.values()])
    tau = np.logspace(0, np.log10(top), 300)
    colors = [plt.get_cmap("tab20")(i) for i in range(20)]
    for i, (label, ratios_a) in enumerate(all_ratios.items()):
        ax.step(tau, [(ratios_a <= x).mean() for x in tau], where="post", label=label,
                color=colors[i % len(colors)], ls=("-", "--", ":")[(i // len(colors)) % 3])
    ax.set_xscale("log")
    ax.set_xlabel("τ (cost within τ × the best controller's)")
    ax.set_ylabel("fraction of tasks")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7, ncol=2)
    out.append(("Performance profiles", _png(fig)))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    sd = df[df["scored"]]
    plotted = 0
    for i, r in enumerate(board.ranking):
        g = sd[(sd["controller_spec"] == r.spec) & np.isfinite(sd["score_settling_time_s"])]
        if len(g):
            ax.scatter(g["e0_norm_rad"], g["score_settling_time_s"], s=8, label=r.label,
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


def html_page(board: Board, df) -> str:
    """The leaderboard as one self-contained HTML page (no external resource)."""
    head, rows, thead, trows = _tables(board)
    esc = html.escape

    def table(h: list[str], rs: list[list[str]]) -> str:
        th = "".join(f"<th>{esc(c)}</th>" for c in h)
        body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in rs)
        return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"

    md = markdown(board).split("## Ranking")[0].splitlines()[2:]
    intro = "".join(f"<p>{esc(line)}</p>" for line in md if line.strip())
    charts = "".join(f"<figure><img alt='{esc(t)}' src='{src}'><figcaption>{esc(t)}"
                     "</figcaption></figure>" for t, src in _charts(board, df))
    extra = ""
    if board.skipped:
        extra += "<h2>Skipped tasks</h2><ul>" + "".join(
            f"<li><code>{esc(t)}</code>: {esc(r)}</li>" for t, r in board.skipped) + "</ul>"
    if board.notes:
        extra += "<h2>Notes</h2><ul>" + "".join(f"<li>{esc(n)}</li>" for n in board.notes) \
            + "</ul>"
    style = ("body{font-family:sans-serif;margin:2em;max-width:80em}table{border-collapse:"
             "collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;"
             "text-align:right}td:first-child,th:first-child{text-align:left}img{max-width:100%}"
             "figure{display:inline-block;margin:0 1em 1em 0}")
    title = f"Leaderboard: {board.suite} v{board.suite_version} ({board.mode})"
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{esc(title)}</title>"
            f"<style>{style}</style></head><body><h1>{esc(title)}</h1>{intro}"
            f"<h2>Ranking</h2>{table(head, rows)}<h2>Charts</h2>{charts}"
            f"<h2>Scores per task [95 % CI]</h2>{table(thead, trows)}{extra}</body></html>\n")


def write_leaderboard(dirs: Sequence[str | Path], out: str | Path) -> tuple[Path, Path]:
    """Rank the results of ``dirs`` together and write ``leaderboard.md`` and
    ``leaderboard.html`` into ``out`` (atomically)."""
    from fxst.bench.ladders import DEFAULT_PASS_RATE
    from fxst.bench.robustness import robustness_section
    from fxst.bench.suite import load_suite

    df, meta = load_results(dirs)
    resamples, primary, needed = 2000, "iae_norm_rad_s", 0.95
    pass_rate = DEFAULT_PASS_RATE
    src = meta.get("suite_source")
    try:
        st = load_suite(src)
        if st.hash == meta.get("suite_hash"):
            resamples, primary = st.bootstrap_resamples, st.primary
            needed = st.margin.converged_fraction if st.margin else needed
            pass_rate = st.ladders.pass_rate if st.ladders else pass_rate
    except BenchError:
        pass  # the suite file moved: the defaults above
    # robustness ladders (task L, fxst.bench.robustness): their own section and numbers
    rob_md, rob_html, rob_json = robustness_section(df, pass_rate=pass_rate, resamples=1000)
    if "kind_of_task" in df.columns:
        df = df[df["kind_of_task"] != "ladder"]  # ladder rows are not in the main board
    board = build_board(df, meta, [str(d) for d in dirs], resamples=resamples,
                        primary=primary, converged_needed=needed)
    p = Path(out)
    md, page = p / "leaderboard.md", p / "leaderboard.html"
    atomic_write_text(md, markdown(board) + (f"\n{rob_md}\n" if rob_md else ""))
    atomic_write_text(page, html_page(board, df).replace("</body>", f"{rob_html}</body>"))
    if rob_json:  # the ladders' numbers (B1's leaderboard.json takes them as "robustness")
        atomic_write_text(p / "leaderboard.json", json.dumps({"robustness": rob_json},
                                                             indent=1))
    return md, page
