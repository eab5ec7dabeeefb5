"""The board per task family: pure functions of the bench rows and the board's
:class:`fxst.bench.verdict.aggregate.BootstrapScores`, for the leaderboard to show beside the suite
score.

- :func:`task_families`: each scored task's family, from the rows' ``family`` column (rows
  written before the families have none: ``tracking``).
- :func:`family_scores`: each entry's score per family — the plain mean of its task scores over
  the family's tasks (:func:`fxst.bench.verdict.aggregate.suite_scores`, the suite score's rule,
  restricted to the family), with the percentile interval of the same paired bootstrap
  resamples (the board's, so the families' intervals and the suite's are of one bootstrap).
- :func:`pose_accuracy_rows`: ISO 9283 pose accuracy and repeatability (``AP``, ``RP``, mm,
  :func:`fxst.families.ee_figures.pose_accuracy_repeatability`) per (controller, track, task)
  of the ``point_to_point`` family, over the task's states (their final pose offsets).
- :func:`leaderboard_section`: the leaderboard's section "Scores per task family" (the
  board's per-family scores, a chart of them, the median end-effector figures per family and
  the ISO 9283 pose figures), one of :data:`fxst.bench.board.leaderboard.SECTION_PROVIDERS`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.bench.board.data import Board, BoardSection
from fxst.bench.board.markup import md_table
from fxst.bench.verdict.aggregate import (
    CONFIDENCE,
    BootstrapScores,
    percentile_interval,
    suite_scores,
)
from fxst.families.ee_figures import pose_accuracy_repeatability
from fxst.families.figures import FIGURE_COLUMNS
from fxst.families.registry import FAMILIES, TRACKING

__all__ = ["FamilyScores", "task_families", "family_scores", "pose_accuracy_rows",
           "leaderboard_section"]


@dataclass(frozen=True)
class FamilyScores:
    """One family's scores of the board's ``E`` entries.

    Attributes:
        family: its name.
        tasks: its tasks (of the board's, in the board's order).
        score: ``(E,)`` the mean task score over its tasks (NaN: no run of any).
        low, high: ``(E,)`` the percentile interval (level ``confidence``).
        samples: ``(E, B)`` the bootstrap samples of ``score``.
        confidence: the interval's level.
    """

    family: str
    tasks: tuple[str, ...]
    score: np.ndarray
    low: np.ndarray
    high: np.ndarray
    samples: np.ndarray
    confidence: float = CONFIDENCE


def task_families(rows: Any) -> dict[str, str]:
    """Each task's family from the bench rows (a ``pandas.DataFrame`` of ``runs.parquet``):
    its rows' ``family`` (``tracking`` where the column is missing or null)."""
    if "family" not in rows.columns:
        return {str(t): TRACKING for t in rows["task"].unique()}
    fam = rows["family"].fillna(TRACKING)
    return {str(t): str(f) for t, f in zip(rows["task"], fam, strict=True)}


def family_scores(bs: BootstrapScores, tasks: Sequence[str], families_of: Mapping[str, str],
                  confidence: float = CONFIDENCE) -> tuple[FamilyScores, ...]:
    """Per family (in the order of :data:`fxst.families.registry.FAMILIES`, then any other),
    the entries' scores over the family's tasks.

    Args:
        bs: the board's bootstrap scores (``task`` ``(E, T)``, ``task_samples``
            ``(E, T, B)``).
        tasks: the ``T`` task ids of ``bs``'s columns, in order.
        families_of: task id → family (:func:`task_families`); a task not in it is
            ``tracking``.
        confidence: the intervals' level.

    Returns:
        One :class:`FamilyScores` per family with at least one task on the board.
    """
    fam = [families_of.get(t, TRACKING) for t in tasks]
    order = [f for f in FAMILIES if f in fam] + sorted({f for f in fam if f not in FAMILIES})
    out = []
    for name in order:
        cols = [j for j, f in enumerate(fam) if f == name]
        score = suite_scores(bs.task[:, cols])
        samples = suite_scores(np.moveaxis(bs.task_samples[:, cols, :], 2, 1))  # (E, B)
        low, high = percentile_interval(samples, confidence)
        out.append(FamilyScores(name, tuple(tasks[j] for j in cols), score, low, high,
                                samples, confidence))
    return tuple(out)


def pose_accuracy_rows(rows: Any) -> list[dict[str, Any]]:
    """ISO 9283 ``AP`` and ``RP`` (mm) per (controller, track, task) of the
    ``point_to_point`` rows (their ``ee_final_d{x,y,z}_mm`` offsets, the successful runs
    only), as dicts with ``controller``, ``track``, ``task``, ``n``, ``pose_accuracy_mm``,
    ``pose_repeatability_mm`` (NaN with fewer than 2 runs)."""
    if "family" not in rows.columns:
        return []
    sel = rows[(rows["family"] == "point_to_point") & (rows["status"] == "ok")]
    out = []
    for (ctrl, track, task), g in sel.groupby(["controller", "track", "task"], sort=True):
        offsets = 1e-3 * g[["ee_final_dx_mm", "ee_final_dy_mm", "ee_final_dz_mm"]].to_numpy(
            dtype=float)
        ap, rp = pose_accuracy_repeatability(offsets)
        out.append({"controller": ctrl, "track": track, "task": task, "n": len(g),
                    "pose_accuracy_mm": ap, "pose_repeatability_mm": rp})
    return out


def _iv_text(point: float, low: float, high: float) -> str:
    if not np.isfinite(point):
        return "—"
    return f"{point:+.2f} [{low:+.2f}, {high:+.2f}]"


def _figures_table(board: Board, rows: Any) -> list[str]:
    """Per family with figures: rows = entries, columns = the median of each figure over the
    entry's successful runs of the family's tasks."""
    if "family" not in rows.columns:
        return []
    ok = rows[(rows["status"] == "ok") & (rows["kind_of_task"] == "scored")]
    md: list[str] = []
    keys = [r.entry for r in board.ranking]
    for family, _tasks, _scores in board.families:
        mine = ok[ok["family"] == family]
        cols = [c for c in FIGURE_COLUMNS if c in mine.columns and mine[c].notna().any()
                and not c.startswith("ee_final_d")]
        if not cols or not len(mine):
            continue
        body = []
        for en in keys:
            g = mine[(mine["source"] == en.source) & (mine["track"] == en.track)
                     & (mine["controller_spec"] == en.spec)]
            if len(g):
                body.append([en.key] + [f"{float(g[c].median()):.3g}" for c in cols])
        md += [f"**{family}**: median over the successful runs ({len(mine)} runs of "
               f"{mine['task'].nunique()} tasks)", "", md_table(["entry"] + cols, body), ""]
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
    best = []
    for f, _, s in board.families:
        pts = {k: iv.point for k, iv in s.items() if np.isfinite(iv.point)}
        if pts:
            top = max(pts, key=lambda k: pts[k])
            best.append(f"{f}: {top} ({pts[top]:+.2f})")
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
