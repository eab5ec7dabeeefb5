"""Replay any run of a sweep or bench folder exactly, from the full scenario its row carries.

The run is simulated again with :func:`fxst.simulate` (every control tick recorded) and its
metrics accumulated tick by tick exactly as the batched engine did
(:class:`fxst.running_metrics.RunningMetrics`), so they equal the row's bit for bit (a batch
column and the same run alone are the same computation: :mod:`fxst.loop`); for a bench row the
scores are recomputed too. One exception: with sensor *noise* a column's noise is drawn with its
batch (``(nv, N)`` draws), so such a run is replayed by rerunning its whole chunk with
:func:`fxst.sweep.batch.simulate_batch` (the chunk's other scenarios are in the folder) and
taking its column.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.scores import failure_kind, run_cost, run_scores
from fxst.bench.store import is_bench_dir, read_bench_runs
from fxst.errors import UsageError
from fxst.metrics import Metrics
from fxst.robot import load_robot
from fxst.running_metrics import RunningMetrics
from fxst.scenario import Scenario, resolve
from fxst.simulation import RunResult, Trajectory, simulate

__all__ = ["Replay", "find_row", "replay", "same"]


@dataclass(frozen=True)
class Replay:
    """A replayed run: its id, the folder's kind (``"sweep"`` / ``"bench"``), how it was rerun
    (``"simulate"`` or ``"batch"``), the result (trajectory at every control tick), the metrics
    as the engine accumulates them, and every compared column ``(name, row value, replay
    value)`` with the names of those that differ (empty: bit for bit)."""

    run_id: int
    kind: str
    method: str
    result: RunResult
    metrics: Metrics
    compared: tuple[tuple[str, Any, Any], ...]
    mismatches: tuple[str, ...]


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


def _noisy(s: Scenario) -> bool:
    return s.sensors is not None and bool(s.sensors.q_noise_rad or s.sensors.v_noise_rad_s)


def _running_metrics(s: Scenario, traj: Trajectory, saturated: tuple[float, ...] | None,
                     nv: int) -> Metrics:
    if traj.failure or len(traj.t) < 2:  # the engine's metrics of a failed run
        nan = tuple([math.nan] * nv)
        return Metrics(nan, nan, nan, nan, nan, s.convergence_tol_rad,
                       s.accuracy_window_fraction, nan if s.saturate else None)
    rm = RunningMetrics(nv, 1, s.duration_s, s.convergence_tol_rad, s.accuracy_window_fraction)
    for k in range(len(traj.t)):
        rm.update(k, float(traj.t[k]), traj.e[k][:, None], traj.u[k][:, None])
    sat = np.array(saturated) if saturated is not None else None
    return rm.metrics(0, sat)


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
    nv = robot.nv
    same_chunk = df[df["chunk_id"] == row["chunk_id"]].sort_values("run_id")
    if _noisy(scenario) and len(same_chunk) > 1:
        from fxst.sweep.batch import simulate_batch

        scen = [resolve(Scenario.from_dict(json.loads(x)), robot).scenario
                for x in same_chunk["scenario"]]
        j = int(np.flatnonzero(same_chunk["run_id"].to_numpy() == run_id)[0])
        b = simulate_batch(scen, robot, threads=1, record_every=1)
        arr = {k: v[:, :, j if v.shape[2] > 1 else 0] for k, v in b.trajectory.items()}
        traj = Trajectory(t=b.t, joint_names=robot.joint_names, failure=b.failure[j], **arr)
        res = RunResult(scen[j], traj, b.metrics[j], b.wall_time_s)
        metrics, method = b.metrics[j], "batch"
    else:
        res = simulate(scenario.replace(record_every=1), robot)
        metrics = _running_metrics(res.scenario, res.trajectory,
                                   res.metrics.saturated_time_s, nv)
        method = "simulate"
    values: dict[str, Any] = {}
    for f in dataclasses.fields(Metrics):
        val = getattr(metrics, f.name)
        if isinstance(val, tuple):
            for i, x in enumerate(val):
                values[f"{f.name}_j{i + 1}"] = float(x)
    traj = res.trajectory
    values["failure"] = traj.failure
    if kind == "bench":
        every = int(row.get("record_every", 0) or 0)
        t = traj.t[::every] if every else None
        e = traj.e[::every] if every else None
        scores, _ = run_scores(metrics, scenario.duration_s, t, e)
        values.update({f"score_{k}": v for k, v in scores.items()})
        kind_ = failure_kind(traj.failure, metrics, float(row["lost_band_rad"]))
        e0_norm = float(np.linalg.norm(traj.e[0])) if len(traj.t) else float(row["e0_norm_rad"])
        values["failure_kind"] = kind_
        values["cost"] = run_cost(scores[str(row["primary"])], bool(kind_), e0_norm,
                                  scenario.duration_s)
        if row["failure_kind"] == "lost":  # the row's text for a lost run
            values["failure"] = row["failure"]
    compared = tuple((k, row[k], v) for k, v in values.items() if k in row.index)
    bad = tuple(k for k, a, b in compared if not same(a, b))
    return Replay(run_id, kind, method, res, metrics, compared, bad)
