"""The leaderboard's "Robustness ladders" section: per robot a table of the fraction passed (AUC)
per ladder and controller and the successes per rung, one small-multiples figure per robot, and
the numbers for ``leaderboard.json`` (:func:`robustness_json`), drawn from the ladders' verdict
(:mod:`fxst.bench.verdict.ladders`, which states the definitions; its names are importable
here too, as they were before the verdict and the board were apart).
"""

from __future__ import annotations

import base64
import io
import math
from typing import Any

import numpy as np

from fxst.bench.board.data import BoardSection
from fxst.bench.board.markup import md_table
from fxst.bench.tasks.ladders import DEFAULT_PASS_RATE, UNITS
from fxst.bench.verdict.data import Board
from fxst.bench.verdict.ladders import (
    ladder_infrastructure_runs,
    ladder_scores,
    rung_stats,
)

__all__ = ["robustness_json", "robustness_figure", "robustness_section", "leaderboard_section",
           "suite_pass_rate"]


def _unit(ladder: str) -> str:
    if ladder in UNITS:
        return UNITS[ladder]
    if ladder.startswith("mass_j"):
        return UNITS["link_mass"]
    return ""


def _num(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def robustness_json(df: Any, *, pass_rate: float = DEFAULT_PASS_RATE, resamples: int = 1000,
                    seed: int = 0) -> dict[str, Any]:
    """The numbers for ``leaderboard.json``: ``{"pass_rate", "definitions",
    "n_infrastructure", "robots": {robot: {ladder: {"unit", "rungs": [...], "controllers":
    {controller: {"fraction_passed", "auc", "first_failed_rung", "per_rung": [{"rung",
    "rung_index", "n", "n_ok", "success", "success_ci", "iqm_cost", "iqm_cost_ci"}]}}}}}}``
    (NaN written as null)."""
    stats = rung_stats(df, resamples=resamples, seed=seed)
    scores = {(s.robot, s.ladder, s.controller): s for s in ladder_scores(stats, pass_rate)}
    n_infra = ladder_infrastructure_runs(df)
    robots: dict[str, Any] = {}
    for s in stats:
        lad_d = robots.setdefault(s.robot, {}).setdefault(
            s.ladder, {"unit": _unit(s.ladder), "rungs": [], "controllers": {}})
        if s.rung not in lad_d["rungs"]:
            lad_d["rungs"].append(s.rung)
        sc = scores[s.robot, s.ladder, s.controller]
        c = lad_d["controllers"].setdefault(s.controller, {
            "fraction_passed": sc.fraction_passed, "auc": sc.auc,
            "first_failed_rung": _num(sc.first_failed_rung), "per_rung": []})
        c["per_rung"].append({
            "rung": s.rung, "rung_index": s.rung_index, "n": s.n, "n_ok": s.n_ok,
            "success": s.success, "success_ci": [_num(s.success_low), _num(s.success_high)],
            "iqm_cost": _num(s.iqm_cost), "iqm_cost_ci": [_num(s.cost_low), _num(s.cost_high)]})
    for lads in robots.values():
        for lad_d in lads.values():
            lad_d["rungs"].sort(key=lambda r: next(
                p["rung_index"] for c in lad_d["controllers"].values() for p in c["per_rung"]
                if p["rung"] == r))
    return {"pass_rate": pass_rate, "n_infrastructure": n_infra, "definitions": {
        "success": "status ok (not failed, not_converged included in failed)",
        "success_ci": "95 % Wilson score interval",
        "iqm_cost": "interquartile mean of cost over the successful runs; CI: 95 % "
                    f"percentile bootstrap, {resamples} resamples",
        "fraction_passed": f"rungs with success >= {pass_rate:g}, consecutive from the "
                           "mildest, over the ladder's rungs",
        "auc": "mean success rate over the rungs (area under the step curve over the rung "
               "index, normalised to [0, 1])"}, "robots": robots}


def robustness_figure(df: Any, robot: str, *, pass_rate: float = DEFAULT_PASS_RATE) -> bytes:
    """A PNG: a panel per ladder of ``robot`` (success rate against rung, mildest left), a line
    per controller (each shifted by a multiple of 0.02 so that equal lines show), the pass rate
    dashed. Empty bytes when the robot has no ladder rows."""
    stats = [s for s in rung_stats(df, resamples=1) if s.robot == robot]
    if not stats:
        return b""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ladders = list(dict.fromkeys(s.ladder for s in stats))
    whos = list(dict.fromkeys(s.controller for s in sorted(stats, key=lambda s: s.controller)))
    ncol = min(4, len(ladders))
    nrow = math.ceil(len(ladders) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.5 * nrow), squeeze=False,
                             sharey=True)
    colors = [plt.get_cmap("tab10")(i) for i in range(10)]
    for ax, ladder in zip(axes.flat, ladders, strict=False):
        mine = [s for s in stats if s.ladder == ladder]
        rungs = sorted({(s.rung_index, s.rung) for s in mine})
        for i, who in enumerate(whos):
            pts = sorted((s.rung_index, s.success) for s in mine if s.controller == who)
            if pts:
                x, y = zip(*pts, strict=True)
                dy = 0.02 * (i - (len(whos) - 1) / 2)  # equal curves side by side, not hidden
                ax.plot(x, np.array(y) + dy, marker="o", ms=3, label=who, color=colors[i % 10],
                        ls=("-", "--", ":")[(i // 10) % 3])
        ax.axhline(pass_rate, color="grey", lw=0.8, ls="--")
        ax.set_xticks([r[0] for r in rungs], [f"{r[1]:g}" for r in rungs], fontsize=7)
        ax.set_title(ladder, fontsize=9)
        ax.set_xlabel(_unit(ladder), fontsize=7)
        ax.set_ylim(-0.1, 1.1)
    for ax in list(axes.flat)[len(ladders):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("success rate", fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=7,
               bbox_to_anchor=(0.5, 0.0))
    fig.suptitle(f"{robot}: robustness ladders (success rate per rung; lines offset by "
                 "0.02 so that equal ones show)", fontsize=10)
    fig.tight_layout(rect=(0, 0.3 / (2.5 * nrow), 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "—" if x is None or not math.isfinite(x) else format(x, spec)


def robustness_section(df: Any, *, pass_rate: float = DEFAULT_PASS_RATE,
                       resamples: int = 1000, seed: int = 0) -> BoardSection | None:
    """The leaderboard's "Robustness ladders" section: its Markdown, one PNG per robot and the
    numbers (:func:`robustness_json`); None when ``df`` has no ladder rows."""
    data = robustness_json(df, pass_rate=pass_rate, resamples=resamples, seed=seed)
    if not data["robots"]:
        return None
    intro = (f"Each ladder steps one perturbation through severities (the mildest first); a "
             f"rung is passed when ≥ {100 * pass_rate:g} % of its runs succeed (status ok). "
             "Score: the fraction of the ladder passed (consecutive rungs from the mildest) "
             "and the AUC (the mean success rate over the rungs). Success rates with 95 % "
             "Wilson CIs; IQM cost of the successful runs with 95 % bootstrap CIs in "
             "leaderboard.json.")
    md = [intro, ""]
    if data["n_infrastructure"]:
        md += [f"{data['n_infrastructure']} ladder runs could not be computed "
               "(infrastructure)", ""]
    figures = []
    for robot, lads in data["robots"].items():
        whos = sorted({w for lad in lads.values() for w in lad["controllers"]})
        head = ["ladder", "unit", "rungs"] + whos
        rows = []
        for name, lad in lads.items():
            cells = []
            for w in whos:
                c = lad["controllers"].get(w)
                cells.append("—" if c is None else
                             f"{_fmt(c['fraction_passed'])} (AUC {_fmt(c['auc'])})")
            rows.append([name, lad["unit"], ", ".join(f"{r:g}" for r in lad["rungs"])] + cells)
        rung_head = ["ladder", "rung"] + whos
        rung_rows = []
        for name, lad in lads.items():
            index_of = {p["rung"]: p["rung_index"] for c in lad["controllers"].values()
                        for p in c["per_rung"]}  # a rung's cells by its rung_index
            for r in lad["rungs"]:
                cells = []
                for w in whos:
                    c = lad["controllers"].get(w)
                    p = next((p for p in c["per_rung"] if p["rung_index"] == index_of[r]),
                             None) if c else None
                    cells.append("—" if p is None else
                                 f"{p['n_ok']}/{p['n']} [{_fmt(p['success_ci'][0])}, "
                                 f"{_fmt(p['success_ci'][1])}]")
                rung_rows.append([name, f"{r:g}"] + cells)
        md += [f"### {robot}: fraction passed (AUC)", "", md_table(head, rows), "",
               "Success per rung (successes/runs [95 % CI]):", "",
               md_table(rung_head, rung_rows), ""]
        png = robustness_figure(df, robot, pass_rate=pass_rate)
        if png:
            figures.append((f"{robot}: success rate per rung",
                            "data:image/png;base64," + base64.b64encode(png).decode("ascii")))
    return BoardSection("robustness", "Robustness ladders", "\n".join(md), tuple(figures), data)


def leaderboard_section(board: Board, rows: Any) -> BoardSection | None:
    """The section provider of :data:`fxst.bench.board.leaderboard.SECTION_PROVIDERS`: the ladders
    of ``rows`` at the pass rate of the board's suite, read with the seed the rows were drawn
    with (``--seed``: the hash covers it); the default pass rate only when the suite file is not
    at hand or no longer the one the rows come from."""
    return robustness_section(rows, pass_rate=suite_pass_rate(board, rows))


def suite_pass_rate(board: Board, rows: Any) -> float:
    """The ``pass_rate`` of the suite ``board`` was computed on (its file and hash), whatever
    seed its rows were drawn with (their ``seed`` column); :data:`DEFAULT_PASS_RATE` when that
    suite cannot be read again."""
    from fxst.bench.tasks.suite import suite_of

    seeds: list[int] = []
    if len(rows) and "seed" in rows.columns:
        seeds = sorted({int(s) for s in rows["seed"].dropna()})
    st = suite_of(board.suite_source or None, board.suite_hash, seeds)
    if st is None or st.ladders is None:
        return DEFAULT_PASS_RATE
    return st.ladders.pass_rate
