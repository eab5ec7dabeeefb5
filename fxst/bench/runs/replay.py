"""Replay any run of a sweep or bench folder exactly, from the full scenario its row carries.

The run is simulated again with :func:`fxst.simulate` (every control tick recorded); its
metrics are accumulated tick by tick as in the batch
(:class:`fxst.measures.running_metrics.RunningMetrics`) and a batch column and the same run alone
are the same computation (:mod:`fxst.engine`; sensor noise is one draw per tick shared by a
batch's columns), so they equal the row's bit for bit; for a bench row the scores, the failure kind,
the cost and the velocity-limit violation time are recomputed too.

On the machine that wrote the folder a replay is ``"exact"``. A folder written on another
machine (another CPU, other builds of numpy / Pinocchio) is judged by
:func:`fxst.measures.tolerance.compare` per value: ``"close"`` when every value that is not bit for
bit equal is within its tolerance, ``"different"`` otherwise (docs/bench.md "Replay").
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.runs.runner import record_every, row_failure_kind, velocity_violation_s
from fxst.bench.runs.store import is_bench_dir, read_bench_runs
from fxst.bench.tasks.suite import effort_limits, velocity_limits
from fxst.bench.verdict.scores import run_scores
from fxst.engine import run_batch
from fxst.errors import UsageError
from fxst.measures.cost import run_cost
from fxst.measures.metrics import Metrics
from fxst.measures.tolerance import Verdict, compare, relative_difference, worst
from fxst.robots.catalog import load_robot
from fxst.scenario import Scenario, resolve
from fxst.simulation import RunResult, Trajectory

__all__ = ["Replay", "find_row", "replay", "same"]


@dataclass(frozen=True)
class Replay:
    """A replayed run: its id, the folder's kind (``"sweep"`` / ``"bench"``), how it was rerun
    (``"simulate"``), the result (trajectory at every control tick), the metrics
    as the engine accumulates them, and every compared column ``(name, row value, replay
    value)`` with the names of those that are not bit for bit equal (``mismatches``) and of
    those beyond their tolerance (``different``, a subset); ``verdict`` is the worst
    :func:`fxst.measures.tolerance.compare` over the columns (``"exact"``: bit for bit) and
    ``max_relative_difference`` the largest ``|replay − row| / |row|`` (0 when exact)."""

    run_id: int
    kind: str
    method: str
    result: RunResult
    metrics: Metrics
    compared: tuple[tuple[str, Any, Any], ...]
    mismatches: tuple[str, ...]
    different: tuple[str, ...] = ()
    verdict: Verdict = "exact"
    max_relative_difference: float = 0.0


def find_row(path: str | Path, run_id: int):  # -> tuple[pandas.Series, str, DataFrame]
    """The row of ``run_id`` in the sweep or bench folder ``path``, the kind, all rows."""
    if is_bench_dir(path):
        kind, df = "bench", read_bench_runs(path)
    elif (Path(path) / "runs.parquet").is_dir():
        from fxst.sweep.store import read_runs

        kind, df = "sweep", read_runs(path)
    else:
        raise UsageError(f"{str(path)!r} holds neither a bench (bench.json) nor a sweep "
                         "(runs.parquet); give a folder written by fxst bench or fxst sweep")
    if not len(df):
        raise UsageError(f"{str(path)!r} holds no finished run yet")
    hit = df[df["run_id"] == run_id]
    if not len(hit):
        raise UsageError(f"--run {run_id} is not a run of {str(path)!r}; its run ids are "
                         f"{int(df['run_id'].min())} to {int(df['run_id'].max())}")
    return hit.iloc[0], kind, df


def same(a: Any, b: Any) -> bool:
    """Equal bit for bit (NaN equals NaN; None equals NaN, a missing per-joint value)."""
    def num(x: Any) -> Any:
        return math.nan if x is None else x

    a, b = num(a), num(b)
    if isinstance(a, float | np.floating) and isinstance(b, float | np.floating):
        return (math.isnan(a) and math.isnan(b)) or float(a) == float(b)
    return bool(a == b)


def replay(path: str | Path, run_id: int) -> Replay:
    """Rerun run ``run_id`` of the folder ``path`` and compare it with its row."""
    row, kind, df = find_row(path, run_id)
    scenario = Scenario.from_dict(json.loads(row["scenario"]))
    robot = load_robot(scenario.robot, scenario.package_dirs, scenario.joints)
    run = resolve(scenario.replace(record_every=1), robot, check_record=True)
    t0 = time.perf_counter()
    eng = run_batch(run, record_every=1)  # what fxst.simulate runs, with the failure kind
    arrays = {k: v[:, :, 0] for k, v in eng.arrays.items()}
    res = RunResult(run.scenario, Trajectory(t=eng.t, joint_names=run.robot.joint_names,
                                             failure=eng.failure[0], **arrays),
                    eng.metrics[0], time.perf_counter() - t0)
    metrics = res.metrics
    values: dict[str, Any] = {}
    for f in dataclasses.fields(Metrics):
        val = getattr(metrics, f.name)
        if isinstance(val, tuple):
            for i, x in enumerate(val):
                values[f"{f.name}_j{i + 1}"] = float(x)
        elif isinstance(val, float):
            values[f.name] = val
    traj = res.trajectory
    method = "simulate"
    values["failure"] = traj.failure
    if kind == "bench":
        scores = run_scores(metrics)
        values.update({f"score_{k}": v for k, v in scores.items()})
        kind_ = row_failure_kind(eng.failure_kind[0], metrics,
                                 float(row["not_converged_band_rad"]))
        e0_norm = float(np.linalg.norm(traj.e[0])) if len(traj.t) else float(row["e0_norm_rad"])
        values["failure_kind"] = kind_
        cost = run_cost(metrics, failed=bool(kind_), e0_norm_rad=e0_norm,
                        duration_s=scenario.duration_s, effort_scale_Nm=effort_limits(robot),
                        effort_weight=float(row["effort_weight"]))
        values.update(cost=cost.total, cost_tracking=cost.tracking, cost_effort=cost.effort)
        k = record_every(run.scenario.control_period_s or run.scenario.dt_s)
        t_end = np.array([traj.t[-1] if not traj.failure else float(eng.t_fail_s[0])])
        values["velocity_limit_violation_s"] = float(velocity_violation_s(
            traj.t[::k], traj.v[::k, :, None], velocity_limits(robot), t_end)[0])
        if row["failure_kind"] == "not_converged":  # the row's text for such a run
            values["failure"] = row["failure"]
    compared = tuple((k, row[k], v) for k, v in values.items() if k in row.index)
    bad = tuple(k for k, a, b in compared if not same(a, b))
    period = scenario.dt_s if scenario.control_period_s is None else scenario.control_period_s
    totals: dict[str, float] = {}  # per-joint quantities are scaled by the run's joint total
    for col, a, _ in compared:
        base, joint = re.subn(r"_j\d+$", "", str(col))
        if joint and isinstance(a, float | np.floating) and math.isfinite(a):
            totals[base] = totals.get(base, 0.0) + abs(float(a))
    verdicts = {col: compare(col, b, a, control_period_s=period,
                             scale=totals.get(re.sub(r"_j\d+$", "", col)))
                for col, a, b in compared}
    return Replay(run_id, kind, method, res, metrics, compared, bad,
                  different=tuple(k for k, v in verdicts.items() if v == "different"),
                  verdict=worst(list(verdicts.values())),
                  max_relative_difference=max((relative_difference(b, a)
                                               for _, a, b in compared), default=0.0))
