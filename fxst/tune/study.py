"""A tuning study: an Optuna study in ``DIR/study.db`` (SQLite) whose trials each simulate the
training set with one set of gains, resumable and shareable by several worker processes.

- **Trial**: gains ``fixed ∪ {g: suggest(g) for g in search}`` (each searched gain one scalar for
  every joint, in its declared range, log or linear), one :func:`simulate_batch` per training
  condition, the objective of :mod:`fxst.tune.objective` over the conditions (``bench``: the
  board's aggregate, each condition a task).
- **Pruning**: a trial whose first batch failed in every run is pruned at once (hopeless gains);
  after each batch Optuna's ``MedianPruner`` (5 start-up trials) may prune it too.
- **Resume**: every trial records its worker's host and pid. A worker starting (or asking for
  a trial) under the lock ``DIR/.tune.lock`` marks ``RUNNING`` trials of dead workers on this
  host ``FAIL`` and enqueues their parameters again (``retry_of``): after ``kill -9`` the same
  command completes the missing trials only — none lost, none repeated. The sampler is seeded
  ``seed + 7919·worker + trials so far``, so a resumed study does not replay its first draws.
- **Stopping**: a worker stops when completed + pruned + running trials reach ``trials``.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import os
import re
import socket
import time
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fxst.controllers.params import GainRange, default_params, params_to_dict
from fxst.errors import MissingExtraError, UsageError
from fxst.loop.timeout import RUN_TIMEOUT_S
from fxst.scenario import ResolvedRun, Scenario, resolve
from fxst.sweep.execute import simulate_limited
from fxst.tune.objective import Objective, RunCosts, effort_scales, run_costs
from fxst.tune.sets import EvalSet, check_disjoint_sets, parse_conditions

__all__ = ["TuneConfig", "SetScore", "STUDY_NAME", "base_run", "evaluate", "open_study",
           "open_storage", "creation_race", "RACE_ERRORS",
           "run_worker", "completed_trials", "config_path", "storage_url"]

STUDY_NAME = "fxst-tune"
SAMPLERS = ("tpe", "cmaes")


@dataclass(frozen=True)
class TuneConfig:
    """Everything that defines a study (saved as ``DIR/tune.json``; a rerun must match it,
    but for ``trials``).

    Attributes:
        controller: controller name or spec (a file's path absolute).
        robot: robot name or URDF path; ``joints`` the driven joints (None: catalogue's).
        duration_s, dt_s, control_period_s: the horizon and steps (s) of every run.
        fixed_gains: gains set for every trial (not searched).
        search: the searched gains and their ranges.
        train, heldout: the sets (:class:`fxst.tune.sets.EvalSet`).
        objective: what is minimised.
        trials: completed + pruned trials wanted.
        seed: the sampler's seed; ``sampler`` ``"tpe"`` or ``"cmaes"``.
        storage: an Optuna RDB URL the study lives in (None: ``DIR/study.db``, SQLite).
    """

    controller: str
    robot: str
    search: tuple[GainRange, ...]
    train: EvalSet
    heldout: EvalSet
    objective: Objective = field(default_factory=Objective)
    joints: tuple[str, ...] | None = None
    duration_s: float = 2.0
    dt_s: float = 1e-4
    control_period_s: float | None = None
    fixed_gains: dict[str, Any] = field(default_factory=dict)
    trials: int = 100
    seed: int = 0
    sampler: str = "tpe"
    storage: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 1:
            raise UsageError(f"trials {self.trials!r} must be an integer >= 1")
        if self.storage is not None and not re.match(r"^[a-z][a-z0-9+]*://", self.storage):
            raise UsageError(f"--storage {self.storage!r} is not a database URL (e.g. "
                             "postgresql+psycopg://user@/db?host=/run/postgresql or "
                             "sqlite:///path/study.db)")
        if self.sampler not in SAMPLERS:
            raise UsageError(f"unknown sampler {self.sampler!r}; accepted: {', '.join(SAMPLERS)}")
        if not self.search:
            raise UsageError("no gain to tune: the controller declares no search range and "
                             "none was given (--range NAME=LOW:HIGH)")
        check_disjoint_sets(self.train, self.heldout)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``DIR/tune.json``)."""
        return {
            "controller": self.controller, "robot": self.robot,
            "joints": list(self.joints) if self.joints is not None else None,
            "duration_s": self.duration_s, "dt_s": self.dt_s,
            "control_period_s": self.control_period_s,
            "fixed_gains": {k: list(v) if isinstance(v, tuple) else v
                            for k, v in self.fixed_gains.items()},
            "search": [{"name": r.name, "low": r.low, "high": r.high, "log": r.log,
                        "default": list(r.default) if isinstance(r.default, tuple)
                        else r.default} for r in self.search],
            "train": self.train.to_dict(), "heldout": self.heldout.to_dict(),
            "objective": self.objective.to_dict(), "trials": self.trials, "seed": self.seed,
            "sampler": self.sampler, "storage": self.storage,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TuneConfig:
        """Inverse of :meth:`to_dict`."""
        def evalset(x: dict) -> EvalSet:
            conds = parse_conditions(",".join(x["conditions"]))
            out = x.get("outside_rad")
            return EvalSet(x["name"], float(x["band_rad"]), int(x["count"]), int(x["seed"]),
                           conds, float(x.get("band_rad_s", 0.0)),
                           float(out) if out is not None else None)
        search = tuple(GainRange(r["name"], float(r["low"]), float(r["high"]), bool(r["log"]),
                                 tuple(r["default"]) if isinstance(r["default"], list)
                                 else r["default"]) for r in d["search"])
        return cls(controller=d["controller"], robot=d["robot"], search=search,
                   train=evalset(d["train"]), heldout=evalset(d["heldout"]),
                   objective=Objective.from_dict(d["objective"]),
                   joints=tuple(d["joints"]) if d.get("joints") is not None else None,
                   duration_s=d["duration_s"], dt_s=d["dt_s"],
                   control_period_s=d["control_period_s"],
                   fixed_gains={k: tuple(v) if isinstance(v, list) else v
                                for k, v in d["fixed_gains"].items()},
                   trials=d["trials"], seed=d["seed"], sampler=d["sampler"],
                   storage=d.get("storage"))

    def study_name(self) -> str:
        """The Optuna study's name: :data:`STUDY_NAME` in ``DIR/study.db``; in a shared
        ``storage``, ``fxst-tune-`` and a digest of the options but ``trials`` (so studies of
        other options never mix, and the same command on several machines shares one)."""
        if self.storage is None:
            return STUDY_NAME
        d = {k: v for k, v in self.to_dict().items() if k not in ("trials", "storage")}
        digest = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
        return f"{STUDY_NAME}-{digest}"

    def default_gains(self, base: ResolvedRun) -> dict[str, Any]:
        """The controller's defaults for the searched gains, with the fixed gains."""
        defaults = params_to_dict(default_params(base.controller_cls))
        out = dict(self.fixed_gains)
        out.update({r.name: defaults[r.name] for r in self.search})
        return out


@dataclass(frozen=True)
class SetScore:
    """One set of gains judged on one set.

    Attributes:
        value: the objective over all the set's runs.
        by_condition: the objective per condition label.
        costs: per-run numbers, all conditions concatenated (``(runs,)`` each).
        e0: initial errors (rad), ``(runs, nv)``.
        pruned: the evaluation stopped early (only the first batches are in ``costs``).
    """

    value: float
    by_condition: dict[str, float]
    costs: RunCosts
    e0: np.ndarray
    pruned: bool = False


def config_path(out_dir: Path) -> Path:
    """``DIR/tune.json``."""
    return Path(out_dir) / "tune.json"


def storage_url(out_dir: Path, url: str | None = None) -> str:
    """The study's database: ``url``, or the SQLite URL of ``DIR/study.db``."""
    return url or f"sqlite:///{(Path(out_dir) / 'study.db').resolve()}"


def base_run(config: TuneConfig) -> ResolvedRun:
    """The resolved scenario every run of the study starts from (the robot's defaults, the
    config's horizon and step, the fixed gains)."""
    s = Scenario(robot=config.robot, joints=config.joints, controller=config.controller,
                 gains=dict(config.fixed_gains), duration_s=config.duration_s,
                 dt_s=config.dt_s, control_period_s=config.control_period_s)
    return resolve(s, None)


def _concat(parts: list[RunCosts]) -> RunCosts:
    return RunCosts(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                      ("cost", "error_integral", "energy", "failed", "converged", "chattering")))


def evaluate(config: TuneConfig, base: ResolvedRun, gains: dict[str, Any], evalset: EvalSet,
             *, after_batch: Callable[[int, RunCosts, float], bool] | None = None,
             threads: int | None = 1) -> SetScore:
    """Simulate ``evalset`` with ``gains`` (one batch per condition) and score it (the
    objective of the conditions so far, :meth:`fxst.tune.objective.Objective.aggregate_sets`).

    Args:
        after_batch: called after batch ``i`` with that batch's costs and the objective so
            far; returning True stops the evaluation (pruning).
        threads: OpenMP threads of each batch.
    """
    from fxst.tune.sets import batches

    parts: list[RunCosts] = []
    e0s: list[np.ndarray] = []
    by_cond: dict[str, float] = {}
    for i, (cond, scenarios) in enumerate(batches(base, evalset, gains)):
        res = simulate_limited(scenarios, base.robot, RUN_TIMEOUT_S, threads)  # a hang: failed
        costs = run_costs(config.objective, res, config.duration_s, effort_scales(base.robot))
        parts.append(costs)
        e0s.append(res.e0)
        by_cond[cond.label if cond.label not in by_cond else f"{cond.label}#{i}"] = \
            config.objective.aggregate(costs.cost)
        so_far = config.objective.aggregate_sets([p.cost for p in parts])
        if after_batch is not None and after_batch(i, costs, so_far):
            return SetScore(so_far, by_cond, _concat(parts), np.concatenate(e0s), True)
    return SetScore(config.objective.aggregate_sets([p.cost for p in parts]), by_cond,
                    _concat(parts), np.concatenate(e0s))


def _sampler(config: TuneConfig, offset: int) -> Any:
    import warnings

    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)

    seed = config.seed + offset
    if config.sampler == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError:
            raise MissingExtraError("--sampler cmaes needs the package 'cmaes' (pip install "
                                    "cmaes); accepted without it: tpe") from None
        return optuna.samplers.CmaEsSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(10, config.trials),
                                      multivariate=True)


#: what the database driver raises when another process created the same object first
#: (psycopg 3: an enum type such as ``studydirection``, a table, a unique row)
RACE_ERRORS = ("DuplicateObject", "DuplicateTable", "UniqueViolation")


def creation_race(exc: BaseException) -> bool:
    """Whether opening a storage failed because another process was creating its tables at
    the same time: SQLAlchemy's ``IntegrityError``, or an error whose driver cause
    (``exc.orig``) is one of :data:`RACE_ERRORS`."""
    return type(exc).__name__ == "IntegrityError" \
        or type(getattr(exc, "orig", None)).__name__ in RACE_ERRORS


def open_storage(out_dir: Path, url: str | None = None) -> Any:
    """The Optuna storage at ``url`` (an RDB URL, e.g. PostgreSQL through psycopg 3), or of
    ``DIR/study.db`` (SQLite, waiting up to 60 s for a lock). Opening a new database creates
    its tables; two processes doing so at once make one fail (:func:`creation_race`: an
    ``IntegrityError`` on Optuna's version row, or on PostgreSQL a type or table the other
    just created): that one tries again.

    Raises:
        MissingExtraError: the URL's database driver is not installed.
        UsageError: the database cannot be reached.
    """
    import optuna

    if url is None:  # fxst's workers open it under DIR/.tune.lock; another process may not
        for attempt in range(5):  # two processes creating the tables at once: one fails
            try:
                return optuna.storages.RDBStorage(
                    storage_url(out_dir), engine_kwargs={"connect_args": {"timeout": 60}})
            except Exception as exc:
                if not creation_race(exc) or attempt == 4:
                    raise
                time.sleep(0.2 * (attempt + 1))
        raise AssertionError("unreachable")
    try:
        for attempt in range(5):  # workers starting together race to create the tables
            try:
                return optuna.storages.RDBStorage(url, engine_kwargs={"pool_pre_ping": True})
            except Exception as exc:
                if not creation_race(exc) or attempt == 4:
                    raise
                time.sleep(0.2 * (attempt + 1))
        raise AssertionError("unreachable")
    except ModuleNotFoundError as exc:
        raise MissingExtraError(f"--storage {url.split('://')[0]}://...: its driver "
                                f"{exc.name!r} is not installed (PostgreSQL: pip install "
                                "'fxst[postgres]')") from None
    except Exception as exc:  # sqlalchemy's OperationalError and the like: cannot connect
        if type(exc).__module__.startswith(("sqlalchemy", "psycopg")):
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise UsageError(f"--storage: cannot open the database: {first}") from None
        raise


def open_study(out_dir: Path, config: TuneConfig, sampler_offset: int = 0, *,
               storage: Any = None) -> Any:
    """The study of ``DIR`` (created when new), with a seeded sampler and the median pruner."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = storage if storage is not None else open_storage(out_dir, config.storage)
    return optuna.create_study(
        storage=storage, study_name=config.study_name(), direction="minimize", load_if_exists=True,
        sampler=_sampler(config, sampler_offset),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=0))


@contextmanager
def _locked(out_dir: Path) -> Iterator[None]:
    with open(Path(out_dir) / ".tune.lock", "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _recover_stale(study: Any, storage: Any, *, local: bool) -> list[int]:
    """Mark trials of dead workers (this host) FAIL and enqueue their parameters again.

    Called under the study lock: with a study of this ``DIR`` only (``local``: no shared
    ``--storage``), a RUNNING trial that has no ``pid`` yet was asked by a worker that died
    between asking and tagging it (both happen under the lock), so it is stale too."""
    from optuna.trial import TrialState

    host = socket.gethostname()
    retried = {t.user_attrs.get("retry_of") for t in study.get_trials(deepcopy=False)}
    study_id = storage.get_study_id_from_name(study.study_name)
    stale = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        pid = t.user_attrs.get("pid")
        orphan = pid is None and local  # its asker died before tagging it
        if not orphan and (t.user_attrs.get("host") != host or pid is None
                           or _alive(int(pid))):
            continue
        trial_id = storage.get_trial_id_from_study_id_trial_number(study_id, t.number)
        storage.set_trial_state_values(trial_id, state=TrialState.FAIL)
        if t.number not in retried and t.params:
            study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})
        stale.append(t.number)
    return stale


def completed_trials(study: Any) -> list[Any]:
    """COMPLETE and PRUNED trials, by number."""
    from optuna.trial import TrialState

    return sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,
                                                            TrialState.PRUNED)),
                  key=lambda t: t.number)


def _ask(study: Any, storage: Any, out_dir: Path, trials: int, *, local: bool = True
         ) -> Any | None:
    """The next trial, or None once the study has ``trials``. The lock serialises workers of
    one ``DIR``; workers of other machines on a shared storage may ask together, so a trial
    whose number ranks beyond ``trials`` among the counted ones is marked FAIL
    (``surplus``) and not run: the database numbers trials atomically."""
    from optuna.trial import TrialState

    with _locked(out_dir):
        _recover_stale(study, storage, local=local)
        states = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.RUNNING)
        if len(study.get_trials(deepcopy=False, states=states)) >= trials:
            return None
        trial = study.ask()
        before = [t for t in study.get_trials(deepcopy=False, states=states)
                  if t.number < trial.number]
        if len(before) >= trials:
            trial.set_user_attr("surplus", True)
            study.tell(trial, state=TrialState.FAIL)
            return None
        trial.set_user_attr("host", socket.gethostname())
        trial.set_user_attr("pid", os.getpid())
        return trial


def run_worker(out_dir: Path, worker: int = 0, *, threads: int | None = 1,
               on_trial: Callable[[Any], None] | None = None, ready: Any = None) -> int:
    """Run trials of ``DIR``'s study until it has enough; returns the trials this worker ran.

    ``DIR/tune.json`` must exist (see :func:`fxst.tune.tune`). ``on_trial`` is called with each
    finished trial (for progress lines); ``ready`` (an event) is set once the study is open.
    """
    import optuna

    out_dir = Path(out_dir)
    config = TuneConfig.from_dict(json.loads(config_path(out_dir).read_text()))
    base = base_run(config)
    with _locked(out_dir):  # workers starting together would race to create the tables
        storage = open_storage(out_dir, config.storage)
        study = open_study(out_dir, config, storage=storage)
        offset = 7919 * worker + len(study.get_trials(deepcopy=False))
    if config.storage is not None:  # processes of other machines: other draws
        offset += zlib.crc32(f"{socket.gethostname()}:{os.getpid()}".encode())
    study.sampler = _sampler(config, offset)
    if ready is not None:
        ready.set()
    ran = 0
    while True:
        trial = _ask(study, storage, out_dir, config.trials, local=config.storage is None)
        if trial is None:
            return ran
        gains = dict(config.fixed_gains)
        for r in config.search:
            gains[r.name] = trial.suggest_float(r.name, r.low, r.high, log=r.log)
        reason = [""]

        def after_batch(i: int, costs: RunCosts, so_far: float, trial: Any = trial,
                        reason: list[str] = reason) -> bool:
            trial.report(so_far, i)
            if i == 0 and bool(np.all(costs.failed)):
                reason[0] = "every run of the first batch failed"
                return True
            if trial.should_prune():
                reason[0] = f"median pruner after batch {i + 1}"
                return True
            return False

        score = evaluate(config, base, gains, config.train, after_batch=after_batch,
                         threads=threads)
        trial.set_user_attr("failed_runs", int(np.sum(score.costs.failed)))
        trial.set_user_attr("runs", int(score.costs.failed.size))
        trial.set_user_attr("by_condition", score.by_condition)
        if score.pruned:
            trial.set_user_attr("pruned", reason[0])
            study.tell(trial, state=optuna.trial.TrialState.PRUNED)
        else:
            study.tell(trial, score.value if math.isfinite(score.value) else float("inf"))
        ran += 1
        if on_trial is not None:
            on_trial(study.trials[trial.number])
