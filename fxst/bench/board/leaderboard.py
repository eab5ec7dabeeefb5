"""The leaderboard of one or more bench folders: ``leaderboard.md``, one self-contained
``leaderboard.html`` (its Markdown rendered, PNG charts inlined as data URIs: it opens offline
and requests nothing) and the machine-readable ``leaderboard.json``
(:mod:`fxst.bench.board.as_json`).

Entries are (folder, track, controller): the same controller with tuned gains (track
``"tuned"``) is its own entry, shown beside its default-gains one. No entry's score depends on
another entry's runs (a fixed cost scale); the suite's ``reference_best`` is only the entry the
headline paired difference "Δ vs" is shown against. Every number shown is the verdict's: the
rows are read by :func:`fxst.bench.verdict.rows.load_results` and the
:class:`~fxst.bench.verdict.data.Board` built by :func:`fxst.bench.verdict.board.build_board`
(both importable here too, as they were before the verdict and the board were apart); this
module only draws it. docs/bench.md states the definitions. Other parts of fxst add sections
through :data:`SECTION_PROVIDERS`.
"""

from __future__ import annotations

import base64
import importlib
import importlib.util
import io
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from fxst.bench.board.data import BoardSection
from fxst.bench.board.markup import markdown_html, md_table
from fxst.bench.verdict.aggregate import CONFIDENCE, performance_profile
from fxst.bench.verdict.board import build_board, suite_settings
from fxst.bench.verdict.data import (
    Board,
    Entry,
    Interval,
)
from fxst.bench.verdict.pairwise import ALPHA, rank_rule
from fxst.bench.verdict.rows import board_rows, entry_rows, load_results
from fxst.bench.verdict.scores import CLIP_L, FAIL_SCORE
from fxst.rundir import atomic_write_text

__all__ = ["SECTION_PROVIDERS", "markdown", "html_page", "write_leaderboard"]

#: ``"module:function"`` of the functions that add a section to the board, each called as
#: ``f(board, rows) -> BoardSection | None`` when its module exists (the robustness ladders'
#: section); :func:`write_leaderboard` also takes more.
SECTION_PROVIDERS: tuple[str, ...] = ("fxst.bench.board.families:leaderboard_section",
                                      "fxst.bench.board.robustness:leaderboard_section")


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


def _pyplot():  # -> the module matplotlib.pyplot, on the Agg backend
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _colors(plt) -> list[tuple[float, float, float, float]]:
    """The 20 colours of the entries, by rank (``tab20``)."""
    return [plt.get_cmap("tab20")(i) for i in range(20)]


def _suite_chart(board: Board) -> str:
    """Suite scores with their intervals, a bar per entry (best on top)."""
    plt = _pyplot()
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
    png = _png(fig)
    plt.close(fig)
    return png


def _profile_chart(board: Board) -> str:
    """Performance profiles: per entry the fraction of its scored runs above each score."""
    plt = _pyplot()
    colors = _colors(plt)
    fig, ax = plt.subplots(figsize=(7, 4))
    tau = np.linspace(FAIL_SCORE - 0.5, CLIP_L + 0.5, 400)
    drawn = 0
    for i, k in enumerate(r.entry.key for r in board.ranking):
        r = board.run_scores.get(k, np.zeros(0))
        if len(r):
            ax.step(tau, performance_profile(r, tau), where="post", label=k,
                    color=colors[i % len(colors)], ls=("-", "--", ":")[(i // len(colors)) % 3])
            drawn += 1
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_xlabel("τ (per-run score; failed runs at −2L)")
    ax.set_ylabel("fraction of runs with score > τ")
    ax.set_ylim(0, 1.02)
    if drawn:
        ax.legend(fontsize=7, ncol=2)
    png = _png(fig)
    plt.close(fig)
    return png


def _pareto_chart(board: Board) -> str | None:
    """Tracking against effort, a panel per robot (marker area: the torque's total
    variation); None without Pareto points."""
    robots = list(dict.fromkeys(p.robot for p in board.pareto))
    if not robots:
        return None
    plt = _pyplot()
    colors = _colors(plt)
    keys = [r.entry.key for r in board.ranking]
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
    png = _png(fig)
    plt.close(fig)
    return png


def _settling_chart(board: Board, rows) -> str:
    """Settling time against the initial error, a point per settled scored run (``rows``:
    the bench rows with the columns of :func:`board_rows`)."""
    plt = _pyplot()
    colors = _colors(plt)
    fig, ax = plt.subplots(figsize=(7, 4))
    sd = rows[rows["kind_of_task"] == "scored"] if "kind_of_task" in rows else \
        rows[rows["scored"]]
    plotted = 0
    for i, line in enumerate(board.ranking):
        g = entry_rows(sd, line.entry)
        g = g[np.isfinite(g["score_settling_time_s"])]
        if len(g):
            ax.scatter(g["e0_norm_rad"], g["score_settling_time_s"], s=8, label=line.entry.key,
                       alpha=0.7, color=colors[i % len(colors)],
                       marker="os^v"[(i // len(colors)) % 4])
            plotted += 1
    ax.set_xlabel("‖e(0)‖ (rad)")
    ax.set_ylabel("settling time (s)")
    if plotted:
        ax.legend(fontsize=7, ncol=2, markerscale=2)
    else:
        ax.text(0.5, 0.5, "no run settled into the band", ha="center", transform=ax.transAxes)
    png = _png(fig)
    plt.close(fig)
    return png


def _charts(board: Board, rows) -> list[tuple[str, str]]:
    """The page's charts, (caption, PNG data URI) each, in order."""
    out = [("Suite score", _suite_chart(board)),
           ("Performance profiles (score distributions over every scored run)",
            _profile_chart(board))]
    pareto = _pareto_chart(board)
    if pareto is not None:
        out.append(("Tracking against effort per robot (marker area: total variation of the "
                    "torque)", pareto))
    out.append(("Settling time against initial error (settled runs)",
                _settling_chart(board, rows)))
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

    df, meta = load_results(dirs)
    settings = suite_settings(meta)  # the defaults when the suite file moved
    board = build_board(df, meta, [str(d) for d in dirs], resamples=settings.resamples,
                        primary=settings.primary, converged_needed=settings.converged_needed)
    secs = [s for s in (f(board, df) for f in _providers(sections)) if s is not None]
    p = Path(out)
    md, page, js = p / "leaderboard.md", p / "leaderboard.html", p / "leaderboard.json"
    atomic_write_text(md, markdown(board, secs))
    atomic_write_text(page, html_page(board, df, secs))
    atomic_write_text(js, board_json(board, secs))
    return md, page, js
