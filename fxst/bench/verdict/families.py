"""The verdict per task family: pure functions of the bench rows and the board's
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
- :func:`family_figure_medians`: per family the median of each end-effector figure over each
  entry's successful scored runs of the family's tasks.
- :func:`highest_family_scores`: per family the entry of the highest point score.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.bench.verdict.aggregate import (
    CONFIDENCE,
    BootstrapScores,
    percentile_interval,
    suite_scores,
)
from fxst.bench.verdict.data import Board, Interval
from fxst.bench.verdict.rows import entry_rows
from fxst.families.ee_figures import pose_accuracy_repeatability
from fxst.families.figures import FIGURE_COLUMNS
from fxst.families.registry import FAMILIES, TRACKING

__all__ = ["FamilyScores", "FamilyFigures", "task_families", "family_scores",
           "pose_accuracy_rows", "family_figure_medians", "highest_family_scores"]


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


@dataclass(frozen=True)
class FamilyFigures:
    """The end-effector figures of one family: its successful scored runs (``n_runs`` of
    ``n_tasks`` tasks), the figure columns that have a value (units in their names), and per
    entry key with runs of the family the median of each column over them."""

    family: str
    n_runs: int
    n_tasks: int
    columns: tuple[str, ...]
    medians: tuple[tuple[str, tuple[float, ...]], ...]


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


def family_figure_medians(board: Board, rows: Any) -> tuple[FamilyFigures, ...]:
    """Per family of ``board`` with figures in ``rows`` (the bench rows with the columns of
    :func:`fxst.bench.verdict.rows.board_rows`), in the board's families' order, the median
    of each figure column (of :data:`fxst.families.figures.FIGURE_COLUMNS` but the final pose
    offsets) over each ranked entry's successful scored runs of the family's tasks."""
    if "family" not in rows.columns:
        return ()
    ok = rows[(rows["status"] == "ok") & (rows["kind_of_task"] == "scored")]
    out = []
    for family, _tasks, _scores in board.families:
        mine = ok[ok["family"] == family]
        cols = [c for c in FIGURE_COLUMNS if c in mine.columns and mine[c].notna().any()
                and not c.startswith("ee_final_d")]
        if not cols or not len(mine):
            continue
        medians = []
        for line in board.ranking:
            g = entry_rows(mine, line.entry)
            if len(g):
                medians.append((line.entry.key, tuple(float(g[c].median()) for c in cols)))
        out.append(FamilyFigures(family, len(mine), int(mine["task"].nunique()), tuple(cols),
                                 tuple(medians)))
    return tuple(out)


def highest_family_scores(families: Sequence[tuple[str, tuple[str, ...], dict[str, Interval]]]
                          ) -> tuple[tuple[str, str, float], ...]:
    """Per family of ``families`` (a board's: name, tasks, per entry key its score) with a
    finite point score, (family, the entry key of the highest point score, that score); the
    first such entry when several tie."""
    best = []
    for f, _, s in families:
        pts = {k: iv.point for k, iv in s.items() if np.isfinite(iv.point)}
        if pts:
            top = max(pts, key=lambda k: pts[k])
            best.append((f, top, pts[top]))
    return tuple(best)
