"""The board's data: small frozen dataclasses of what the leaderboard shows (built by
:func:`fxst.bench.leaderboard.build_board`, written by :mod:`fxst.bench.leaderboard` and
:mod:`fxst.bench.board_json`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Interval", "Entry", "EntryScore", "TaskCell", "PairVerdict", "ParetoPoint",
           "BoardSection", "Board"]


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95 % interval (``low ≤ high``; NaN: undefined)."""

    point: float
    low: float
    high: float

    @property
    def half_width(self) -> float:
        """``(high − low) / 2``."""
        return (self.high - self.low) / 2.0


@dataclass(frozen=True)
class Entry:
    """One line of the board: the ``key`` shown (unique), the controller's label and spec, its
    track (``"default"``/``"tuned"``) and the folder its rows came from."""

    key: str
    label: str
    spec: str
    track: str
    source: str


@dataclass(frozen=True)
class EntryScore:
    """An entry's line of the ranking: its suite score, rank (``rank_label``: ``"2="`` when
    tied), success rate over its scored runs, tasks scored, the largest change of its suite
    score when one task is left out (and that task), and margins per robot (the largest
    factor on the margin condition with enough runs converged)."""

    entry: Entry
    suite: Interval
    rank: int
    rank_label: str
    success_rate: float
    n_tasks: int
    loto_max_change: float
    loto_task: str
    margins: dict[str, float]


@dataclass(frozen=True)
class TaskCell:
    """One entry on one task: the task score and its interval, the IQM of the successful runs'
    costs (unit-free) and its interval, the success rate, the runs scored, the reference cost
    ``G_ref`` it was scored against, and the count of each failure kind."""

    score: Interval
    iqm_cost: Interval
    success_rate: float
    n_runs: int
    g_ref: float
    failure_kinds: dict[str, int]


@dataclass(frozen=True)
class PairVerdict:
    """Entry X against entry Y: ``P(X < Y)`` (a run of X costs less), ``S_X − S_Y`` with its
    paired interval, and whether they tie (the interval contains 0)."""

    prob_improvement: float
    difference: Interval
    tie: bool


@dataclass(frozen=True)
class ParetoPoint:
    """An entry on one robot: IQMs over its successful scored runs of the tracking and effort
    cost components (unit-free) and of the total variation of the torque (N·m)."""

    robot: str
    key: str
    tracking: float
    effort: float
    total_variation_Nm: float


@dataclass(frozen=True)
class BoardSection:
    """A section another part of fxst adds: its title, Markdown body, charts (caption, PNG data
    URI) and the data written under ``sections[key]`` of leaderboard.json."""

    key: str
    title: str
    markdown: str
    figures: tuple[tuple[str, str], ...] = ()
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Board:
    """Everything the leaderboard shows: the suite, the scoring version, the reference, the
    bootstrap's resamples and seed; the ranking (best first); per (entry key, task) the cells;
    per ordered pair of keys the verdicts; per controller its tracks' suite scores (when both
    tracks are present); the Pareto points; the infrastructure runs left out; skipped tasks;
    the folders; notes; per entry key every scored run's score ``r`` (for the score
    distributions); and the suite file it was read from."""

    suite: str
    suite_version: str
    suite_hash: str
    mode: str
    scoring_version: str
    reference: str
    resamples: int
    seed: int
    ranking: tuple[EntryScore, ...]
    tasks: tuple[str, ...]
    cells: dict[tuple[str, str], TaskCell]
    pairs: dict[tuple[str, str], PairVerdict]
    tracks: dict[str, dict[str, Interval]]
    pareto: tuple[ParetoPoint, ...]
    infrastructure: tuple[dict[str, Any], ...]
    skipped: tuple[tuple[str, str], ...]
    sources: tuple[str, ...]
    primary: str
    notes: tuple[str, ...]
    run_scores: dict[str, np.ndarray] = field(default_factory=dict, compare=False)
    suite_source: str = ""
