"""The leaderboard's section "Scores per task family" (one of
:data:`fxst.bench.board.leaderboard.SECTION_PROVIDERS`): the board's per-family scores, a chart
of them, the median end-effector figures per family and the ISO 9283 pose figures, drawn from
the verdict's numbers (:mod:`fxst.bench.verdict.families`, whose names are importable here too,
as they were before the verdict and the board were apart).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fxst.bench.board.data import BoardSection
from fxst.bench.board.markup import md_table
from fxst.bench.verdict.aggregate import CONFIDENCE
from fxst.bench.verdict.data import Board
from fxst.bench.verdict.families import (
    family_figure_medians,
    highest_family_scores,
    pose_accuracy_rows,
)

__all__ = ["leaderboard_section"]


def _iv_text(point: float, low: float, high: float) -> str:
    if not np.isfinite(point):
        return "—"
    return f"{point:+.2f} [{low:+.2f}, {high:+.2f}]"


def _figures_table(board: Board, rows: Any) -> list[str]:
    """Per family with figures: rows = entries, columns = the median of each figure over the
    entry's successful runs of the family's tasks."""
    md: list[str] = []
    for f in family_figure_medians(board, rows):
        body = [[key] + [f"{m:.3g}" for m in medians] for key, medians in f.medians]
        md += [f"**{f.family}**: median over the successful runs ({f.n_runs} runs of "
               f"{f.n_tasks} tasks)", "", md_table(["entry", *f.columns], body), ""]
    return md


def _chart(board: Board) -> str:
    import base64
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fams = [f for f, _, _ in board.families]
    keys = [r.entry.key for r in board.ranking]
    fig, ax = plt.subplots(figsize=(7.5, 0.35 * len(keys) * max(1, len(fams)) / 2 + 1.5))
    height = 0.8 / max(1, len(fams))
    cmap = plt.get_cmap("tab10")
    y0 = np.arange(len(keys))[::-1].astype(float)
    for i, (fam, _, scores) in enumerate(board.families):
        pt = np.array([scores[k].point if k in scores else np.nan for k in keys])
        lo = np.array([scores[k].low if k in scores else np.nan for k in keys])
        hi = np.array([scores[k].high if k in scores else np.nan for k in keys])
        y = y0 + (i - (len(fams) - 1) / 2) * height
        ax.barh(y, np.nan_to_num(pt), height=height, color=cmap(i % 10), label=fam)
        ax.errorbar(np.nan_to_num(pt), y, xerr=[np.maximum(np.nan_to_num(pt - lo), 0),
                                                np.maximum(np.nan_to_num(hi - pt), 0)],
                    fmt="none", ecolor="k", capsize=2, lw=0.7)
    ax.set_yticks(y0, keys)
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_xlabel(f"score per family ({100 * CONFIDENCE:g} % CI; 0 = the no-progress cost)")
    ax.legend(fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def leaderboard_section(board: Board, rows: Any) -> BoardSection | None:
    """The leaderboard's section of scores per task family (None when the board has one
    family only): a table of each entry's score per family with its interval beside the
    suite score, a chart of them, the median end-effector figures per family (units in the
    column names) and the ISO 9283 pose accuracy and repeatability of ``point_to_point``."""
    if len(board.families) < 2:
        return None
    fams = [f for f, _, _ in board.families]
    head = ["entry", "suite score"] + [f"{f} ({len(t)} tasks)" for f, t, _ in board.families]
    body = []
    for r in board.ranking:
        k = r.entry.key
        body.append([f"{r.rank_label} {k}", _iv_text(r.suite.point, r.suite.low, r.suite.high)]
                    + [_iv_text(s[k].point, s[k].low, s[k].high) if k in s else "—"
                       for _, _, s in board.families])
    best = [f"{f}: {top} ({point:+.2f})"
            for f, top, point in highest_family_scores(board.families)]
    md = ["Each entry's score per task family: the mean of its task scores over the family's "
          "tasks (the suite score's rule restricted to the family), with the percentile "
          "interval of the board's own paired bootstrap.", "",
          md_table(head, body), "", "Highest point score per family: " + "; ".join(best) + ".",
          ""]
    md += _figures_table(board, rows)
    pose = pose_accuracy_rows(rows)
    if pose:
        md += ["**ISO 9283 pose accuracy AP and repeatability RP** (mm, over a task's states, "
               "the successful runs)", "",
               md_table(["controller", "track", "task", "runs", "AP (mm)", "RP (mm)"],
                        [[p["controller"], p["track"], p["task"], str(p["n"]),
                          f"{p['pose_accuracy_mm']:.3g}", f"{p['pose_repeatability_mm']:.3g}"]
                         for p in pose]), ""]
    data = {"families": fams, "pose_accuracy": [
        {k: (float(v) if isinstance(v, float) and np.isfinite(v) else
             None if isinstance(v, float) else v) for k, v in p.items()} for p in pose]}
    return BoardSection("families", "Scores per task family", "\n".join(md),
                        (("Scores per task family", _chart(board)),), data)
