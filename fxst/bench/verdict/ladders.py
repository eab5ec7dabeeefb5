"""The ladders' verdict from a bench's ladder rows: per robot, ladder, controller and rung the
success rate and the IQM cost of the successful runs, with 95 % CIs; per ladder the robustness
score.

Pure functions of the rows DataFrame (``runs.parquet``, rows with ``kind_of_task == "ladder"``
and the columns ``ladder``, ``rung``, ``rung_index``; see :mod:`fxst.bench.tasks.ladders`):

- success: ``status == "ok"`` (a failed run of any kind, ``not_converged`` included, is not a
  success); rows of ``failure_kind == "infrastructure"`` are left out of every statistic and
  counted separately.
- success rate ``k / n`` with the 95 % Wilson score interval; the IQM (mean of the middle half)
  of ``cost`` over the successful runs with a 95 % percentile bootstrap CI (seeded; none below
  2 successful runs).
- fraction passed: the number of rungs, consecutive from the mildest, whose success rate is
  ≥ ``pass_rate``, over the ladder's rungs (a rung passed after a failed one does not count:
  success that is not monotone in severity counts up to the first failed rung only).
- AUC: the area under the success-rate step curve over the rung index, normalised to [0, 1]
  (the mean success rate over the rungs).

A controller is its ``controller`` label, with `` (tuned)`` for rows of ``track == "tuned"``
and `` [source]`` when the rows come from several folders (``source``).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.bench.tasks.ladders import DEFAULT_PASS_RATE
from fxst.bench.verdict.scores import iqm

__all__ = ["Z95", "RungStats", "LadderScore", "ladder_rows", "wilson_interval", "rung_stats",
           "ladder_scores", "ladder_infrastructure_runs"]

#: the z of a two-sided 95 % interval
Z95 = 1.959963984540054


@dataclass(frozen=True)
class RungStats:
    """One controller on one rung: runs ``n`` (infrastructure rows left out), successes
    ``n_ok``, success rate with its 95 % Wilson CI, IQM cost of the successful runs with its
    95 % bootstrap CI (NaN without successful runs; CI NaN below 2)."""

    robot: str
    ladder: str
    controller: str
    rung: float
    rung_index: int
    n: int
    n_ok: int
    success: float
    success_low: float
    success_high: float
    iqm_cost: float
    cost_low: float
    cost_high: float


@dataclass(frozen=True)
class LadderScore:
    """One controller on one ladder: rungs, the fraction passed, the AUC of the success curve,
    and the first rung not passed (its value; NaN when every rung is passed)."""

    robot: str
    ladder: str
    controller: str
    n_rungs: int
    fraction_passed: float
    auc: float
    first_failed_rung: float


def ladder_rows(df: Any) -> Any:
    """The ladder rows of ``df`` (a pandas DataFrame), a ``who`` column added (the controller
    as shown), infrastructure rows removed; an empty frame when there are none."""
    if not len(df) or "ladder" not in df.columns:
        return df.iloc[0:0].assign(who=[])
    if "kind_of_task" in df.columns:
        lad = df[df["kind_of_task"] == "ladder"]
    else:
        lad = df[df["ladder"].notna()]
    if "failure_kind" in lad.columns:
        lad = lad[lad["failure_kind"] != "infrastructure"]
    who = lad["controller"].astype(str)
    if "track" in lad.columns:
        who = who + np.where(lad["track"] == "tuned", " (tuned)", "")
    if "source" in lad.columns and lad["source"].nunique() > 1:
        who = who + " [" + lad["source"].astype(str) + "]"
    return lad.assign(who=who)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (NaN, NaN for ``n = 0``)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo, hi = max(0.0, mid - half), min(1.0, mid + half)
    return (0.0 if k == 0 else lo), (1.0 if k == n else hi)  # exact at the edges


def _bootstrap_iqm(cost: np.ndarray, resamples: int, key: str, seed: int
                   ) -> tuple[float, float]:
    if len(cost) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng([seed, zlib.crc32(key.encode())])
    idx = rng.integers(0, len(cost), (resamples, len(cost)))
    boot = iqm(cost[idx], axis=1)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return float(lo), float(hi)


def rung_stats(df: Any, *, resamples: int = 1000, seed: int = 0) -> tuple[RungStats, ...]:
    """Every (robot, ladder, controller, rung) of the ladder rows of ``df``, sorted by robot,
    ladder, controller and rung index."""
    lad = ladder_rows(df)
    out = []
    for (robot, ladder, who, idx), g in lad.groupby(["robot", "ladder", "who", "rung_index"],
                                                    sort=True):
        ok = (g["status"] == "ok").to_numpy()
        n, k = len(g), int(ok.sum())
        lo, hi = wilson_interval(k, n)
        cost = g["cost"].to_numpy(float)[ok]
        cost = cost[np.isfinite(cost)]
        key = f"{robot}/{ladder}/{who}/{idx}"
        clo, chi = _bootstrap_iqm(cost, resamples, key, seed)
        out.append(RungStats(str(robot), str(ladder), str(who), float(g["rung"].iloc[0]),
                             int(idx), n, k, k / n, lo, hi,
                             float(iqm(cost)) if len(cost) else math.nan,
                             clo, chi))
    return tuple(out)


def ladder_scores(stats: tuple[RungStats, ...], pass_rate: float = DEFAULT_PASS_RATE
                  ) -> tuple[LadderScore, ...]:
    """The robustness score of each (robot, ladder, controller) from its rungs' stats (see the
    module docstring: fraction passed, AUC)."""
    groups: dict[tuple[str, str, str], list[RungStats]] = {}
    for s in stats:
        groups.setdefault((s.robot, s.ladder, s.controller), []).append(s)
    out = []
    for (robot, ladder, who), rungs in groups.items():
        rungs = sorted(rungs, key=lambda s: s.rung_index)
        passed, first_failed = 0, math.nan
        for s in rungs:
            if s.success >= pass_rate:
                passed += 1
            else:
                first_failed = s.rung
                break
        out.append(LadderScore(robot, ladder, who, len(rungs), passed / len(rungs),
                               float(np.mean([s.success for s in rungs])), first_failed))
    return tuple(out)


def ladder_infrastructure_runs(df: Any) -> int:
    """How many ladder rows of ``df`` (a pandas DataFrame) are infrastructure failures (left
    out of every statistic; 0 without ladder rows or the ``failure_kind`` column)."""
    if not (len(df) and "failure_kind" in df.columns and "ladder" in df.columns):
        return 0
    lad = df[df["kind_of_task"] == "ladder"] if "kind_of_task" in df.columns else \
        df[df["ladder"].notna()]
    return int((lad["failure_kind"] == "infrastructure").sum())
