"""The benchmark suite: a versioned TOML file (``fxst/bench/suite.toml``) → tasks and runs.

A *task* is one robot under one condition (``"ur5/random20"``), over a set of seeded initial
states; margin tasks (``"ur5/random20@x2.5"``) scale the margin condition's perturbation and
are not scored. The suite's content hash (SHA-256 of its canonical JSON, 16 hex digits) goes
into every result, and results of different hashes are never ranked together.

Initial states of a task (the same for every controller): joint ``i`` starts at
``θ_ref,i(0) + e0_i``, ``e0_i ~ U(−b_i, b_i)``, ``b_i = min(band_rad, ½ room to the nearer
position limit from θ_ref,i(0))`` rad, and ``v0_i = θ̇_ref,i(0) + U(−band_rad_s, band_rad_s)``;
drawn by ``numpy.random.default_rng([seed, crc32(task)])``.

A condition may set any :class:`fxst.scenario.Scenario` field through its ``scenario`` table
(the field's ``config.json`` form, read by :meth:`Scenario.from_dict`). A condition whose
``requires`` (one field or a list) names a field this fxst does not have yet (``payload``,
``friction``, ``delay``, ``plant``) is skipped with a note; it switches on when the field lands.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import json
import sys
import zlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from fxst import disturbance as dist_mod
from fxst import perturbation as pert_mod
from fxst.bench.ladders import Ladders, Rung, apply_rung, ladder_tasks, parse_ladders
from fxst.errors import FxstError
from fxst.joint_limits import tangent_limits
from fxst.robot import Robot
from fxst.scenario import Scenario, robot_defaults
from fxst.sensors import SensorModel

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["BenchError", "Condition", "RobotEntry", "Mode", "Margin", "Suite", "Task",
           "SkippedTask", "load_suite", "DEFAULT_SUITE", "plan_tasks", "task_scenarios",
           "scenario_fields"]

#: the suite shipped with fxst
DEFAULT_SUITE = "fxst-bench"
_CONDITION_KEYS = {"name", "about", "perturbation", "disturbance", "sensors", "saturate",
                   "requires", "scenario"}


class BenchError(FxstError):
    """A suite, task, condition, controller set or bench folder that is not accepted."""


@dataclass(frozen=True)
class Condition:
    """What a task changes in the plant or the loop.

    ``perturbation``: ``"default"`` (the robot's), ``"none"``, or a
    :func:`fxst.perturbation.from_spec` text (``random:P`` gets the task's seed); ``disturbance``:
    ``"default"`` or ``"none"``; ``sensors``: :class:`fxst.sensors.SensorModel` fields (its seed
    is the task's); ``saturate``: clip at the URDF effort limits; ``requires``: the Scenario
    fields the condition needs (skipped while one is absent); ``scenario``: Scenario fields to
    set, as JSON (their ``config.json`` form).
    """

    name: str
    about: str = ""
    perturbation: str = "default"
    disturbance: str = "default"
    sensors: tuple[tuple[str, Any], ...] | None = None
    saturate: bool = False
    requires: tuple[str, ...] = ()
    scenario: str = "{}"


@dataclass(frozen=True)
class RobotEntry:
    """A robot of the suite (catalogue name) and its initial-error band (rad, None: suite's)."""

    name: str
    band_rad: float | None = None


@dataclass(frozen=True)
class Mode:
    """``full`` or ``quick``: initial states per task, simulated time (s), plant step and
    control period (s; None: the suite's ``dt_s``)."""

    states: int
    duration_s: float
    dt_s: float | None = None


@dataclass(frozen=True)
class Margin:
    """Robustness margin: factors on ``condition``'s perturbation, the converged fraction
    needed, and the robots (full / quick)."""

    condition: str
    factors: tuple[float, ...]
    converged_fraction: float
    robots: tuple[str, ...]
    quick_robots: tuple[str, ...]
    quick_factors: tuple[float, ...]


@dataclass(frozen=True)
class Suite:
    """A parsed suite (see ``fxst/bench/suite.toml`` for every key and its unit)."""

    name: str
    version: str
    seed: int
    dt_s: float
    band_rad: float
    band_rad_s: float
    convergence_tol_rad: float
    lost_band_rad: float
    accuracy_window_fraction: float
    primary: str
    reference_best: str
    reference_worst: str
    bootstrap_resamples: int
    modes: dict[str, Mode]
    robots: tuple[RobotEntry, ...]
    conditions: tuple[Condition, ...]
    margin: Margin | None
    source: str
    hash: str
    ladders: Ladders | None = None  # robustness ladders (fxst.bench.ladders)

    def condition(self, name: str) -> Condition:
        """The condition called ``name`` (BenchError if none)."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise BenchError(f"unknown condition {name!r}; the suite has "
                         f"{', '.join(c.name for c in self.conditions)}")

    def robot(self, name: str) -> RobotEntry:
        """The robot entry called ``name`` (BenchError if none)."""
        for r in self.robots:
            if r.name == name:
                return r
        raise BenchError(f"unknown robot {name!r} in the suite; it has "
                         f"{', '.join(r.name for r in self.robots)}")


@dataclass(frozen=True)
class Task:
    """One task: id, robot, condition, factor on the condition's perturbation, scored or a
    margin task."""

    task_id: str
    robot: str
    condition: str
    factor: float = 1.0
    scored: bool = True
    ladder: Rung | None = None  # a ladder's rung (fxst.bench.ladders), None for other tasks


@dataclass(frozen=True)
class SkippedTask:
    """A task of the suite that is not run, and why."""

    task_id: str
    reason: str


def scenario_fields() -> set[str]:
    """The fields of :class:`fxst.scenario.Scenario` in this fxst."""
    return {f.name for f in dataclasses.fields(Scenario)}


def _get(table: dict, key: str, typ: type | tuple[type, ...], where: str, default: Any = ...
         ) -> Any:
    if key not in table:
        if default is ...:
            raise BenchError(f"suite {where}: missing key {key!r}")
        return default
    val = table[key]
    if typ is float and isinstance(val, int) and not isinstance(val, bool):
        val = float(val)
    if not isinstance(val, typ) or isinstance(val, bool) and typ is not bool:
        name = typ.__name__ if isinstance(typ, type) else "/".join(t.__name__ for t in typ)
        raise BenchError(f"suite {where}: {key} = {val!r} must be a {name}")
    return val


def _positive(val: float, key: str) -> float:
    if not (np.isfinite(val) and val > 0):
        raise BenchError(f"suite: {key} = {val!r} must be > 0")
    return float(val)


_KEYS = {
    "": {"suite", "modes", "robots", "conditions", "margin", "ladders"},
    "[suite]": {"name", "version", "seed", "dt_s", "band_rad", "band_rad_s",
                "convergence_tol_rad", "lost_band_rad", "accuracy_window_fraction",
                "primary", "reference_best", "reference_worst",
                "bootstrap_resamples"},
    "[modes.*]": {"states", "duration_s", "dt_s"},
    "[[robots]]": {"name", "band_rad"},
    "[margin]": {"condition", "factors", "converged_fraction", "robots", "quick_robots",
                 "quick_factors"},
}


def _check_keys(data: dict, source: str) -> None:
    tables: list[tuple[str, Any]] = [("", data), ("[suite]", data.get("suite", {})),
                                     ("[margin]", data.get("margin", {}))]
    tables += [("[modes.*]", m) for m in data.get("modes", {}).values()]
    tables += [("[[robots]]", r) for r in data.get("robots", [])]
    for where, table in tables:
        if not isinstance(table, dict):
            raise BenchError(f"suite {source!r}: {where or 'the file'} must be a table")
        unknown = set(table) - _KEYS[where]
        if unknown:
            raise BenchError(f"suite {source!r}: unknown key(s) {', '.join(sorted(unknown))} in "
                             f"{where or 'the top level'}; accepted: "
                             f"{', '.join(sorted(_KEYS[where]))}")
    bad_modes = set(data.get("modes", {})) - {"full", "quick"}
    if bad_modes:
        raise BenchError(f"suite {source!r}: unknown mode(s) {', '.join(sorted(bad_modes))}; "
                         "accepted: full, quick")


def _parse(data: dict, source: str, digest: str) -> Suite:
    _check_keys(data, source)
    s = data.get("suite")
    if not isinstance(s, dict):
        raise BenchError(f"suite {source!r} has no [suite] table")
    modes: dict[str, Mode] = {}
    for mode in ("full", "quick"):
        m = data.get("modes", {}).get(mode)
        if not isinstance(m, dict):
            raise BenchError(f"suite {source!r} has no [modes.{mode}] table")
        states = _get(m, "states", int, f"[modes.{mode}]")
        if states < 4:
            raise BenchError(f"suite [modes.{mode}]: states = {states} must be >= 4")
        dt = _get(m, "dt_s", float, f"[modes.{mode}]", None)
        modes[mode] = Mode(states, _positive(_get(m, "duration_s", float, f"[modes.{mode}]"),
                                             f"modes.{mode}.duration_s"),
                           _positive(dt, f"modes.{mode}.dt_s") if dt is not None else None)
    robots = []
    for r in data.get("robots", []):
        name = _get(r, "name", str, "[[robots]]")
        band = _get(r, "band_rad", float, f"[[robots]] {name}", None)
        robots.append(RobotEntry(name, band))
    conditions = []
    for c in data.get("conditions", []):
        name = _get(c, "name", str, "[[conditions]]")
        where = f"[[conditions]] {name}"
        sensors = _get(c, "sensors", dict, where, None)
        if sensors is not None:
            allowed = {f.name for f in dataclasses.fields(SensorModel)} - {"seed"}
            bad = set(sensors) - allowed
            if bad:
                raise BenchError(f"suite {where}: sensors key(s) {', '.join(sorted(bad))}; "
                                 f"accepted: {', '.join(sorted(allowed))}")
        dist = _get(c, "disturbance", str, where, "default")
        if dist not in ("default", "none"):
            raise BenchError(f"suite {where}: disturbance = {dist!r}; accepted: default, none")
        unknown = set(c) - _CONDITION_KEYS
        if unknown:
            raise BenchError(f"suite {where}: unknown key(s) {', '.join(sorted(unknown))}; "
                             f"accepted: {', '.join(sorted(_CONDITION_KEYS))}")
        req = _get(c, "requires", (str, list), where, [])
        req = [req] if isinstance(req, str) else req
        fields = _get(c, "scenario", dict, where, {})
        conditions.append(Condition(
            name, _get(c, "about", str, where, ""), _get(c, "perturbation", str, where,
                                                         "default"), dist,
            tuple(sorted(sensors.items())) if sensors is not None else None,
            _get(c, "saturate", bool, where, False), tuple(str(x) for x in req),
            json.dumps(fields, sort_keys=True)))
    if not robots or not conditions:
        raise BenchError(f"suite {source!r} needs at least one [[robots]] and one "
                         "[[conditions]]")
    for items, what in ((robots, "robot"), (conditions, "condition")):
        names = [x.name for x in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise BenchError(f"suite {source!r}: {what} {', '.join(dup)} given twice")
    margin = None
    if "margin" in data:
        m = data["margin"]
        factors = tuple(float(x) for x in _get(m, "factors", list, "[margin]"))
        margin = Margin(_get(m, "condition", str, "[margin]"), factors,
                        _get(m, "converged_fraction", float, "[margin]", 0.95),
                        tuple(_get(m, "robots", list, "[margin]", [r.name for r in robots])),
                        tuple(_get(m, "quick_robots", list, "[margin]", [])),
                        tuple(float(x) for x in _get(m, "quick_factors", list, "[margin]",
                                                     list(factors))))
    suite = Suite(
        name=_get(s, "name", str, "[suite]"), version=str(_get(s, "version", (str, int),
                                                               "[suite]")),
        seed=_get(s, "seed", int, "[suite]", 0),
        dt_s=_positive(_get(s, "dt_s", float, "[suite]"), "dt_s"),
        band_rad=_positive(_get(s, "band_rad", float, "[suite]"), "band_rad"),
        band_rad_s=float(_get(s, "band_rad_s", float, "[suite]", 0.0)),
        convergence_tol_rad=_positive(_get(s, "convergence_tol_rad", float, "[suite]"),
                                      "convergence_tol_rad"),
        lost_band_rad=_positive(_get(s, "lost_band_rad", float, "[suite]"), "lost_band_rad"),
        accuracy_window_fraction=_get(s, "accuracy_window_fraction", float, "[suite]", 0.2),
        primary=_get(s, "primary", str, "[suite]", "iae_norm_rad_s"),
        reference_best=_get(s, "reference_best", str, "[suite]"),
        reference_worst=_get(s, "reference_worst", str, "[suite]"),
        bootstrap_resamples=_get(s, "bootstrap_resamples", int, "[suite]", 2000),
        modes=modes, robots=tuple(robots), conditions=tuple(conditions), margin=margin,
        source=source, hash=digest,
        ladders=parse_ladders(data.get("ladders"), source, tuple(r.name for r in robots),
                              tuple(c.name for c in conditions)))  # [ladders] (task L)
    if margin is not None:
        suite.condition(margin.condition)
        for r in margin.robots + margin.quick_robots:
            suite.robot(r)
        if any(not (f > 0) for f in margin.factors + margin.quick_factors):
            raise BenchError(f"suite [margin]: factors {list(margin.factors)} must be > 0")
    from fxst.bench.scores import PRIMARY_COSTS  # the costs a suite may rank by

    if suite.primary not in PRIMARY_COSTS:
        raise BenchError(f"suite [suite]: primary = {suite.primary!r}; accepted: "
                         f"{', '.join(PRIMARY_COSTS)}")
    return suite


def load_suite(path: str | Path | None = None) -> Suite:
    """The suite in the TOML file ``path`` (``None`` or ``"fxst-bench"``: the shipped one).

    Raises:
        BenchError: no such file, not TOML, or a key that is not accepted.
    """
    if path is None or str(path) == DEFAULT_SUITE:
        text = resources.files("fxst.bench").joinpath("suite.toml").read_text(encoding="utf-8")
        source = DEFAULT_SUITE
    else:
        p = Path(path)
        if p.suffix != ".toml":
            raise BenchError(f"unknown suite {str(path)!r}: give {DEFAULT_SUITE!r} (the shipped "
                             "suite) or the path of a suite .toml file")
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise BenchError(f"suite file {str(path)!r} cannot be read: "
                             f"{exc.strerror or exc}") from None
        source = str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BenchError(f"suite {source!r} is not valid TOML: {exc}") from None
    digest = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    return _parse(data, source, digest)


def _requires_missing(cond: Condition) -> str:
    """"" or the note on why ``cond`` cannot run in this fxst."""
    missing = [f for f in cond.requires if f not in scenario_fields()]
    if missing:
        return (f"condition {cond.name!r} needs Scenario.{', Scenario.'.join(missing)}, which "
                "this fxst does not have yet: skipped")
    plant = json.loads(cond.scenario).get("plant", "pinocchio")
    if plant != "pinocchio" and importlib.util.find_spec("mujoco") is None:
        return (f"condition {cond.name!r} needs the MuJoCo plant, and the extra is not "
                "installed (pip install \"fxst[mujoco]\"): skipped")
    return ""


def plan_tasks(suite: Suite, *, quick: bool, only: tuple[str, ...] | None = None
               ) -> tuple[tuple[Task, ...], tuple[SkippedTask, ...]]:
    """The tasks to run and those skipped (with the reason), in a fixed order.

    ``only``: task ids, ``robot/*`` or ``*/condition`` patterns to keep (BenchError for one
    that matches nothing).
    """
    tasks: list[Task] = []
    skipped: list[SkippedTask] = []
    for r in suite.robots:
        for c in suite.conditions:
            tid = f"{r.name}/{c.name}"
            why = _requires_missing(c)
            if why:
                skipped.append(SkippedTask(tid, why))
            else:
                tasks.append(Task(tid, r.name, c.name))
    m = suite.margin
    if m is not None:
        robots, factors = (m.quick_robots or m.robots, m.quick_factors) if quick else \
            (m.robots, m.factors)
        for name in robots:
            for f in factors:
                if f == 1.0:
                    continue  # the condition's own task
                tid = f"{name}/{m.condition}@x{f:g}"
                why = _requires_missing(suite.condition(m.condition))
                if why:
                    skipped.append(SkippedTask(tid, why))
                else:
                    tasks.append(Task(tid, name, m.condition, f, scored=False))
    # robustness ladders (fxst.bench.ladders): one unscored task per rung
    rungs, not_run = ladder_tasks(suite.ladders, tuple(r.name for r in suite.robots),
                                  quick=quick)
    for rung in rungs:
        reason = _requires_missing(suite.condition(rung.base))
        if reason:
            skipped.append(SkippedTask(rung.task_id, reason))
        else:
            tasks.append(Task(rung.task_id, rung.robot, rung.base, scored=False, ladder=rung))
    skipped += [SkippedTask(t, r) for t, r in not_run]
    if only:
        keep: list[Task] = []
        for pat in only:
            robot, _, cond = pat.partition("/")
            hits = [t for t in tasks if t.task_id == pat or (
                cond and (robot in ("*", t.robot)) and (cond in ("*", t.condition))
                and t.scored)]
            if not hits:
                known = ", ".join(t.task_id for t in tasks if t.scored)
                raise BenchError(f"unknown task {pat!r}; accepted: robot/condition (or * for "
                                 f"either) among {known}")
            keep += [t for t in hits if t not in keep]
        tasks = [t for t in tasks if t in keep]
    return tuple(tasks), tuple(skipped)


def task_seed(suite: Suite, task_id: str) -> int:
    """The task's seed (initial states, random perturbation, sensor noise)."""
    base = task_id.split("@")[0]  # a margin task shares its condition's draws
    return int(np.random.SeedSequence([suite.seed, zlib.crc32(base.encode())])
               .generate_state(1)[0])


def task_scenarios(suite: Suite, task: Task, controller: str, robot: Robot, *, quick: bool
                   ) -> tuple[Scenario, ...]:
    """The task's runs for ``controller`` (a name or ``module:Class`` / ``file.py:Class``), one
    per initial state, every field explicit (what a result row stores, and replays)."""
    mode = suite.modes["quick" if quick else "full"]
    cond = suite.condition(task.condition)
    entry = suite.robot(task.robot)
    seed = task_seed(suite, task.task_id)
    d = robot_defaults(robot)
    joints = robot.joint_names
    if cond.perturbation == "default":
        pert = d["perturbation"]
    else:
        spec = cond.perturbation
        if spec.split(":")[0].lower() == "random" and spec.count(":") < 2:
            spec = f"{spec if ':' in spec else spec + ':0.05'}:{seed % 2**31}"
        try:
            pert = pert_mod.from_spec(spec, joints)
        except ValueError as exc:
            raise BenchError(f"suite condition {cond.name!r}: {exc}") from None
    if task.factor != 1.0:
        pert = pert.scaled(task.factor)
        worst = max((abs(s.offset) + abs(s.amplitude) for lp in pert.links
                     for s in (lp.mass, lp.inertia)), default=0.0)
        if worst >= 1.0:
            raise BenchError(f"margin factor {task.factor:g} on {cond.name!r} makes a link's "
                             f"mass or inertia <= 0 (relative change {worst:g}); use smaller "
                             "factors")
    dist = d["disturbance"] if cond.disturbance == "default" else dist_mod.zero(robot.nv)
    sensors = SensorModel(**dict(cond.sensors), seed=seed % 2**31) if cond.sensors else None
    reference = d["reference"]
    th0, dth0, _ = reference(0.0)
    lim = tangent_limits(robot.model)
    room = np.maximum(np.minimum(th0 - lim.lower, lim.upper - th0), 0.0)
    band = np.minimum(entry.band_rad or suite.band_rad, 0.5 * room)
    rng = np.random.default_rng(seed)
    n_states = task.ladder.states if task.ladder is not None else mode.states  # a rung's
    e0 = rng.uniform(-1.0, 1.0, (n_states, robot.nv)) * band
    dv0 = rng.uniform(-1.0, 1.0, (n_states, robot.nv)) * suite.band_rad_s
    dt = mode.dt_s or suite.dt_s
    base = Scenario(robot=task.robot, controller=controller, duration_s=mode.duration_s,
                    dt_s=dt, control_period_s=dt, perturbation=pert,
                    disturbance=dist, reference=reference,
                    convergence_tol_rad=suite.convergence_tol_rad,
                    accuracy_window_fraction=suite.accuracy_window_fraction,
                    saturate=cond.saturate, sensors=sensors)
    fields = json.loads(cond.scenario)
    if fields:
        try:
            base = Scenario.from_dict({**base.to_dict(), **fields})
        except (FxstError, TypeError, ValueError) as exc:
            raise BenchError(f"suite condition {cond.name!r}: scenario = {fields} is not "
                             f"accepted: {exc}") from None
    base = apply_rung(base, task.ladder, robot, seed)  # a ladder's rung (fxst.bench.ladders)
    return tuple(base.replace(x0=tuple(float(x) for x in th0 + e0[i]),
                              v0=tuple(float(x) for x in dth0 + dv0[i]))
                 for i in range(n_states))
