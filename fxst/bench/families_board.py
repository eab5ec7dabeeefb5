"""The board per task family: pure functions of the bench rows and the board's
:class:`fxst.bench.aggregate.BootstrapScores`, for the leaderboard to show beside the suite
score.

- :func:`task_families`: each scored task's family, from the rows' ``family`` column (rows
  written before the families have none: ``tracking``).
- :func:`family_scores`: each entry's score per family — the plain mean of its task scores over
  the family's tasks (:func:`fxst.bench.aggregate.suite_scores`, the suite score's rule,
  restricted to the family), with the percentile interval of the same paired bootstrap
  resamples (the board's, so the families' intervals and the suite's are of one bootstrap).
- :func:`pose_accuracy_rows`: ISO 9283 pose accuracy and repeatability (``AP``, ``RP``, mm,
  :func:`fxst.families.ee_figures.pose_accuracy_repeatability`) per (controller, track, task)
  of the ``point_to_point`` family, over the task's states (their final pose offsets).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.bench.aggregate import CONFIDENCE, BootstrapScores, percentile_interval, suite_scores
from fxst.families.ee_figures import pose_accuracy_repeatability
from fxst.families.registry import FAMILIES, TRACKING

__all__ = ["FamilyScores", "task_families", "family_scores", "pose_accuracy_rows"]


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
