"""``leaderboard.json``: the board as data (every number of leaderboard.md, unrounded).

Top level: ``format`` (this file's layout, :data:`JSON_FORMAT`), ``scoring_version``, the
suite (name, version, hash, mode), ``reference``, ``resamples``, ``seed``, ``confidence``,
``alpha``, ``definitions`` (one line per quantity, the ranking rule under ``rank``),
``sources``, ``tasks``; ``ranking`` (per entry: key, label, spec, track, source, rank and its
label, suite score and interval, CI half-width, ``vs_reference`` (the paired difference
against the reference entry), success rate, tasks, the largest leave-one-task-out change and
its task, margins); ``tasks_table`` (per task and entry: task score and interval,
``gm_cost`` (geometric mean cost of the successful runs) and interval, success rate, runs,
counts per failure kind); ``pairwise`` (per ordered pair: probability of improvement, paired
difference and interval, ``p_value``, the Holm ``verdict`` and ``tie``); ``tracks``;
``pareto``; ``infrastructure`` (the runs left out); ``skipped``; ``notes``; ``sections`` (those
added by other parts of fxst). Non-finite numbers are ``null``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from fxst.bench.board.data import BoardSection
from fxst.bench.verdict.aggregate import CONFIDENCE
from fxst.bench.verdict.data import Board, Interval
from fxst.bench.verdict.pairwise import ALPHA, rank_rule

__all__ = ["JSON_FORMAT", "DEFINITIONS", "board_dict", "board_json"]

#: the layout of leaderboard.json
JSON_FORMAT = 1
#: what each quantity is (docs/bench.md has the reasons); ``rank`` is filled in per board
#: (:func:`fxst.bench.verdict.pairwise.rank_rule`, the number of pairs)
DEFINITIONS = {
    "cost": "unit-free run cost fxst.measures.cost.run_cost(...).total (tracking + effort_weight · "
            "effort); lower is better; 1 = holding the initial error for the whole run with "
            "no effort",
    "run_score": "clip(ln(1 / cost), -L, L) for a successful run, -2L for a failed one "
                 "(any kind but infrastructure), L = ln 100: a fixed cost scale, no entry's "
                 "score depends on another entry's runs",
    "task_score": "mean of the run scores over the task's runs (failures included)",
    "suite_score": "plain mean over the scored tasks of the task scores (no task trimmed)",
    "interval": "95 % percentile interval over a bootstrap stratified by task: per task its "
                "plant draws (where it has >= 2; every state of a drawn plant with it) else "
                "its runs resampled with replacement, the same resamples for every entry "
                "(paired); each task's deviation from its point scaled by sqrt(n/(n-1)), n "
                "its units, before the mean over tasks",
    "prob_improvement": "P(row < column): per task the probability that a run of X costs "
                        "less than a run of Y (failures +inf, ties 1/2), averaged over tasks",
    "p_value": "min(1, 2·min(frac(d* <= 0), frac(d* >= 0))) over the paired bootstrap "
               "resamples d* of the difference of suite scores",
    "verdict": "Holm's step-down decision over all pairs at alpha = 0.05 on p_value, with "
               "the difference's 95 % interval excluding 0: better (x significantly above y), "
               "worse, or tie",
    "tie": "verdict is tie",
    "vs_reference": "the paired difference of suite scores S_entry - S_reference (reference: "
                    "the suite's reference_best; shown for reference, no score depends on it)",
    "loto_max_change": "largest |suite score − suite score without one task| over tasks",
    "gm_cost": "geometric mean of the successful runs' costs (the statistic the task score "
               "is made of), beside the success rate",
}


def _num(x: float | int | None) -> float | int | None:
    if x is None:
        return None
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return x
    return float(x) if math.isfinite(float(x)) else None


def _iv(iv: Interval) -> dict[str, float | int | None]:
    return {"point": _num(iv.point), "low": _num(iv.low), "high": _num(iv.high)}


def board_dict(board: Board, sections: Sequence[BoardSection] = ()) -> dict[str, Any]:
    """The board as a JSON-ready dict (the layout of the module docstring)."""
    return {
        "format": JSON_FORMAT, "scoring_version": board.scoring_version,
        "suite": board.suite, "suite_version": board.suite_version,
        "suite_hash": board.suite_hash, "mode": board.mode, "reference": board.reference,
        "resamples": board.resamples, "seed": board.seed, "confidence": CONFIDENCE,
        "definitions": {**DEFINITIONS, "rank": rank_rule(len(board.ranking))},
        "alpha": ALPHA, "sources": list(board.sources), "tasks": list(board.tasks),
        "ranking": [{
            "key": r.entry.key, "label": r.entry.label, "spec": r.entry.spec,
            "track": r.entry.track, "source": r.entry.source, "rank": r.rank,
            "searched_gains": r.entry.searched_gains,
            "rank_label": r.rank_label, "suite_score": _iv(r.suite),
            "ci_half_width": _num(r.suite.half_width), "success_rate": _num(r.success_rate),
            "vs_reference": _iv(r.vs_reference),
            "n_tasks": r.n_tasks, "loto_max_change": _num(r.loto_max_change),
            "loto_task": r.loto_task,
            "loto_within_ci": bool(r.loto_max_change <= r.suite.half_width)
            if math.isfinite(r.suite.half_width) else None,
            "margins": {k: _num(v) for k, v in r.margins.items()}}
            for r in board.ranking],
        "tasks_table": [{
            "task": t, "key": k, "task_score": _iv(c.score), "gm_cost": _iv(c.gm_cost),
            "success_rate": _num(c.success_rate), "n_runs": c.n_runs,
            "failure_kinds": dict(c.failure_kinds)}
            for (k, t), c in sorted(board.cells.items(), key=lambda kv: (kv[0][1], kv[0][0]))],
        "pairwise": [{
            "x": x, "y": y, "prob_improvement": _num(v.prob_improvement),
            "difference": _iv(v.difference), "p_value": _num(v.p_value),
            "verdict": v.verdict, "tie": v.tie}
            for (x, y), v in board.pairs.items()],
        "tracks": {name: {tr: _iv(iv) for tr, iv in v.items()}
                   for name, v in board.tracks.items()},
        "pareto": [{"robot": p.robot, "key": p.key, "tracking": _num(p.tracking),
                    "effort": _num(p.effort), "total_variation_Nm": _num(p.total_variation_Nm)}
                   for p in board.pareto],
        "infrastructure": list(board.infrastructure),
        "skipped": [{"task": t, "reason": r} for t, r in board.skipped],
        "notes": list(board.notes),
        "families": {f: {"tasks": list(t), "scores": {k: _iv(iv) for k, iv in s.items()}}
                     for f, t, s in board.families},
        "sections": {s.key: s.data for s in sections},
    }


def board_json(board: Board, sections: Sequence[BoardSection] = ()) -> str:
    """:func:`board_dict` as JSON text (sorted keys, no NaN)."""
    return json.dumps(board_dict(board, sections), indent=1, sort_keys=True,
                      allow_nan=False) + "\n"
