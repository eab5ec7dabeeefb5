"""The bench's tuned track: every controller on the board, the two references too, tuned with
the same budget per robot on the board's own aggregate, then benched with its tuned gains
beside its shipped ones (rows with ``track = "tuned"``; the references' shipped-gains rows stay
the board's).

Per (controller, robot) one Optuna study (:func:`tune_pair`; seeded, in batches of a fixed
size, so its gains are the same wherever it runs; the studies of one robot run in lockstep,
their trials in shared batches, each study's gains those it finds alone:
:func:`tune_together`, one task per :func:`study_groups` group for a local worker or Dask):

- **training set**: the robot's scored tasks of the bench, drawn with the *training seed*
  (:func:`training_seed`, derived from the suite's seed): other initial states, other random
  plant draws and other sensor noise than the bench's (:func:`check_disjoint` refuses any
  repeat);
- **trials**: TPE (multivariate, ``constant_liar``, seeded) over the controller's declared gain
  ranges (or ``--range``), each gain one value for every joint; :data:`TRIALS_PER_BATCH`
  trials are asked together and evaluated as one batch per (task, plant draw) of
  ``K × states`` columns (:func:`trial_costs`: gains per column, :mod:`fxst.controllers.columns`),
  then told together; each run's numbers are those of its trial evaluated alone, bit for bit (a
  batch in which a controller call raised or a run timed out is rerun trial by trial; a
  controller that does not take gains per column is evaluated trial by trial);
- **objective**: the board's own aggregate, :func:`fxst.bench.verdict.aggregate.board_score` of the
  trial's runs over the training tasks (per run the :func:`fxst.measures.cost.run_cost` total,
  effort scaled by the robot's effort limits; a run failed, cost ``+inf``, when it diverged, its
  controller failed or its final-window accuracy is above the suite's band); Optuna minimises
  ``−score``;
- **multi-fidelity**: each trial is evaluated on a third of the training tasks (every third
  task, so each third spans the conditions), then two thirds, then all (each level reports the
  board score of the tasks so far; each level adds runs, none is simulated twice, so a trial
  that reaches the end costs one full evaluation); Optuna's ``SuccessiveHalvingPruner``
  (reduction factor 2, a rung at each of the first two levels) stops the worst; the best
  *complete* trial's gains are kept. Trial 0 is the shipped gains (those that are one value in
  range), so tuning never keeps gains worse on the training set than the shipped ones.

Gains are stored as JSON per (controller, robot) in ``GAINS_DIR/<controller>/<robot>.json``
with the number of gains searched, and reused when the suite hash, mode, budget, ranges,
sampler settings and training tasks are the same (:func:`track_identity` is the bench.json
record of the same: a resume with other ranges or sampler settings retunes and replaces the
tuned rows). The run time limit (``--run-timeout``) applies to every batch of a trial
(:func:`trial_costs`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.runs.options import BenchOptions
from fxst.bench.verdict.aggregate import board_score
from fxst.controllers.base import get_controller
from fxst.controllers.columns import column_params, supports_column_gains
from fxst.controllers.params import GainRange, default_params, gain_ranges
from fxst.engine import Backend, EngineResult, run_batch
from fxst.errors import ControllerError
from fxst.loop.driver import ControllerGroups
from fxst.loop.failures import CONTROLLER_ERROR, TIMED_OUT
from fxst.loop.timeout import RunTimeout, time_limit
from fxst.measures.cost import converged, run_cost
from fxst.measures.metrics import Metrics
from fxst.robots.robot import Robot
from fxst.rundir import atomic_write_text
from fxst.scenario import ResolvedRun, Scenario, resolve
from fxst.sweep.batch import BatchResult, batch_key, loop_key, plant_key, simulate_batch
from fxst.sweep.execute import isolated, simulate_chunk
from fxst.tune.objective import effort_scales

__all__ = ["FIDELITIES", "TunedGains", "TuningJob", "training_seed", "training_suite",
           "search_ranges", "check_disjoint", "tune_pair", "gains_path", "load_gains",
           "run_failed", "tuned_gains", "tuned_scenarios", "TuningPlan",
           "plan_tuning", "tuned_chunks", "batch_costs", "evaluate", "level_tasks",
           "task_costs", "trial_costs", "trial_values", "board_costs", "track_identity",
           "TRIALS_PER_BATCH", "sampler_settings", "tune_together", "trials_costs_together",
           "study_groups"]

#: the fidelities a trial is evaluated at: (fraction of the training tasks, Optuna step);
#: each level adds the tasks :func:`level_tasks` gives it, every run at the bench's horizon
FIDELITIES = ((1 / 3, 1), (2 / 3, 2), (1.0, 3))
#: the version of the gains files (and of the study): a file of another one is not reused
#: (2: the board's aggregate as the objective, trials in batches)
GAINS_FORMAT = 2
#: trials asked, evaluated as one batch (K × states columns per plant draw) and told together
TRIALS_PER_BATCH = 5


def training_seed(suite_seed: int) -> int:
    """The seed of the tuned track's training set, derived from the suite's: never the suite's
    own (so no initial state, plant draw or sensor noise repeats the bench's)."""
    seed = int(np.random.SeedSequence([int(suite_seed), zlib.crc32(b"fxst-tuned-train")])
               .generate_state(1)[0])
    return seed if seed != suite_seed else seed + 1


def training_suite(suite: Any) -> Any:
    """The suite with its seed replaced by :func:`training_seed` (its tasks, modes and hash
    unchanged): :func:`fxst.bench.tasks.suite.task_scenarios` of it draws the training runs."""
    return dataclasses.replace(suite, seed=training_seed(suite.seed))


def search_ranges(spec: str, label: str, given: dict[str, GainRange] | None = None
                  ) -> tuple[GainRange, ...]:
    """The gains the tuned track searches for controller ``spec``: its declared ranges
    (:func:`fxst.controllers.gain_ranges`), overridden or completed by ``given``.

    Raises:
        ControllerError: it has no range at all (the message names ``--range``).
    """
    cls = get_controller(spec)
    ranges = dict(gain_ranges(cls))
    fields = {f.name: f for f in dataclasses.fields(default_params(cls))}
    for name, r in (given or {}).items():
        if name not in fields:
            raise ControllerError(f"--range {label}.{name}: {label!r} has no gain {name!r}; "
                                  f"its gains: {', '.join(fields) or '(none)'}")
        ranges[name] = dataclasses.replace(r, name=name,
                                           default=getattr(default_params(cls), name))
    if not ranges:
        raise ControllerError(f"controller {label!r} declares no gain search range, so --tuned "
                              "cannot tune it; declare them in its Params "
                              "(fxst.controllers.tunable) or give "
                              f"--range {label}.GAIN=LOW:HIGH[:log|lin]")
    return tuple(ranges.values())


def run_failed(failure: str, metrics: Metrics, band_rad: float) -> bool:
    """A run failed: it diverged or its controller failed (``failure`` set), or its accuracy
    over the final window is above ``band_rad`` on some joint (not converged)."""
    return bool(failure) or not converged(metrics, band_rad)


def batch_costs(result: BatchResult | EngineResult, scenarios: Sequence[Scenario], robot: Robot,
                band_rad: float, effort_weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Per run of a batch: the :func:`fxst.measures.cost.run_cost` total (NaN when failed) and
    whether it failed, ``(N,)`` each."""
    scale = effort_scales(robot)
    cost, failed = [], []
    for j, s in enumerate(scenarios):
        m = result.metrics[j]
        bad = run_failed(result.failure[j], m, band_rad)
        rc = run_cost(m, failed=bad, e0_norm_rad=float(np.linalg.norm(result.e0[j])),
                      duration_s=s.duration_s, effort_scale_Nm=scale,
                      effort_weight=effort_weight)
        cost.append(rc.total)
        failed.append(rc.failed or not math.isfinite(rc.total))
    return np.array(cost, dtype=float), np.array(failed, dtype=bool)


@dataclass(frozen=True)
class TuningJob:
    """One (controller, robot) study: everything it needs, picklable (a Dask task).

    Attributes:
        controller: the spec; ``label`` its display name; ``robot`` the robot.
        training: per training task, its runs (every field explicit, the controller's default
            gains), ``(task id, scenarios)``.
        search: the searched gains; ``budget`` the trials (complete + pruned).
        band_rad: a run whose final accuracy is above it failed (the suite's band).
        effort_weight: ``w`` of the run cost; ``seed`` the sampler's seed.
        trials_per_batch: trials asked and evaluated together (:func:`trial_costs`).
        run_timeout_s: the wall-time limit of a batch of a trial's runs (s; None: none).
    """

    controller: str
    label: str
    robot: Robot
    training: tuple[tuple[str, tuple[Scenario, ...]], ...]
    search: tuple[GainRange, ...]
    budget: int
    band_rad: float
    effort_weight: float
    seed: int
    trials_per_batch: int = TRIALS_PER_BATCH
    run_timeout_s: float | None = None


@dataclass(frozen=True)
class TunedGains:
    """The result of one study (the JSON of ``GAINS_DIR/<controller>/<robot>.json``).

    Attributes:
        controller, label, robot: whose gains; ``gains`` the best complete trial's.
        value: its training objective (``−`` its board score on the training tasks);
            ``best_trial`` its number; ``complete`` / ``pruned`` the trials that ran to the
            end / were stopped early.
        key: what the gains were tuned for (suite hash, mode, budget, ranges, sampler, tasks,
            seed); a stored file is reused only for the same key.
        searched: how many gains the study searched (``len(gains)``).
        cpu_s: the study's CPU time in its process (s; for estimates, not part of the result).
    """

    controller: str
    label: str
    robot: str
    gains: dict[str, float]
    value: float
    best_trial: int
    complete: int
    pruned: int
    key: dict[str, Any]
    searched: int = 0
    cpu_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dataclasses.asdict(self)


def level_tasks(n_tasks: int, level: int) -> list[int]:
    """The training tasks (indices) fidelity ``level`` adds: every ``len(FIDELITIES)``-th task
    from ``level`` on (round robin, so each level spans the conditions)."""
    return list(range(level, n_tasks, len(FIDELITIES)))


def _refused(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` runs of gains the controller refuses: every one failed."""
    return np.full(n, np.nan), np.ones(n, dtype=bool)


def _groups(scenarios: Sequence[Scenario]) -> list[list[int]]:
    """The runs of a task by plant draw (a batch shares one plant): index lists, in order."""
    groups: dict[str, list[int]] = {}
    for j, s in enumerate(scenarios):
        groups.setdefault(batch_key(s), []).append(j)
    return list(groups.values())


def _simulate(job: TuningJob, part: Sequence[Scenario]) -> BatchResult:
    """One plant draw's runs of one gain set as the bench computes a chunk
    (:func:`fxst.sweep.execute.simulate_chunk`): a plug-in in a supervised child process (a
    run that kills it twice fails ``crashed``), each run within the run time limit (one that
    passes it alone fails ``timed_out``), a refusal in ``reset`` a failed run."""
    if job.run_timeout_s is None and not isolated(job.controller):
        return simulate_batch(part, job.robot, threads=1)
    return simulate_chunk(part, job.robot, job.run_timeout_s, 1, refusal_fails=True,
                          on_event=lambda _line: None)


def task_costs(job: TuningJob, gains: dict[str, float], index: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """Training task ``index`` simulated with ``gains`` alone (one batch per plant draw, the
    bench's states and horizon, within ``job.run_timeout_s`` per batch): per run the run cost
    (NaN when failed) and whether it failed, ``(N,)`` each."""
    scenarios = job.training[index][1]
    try:
        runs = tuple(resolve(s.replace(gains=dict(gains)), job.robot).scenario
                     for s in scenarios)
    except ControllerError:  # gains the controller refuses: every run failed
        return _refused(len(scenarios))
    cost, failed = np.empty(len(runs)), np.empty(len(runs), dtype=bool)
    for idx in _groups(runs):
        part = [runs[j] for j in idx]
        res = _simulate(job, part)
        cost[idx], failed[idx] = batch_costs(res, part, job.robot, job.band_rad,
                                             job.effort_weight)
    return cost, failed


def _columns_batch(job: TuningJob, runs: Sequence[Sequence[ResolvedRun]], idx: list[int]
                   ) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The runs ``idx`` (one plant draw) of every trial of ``runs`` as one batch of
    ``K × len(idx)`` columns (gains per column): :func:`_stacked_batch` of this one study; None
    when it must be rerun trial by trial (a controller call raised, or a run passed the time
    limit)."""
    got = _stacked_batch([_Entry(0, job, [tuple(r) for r in runs], list(range(len(runs))))],
                         idx)
    return None if got is None else got[0]


def trial_costs(job: TuningJob, gains: Sequence[dict[str, float]], index: int
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Training task ``index`` simulated with each of ``K`` gain sets: per set what
    :func:`task_costs` gives it alone, bit for bit, computed as one batch of ``K × states``
    columns per plant draw when the controller takes gains per column
    (:mod:`fxst.controllers.columns`) and every searched gain is one it declares a range for,
    else set by set."""
    scenarios = job.training[index][1]
    cls = get_controller(job.controller)
    declared = gain_ranges(cls)  # read through gain(): a field --range adds may not be
    if (len(gains) == 1 or not supports_column_gains(cls) or isolated(job.controller)
            or any(r.name not in declared for r in job.search)):
        return [task_costs(job, g, index) for g in gains]
    runs: list[tuple[ResolvedRun, ...] | None] = []
    for g in gains:
        try:
            runs.append(tuple(resolve(s.replace(gains=dict(g)), job.robot) for s in scenarios))
        except ControllerError:  # gains the controller refuses: every run failed
            runs.append(None)
    out = [_refused(len(scenarios)) if r is None else
           (np.empty(len(scenarios)), np.empty(len(scenarios), dtype=bool)) for r in runs]
    ok = [k for k, r in enumerate(runs) if r is not None]
    if not ok:
        return out
    for idx in _groups(scenarios):
        got = _columns_batch(job, [runs[k] for k in ok], idx)  # type: ignore[misc]
        for n, k in enumerate(ok):
            if got is None:  # rerun alone: what task_costs gives
                part = [runs[k][j].scenario for j in idx]  # type: ignore[index]
                res = _simulate(job, part)
                c, f = batch_costs(res, part, job.robot, job.band_rad, job.effort_weight)
            else:
                c, f = got[n]
            out[k][0][idx], out[k][1][idx] = c, f
    return out


def trials_costs_together(pairs: Sequence[tuple[TuningJob, Sequence[dict[str, float]]]],
                          index: int) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Training task ``index`` of several studies of one robot, each with its gain sets: per
    study what :func:`trial_costs` gives it, bit for bit. The studies whose controller takes
    gains per column and whose task ``index`` shares one loop (:func:`_shared`) are simulated
    as one batch per plant draw, each controller on its own columns
    (:class:`fxst.loop.driver.ControllerGroups`, its sets as gains per column); a batch in
    which a controller call raised or a run passed the time limit, and every other study, are
    computed study by study (:func:`trial_costs`)."""
    together = _shared(pairs, index) if len(pairs) > 1 else []
    out: list[list[tuple[np.ndarray, np.ndarray]] | None] = [None] * len(pairs)
    if len(together) > 1:
        got = _together(pairs, together, index)
        if got is not None:
            for k, costs in zip(together, got, strict=True):
                out[k] = costs
    return [trial_costs(job, gains, index) if o is None else o
            for (job, gains), o in zip(pairs, out, strict=True)]


def _shared(pairs: Sequence[tuple[TuningJob, Sequence[dict[str, float]]]], index: int
            ) -> list[int]:
    """The studies of ``pairs`` (indices) that may share a batch on task ``index`` with the
    first such one: fxst's own controller taking gains per column, every searched gain one it
    declares, the same run time limit, task and runs but for the controller and gains (one loop
    and plant per run: :func:`fxst.sweep.batch.loop_key`, ``plant_key``)."""
    def key(job: TuningJob) -> tuple:
        runs = job.training[index][1]
        return (job.robot.name, job.run_timeout_s, job.training[index][0],
                tuple(loop_key(r) for r in runs), tuple(plant_key(r) for r in runs))

    ok = []
    for k, (job, _) in enumerate(pairs):
        cls = get_controller(job.controller)
        declared = gain_ranges(cls)
        if (supports_column_gains(cls) and not isolated(job.controller)
                and all(r.name in declared for r in job.search)):
            ok.append(k)
    if not ok:
        return []
    first = key(pairs[ok[0]][0])
    return [k for k in ok if key(pairs[k][0]) == first]


def _together(pairs: Sequence[tuple[TuningJob, Sequence[dict[str, float]]]],
              together: Sequence[int], index: int
              ) -> list[list[tuple[np.ndarray, np.ndarray]]] | None:
    """The studies ``together`` of ``pairs`` on task ``index``, one batch per plant draw (None:
    a batch to recompute study by study)."""
    n = len(pairs[together[0]][0].training[index][1])
    out: list[list[tuple[np.ndarray, np.ndarray]]] = []
    entries: list[_Entry] = []  # the studies with a gain set their controller accepts
    for p, k in enumerate(together):
        job, gains = pairs[k]
        sets: list[tuple[ResolvedRun, ...] | None] = []
        for g in gains:
            try:
                sets.append(tuple(resolve(s.replace(gains=dict(g)), job.robot)
                                  for s in job.training[index][1]))
            except ControllerError:  # gains the controller refuses: every run failed
                sets.append(None)
        out.append([_refused(n) if r is None else (np.empty(n), np.empty(n, dtype=bool))
                    for r in sets])
        kept = [i for i, r in enumerate(sets) if r is not None]
        if kept:
            entries.append(_Entry(p, job, [r for r in sets if r is not None], kept))
    for idx in _groups(pairs[together[0]][0].training[index][1]) if entries else ():
        got = _stacked_batch(entries, idx)
        if got is None:
            return None
        for e, costs in zip(entries, got, strict=True):
            for i, (c, f) in zip(e.kept, costs, strict=True):
                out[e.study][i][0][idx], out[e.study][i][1][idx] = c, f
    return out


@dataclass(frozen=True)
class _Entry:
    """A study in a shared batch: its position among the studies, its job, the runs of each
    gain set it accepts and those sets' positions among its gain sets."""

    study: int
    job: TuningJob
    runs: list[tuple[ResolvedRun, ...]]
    kept: list[int]


def _stacked_batch(entries: Sequence[_Entry], idx: list[int]
                   ) -> list[list[tuple[np.ndarray, np.ndarray]]] | None:
    """The runs ``idx`` (one plant draw) of every gain set of every entry as one batch: each
    entry's controller on its ``sets × len(idx)`` columns, its sets as gains per column (one
    entry: the only controller). Per entry and set ``(cost, failed)``; None when the batch must
    be recomputed study by study (a controller call raised, or a run passed the time limit)."""
    robot = entries[0].job.robot
    controllers: list = []
    columns: list[tuple[int, ...]] = []
    x0: list[Any] = []
    v0: list[Any] = []
    for e in entries:
        first = e.runs[0][idx[0]]
        params = column_params(first.controller_cls, [r[idx[0]].params for r in e.runs],
                               [len(idx)] * len(e.runs), robot.nv)
        controllers.append(first.controller_cls(params))
        lo = len(x0)
        x0 += [r[j].scenario.x0 for r in e.runs for j in idx]
        v0 += [r[j].scenario.v0 for r in e.runs for j in idx]
        columns.append(tuple(range(lo, len(x0))))
    base = entries[0].runs[0][idx[0]]
    try:
        with time_limit(entries[0].job.run_timeout_s):
            res: EngineResult = run_batch(
                base, x0=np.array(x0, dtype=float).T, v0=np.array(v0, dtype=float).T,
                controller=ControllerGroups(tuple(controllers), tuple(columns)),
                backend=Backend(threads=1))
    except RunTimeout:
        return None
    if {CONTROLLER_ERROR, TIMED_OUT} & set(res.failure_kind):
        return None
    out = []
    n = len(idx)
    for e, cols in zip(entries, columns, strict=True):
        per_set = []
        for k, r in enumerate(e.runs):
            sl = slice(cols[0] + k * n, cols[0] + (k + 1) * n)
            part = dataclasses.replace(res, metrics=res.metrics[sl], failure=res.failure[sl],
                                       e0=res.e0[sl])
            per_set.append(batch_costs(part, [r[j].scenario for j in idx], e.job.robot,
                                       e.job.band_rad, e.job.effort_weight))
        out.append(per_set)
    return out


def board_costs(cost: np.ndarray, failed: np.ndarray) -> np.ndarray:
    """Run costs as the board scores them: ``+inf`` where failed, ``(N,)``."""
    return np.where(np.asarray(failed, dtype=bool), np.inf, np.asarray(cost, dtype=float))


def trial_values(costs: Sequence[np.ndarray]) -> float:
    """A trial's objective from its runs so far: ``−``
    :func:`fxst.bench.verdict.aggregate.board_score` (per task ``(m_t,)`` board costs,
    :func:`board_costs`); lower is better."""
    return -board_score(list(costs))


def evaluate(job: TuningJob, gains: dict[str, float], level: int = len(FIDELITIES) - 1
             ) -> float:
    """The objective of ``gains`` on the training tasks of fidelity ``level`` and below (the
    last: every training task): ``−`` their board score."""
    return trial_values([board_costs(*task_costs(job, gains, i)) for lv in range(level + 1)
                         for i in level_tasks(len(job.training), lv)])


def sampler_settings(budget: int, trials_per_batch: int = TRIALS_PER_BATCH) -> dict[str, Any]:
    """The study's sampler and pruner, as recorded in the gains' key and bench.json."""
    return {"sampler": "tpe", "multivariate": True, "constant_liar": True,
            "n_startup_trials": min(8, budget), "trials_per_batch": trials_per_batch,
            "pruner": "successive_halving", "reduction_factor": 2, "objective": "board_score"}


def tune_pair(job: TuningJob) -> TunedGains:
    """Run the study of one (controller, robot) in this process (see the module docstring)."""
    return tune_together([job])[0]


def tune_together(jobs: Sequence[TuningJob]) -> list[TunedGains]:
    """Run several studies in this process in lockstep: each study asks, reports, prunes and
    tells exactly as it would alone (:func:`tune_pair`: its trials in batches, each fidelity
    level's tasks in order), and the trials of every study still running are evaluated
    together, one batch per training task and plant draw (:func:`trials_costs_together`: each
    study's controller on its own columns, its trials as gains per column). Each study's gains
    are those it finds alone, bit for bit (tested). ``cpu_s`` is the whole CPU time shared
    evenly among the studies."""
    import time
    import warnings

    import optuna

    cpu0 = time.process_time()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    studies = [_Study(job) for job in jobs]
    while live := [st for st in studies if st.open]:
        for st in live:
            st.ask()
        for level in range(len(FIDELITIES)):  # each level adds tasks: no rerun
            running = [st for st in live if st.active]
            for i in sorted({i for st in running for i in st.level_tasks(level)}):
                here = [st for st in running if i in st.level_tasks(level)]
                got = trials_costs_together([(st.job, st.active_gains()) for st in here], i)
                for st, costs in zip(here, got, strict=True):
                    st.add(costs)
            for st in running:
                st.report(level)
        for st in live:
            st.tell()
    cpu_s = round((time.process_time() - cpu0) / max(1, len(jobs)), 3)
    return [st.result(cpu_s) for st in studies]


class _Study:
    """One (controller, robot) study stepped by :func:`tune_together`: TPE (multivariate,
    ``constant_liar``, seeded) under a successive-halving pruner, trial 0 the shipped gains;
    the trials of the batch last asked, their costs so far, values, and which are still
    evaluated (``active``)."""

    def __init__(self, job: TuningJob) -> None:
        import optuna

        settings = sampler_settings(job.budget, job.trials_per_batch)
        sampler = optuna.samplers.TPESampler(seed=job.seed,
                                             n_startup_trials=settings["n_startup_trials"],
                                             multivariate=True, constant_liar=True)
        pruner = optuna.pruners.SuccessiveHalvingPruner(min_resource=1, reduction_factor=2)
        self.study = optuna.create_study(direction="minimize", sampler=sampler, pruner=pruner)
        shipped = {r.name: float(r.default) for r in job.search
                   if isinstance(r.default, int | float) and r.low <= r.default <= r.high}
        if shipped:  # trial 0: the shipped gains (the scalar ones in range), fully evaluated
            self.study.enqueue_trial(shipped)
        self.job, self.asked = job, 0
        self.trials: list[Any] = []
        self.gains: list[dict[str, float]] = []
        self.costs: list[list[np.ndarray]] = []
        self.values: list[float] = []
        self.active: list[int] = []
        self.pruned: set[int] = set()

    @property
    def open(self) -> bool:
        """True while trials of the budget are left to ask."""
        return self.asked < self.job.budget

    def level_tasks(self, level: int) -> list[int]:
        """The training tasks fidelity ``level`` adds (:func:`level_tasks`)."""
        return level_tasks(len(self.job.training), level)

    def ask(self) -> None:
        """Ask the next batch of trials (``trials_per_batch``, fewer at the budget's end)."""
        job = self.job
        k = min(max(1, job.trials_per_batch), job.budget - self.asked)
        self.trials = [self.study.ask() for _ in range(k)]
        self.asked += k
        self.gains = [{r.name: t.suggest_float(r.name, r.low, r.high, log=r.log)
                       for r in job.search} for t in self.trials]
        self.costs = [[] for _ in self.trials]
        self.values = [math.inf] * k
        self.active = list(range(k))
        self.pruned = set()

    def active_gains(self) -> list[dict[str, float]]:
        """The gains of the trials still evaluated."""
        return [self.gains[a] for a in self.active]

    def add(self, costs: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        """One training task's ``(cost, failed)`` per active trial, in order."""
        for a, cf in zip(self.active, costs, strict=True):
            self.costs[a].append(board_costs(*cf))

    def report(self, level: int) -> None:
        """Report each active trial's value at ``level``'s step; prune those the pruner stops
        (never at the last level)."""
        step = FIDELITIES[level][1]
        for a in list(self.active):
            self.values[a] = trial_values(self.costs[a])
            self.trials[a].report(self.values[a], step)
            if level < len(FIDELITIES) - 1 and self.trials[a].should_prune():
                self.pruned.add(a)
                self.active.remove(a)

    def tell(self) -> None:
        """Tell the batch's trials: pruned, or their final value."""
        import optuna

        for a, t in enumerate(self.trials):
            if a in self.pruned:
                self.study.tell(t, state=optuna.trial.TrialState.PRUNED)
            else:
                self.study.tell(t, self.values[a])

    def result(self, cpu_s: float) -> TunedGains:
        """The best complete trial's gains."""
        import optuna

        states = optuna.trial.TrialState
        complete = self.study.get_trials(deepcopy=False, states=(states.COMPLETE,))

        def final(t: Any) -> float:
            return float(t.value) if t.value is not None else math.inf

        best = min(complete, key=lambda t: (final(t), t.number))
        n_pruned = len(self.study.get_trials(deepcopy=False, states=(states.PRUNED,)))
        job = self.job
        return TunedGains(job.controller, job.label, job.robot.name,
                          {k: float(v) for k, v in best.params.items()}, final(best),
                          best.number, len(complete), n_pruned, {}, len(job.search), cpu_s)


def gains_path(gains_dir: Path, label: str, robot: str) -> Path:
    """``GAINS_DIR/<controller>/<robot>.json`` (names made file-safe)."""
    def safe(x: str) -> str:
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", x) or "_"

    return Path(gains_dir) / safe(label) / f"{safe(robot)}.json"


def load_gains(path: Path, key: dict[str, Any]) -> TunedGains | None:
    """The stored gains at ``path`` when tuned for ``key``, else None (absent, or another key:
    the study is run again and the file replaced)."""
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text())
        if d.get("key") != json.loads(json.dumps(key)):
            return None
        return TunedGains(**d)
    except (ValueError, TypeError):
        return None


def check_disjoint(bench: Sequence[tuple[str, Sequence[Scenario]]],
                   training: Sequence[tuple[str, Sequence[Scenario]]]) -> None:
    """Refuse a training set that repeats any of the bench's initial states or, on tasks whose
    plant is a random draw, any of its plants (a bug: the seeds are derived apart).

    Args:
        bench, training: ``(task id, scenarios)`` per task.
    Raises:
        RuntimeError: a state ``(x0, v0)`` or a random plant draw is in both.
    """
    def states(sets: Sequence[tuple[str, Sequence[Scenario]]]) -> set[tuple]:
        return {(s.x0, s.v0) for _, ss in sets for s in ss}

    both = states(bench) & states(training)
    if both:
        raise RuntimeError(f"{len(both)} initial state(s) of the bench are in the tuned "
                           "track's training set")
    plants = {tid: {json.dumps(s.to_dict().get("perturbation"), sort_keys=True, default=str)
                    for s in ss} for tid, ss in bench}
    for tid, ss in training:
        mine = {json.dumps(s.to_dict().get("perturbation"), sort_keys=True, default=str)
                for s in ss}
        if len(plants.get(tid, set())) and _random_plant(ss) and mine & plants[tid]:
            raise RuntimeError(f"task {tid}: a random plant draw of the bench is in the tuned "
                               "track's training set")


def _random_plant(scenarios: Sequence[Scenario]) -> bool:
    pert = scenarios[0].to_dict().get("perturbation")
    return "random" in json.dumps(pert, default=str).lower()


def tuned_gains(jobs: Sequence[TuningJob], keys: Sequence[dict[str, Any]], gains_dir: Path, *,
                workers: int | None = None, dask: str | None = None, dask_workers: int = 2
                ) -> list[TunedGains]:
    """The gains of every job: stored ones reused (same key), the others tuned — here, in
    ``workers`` local processes (None: one per core), or on Dask (one task per study) — and
    stored."""
    out: list[TunedGains | None] = []
    todo: list[int] = []
    for i, (job, key) in enumerate(zip(jobs, keys, strict=True)):
        hit = load_gains(gains_path(gains_dir, job.label, job.robot.name), key)
        out.append(hit)
        if hit is None:
            todo.append(i)
    if todo:
        results = _run_jobs([jobs[i] for i in todo], workers, dask, dask_workers)
        for i, res in zip(todo, results, strict=True):
            res = dataclasses.replace(res, key=json.loads(json.dumps(keys[i])))
            path = gains_path(gains_dir, res.label, res.robot)
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, json.dumps(res.to_dict(), indent=2) + "\n")
            out[i] = res
    return [g for g in out if g is not None]


def _run_jobs(jobs: list[TuningJob], workers: int | None, dask: str | None, dask_workers: int
              ) -> list[TunedGains]:
    """Every job's study, in order: the studies of one robot in lockstep
    (:func:`tune_together`, one task per group of :func:`study_groups`) here, in ``workers``
    local processes or on Dask."""
    import os

    n_workers = dask_workers if dask is not None else (
        workers if workers is not None else (os.cpu_count() or 1))
    groups = study_groups(jobs, n_workers)
    batches = [[jobs[i] for i in g] for g in groups]
    if dask is not None:
        from fxst.sweep.execute import connect_dask

        conn = connect_dask(dask, dask_workers)
        try:
            futures = [conn.client.submit(tune_together, b, pure=False) for b in batches]
            results = [f.result() for f in futures]
        finally:
            conn.close()
    elif n_workers <= 1 or len(batches) == 1:
        results = [tune_together(b) for b in batches]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(n_workers, len(batches)),
                                 mp_context=ctx) as pool:
            results = list(pool.map(tune_together, batches))
    out: list[TunedGains | None] = [None] * len(jobs)
    for g, res in zip(groups, results, strict=True):
        for i, r in zip(g, res, strict=True):
            out[i] = r
    return [r for r in out if r is not None]


def study_groups(jobs: Sequence[TuningJob], workers: int) -> list[list[int]]:
    """The jobs (indices) whose studies run in lockstep: one robot's, split into groups of
    near-equal size when there are fewer robots than twice the ``workers`` (so that every
    worker has work), the dearest group first. A study's gains do not depend on its group."""
    by_robot: dict[str, list[int]] = {}
    for i, job in enumerate(jobs):
        by_robot.setdefault(job.robot.name, []).append(i)
    parts = math.ceil(2 * max(1, workers) / len(by_robot)) if by_robot else 1
    out = []
    for ids in by_robot.values():
        size = math.ceil(len(ids) / min(parts, len(ids)))
        out += [ids[lo:lo + size] for lo in range(0, len(ids), size)]
    # the dearest first (joints × studies), so that the workers end together
    return sorted(out, key=lambda g: -jobs[g[0]].robot.nv * len(g))


def tuned_scenarios(scenarios: Sequence[Scenario], gains: dict[str, float]
                    ) -> tuple[Scenario, ...]:
    """A bench task's runs with the tuned gains (over the controller's defaults)."""
    return tuple(s.replace(gains={**dict(s.gains or {}), **gains}) for s in scenarios)



@dataclass(frozen=True)
class TuningPlan:
    """The tuned track of a bench, checked and ready to run: one study per (controller, robot)
    with its key, and the default-track chunks each pair's tuned chunks copy.

    Attributes:
        jobs, keys: the studies and what each is tuned for (``keys[i]`` of ``jobs[i]``).
        pairs: ``((controller spec, robot), default chunks)`` in the bench's order.
        identity: what bench.json records of the track (:func:`track_identity`).
    """

    jobs: tuple[TuningJob, ...]
    keys: tuple[dict[str, Any], ...]
    pairs: tuple[tuple[tuple[str, str], tuple[Any, ...]], ...]
    identity: dict[str, Any] = dataclasses.field(default_factory=dict)


def _range_dict(r: GainRange) -> dict[str, Any]:
    return {"name": r.name, "low": r.low, "high": r.high, "log": r.log}


def track_identity(budget: int, searches: dict[str, tuple[GainRange, ...]],
                   trials_per_batch: int = TRIALS_PER_BATCH) -> dict[str, Any]:
    """The tuned track as bench.json records it (a key of :data:`fxst.bench.runs.store.IDENTITY`):
    the budget, the gains file format, the sampler settings and every controller's search
    ranges (by label): a resume that changes any of them retunes and replaces the tuned rows.
    """
    return {"budget": budget, "format": GAINS_FORMAT,
            "sampler": sampler_settings(budget, trials_per_batch),
            "search": {label: [_range_dict(r) for r in rs]
                       for label, rs in sorted(searches.items())}}


def plan_tuning(suite: Any, chunks: Sequence[Any], robots: dict[str, Robot],
                labels: dict[str, str], options: BenchOptions,
                trials_per_batch: int = TRIALS_PER_BATCH) -> TuningPlan:
    """Plan the tuned track (nothing simulated or written): every controller of ``chunks``,
    the suite's two references included, is tuned per robot, on that robot's scored tasks drawn
    with :func:`training_seed` (checked disjoint from the bench's runs).

    Args:
        chunks: the default track's :class:`fxst.bench.runs.runner.BenchChunk` list, in order.
        labels: controller spec → display name.
        options: the bench's options; read here: ``quick`` (the mode), ``tuned`` (the budget:
            trials per (controller, robot), the same for every controller), ``ranges`` (per
            controller label, gain ranges given on the command line, ``--range``) and
            ``run_timeout_s`` (the wall-time limit of a batch of a trial's runs, s; None: none).
        trials_per_batch: trials evaluated together (:func:`trial_costs`).
    Raises:
        ControllerError: a controller to tune has no gain range (the message names --range).
        ValueError: ``options.tuned`` is None (no tuned track to plan).
    """
    from fxst.bench.tasks.suite import task_scenarios

    if options.tuned is None:
        raise ValueError("plan_tuning needs options.tuned, the tuned track's budget")
    quick, budget, ranges = options.quick, options.tuned, options.ranges
    run_timeout_s = options.run_timeout_s
    train_suite = training_suite(suite)
    pairs: dict[tuple[str, str], list[Any]] = {}
    for c in chunks:
        pairs.setdefault((c.controller, c.task.robot), []).append(c)
    unknown = sorted(set(ranges or {}) - {labels[spec] for spec, _ in pairs})
    if unknown:
        raise ControllerError(f"--range {unknown[0]}.GAIN: {unknown[0]!r} is not a tuned "
                              "controller of this bench; tuned: "
                              f"{', '.join(sorted({labels[s] for s, _ in pairs})) or '(none)'}")
    searches: dict[str, tuple[GainRange, ...]] = {}
    for spec, _ in pairs:
        if spec not in searches:
            searches[spec] = search_ranges(spec, labels[spec], (ranges or {}).get(labels[spec]))
    weight = suite.effort_weight
    settings = sampler_settings(budget, trials_per_batch)
    jobs, keys = [], []
    for (spec, robot_name), cs in pairs.items():
        robot = robots[robot_name]
        scored = list({c.task.task_id: c for c in cs  # one entry per task (its plant draws
                       if c.task.scored and not c.setup_error}.values())  # are chunks)
        training = tuple((c.task.task_id, task_scenarios(train_suite, c.task, spec, robot,
                                                         quick=quick)) for c in scored)
        check_disjoint([(c.task.task_id, c.scenarios) for c in cs], training)
        seed = int(np.random.SeedSequence([train_suite.seed, zlib.crc32(
            f"{labels[spec]}/{robot_name}".encode())]).generate_state(1)[0])
        search = searches[spec]
        jobs.append(TuningJob(spec, labels[spec], robot, training, search, budget,
                              suite.not_converged_band_rad, weight, seed, trials_per_batch,
                              run_timeout_s))
        keys.append({"format": GAINS_FORMAT, "suite_hash": suite.hash, "mode":
                     "quick" if quick else "full", "budget": budget, "controller": spec,
                     "robot": robot_name, "tasks": [t for t, _ in training], "seed": seed,
                     "effort_weight": weight, "sampler": settings,
                     "search": [_range_dict(r) for r in search]})
    identity = track_identity(budget, {labels[s]: r for s, r in searches.items()},
                              trials_per_batch)
    return TuningPlan(tuple(jobs), tuple(keys),
                      tuple((k, tuple(v)) for k, v in pairs.items()), identity)


def tuned_chunks(plan: TuningPlan, n_chunks: int, n_runs: int, gains_dir: Path, *,
                 workers: int | None = None, dask: str | None = None, dask_workers: int = 2
                 ) -> list[Any]:
    """Run the plan's studies (or reuse stored gains) and return the tuned track's chunks: for
    each default chunk of a tuned pair the same chunk (same task, states and plant draws) with
    the tuned gains, ``track = "tuned"`` and ``searched_gains`` the number of gains searched,
    numbered from chunk ``n_chunks`` and run ``n_runs`` on (the default track's counts)."""
    ok = [i for i, j in enumerate(plan.jobs) if j.training]
    found = tuned_gains([plan.jobs[i] for i in ok], [plan.keys[i] for i in ok], gains_dir,
                        workers=workers, dask=dask, dask_workers=dask_workers)
    by_pair = {(g.controller, g.robot): g for g in found}
    searched = {(j.controller, j.robot.name): len(j.search) for j in plan.jobs}
    out: list[Any] = []
    for pair, cs in plan.pairs:
        g = by_pair.get(pair)
        for c in cs:
            cid = n_chunks + len(out)
            ids = tuple(range(n_runs, n_runs + len(c.run_ids)))
            n_runs += len(c.run_ids)
            common = {"chunk_id": cid, "run_ids": ids, "track": "tuned",
                      "searched_gains": searched.get(pair)}
            if g is None or c.setup_error:
                out.append(dataclasses.replace(c, **common, setup_error=c.setup_error or
                                               "no training task to tune on"))
            else:
                out.append(dataclasses.replace(c, **common,
                                               scenarios=tuned_scenarios(c.scenarios, g.gains)))
    return out
