"""Run a bench end to end: the suite's tasks × the controllers, one chunk per (controller,
task, plant draw), the chunks that can share a loop simulated as one batch (:func:`plan_batches`:
a robot's tasks and plant draws that differ only in the plant) through
:func:`fxst.sweep.batch.simulate_batch` (here, in local worker processes, or on Dask), each
chunk committed as its batch finishes, then the leaderboard.

A controller that fails on a task does not stop the bench: its runs are marked failed with
their kind (``diverged``, ``controller_error``, ``timed_out``, ``crashed``: the engine's and the
executor's; ``not_converged``: the final-window accuracy above the suite's band); one that
cannot even be set up on a robot (its gains refused, or its ``reset`` refusing every state of a
chunk with an FxstError) has those runs failed (``controller_error``, "cannot run") with the
reason. A plug-in runs in a child process, also with one worker
(:func:`fxst.sweep.execute.run_local`): a run that kills its process twice alone is
``crashed``. Runs that could not be computed (``infrastructure``: a lost Dask task) are
written, and their chunk is computed again on the next resume.

Velocity-limit violations: the engine has no per-joint velocity counter, so the runner records
``v`` every :data:`VELOCITY_SAMPLE_S` (the recorder of :func:`fxst.engine.run_batch`, which
does not change the numbers) and counts the samples with any ``|v_i|`` above the URDF limit.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from fxst.bench.runs.options import BenchOptions
from fxst.bench.runs.store import FORMAT, MAX_JOINTS, BenchDir, read_bench_runs
from fxst.bench.tasks.ladders import ladder_columns
from fxst.bench.tasks.suite import (
    SkippedTask,
    Suite,
    Task,
    check_limits,
    effort_limits,
    load_suite,
    plan_tasks,
    plant_draws,
    state_ids,
    task_scenarios,
    velocity_limits,
)
from fxst.bench.verdict.scores import run_scores
from fxst.controllers.base import controller_names, get_controller
from fxst.controllers.plugins import canonical_spec, is_spec
from fxst.errors import FxstError
from fxst.families.figures import no_figures, run_figures
from fxst.families.registry import TRACKING
from fxst.loop.failures import CONTROLLER_ERROR, FAILURE_KINDS, INFRASTRUCTURE
from fxst.measures.cost import RunCost, converged, run_cost
from fxst.measures.metrics import Metrics
from fxst.provenance import DECIDING, manifest
from fxst.robots.catalog import load_robot
from fxst.robots.dynamics import Dynamics
from fxst.robots.robot import Robot
from fxst.scenario import ResolvedRun, Scenario, resolve
from fxst.sweep.batch import BatchResult, loop_key, plant_key, split_result
from fxst.sweep.execute import (
    ChunkTask,
    check_dask_address,
    isolated,
    local_layout,
    run_dask,
    run_local,
)

if TYPE_CHECKING:
    from fxst.bench.runs.tuned import TuningPlan

__all__ = ["BenchChunk", "BenchOutcome", "controller_specs", "controller_label", "plan_chunks",
           "chunk_rows", "run_bench", "BenchOptions", "MAX_JOINTS", "NOT_CONVERGED",
           "ROW_FAILURE_KINDS", "VELOCITY_SAMPLE_S", "row_failure_kind", "velocity_violation_s",
           "record_every", "plan_batches", "order_batches", "MAX_BATCH_COLUMNS",
           "ROW_SIGNALS"]

#: a run that ended with ``max_i`` accuracy over the final window above the suite's band
NOT_CONVERGED = "not_converged"
#: every ``failure_kind`` of a bench row (``""``: the run did not fail)
ROW_FAILURE_KINDS = FAILURE_KINDS + (NOT_CONVERGED,)
#: the sampling period of the velocity-limit check (s; every control tick when longer)
VELOCITY_SAMPLE_S = 1e-3
#: the recorded signals a row is computed from: ``v`` (the velocity-limit check), ``q`` and
#: ``q_ref`` (the end-effector figures); the others are not computed
ROW_SIGNALS = ("q", "v", "q_ref")
#: the most runs :func:`plan_batches` puts in one batch: every controller group and plant block
#: of a loop costs its Python work once per tick whatever its columns, so a loop's chunks go in
#: as few batches as this allows; it bounds a batch's memory (its recorded ``ROW_SIGNALS``)
MAX_BATCH_COLUMNS = 512


def controller_specs(names: Sequence[str], suite: Suite) -> tuple[str, ...]:
    """The controllers to run: ``"all"`` is every registered one; the suite's two references
    are always added (the scores are normalised by them). Specs are checked (ControllerError)."""
    out: list[str] = []
    for name in names:
        group = controller_names() if name == "all" else [name]
        for n in group:
            get_controller(n)  # one-line error for an unknown name or a bad plug-in
            spec = canonical_spec(n)
            if spec not in out:
                out.append(spec)
    for ref in (suite.reference_best, suite.reference_worst):
        cls = get_controller(ref)
        spec = canonical_spec(ref)
        # a registered name of the reference's class (``pd_gravity`` for the suite's
        # ``fxst.bench.pd_gravity:PDGravity``) is the reference: one entry, named by the suite
        out = [n for n in out if n == spec or is_spec(n) or get_controller(n) is not cls]
        if spec not in out:
            out.append(spec)
    return tuple(out)


def controller_label(spec: str) -> str:
    """A controller's display name: its registered name, or its class's ``name`` attribute
    (else its class name) for a ``module:Class`` / ``file.py:Class`` plug-in."""
    if not is_spec(spec):
        return spec
    cls = get_controller(spec)
    return str(getattr(cls, "name", None) or cls.__name__)


@dataclass(frozen=True)
class BenchChunk:
    """One (controller, task, plant draw) batch: its id, run ids, the task's states it holds,
    resolved scenarios (unresolved when the controller could not be set up: ``setup_error``
    says why), the task, and the track (``"default"``: shipped gains; ``"tuned"``: the gains in
    the scenarios come from a tuning study, ``searched_gains`` of them searched; None on the
    default track)."""

    chunk_id: int
    controller: str
    task: Task
    run_ids: tuple[int, ...]
    scenarios: tuple[Scenario, ...]
    setup_error: str = ""
    plant_draw: int = 0
    states: tuple[int, ...] = ()
    track: str = "default"
    searched_gains: int | None = None


def plan_chunks(suite: Suite, controllers: Sequence[str], tasks: Sequence[Task],
                robots: dict[str, Robot], *, quick: bool) -> list[BenchChunk]:
    """Every chunk, in a fixed order (controller-major, then task, then plant draw); run ids
    are consecutive, and a task's states keep their order."""
    chunks: list[BenchChunk] = []
    refused: dict[tuple[str, str], str] = {}  # (controller, robot) → why it cannot start
    next_id = 0
    for ctrl in controllers:
        for task in tasks:
            robot = robots[task.robot]
            raw = task_scenarios(suite, task, ctrl, robot, quick=quick)
            try:
                runs = [resolve(s, robot) for s in raw]
                scen = tuple(r.scenario for r in runs)
                if (ctrl, task.robot) not in refused:
                    refused[ctrl, task.robot] = _reset_refusal(runs)
                err = refused[ctrl, task.robot]
            except FxstError as exc:
                scen, err = raw, str(exc)
            if err:
                err = f"controller {controller_label(ctrl)!r} cannot run: {err}"
            draws = plant_draws(suite, task, quick=quick)
            sids = state_ids(suite, task, quick=quick)
            for draw in dict.fromkeys(draws):
                idx = tuple(j for j, d in enumerate(draws) if d == draw)
                ids = tuple(range(next_id, next_id + len(idx)))
                next_id += len(idx)
                chunks.append(BenchChunk(len(chunks), ctrl, task, ids,
                                         tuple(scen[j] for j in idx), err, draw,
                                         tuple(sids[j] for j in idx)))
    return chunks


def plan_batches(chunks: Sequence[BenchChunk], max_columns: int = MAX_BATCH_COLUMNS
                 ) -> list[tuple[int, ...]]:
    """The chunks simulated together, as tuples of chunk ids: chunks of one robot and one
    track whose runs share a loop (:func:`fxst.sweep.batch.loop_key`: the same clock and
    reference; plants, sensors and saturated actuators that differ only in
    :data:`fxst.sweep.batch.PLANT_FIELDS`, ``SENSOR_FIELDS`` and ``ACTUATOR_FIELDS``, such as a
    task's plant draws; fxst's own controllers, each on its own columns) go in one
    batch, up to ``max_columns`` runs (a chunk is never split; a chunk with a ``setup_error``
    is in none). In a batch, chunks of one plant are next to each other (they share it: one
    block of :class:`fxst.plants.plant.PlantStack`), else in chunk order. Each run's numbers
    are those of its chunk alone (tested)."""
    open_batches: dict[tuple[str, str, str], list[int]] = {}
    columns: dict[tuple[str, str, str], int] = {}
    batches: list[list[int]] = []
    for c in chunks:
        if c.setup_error:
            continue
        key = (c.task.robot, c.track, loop_key(c.scenarios[0]))
        n = len(c.run_ids)
        if key in open_batches and columns[key] + n <= max_columns:
            open_batches[key].append(c.chunk_id)
            columns[key] += n
        else:
            batch = [c.chunk_id]
            batches.append(batch)
            open_batches[key], columns[key] = batch, n
    by_id = {c.chunk_id: c for c in chunks}
    return [_plants_together(b, by_id) for b in batches]


def _plants_together(batch: Sequence[int], by_id: dict[int, BenchChunk]) -> tuple[int, ...]:
    """The chunk ids of ``batch``, those of one plant (:func:`fxst.sweep.batch.plant_key`)
    next to each other in the order of the plants' first chunks, the Pinocchio plants first
    (one RK4 for them all: :class:`fxst.plants.plant.PlantStack`), chunk order within one."""
    first: dict[str, int] = {}
    keys = {i: first.setdefault(plant_key(by_id[i].scenarios[0]), len(first)) for i in batch}
    return tuple(sorted(batch, key=lambda i: (by_id[i].scenarios[0].plant != "pinocchio",
                                              keys[i], i)))


def _reset_refusal(runs: Sequence[ResolvedRun]) -> str:
    """"" or why the controller refuses this robot in ``reset``: an FxstError on each of the
    task's initial states alone (the first message). A plug-in's ``reset`` is never called
    here (its code runs in a child process: :func:`fxst.sweep.execute.isolated`): the engine
    fails the runs it refuses there, and a chunk it refuses entirely is written as "cannot run"
    rows (``ChunkTask.refusal_fails``). A reset that refuses some states only is left to the
    engine too, which fails those runs only."""
    if not runs or isolated(runs[0].scenario.controller):
        return ""
    first = ""
    for run in runs:
        s = run.scenario
        dyn = Dynamics(run.robot.model)
        q = dyn.integrate(pin.neutral(run.robot.model)[:, None], np.array(s.x0)[:, None])
        th_ref, v_ref, _ = (np.asarray(a, dtype=float)[:, None] for a in run.reference(0.0))
        e = np.array(s.x0, dtype=float)[:, None] - th_ref  # the initial error (tangent, rad)
        v = np.array(s.v0, dtype=float)[:, None]
        try:
            run.make_controller().reset(dyn, q, v, e, v - v_ref)
        except FxstError as exc:
            first = first or str(exc)
            continue
        except Exception:  # anything else is the engine's to report: it fails the runs with it
            return ""
        return ""
    return first


def _metric_columns(m: Metrics, nv: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(Metrics):
        val = getattr(m, f.name)
        if isinstance(val, tuple):
            for i in range(MAX_JOINTS):
                out[f"{f.name}_j{i + 1}"] = float(val[i]) if i < len(val) else None
        elif val is None:
            for i in range(MAX_JOINTS):
                out[f"{f.name}_j{i + 1}"] = None
        elif isinstance(val, (int, float)):
            out[f.name] = float(val)
    return out


def record_every(dt_s: float) -> int:
    """Control ticks between two samples of the velocity-limit check (≥ 1)."""
    return max(1, round(VELOCITY_SAMPLE_S / dt_s))


def velocity_violation_s(t: np.ndarray, v: np.ndarray, limit: np.ndarray,
                         t_end: np.ndarray) -> np.ndarray:
    """Time (s) each run spent with some ``|v_i|`` above its limit, ``(N,)``: the recorded
    samples ``t`` ``(K,)`` (equally spaced), ``v`` ``(K, nv, N)`` rad/s, ``limit`` ``(nv,)``
    rad/s (inf: none), counted up to ``t_end`` ``(N,)`` s (a failed run's failure time); each
    sample above stands for one sampling period. 0 without samples."""
    if len(t) < 2:
        return np.zeros(v.shape[2] if v.ndim == 3 else 0)
    period = float(t[1] - t[0])
    over = (np.abs(v) > limit[None, :, None]).any(axis=1)  # (K, N)
    live = (t[1:, None] <= t_end[None, :] + 1e-12)
    return (over[1:] & live).sum(axis=0) * period


def row_failure_kind(engine_kind: str, metrics: Metrics, band_rad: float) -> str:
    """The row's ``failure_kind``: the engine's (``diverged``, ``controller_error``,
    ``timed_out``, ``infrastructure``), else ``not_converged`` when ``max_i accuracy_rad_i``
    over the final window is above ``band_rad`` (rad) or not finite, else ``""``."""
    if engine_kind:
        return engine_kind
    return "" if converged(metrics, band_rad) else NOT_CONVERGED


def _saturated(m: Metrics) -> bool:
    sat = np.asarray(m.saturated_time_s if m.saturated_time_s is not None else (), float)
    return bool((sat[np.isfinite(sat)] > 0).any())


def chunk_rows(suite: Suite, chunk: BenchChunk, result: BatchResult | None,
               quick: bool, robot: Robot | None = None) -> list[dict[str, Any]]:
    """The rows of one finished chunk (the columns of ``docs/bench.md`` and
    :func:`fxst.bench.runs.store.row_schema`): ids, suite hash and seed, task, controller, state and
    plant draw, status and ``failure_kind`` (:data:`ROW_FAILURE_KINDS`), ``saturated``, the
    initial error, every :class:`Metrics` field per joint, the scores of
    :data:`fxst.bench.verdict.scores.RUN_SCORES` (``score_*``), the run cost
    (:func:`fxst.measures.cost.run_cost`: ``cost``, ``cost_tracking``, ``cost_effort``, NaN when
    failed), the task's ``family`` and its end-effector figures
    (:data:`fxst.families.figures.FIGURE_COLUMNS`, NaN where they do not apply: every
    ``tracking`` row), ``velocity_limit_violation_s`` and the full ``scenario`` (JSON)."""
    label = controller_label(chunk.controller)
    robot = robot if robot is not None else load_robot(chunk.task.robot)
    scale = effort_limits(robot)
    viol = _violation_s(result, velocity_limits(robot), len(chunk.run_ids))
    figures = _chunk_figures(chunk, result, robot)
    rows = []
    for j in range(len(chunk.run_ids)):
        run = _run_outcome(suite, chunk, result, j, scale)
        row = _run_columns(suite, chunk, j, run, label, quick)
        row["family"] = chunk.task.family
        row.update(figures[j] if figures is not None else no_figures())
        row["velocity_limit_violation_s"] = float(viol[j])
        row["not_converged_band_rad"] = suite.not_converged_band_rad
        row["effort_weight"] = suite.effort_weight
        row["primary"] = suite.primary
        row["scenario"] = json.dumps(chunk.scenarios[j].to_dict(), default=str)
        rows.append(row)
    return rows


def _violation_s(result: BatchResult | None, limit: np.ndarray, n: int) -> np.ndarray:
    """:func:`velocity_violation_s` of a chunk's ``n`` runs (zeros when nothing was recorded:
    the chunk was not simulated, or without ``v`` samples)."""
    if result is not None and "v" in result.trajectory and len(result.t):
        t_end = np.where(np.isfinite(result.t_fail_s), result.t_fail_s, np.inf)
        return velocity_violation_s(result.t, result.trajectory["v"], limit, t_end)
    return np.zeros(n)


def _chunk_figures(chunk: BenchChunk, result: BatchResult | None, robot: Robot
                   ) -> list[dict[str, float]] | None:
    """The end-effector figures of a family's runs (:mod:`fxst.families.figures`; a failed
    run's are :func:`no_figures`); None for a ``tracking`` task or a chunk not simulated."""
    task = chunk.task
    if result is None or task.family == TRACKING or "q" not in result.trajectory \
            or not len(result.t):
        return None
    traj = result.trajectory
    return [run_figures(task.family, chunk.scenarios[j], robot.model, result.t,
                        traj["q"][:, :, j], traj["q_ref"][:, :, j])
            if not result.failure_kind[j] else no_figures() for j in range(len(chunk.run_ids))]


@dataclass(frozen=True)
class _RunOutcome:
    """One run of a chunk as its row reports it: metrics, the failure's message and
    ``failure_kind`` ("" when ok), failure time (s), initial error ``(nv,)`` rad and its norm,
    the run scores and the run cost."""

    metrics: Metrics
    failure: str
    kind: str
    t_fail_s: float
    e0: np.ndarray
    e0_norm_rad: float
    scores: dict[str, float]
    cost: RunCost


def _run_outcome(suite: Suite, chunk: BenchChunk, result: BatchResult | None, j: int,
                 scale: np.ndarray) -> _RunOutcome:
    """Run ``j`` of ``chunk`` (``result`` None: the chunk could not be set up, every run a
    ``controller_error``); ``scale``: the effort limits ``(nv,)`` N·m of the run cost."""
    s = chunk.scenarios[j]
    nv = len(s.x0 or ())
    if result is None:
        m = Metrics.undefined(nv, s.convergence_tol_rad, s.accuracy_window_fraction,
                              s.saturate)
        failure, t_fail, e0 = chunk.setup_error, 0.0, np.full(nv, np.nan)
        kind = CONTROLLER_ERROR
    else:
        m, failure = result.metrics[j], result.failure[j]
        t_fail, e0 = float(result.t_fail_s[j]), result.e0[j]
        kind = row_failure_kind(result.failure_kind[j], m, suite.not_converged_band_rad)
    if not np.isfinite(e0).all() and s.reference is not None:  # never simulated
        e0 = np.array(s.x0) - s.reference(0.0)[0]
    e0_norm = float(np.linalg.norm(e0))
    scores = run_scores(m)
    cost = run_cost(m, failed=bool(kind), e0_norm_rad=e0_norm, duration_s=s.duration_s,
                    effort_scale_Nm=scale, effort_weight=suite.effort_weight)
    if kind == NOT_CONVERGED and not failure:
        failure = (f"not converged: max_i |e_i| over the final "
                   f"{s.accuracy_window_fraction:g} of the run "
                   f"{float(np.nanmax(m.accuracy_rad)):.3g} rad > "
                   f"{suite.not_converged_band_rad:g} rad")
    return _RunOutcome(m, failure, kind, t_fail, e0, e0_norm, scores, cost)


def _run_columns(suite: Suite, chunk: BenchChunk, j: int, run: _RunOutcome, label: str,
                 quick: bool) -> dict[str, Any]:
    """A row's columns up to the cost, in the order of the stored rows: ids, suite, task,
    controller, state, status, initial error, ladder rung, metrics, scores and cost."""
    task, m = chunk.task, run.metrics
    nv = len(chunk.scenarios[j].x0 or ())
    row: dict[str, Any] = {
        "run_id": chunk.run_ids[j], "chunk_id": chunk.chunk_id, "suite": suite.name,
        "suite_version": suite.version, "suite_hash": suite.hash, "seed": suite.seed,
        "mode": "quick" if quick else "full", "task": task.task_id,
        "robot": task.robot, "condition": task.condition,
        "factor": task.factor, "scored": task.scored, "kind_of_task": task.kind_of_task,
        "controller": label, "controller_spec": chunk.controller, "track": chunk.track,
        "searched_gains": chunk.searched_gains,
        "state": chunk.states[j] if chunk.states else j, "plant_draw": chunk.plant_draw,
        "status": "failed" if run.kind else "ok", "failure_kind": run.kind,
        "failure": run.failure, "saturated": _saturated(m), "t_fail_s": run.t_fail_s,
        "e0_norm_rad": run.e0_norm_rad,
        "converged": bool(not run.kind and np.isfinite(run.scores["settling_time_s"])),
    }
    for i in range(MAX_JOINTS):
        row[f"e0_j{i + 1}"] = float(run.e0[i]) if i < nv else None
    row.update(ladder_columns(task.ladder, task.scored))  # rows.md (task L)
    row.update(_metric_columns(m, nv))
    row.update({f"score_{k}": v for k, v in run.scores.items()})
    row["cost"], row["cost_tracking"], row["cost_effort"] = (run.cost.total, run.cost.tracking,
                                                             run.cost.effort)
    return row


def _bench_event(message: str) -> None:
    """A worker process died (or a chunk is bisected): one line on stderr, above the bar."""
    tqdm.write(f"fxst bench: {message}", file=sys.stderr)


@dataclass(frozen=True)
class BenchOutcome:
    """What :func:`run_bench` did: runs in the bench, resumed, computed now, failed (the
    controller's failures: ``infrastructure`` rows are not counted); skipped
    tasks (id, reason); the folder; wall time (s) of this session; plant steps × runs
    simulated now and the simulation wall time summed over chunks (s)."""

    n_runs: int
    n_resumed: int
    n_computed: int
    n_failed: int
    skipped: tuple[tuple[str, str], ...]
    out: Path
    wall_time_s: float
    run_steps: int
    batch_wall_s: float


def run_bench(suite: str | Path | None, out: str | Path,
              options: BenchOptions | None = None, *, stream: TextIO | None = None
              ) -> BenchOutcome:
    """Run (or resume) the bench of the suite file ``suite`` (None: the shipped
    ``fxst-bench``) into the folder ``out`` with ``options`` (None: the defaults;
    :class:`BenchOptions`: the controllers, mode, tasks, workers, tuned track, …), write its
    leaderboard and print a summary to ``stream`` (default stdout).

    Bad input (BenchError, ControllerError, …) is raised before anything is written.
    """
    t_start = time.perf_counter()
    stream = stream if stream is not None else sys.stdout
    options = BenchOptions() if options is None else options
    plan = _plan_bench(suite, options)
    bdir = BenchDir.open(out, _bench_meta(plan, options), force=options.force,
                         deciding=DECIDING)
    chunks = plan.chunks + _tuned_track(plan, options, bdir)
    done = bdir.done_chunks({c.chunk_id: c.run_ids for c in chunks})
    n_resumed = sum(len(chunks[i].run_ids) for i in done)
    todo = [c for c in chunks if c.chunk_id not in done]
    for c in todo:
        if c.setup_error:
            bdir.write_chunk(c.chunk_id, chunk_rows(plan.suite, c, None, options.quick,
                                                    plan.robots[c.task.robot]))
    n_total = sum(len(c.run_ids) for c in chunks)
    bar = tqdm(total=n_total, initial=n_resumed, unit="run", desc="bench",
               disable=not options.progress, dynamic_ncols=True)
    try:
        session = _simulate(plan, options, chunks, todo, bdir, bar)
    finally:
        bar.close()
    computed = session.computed + sum(len(c.run_ids) for c in todo if c.setup_error)
    wall = time.perf_counter() - t_start
    bdir.write_meta(status="complete", last_session={
        "computed_runs": computed, "resumed_runs": n_resumed, "wall_time_s": round(wall, 3),
        "run_steps": session.run_steps, "batch_wall_s": round(session.batch_wall_s, 3)})
    n_failed = _report(plan, options, bdir, n_resumed, computed, stream)
    return BenchOutcome(n_total, n_resumed, computed, n_failed,
                        tuple((s.task_id, s.reason) for s in plan.skipped), bdir.path, wall,
                        session.run_steps, session.batch_wall_s)


@dataclass(frozen=True)
class _BenchPlan:
    """A bench checked and planned, nothing written yet: the suite, the controller specs and
    their labels, the robots by name, the tasks run and skipped, the default track's chunks
    and the tuned track's plan (None: no tuned track)."""

    suite: Suite
    specs: tuple[str, ...]
    labels: dict[str, str]
    robots: dict[str, Robot]
    tasks: tuple[Task, ...]
    skipped: tuple[SkippedTask, ...]
    chunks: list[BenchChunk]
    tuning: TuningPlan | None


def _plan_bench(suite: str | Path | None, options: BenchOptions) -> _BenchPlan:
    """Load and check everything the bench needs, in a fixed order (the first bad input is
    the one named): the suite, the Dask address, the controllers, the robots and their effort
    limits, the tasks, then the tuned track."""
    st = load_suite(suite, seed=options.seed)
    if options.dask is not None:
        check_dask_address(options.dask)
    specs = controller_specs(options.controllers, st)
    robots, todo_tasks, skipped = _plan_robots_and_tasks(st, options)
    chunks = plan_chunks(st, specs, todo_tasks, robots, quick=options.quick)
    labels = {s: controller_label(s) for s in specs}
    tuning = None
    if options.tuned is not None:  # the tuned track (fxst.bench.runs.tuned): checked before
        from fxst.bench.runs.tuned import plan_tuning  # any write

        tuning = plan_tuning(st, chunks, robots, labels, options)
    return _BenchPlan(st, specs, labels, robots, todo_tasks, skipped, chunks, tuning)


def _plan_robots_and_tasks(st: Suite, options: BenchOptions
                           ) -> tuple[dict[str, Robot], tuple[Task, ...],
                                      tuple[SkippedTask, ...]]:
    """The robots the kept tasks run on (loaded, their effort limits checked), the tasks to
    run and those skipped (:func:`fxst.bench.tasks.suite.plan_tasks`)."""
    tasks, families = options.tasks, options.families
    names = {t.split("/")[0] for t in (tasks or ())}
    robots = {r.name: load_robot(r.name) for r in st.robots
              if not tasks or r.name in names or "*" in names}
    todo_tasks, skipped = plan_tasks(st, quick=options.quick,
                                     only=tuple(tasks) if tasks else None,
                                     families=tuple(families) if families else None)
    for t in todo_tasks:
        if t.robot not in robots:
            robots[t.robot] = load_robot(t.robot)
    for name in sorted({t.robot for t in todo_tasks}):
        check_limits(robots[name])
    return robots, todo_tasks, skipped


def _bench_meta(plan: _BenchPlan, options: BenchOptions) -> dict[str, Any]:
    """What ``bench.json`` records of the bench (:class:`fxst.bench.runs.store.BenchDir`): the
    suite, mode, controllers, tasks, skipped tasks, the manifest and the tuned track."""
    st = plan.suite
    meta = {"format": FORMAT, "suite": st.name, "suite_version": st.version,
            "suite_hash": st.hash, "suite_source": st.source, "seed": st.seed,
            "effort_weight": st.effort_weight,
            "not_converged_band_rad": st.not_converged_band_rad,
            "mode": options.mode, "controllers": list(plan.specs),
            "labels": plan.labels,
            "reference_best": canonical_spec(st.reference_best),
            "reference_worst": canonical_spec(st.reference_worst),
            "tasks": [t.task_id for t in plan.tasks],
            "skipped": [{"task": s.task_id, "reason": s.reason} for s in plan.skipped],
            "manifest": manifest()}
    if plan.tuning is not None:
        meta["tuned"] = plan.tuning.identity
    return meta


def _tuned_track(plan: _BenchPlan, options: BenchOptions, bdir: BenchDir) -> list[BenchChunk]:
    """The tuned track's chunks, numbered after the default track's (its studies run, or
    their stored gains read, in ``options.gains_dir``, default ``OUT/gains``); none without a
    tuned track."""
    if plan.tuning is None:
        return []
    from fxst.bench.runs.tuned import tuned_chunks

    chunks = plan.chunks
    return tuned_chunks(plan.tuning, len(chunks), sum(len(c.run_ids) for c in chunks),
                        Path(options.gains_dir or bdir.path / "gains"),
                        workers=options.workers, dask=options.dask,
                        dask_workers=options.dask_workers)


@dataclass(frozen=True)
class _Session:
    """What this session simulated: runs computed, plant steps × runs, and the simulation wall
    time summed over chunks (s)."""

    computed: int = 0
    run_steps: int = 0
    batch_wall_s: float = 0.0


def _chunk_tasks(plan: _BenchPlan, chunks: Sequence[BenchChunk],
                 batches: dict[int, tuple[int, ...]], run_timeout_s: float | None
                 ) -> list[ChunkTask]:
    """One :class:`fxst.sweep.execute.ChunkTask` per batch (by the id of its first chunk):
    the batch's scenarios in its order, :data:`ROW_SIGNALS` recorded."""
    out = []
    for first, ids in batches.items():
        c = chunks[first]
        out.append(ChunkTask(first, plan.robots[c.task.robot],
                             tuple(s for i in ids for s in chunks[i].scenarios), 1,
                             record_every(c.scenarios[0].control_period_s or plan.suite.dt_s),
                             run_timeout_s, refusal_fails=True, record_signals=ROW_SIGNALS))
    return out


def _simulate(plan: _BenchPlan, options: BenchOptions, chunks: Sequence[BenchChunk],
              todo: Sequence[BenchChunk], bdir: BenchDir, bar: tqdm) -> _Session:
    """Simulate the ``todo`` chunks that could be set up, batched (:func:`plan_batches`), here,
    in local workers or on Dask, each chunk's rows written as its batch finishes."""
    # by the id of the batch's first chunk, a robot at a time, the dearest first
    batches = {b[0]: b for b in order_batches(plan_batches(todo), chunks)}
    task_list = _chunk_tasks(plan, chunks, batches, options.run_timeout_s)
    if options.dask is not None:
        results = run_dask(task_list, options.dask, options.dask_workers)
    else:
        n_workers, _ = local_layout(len(task_list), options.workers, 1)
        results = run_local(task_list, n_workers, on_event=_bench_event) \
            if task_list else iter(())
    run_steps, batch_wall, computed = 0, 0.0, 0
    for first, batch_result in results:
        ids = batches[first]
        parts = split_result(batch_result, [len(chunks[i].run_ids) for i in ids])
        for cid, result in zip(ids, parts, strict=True):
            chunk = chunks[cid]
            bdir.write_chunk(cid, chunk_rows(plan.suite, chunk, result, options.quick,
                                             plan.robots[chunk.task.robot]))
            s0 = chunk.scenarios[0]
            run_steps += len(chunk.run_ids) * round(s0.duration_s / s0.dt_s)
            batch_wall += result.wall_time_s
            computed += len(chunk.run_ids)
            bar.update(len(chunk.run_ids))
    return _Session(computed, run_steps, batch_wall)


def order_batches(batches: Sequence[tuple[int, ...]], chunks: Sequence[BenchChunk]
                   ) -> list[tuple[int, ...]]:
    """``batches`` (chunk ids), a robot's together in the order of their first batches, and
    each robot's by their plant run-steps, the dearest first (ties in their order), so that
    the workers end together. (Robots interleaved cost the quick board more CPU time, measured
    in docs/bench.md; why was not found.)"""
    robots: dict[str, int] = {}

    def key(batch: tuple[int, ...]) -> tuple[int, int]:
        c = chunks[batch[0]]
        s = c.scenarios[0]
        steps = round(s.duration_s / s.dt_s) * sum(len(chunks[i].run_ids) for i in batch)
        return robots.setdefault(c.task.robot, len(robots)), -steps

    return sorted(batches, key=key)


def _report(plan: _BenchPlan, options: BenchOptions, bdir: BenchDir, n_resumed: int,
            computed: int, stream: TextIO) -> int:
    """Print the bench's summary and notes to ``stream``, write its leaderboard (unless
    ``options.leaderboard`` is off) and return the controllers' failed runs (``infrastructure``
    rows are not counted)."""
    df = read_bench_runs(bdir.path)
    n_infra = int((df["failure_kind"] == INFRASTRUCTURE).sum()) if len(df) else 0
    n_failed = int((df["status"] != "ok").sum()) - n_infra if len(df) else 0
    print(f"{len(df)} runs ({n_resumed} from before, {computed} now), {n_failed} failed, "
          f"in {bdir.path}/runs.parquet", file=stream)
    if n_infra:
        print(f"note: {n_infra} runs could not be computed (infrastructure: a worker or task "
              "was lost); rerun the same command to compute them", file=stream)
    for s in plan.skipped:
        print(f"note: {s.task_id}: {s.reason}", file=stream)
    if options.leaderboard and len(df):
        from fxst.bench.board.leaderboard import write_leaderboard

        paths = write_leaderboard([bdir.path], bdir.path)
        print(f"wrote {', '.join(str(p) for p in paths)}", file=stream)
    return n_failed
