"""The verdict's data: small frozen dataclasses of every number the leaderboard shows (built from
the rows by :func:`fxst.bench.verdict.board.build_board`; drawn as Markdown, HTML and JSON by
the board's modules, which import these, never the other way)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Interval", "Entry", "EntryScore", "TaskCell", "PairVerdict", "ParetoPoint", "Board"]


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
    track (``"default"``/``"tuned"``), the folder its rows came from, and how many gains its
    tuning study searched (None: the shipped gains)."""

    key: str
    label: str
    spec: str
    track: str
    source: str
    searched_gains: int | None = None


@dataclass(frozen=True)
class EntryScore:
    """An entry's line of the ranking: its suite score, rank (``rank_label``: ``"2="`` when
    tied), success rate over its scored runs, tasks scored, the largest change of its suite
    score when one task is left out (and that task), and margins per robot (the largest
    factor on the margin condition with enough runs converged), and its paired difference
    ``S_entry − S_reference`` with its interval (the headline "Δ vs" the board's reference
    entry; NaN when the board has none)."""

    entry: Entry
    suite: Interval
    rank: int
    rank_label: str
    success_rate: float
    n_tasks: int
    loto_max_change: float
    loto_task: str
    margins: dict[str, float]
    vs_reference: Interval = Interval(float("nan"), float("nan"), float("nan"))


@dataclass(frozen=True)
class TaskCell:
    """One entry on one task: the task score and its interval, the geometric mean of the
    successful runs' costs (unit-free; the statistic the task score is made of) and its
    interval, the success rate, the runs scored, and the count of each failure kind."""

    score: Interval
    gm_cost: Interval
    success_rate: float
    n_runs: int
    failure_kinds: dict[str, int]


@dataclass(frozen=True)
class PairVerdict:
    """Entry X against entry Y: ``P(X < Y)`` (a run of X costs less), ``S_X − S_Y`` with its
    paired interval, the bootstrap p-value of ``S_X = S_Y`` and the Holm-corrected decision
    (``verdict`` ``"better"``: X significantly better than Y, ``"worse"``, or ``"tie"``;
    :func:`fxst.bench.verdict.pairwise.significantly_better`)."""

    prob_improvement: float
    difference: Interval
    p_value: float
    verdict: str

    @property
    def tie(self) -> bool:
        """Neither entry is significantly better (Holm)."""
        return self.verdict == "tie"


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
class Board:
    """Everything the leaderboard shows: the suite, the scoring version, the reference entry
    (the headline paired difference is shown against it; no score depends on it), the
    bootstrap's resamples and seed; the ranking (best first); per (entry key, task) the cells;
    per ordered pair of keys the verdicts; per controller its tracks' suite scores (when both
    tracks are present); the Pareto points; the infrastructure runs left out; skipped tasks;
    the folders; notes; per entry key every scored run's score ``r`` (for the score
    distributions); the suite file it was read from; and the scores per task family."""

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
    #: per task family (in the families' order): its tasks, and per entry key its score (the
    #: mean of the entry's task scores over the family's tasks) with its interval
    families: tuple[tuple[str, tuple[str, ...], dict[str, Interval]], ...] = ()
