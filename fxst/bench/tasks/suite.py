"""The benchmark suite: a versioned TOML file (``fxst/bench/tasks/suite.toml``) → tasks and runs.

A *task* is one robot under one condition (``"ur5/random20"``), over a set of seeded initial
states; margin tasks (``"ur5/random20@x2"``) scale the margin condition's perturbation and
are not scored. The suite hash (:func:`suite_hash`: the suite's canonical JSON with its
effective seed, the reference controllers' default gains, the scoring version and the robots'
defaults the tasks use, 16 hex digits) goes into every result, and results of different hashes
are never ranked together.

Every task runs in the physical regime: torques clipped at the URDF effort limits, unless its
condition says ``saturate = false`` (allowed only in a condition named ``unlimited…``).

Draws (the same for every controller: common random numbers). State ``j`` of a task: joint
``i`` starts at ``θ_ref,i(0) + e0_i``, ``e0_i ~ U(−b_i, b_i)``, ``b_i = min(band_rad, ½ room
to the nearer position limit from θ_ref,i(0))`` rad, and ``v0_i = θ̇_ref,i(0) + U(−band_rad_s,
band_rad_s)``, drawn from ``SeedSequence([seed, crc32(task), 0, j])``: a state does not depend
on how many there are. A task whose condition is random (a ``random:`` perturbation) draws
its plant per *plant draw* ``d = j // states_per_plant_draw`` from
``SeedSequence([seed, crc32(task), 1, d])``; the quick mode runs the first ``states_per_draw``
states of each of its first ``states / states_per_draw`` plant draws (:func:`state_ids`: a
subset of the full mode's states, so that its intervals hold plant variance too); other
tasks have one plant (draw 0). Sensor noise is seeded per plant draw
(``SeedSequence([seed, crc32(task), 2, d])``). A margin task shares its condition's draws.

Task families (:mod:`fxst.families`, ``docs/families.md``): every robot × condition task is of
the family ``tracking``; each ``[[families]]`` entry adds, on each of its robots (default: every
suite robot), one task per task of the family (``ur5/point_to_point``, ``ur5/line``,
``ur5/circle``, ``ur5/pick``, ``ur5/push``, ``ur5/speed2x``) on its ``condition``'s plant, its
reference, duration, payload or push from :func:`fxst.families.registry.family_changes`, its
initial errors drawn in its own ``band_rad`` around the family's ``θ_ref(0)``.

A condition may set any :class:`fxst.scenario.Scenario` field through its ``scenario`` table
(the field's ``config.json`` form, read by :meth:`Scenario.from_dict`). A condition whose
``requires`` (one field or a list) names a field this fxst does not have yet (``payload``,
``friction``, ``delay``, ``plant``) is skipped with a note; it switches on when the field lands.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import functools
import hashlib
import importlib.util
import json
import math
import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from fxst.bench.tasks.ladders import Ladders, Rung, apply_rung, ladder_tasks, parse_ladders
from fxst.bench.tasks.tables import table_value
from fxst.errors import FxstError
from fxst.families.registry import FAMILIES, FAMILY_TASKS, TRACKING, family_changes, family_task
from fxst.measures.cost import DEFAULT_EFFORT_WEIGHT
from fxst.plants import disturbance as dist_mod
from fxst.plants import perturbation as pert_mod
from fxst.plants.sensors import SensorModel
from fxst.robots.joint_limits import tangent_limits
from fxst.robots.robot import Robot, effort_limits
from fxst.scenario import Scenario, robot_defaults

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["BenchError", "Condition", "RobotEntry", "Mode", "Margin", "Suite", "Task", "Family",
           "parse_families",
           "SkippedTask", "load_suite", "DEFAULT_SUITE", "plan_tasks", "task_scenarios",
           "scenario_fields", "plant_draws", "is_random", "task_seed", "suite_hash",
           "effort_limits", "velocity_limits", "check_limits", "UNLIMITED", "PRIMARY_COSTS"]

#: the suite shipped with fxst
#: the run scores a suite may rank by (``primary``; :mod:`fxst.bench.verdict.scores`)
PRIMARY_COSTS = ("iae_norm_rad_s", "ise_norm_rad2_s", "itae_norm_rad_s2", "rmse_norm_rad")
DEFAULT_SUITE = "fxst-bench"
#: the word a condition that does not clip the torques must have in its name and ``about``
UNLIMITED = "unlimited"
_STREAM_STATE, _STREAM_PLANT, _STREAM_SENSOR = 0, 1, 2
_CONDITION_KEYS = {"name", "about", "perturbation", "disturbance", "sensors", "saturate",
                   "requires", "scenario", "quick", "robots"}


class BenchError(FxstError):
    """A suite, task, condition, controller set or bench folder that is not accepted."""


@dataclass(frozen=True)
class Condition:
    """What a task changes in the plant or the loop.

    ``perturbation``: ``"default"`` (the robot's), ``"none"``, or a
    :func:`fxst.plants.perturbation.from_spec` text (``random:P`` gets the plant draw's seed);
    ``disturbance``: ``"default"`` or ``"none"``; ``sensors``:
    :class:`fxst.plants.sensors.SensorModel` fields (its seed is the plant draw's); ``saturate``:
    clip at the URDF effort limits (the default; ``False`` only for an ``unlimited`` condition);
    ``requires``: the Scenario fields the condition needs (skipped while one is absent);
    ``scenario``: Scenario fields to set, as JSON (their ``config.json`` form); ``quick``: its tasks
    are in the quick mode too (False: the full mode only — the quick board is then a subset of the
    full one's tasks); ``robots``: the suite robots it applies to (empty: every one; ``identified``
    is panda's).
    """

    name: str
    about: str = ""
    perturbation: str = "default"
    disturbance: str = "default"
    sensors: tuple[tuple[str, Any], ...] | None = None
    saturate: bool = True
    requires: tuple[str, ...] = ()
    scenario: str = "{}"
    quick: bool = True
    robots: tuple[str, ...] = ()


@dataclass(frozen=True)
class RobotEntry:
    """A robot of the suite (catalogue name), its initial-error band (rad) and its runs'
    duration (s); None: the suite's."""

    name: str
    band_rad: float | None = None
    duration_s: float | None = None


@dataclass(frozen=True)
class Mode:
    """``full`` or ``quick``: initial states per task (a multiple of ``states_per_draw``, the
    states it runs of each plant draw, at most the suite's ``states_per_plant_draw``). Both
    modes share the step, the durations and the draws: a mode's states are the first
    ``states_per_draw`` of each of the first ``states / states_per_draw`` plant draws
    (:func:`state_ids`), so the quick mode's are a subset of the full mode's."""

    states: int
    states_per_draw: int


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
class Family:
    """A ``[[families]]`` entry: a task family (:data:`fxst.families.registry.FAMILIES`) on the
    plant of ``condition``, its initial-error band (rad; None: the suite's), the robots it runs
    on in the full mode (empty: every suite robot) and in the quick mode (``quick`` False:
    none; ``quick_robots`` empty: the full mode's)."""

    name: str
    condition: str = "nominal"
    band_rad: float | None = None
    robots: tuple[str, ...] = ()
    quick: bool = True
    quick_robots: tuple[str, ...] = ()


@dataclass(frozen=True)
class Suite:
    """A parsed suite (see ``fxst/bench/tasks/suite.toml`` for every key and its unit)."""

    name: str
    version: str
    seed: int
    dt_s: float
    duration_s: float
    band_rad: float
    band_rad_s: float
    convergence_tol_rad: float
    not_converged_band_rad: float
    accuracy_window_fraction: float
    effort_weight: float
    states_per_plant_draw: int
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
    ladders: Ladders | None = None  # robustness ladders (fxst.bench.tasks.ladders)
    families: tuple[Family, ...] = ()  # task families beside tracking (fxst.families)

    def condition(self, name: str) -> Condition:
        """The condition called ``name`` (BenchError if none)."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise BenchError(f"unknown condition {name!r}; the suite has "
                         f"{', '.join(c.name for c in self.conditions)}")

    def duration(self, robot: str) -> float:
        """The duration (s) of the runs of ``robot``'s tasks."""
        return self.robot(robot).duration_s or self.duration_s

    def robot(self, name: str) -> RobotEntry:
        """The robot entry called ``name`` (BenchError if none)."""
        for r in self.robots:
            if r.name == name:
                return r
        raise BenchError(f"unknown robot {name!r} in the suite; it has "
                         f"{', '.join(r.name for r in self.robots)}")


@dataclass(frozen=True)
class Task:
    """One task: id, robot, condition, factor on the condition's perturbation, scored or not;
    a ladder task also carries its rung (``ladder``: the perturbation type, the severity in the
    ladder's unit and the rung's index, :class:`fxst.bench.tasks.ladders.Rung`); its ``family`` and
    the family's task (``tracking`` for every robot × condition task)."""

    task_id: str
    robot: str
    condition: str
    factor: float = 1.0
    scored: bool = True
    ladder: Rung | None = None  # a ladder's rung (fxst.bench.tasks.ladders), None for other tasks
    family: str = TRACKING  # its task family (fxst.families.registry.FAMILIES)
    family_task: str = TRACKING  # the family's task (``line``, ``speed2x``, ...)

    @property
    def kind_of_task(self) -> str:
        """``"scored"``, ``"margin"`` or ``"ladder"``."""
        return "ladder" if self.ladder is not None else "scored" if self.scored else "margin"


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
    return table_value(table, key, typ, where, default, error=BenchError)


def _positive(val: float, key: str) -> float:
    if not (np.isfinite(val) and val > 0):
        raise BenchError(f"suite: {key} = {val!r} must be > 0")
    return float(val)


_KEYS = {
    "": {"suite", "modes", "robots", "conditions", "margin", "ladders", "families"},
    "[suite]": {"name", "version", "seed", "dt_s", "duration_s", "band_rad", "band_rad_s",
                "convergence_tol_rad", "not_converged_band_rad", "accuracy_window_fraction",
                "effort_weight", "states_per_plant_draw", "primary", "reference_best",
                "reference_worst", "bootstrap_resamples"},
    "[modes.*]": {"states", "states_per_plant_draw"},
    "[[robots]]": {"name", "band_rad", "duration_s"},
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
    """The suite of the TOML ``data`` read from ``source`` (its hash ``digest``), every table
    checked in a fixed order (the first bad key is the one named)."""
    _check_keys(data, source)
    s = data.get("suite")
    if not isinstance(s, dict):
        raise BenchError(f"suite {source!r} has no [suite] table")
    per_draw = _get(s, "states_per_plant_draw", int, "[suite]", 4)
    if per_draw < 1:
        raise BenchError(f"suite [suite]: states_per_plant_draw = {per_draw} must be >= 1")
    modes = _parse_modes(data, source, per_draw)
    robots = [_parse_robot(r) for r in data.get("robots", [])]
    conditions = [_parse_condition(c) for c in data.get("conditions", [])]
    _check_entries(robots, conditions, source)
    margin = _parse_margin(data["margin"], robots) if "margin" in data else None
    robot_names = tuple(r.name for r in robots)
    condition_names = tuple(c.name for c in conditions)
    suite = Suite(
        **_suite_table(s), states_per_plant_draw=per_draw,
        modes=modes, robots=tuple(robots), conditions=tuple(conditions), margin=margin,
        source=source, hash=digest,
        ladders=parse_ladders(data.get("ladders"), source, robot_names,
                              condition_names),  # [ladders] (task L)
        families=parse_families(data.get("families", []), source, robot_names,
                                condition_names))
    _check_suite(suite)
    return suite


def _parse_modes(data: dict, source: str, per_draw: int) -> dict[str, Mode]:
    """The ``[modes.full]`` and ``[modes.quick]`` tables; the quick mode's states must be among
    the full mode's (``per_draw``: the suite's ``states_per_plant_draw``)."""
    modes: dict[str, Mode] = {}
    for mode in ("full", "quick"):
        m = data.get("modes", {}).get(mode)
        if not isinstance(m, dict):
            raise BenchError(f"suite {source!r} has no [modes.{mode}] table")
        states = _get(m, "states", int, f"[modes.{mode}]")
        k = _get(m, "states_per_plant_draw", int, f"[modes.{mode}]", per_draw)
        if not 1 <= k <= per_draw:
            raise BenchError(f"suite [modes.{mode}]: states_per_plant_draw = {k} must be in "
                             f"[1, {per_draw}] (the suite's states_per_plant_draw)")
        if states < 4 or states % k:
            raise BenchError(f"suite [modes.{mode}]: states = {states} must be >= 4 and a "
                             f"multiple of its states_per_plant_draw = {k}")
        modes[mode] = Mode(states, k)
    q, f = modes["quick"], modes["full"]
    if not set(mode_state_ids(q, per_draw)) <= set(mode_state_ids(f, per_draw)):
        raise BenchError(f"suite [modes.quick]: its states {mode_state_ids(q, per_draw)} must "
                         f"be among the full mode's {mode_state_ids(f, per_draw)}")
    return modes


def _parse_robot(r: dict) -> RobotEntry:
    """One ``[[robots]]`` table (its duration, when given, > 0 s)."""
    name = _get(r, "name", str, "[[robots]]")
    band = _get(r, "band_rad", float, f"[[robots]] {name}", None)
    dur = _get(r, "duration_s", float, f"[[robots]] {name}", None)
    return RobotEntry(name, band, None if dur is None else
                      _positive(dur, f"[[robots]] {name} duration_s"))


def _parse_condition(c: dict) -> Condition:
    """One ``[[conditions]]`` table: its sensors keys, disturbance, keys, and ``saturate``
    (false only in an ``unlimited`` condition, never in its scenario table) checked."""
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
    about = _get(c, "about", str, where, "")
    saturate = _get(c, "saturate", bool, where, True)
    if not saturate and not (UNLIMITED in name and UNLIMITED in about):
        raise BenchError(f"suite {where}: saturate = false (torques not clipped at the "
                         f"effort limits) is accepted only in a condition whose name and "
                         f"about say {UNLIMITED!r}")
    if "saturate" in fields:
        raise BenchError(f"suite {where}: set saturate as the condition's own key, not in "
                         "its scenario table")
    return Condition(
        name, about, _get(c, "perturbation", str, where, "default"), dist,
        tuple(sorted(sensors.items())) if sensors is not None else None,
        saturate, tuple(str(x) for x in req), json.dumps(fields, sort_keys=True),
        _get(c, "quick", bool, where, True),
        tuple(str(x) for x in _get(c, "robots", list, where, [])))


def _check_entries(robots: Sequence[RobotEntry], conditions: Sequence[Condition],
                   source: str) -> None:
    """At least one robot and one condition, none given twice, and a condition's ``robots``
    among the suite's."""
    if not robots or not conditions:
        raise BenchError(f"suite {source!r} needs at least one [[robots]] and one "
                         "[[conditions]]")
    for items, what in ((robots, "robot"), (conditions, "condition")):
        names = [x.name for x in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise BenchError(f"suite {source!r}: {what} {', '.join(dup)} given twice")
    robot_names = [r.name for r in robots]
    for cond in conditions:
        strays = [n for n in cond.robots if n not in robot_names]
        if strays:
            raise BenchError(f"suite [[conditions]] {cond.name}: robots = {list(cond.robots)} "
                             f"names {strays[0]!r}, not a suite robot; accepted: "
                             f"{', '.join(robot_names)}")


def _parse_margin(m: dict, robots: Sequence[RobotEntry]) -> Margin:
    """The ``[margin]`` table (its robots default to every suite robot); its quick factors and
    robots must be among the full mode's."""
    factors = tuple(float(x) for x in _get(m, "factors", list, "[margin]"))
    margin = Margin(_get(m, "condition", str, "[margin]"), factors,
                    _get(m, "converged_fraction", float, "[margin]", 0.95),
                    tuple(_get(m, "robots", list, "[margin]", [r.name for r in robots])),
                    tuple(_get(m, "quick_robots", list, "[margin]", [])),
                    tuple(float(x) for x in _get(m, "quick_factors", list, "[margin]",
                                                 list(factors))))
    if not (set(margin.quick_factors) <= set(factors)
            and set(margin.quick_robots) <= set(margin.robots)):
        raise BenchError("suite [margin]: quick_factors and quick_robots must be among "
                         f"factors {list(factors)} and robots {list(margin.robots)} (the "
                         "quick mode runs a subset of the full one)")
    return margin


def _suite_table(s: dict) -> dict[str, Any]:
    """The :class:`Suite` fields of the ``[suite]`` table but ``states_per_plant_draw``, in
    the order they are read (positive where they must be)."""
    return dict(
        name=_get(s, "name", str, "[suite]"), version=str(_get(s, "version", (str, int),
                                                               "[suite]")),
        seed=_get(s, "seed", int, "[suite]", 0),
        dt_s=_positive(_get(s, "dt_s", float, "[suite]"), "dt_s"),
        duration_s=_positive(_get(s, "duration_s", float, "[suite]"), "duration_s"),
        band_rad=_positive(_get(s, "band_rad", float, "[suite]"), "band_rad"),
        band_rad_s=float(_get(s, "band_rad_s", float, "[suite]", 0.0)),
        convergence_tol_rad=_positive(_get(s, "convergence_tol_rad", float, "[suite]"),
                                      "convergence_tol_rad"),
        not_converged_band_rad=_positive(_get(s, "not_converged_band_rad", float, "[suite]"),
                                         "not_converged_band_rad"),
        accuracy_window_fraction=_get(s, "accuracy_window_fraction", float, "[suite]", 0.2),
        effort_weight=_get(s, "effort_weight", float, "[suite]", DEFAULT_EFFORT_WEIGHT),
        primary=_get(s, "primary", str, "[suite]", "iae_norm_rad_s"),
        reference_best=_get(s, "reference_best", str, "[suite]"),
        reference_worst=_get(s, "reference_worst", str, "[suite]"),
        bootstrap_resamples=_get(s, "bootstrap_resamples", int, "[suite]", 2000))


def _check_suite(suite: Suite) -> None:
    """What needs the whole suite: its effort weight and seed, the margin's condition, robots
    and factors, and the primary cost."""
    if not (math.isfinite(suite.effort_weight) and suite.effort_weight >= 0):
        raise BenchError(f"suite [suite]: effort_weight = {suite.effort_weight!r} must be a "
                         "finite number >= 0")
    if not 0 <= suite.seed < 2**63:
        raise BenchError(f"suite [suite]: seed = {suite.seed} must be in [0, 2**63)")
    margin = suite.margin
    if margin is not None:
        suite.condition(margin.condition)
        for r in margin.robots + margin.quick_robots:
            suite.robot(r)
        if any(not (f > 0) for f in margin.factors + margin.quick_factors):
            raise BenchError(f"suite [margin]: factors {list(margin.factors)} must be > 0")

    if suite.primary not in PRIMARY_COSTS:
        raise BenchError(f"suite [suite]: primary = {suite.primary!r}; accepted: "
                         f"{', '.join(PRIMARY_COSTS)}")


_FAMILY_KEYS = {"name", "condition", "band_rad", "robots", "quick", "quick_robots"}


def parse_families(tables: Any, source: str, robots: tuple[str, ...],
                   conditions: tuple[str, ...]) -> tuple[Family, ...]:
    """The ``[[families]]`` entries (BenchError, one line, for an unknown family, key, robot or
    condition, or a family given twice)."""
    if not isinstance(tables, list):
        raise BenchError(f"suite {source!r}: families must be an array of tables [[families]]")
    out: list[Family] = []
    for t in tables:
        if not isinstance(t, dict):
            raise BenchError(f"suite {source!r}: each [[families]] entry must be a table")
        name = _get(t, "name", str, "[[families]]")
        where = f"[[families]] {name}"
        if name not in FAMILIES or name == TRACKING:
            raise BenchError(f"suite {where}: unknown family {name!r}; accepted: "
                             f"{', '.join(f for f in FAMILIES if f != TRACKING)} (tracking is "
                             "every robot x condition task)")
        unknown = set(t) - _FAMILY_KEYS
        if unknown:
            raise BenchError(f"suite {where}: unknown key(s) {', '.join(sorted(unknown))}; "
                             f"accepted: {', '.join(sorted(_FAMILY_KEYS))}")
        cond = _get(t, "condition", str, where, "nominal")
        if cond not in conditions:
            raise BenchError(f"suite {where}: condition {cond!r} is not one of the suite's "
                             f"({', '.join(conditions)})")
        band = _get(t, "band_rad", float, where, None)
        fam_robots = tuple(_get(t, "robots", list, where, []))
        quick_robots = tuple(_get(t, "quick_robots", list, where, []))
        for r in fam_robots + quick_robots:
            if r not in robots:
                raise BenchError(f"suite {where}: robot {r!r} is not one of the suite's "
                                 f"({', '.join(robots)})")
        if fam_robots and not set(quick_robots) <= set(fam_robots):
            raise BenchError(f"suite {where}: quick_robots {list(quick_robots)} must be among "
                             f"its robots {list(fam_robots)} (the quick mode runs a subset)")
        out.append(Family(name, cond, None if band is None else _positive(band, f"{where} "
                                                                           "band_rad"),
                          fam_robots, _get(t, "quick", bool, where, True), quick_robots))
    names = [f.name for f in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise BenchError(f"suite {source!r}: family {', '.join(dup)} given twice")
    return tuple(out)


def family_tasks(suite: Suite, *, quick: bool) -> list[Task]:
    """The tasks of the suite's ``[[families]]`` (in their order, robot-major within each), the
    quick mode's those of its ``quick_robots`` (or robots) when ``quick`` is true."""
    out = []
    for fam in suite.families:
        if quick and not fam.quick:
            continue
        names = (fam.quick_robots or fam.robots) if quick else fam.robots
        for r in suite.robots:
            if names and r.name not in names:
                continue
            for task in FAMILY_TASKS[fam.name]:
                out.append(Task(f"{r.name}/{task}", r.name, fam.condition, family=fam.name,
                                family_task=task))
    return out


def load_suite(path: str | Path | None = None, *, seed: int | None = None) -> Suite:
    """The suite in the TOML file ``path`` (``None`` or ``"fxst-bench"``: the shipped one).

    ``seed``: the suite's draws (initial states, plants, sensor noise) instead of its own
    ``[suite] seed``; the hash covers the seed used.

    Raises:
        BenchError: no such file, not TOML, a key that is not accepted, or a bad seed.
    """
    if path is None or str(path) == DEFAULT_SUITE:
        shipped = resources.files("fxst.bench.tasks").joinpath("suite.toml")
        text = shipped.read_text(encoding="utf-8")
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
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise BenchError(f"--seed {seed!r} must be an integer in [0, 2**63)")
        if isinstance(data.get("suite"), dict):
            data["suite"]["seed"] = seed
    suite = _parse(data, source, "")
    return dataclasses.replace(suite, hash=suite_hash(suite, data))


def suite_of(source: str | None, suite_hash: str, seeds: Sequence[int | None] = (None,)
             ) -> Suite | None:
    """The suite a result of hash ``suite_hash`` was drawn from: the file ``source`` (None:
    the shipped suite) loaded with each of ``seeds`` in turn (None: the file's own seed) until
    its hash matches; None when none does or the file cannot be read again."""
    for seed in dict.fromkeys([None, *seeds]):
        try:
            st = load_suite(source or None, seed=seed)
        except FxstError:  # BenchError, LadderError: the suite file moved or changed
            return None
        if st.hash == suite_hash:
            return st
    return None


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


@functools.lru_cache(maxsize=32)
def _robot_fingerprint(name: str) -> str:
    """What the tasks take from a robot: its joints, effort and velocity limits, and its
    defaults (reference, perturbation, disturbance), as canonical JSON."""
    from fxst.robots.catalog import load_robot

    robot = load_robot(name)
    d = robot_defaults(robot)
    return _canonical({
        "joints": list(robot.joint_names), "nq": robot.model.nq, "nv": robot.nv,
        "effort_Nm": effort_limits(robot).tolist(),
        "velocity_rad_s": velocity_limits(robot).tolist(),
        "lower": robot.model.lowerPositionLimit.tolist(),
        "upper": robot.model.upperPositionLimit.tolist(),
        "reference": d["reference"].to_dict(), "perturbation": d["perturbation"].to_dict(),
        "disturbance": d["disturbance"].to_dict()})


def suite_hash(suite: Suite, data: dict[str, Any]) -> str:
    """SHA-256 (16 hex digits) over everything that defines a score: the suite file's
    content ``data`` (with the seed used), the default gains of the two reference controllers,
    :data:`fxst.bench.tasks.version.SCORING_VERSION`, and each robot's fingerprint (joints, effort
    and velocity limits, position limits, default reference, perturbation and disturbance), and
    the content of any condition's ``plant_urdf`` file."""
    from fxst.bench.tasks.version import SCORING_VERSION
    from fxst.controllers.base import get_controller
    from fxst.controllers.params import default_params, params_to_dict
    from fxst.controllers.plugins import canonical_spec

    refs = {}
    for spec in (suite.reference_best, suite.reference_worst):
        try:
            refs[canonical_spec(spec)] = params_to_dict(default_params(get_controller(spec)))
        except FxstError as exc:
            raise BenchError(f"suite [suite]: reference controller {spec!r}: {exc}") from None
    robots = {r.name: _robot_fingerprint(r.name) for r in suite.robots}
    doc = {"suite": data, "references": refs, "scoring_version": SCORING_VERSION,
           "robots": robots}
    plant_urdfs = _plant_urdf_digests(suite)
    if plant_urdfs:  # only where a condition has one: the other suites' hashes stay
        doc["plant_urdfs"] = plant_urdfs
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:16]


def _plant_urdf_digests(suite: Suite) -> dict[str, str]:
    """SHA-256 of each condition's ``plant_urdf`` file (by condition name): an edited plant
    file is another suite."""
    from fxst.plants.plant_urdf import plant_urdf_path

    out = {}
    for cond in suite.conditions:
        spec = json.loads(cond.scenario).get("plant_urdf")
        if spec:
            try:
                path = plant_urdf_path(spec)
            except FxstError as exc:
                raise BenchError(f"suite condition {cond.name!r}: {exc}") from None
            out[cond.name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def velocity_limits(robot: Robot) -> np.ndarray:
    """The URDF velocity limits of ``robot``'s joints (rad/s, ``(nv,)``; inf where none)."""
    return np.asarray(robot.model.velocityLimit, dtype=float)[:robot.nv].copy()


def check_limits(robot: Robot) -> None:
    """BenchError unless every joint of ``robot`` has a finite effort limit > 0 (the bench
    clips torques at them and scales the effort cost by them)."""
    eff = effort_limits(robot)
    bad = [n for n, x in zip(robot.joint_names, eff, strict=True)
           if not (np.isfinite(x) and x > 0)]
    if bad:
        raise BenchError(f"robot {robot.name!r} has no finite effort limit on joint(s) "
                         f"{', '.join(bad)}; the bench needs one per joint (URDF <limit "
                         "effort=...>)")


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


def plan_tasks(suite: Suite, *, quick: bool, only: tuple[str, ...] | None = None,
               families: tuple[str, ...] | None = None
               ) -> tuple[tuple[Task, ...], tuple[SkippedTask, ...]]:
    """The tasks to run and those skipped (with the reason), in a fixed order: the robot ×
    condition tasks (family ``tracking``), the margin tasks, the ladders' rungs, then the
    ``[[families]]`` tasks.

    ``only``: task ids or globs on them to keep (BenchError for one that matches nothing):
    ``robot/*`` every task of the robot (scored, margin and ladder rungs), ``*/condition`` the
    condition's scored tasks (``*/line``: a family's task by its name), ``robot/ladder:NAME@*``
    a ladder's rungs. ``families``: keep the scored tasks of these families only (BenchError
    for an unknown one).
    """
    tasks: list[Task] = []
    skipped: list[SkippedTask] = []
    for r in suite.robots:
        for c in suite.conditions:
            if quick and not c.quick:
                continue  # a condition of the full mode only
            if c.robots and r.name not in c.robots:
                continue  # a condition of some robots only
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
    # robustness ladders (fxst.bench.tasks.ladders): one unscored task per rung
    rungs, not_run = ladder_tasks(suite.ladders, tuple(r.name for r in suite.robots),
                                  quick=quick)
    for rung in rungs:
        reason = _requires_missing(suite.condition(rung.base))
        if reason:
            skipped.append(SkippedTask(rung.task_id, reason))
        else:
            tasks.append(Task(rung.task_id, rung.robot, rung.base, scored=False, ladder=rung))
    skipped += [SkippedTask(t, r) for t, r in not_run]
    for task in family_tasks(suite, quick=quick):
        reason = _requires_missing(suite.condition(task.condition))
        if reason:
            skipped.append(SkippedTask(task.task_id, reason))
        else:
            tasks.append(task)
    if families:
        for name in families:
            if name not in FAMILIES:
                raise BenchError(f"unknown family {name!r}; accepted: {', '.join(FAMILIES)}")
        tasks = [t for t in tasks if t.scored and t.family in families]
        if not tasks:
            raise BenchError(f"no task of the families {', '.join(families)} in this suite's "
                             f"{'quick' if quick else 'full'} mode")
    if only:
        keep: list[Task] = []
        for pat in only:  # a glob on the task id: robot/* is every task of the robot (scored,
            # margin, ladder rungs), */condition that condition's scored tasks
            hits = [t for t in tasks if fnmatch.fnmatchcase(t.task_id, pat)]
            if not hits:
                known = ", ".join(t.task_id for t in tasks if t.scored)
                raise BenchError(f"unknown task {pat!r}; accepted: robot/condition (or * for "
                                 f"either), robot/ladder:NAME@VALUE, among {known}")
            keep += [t for t in hits if t not in keep]
        tasks = [t for t in tasks if t in keep]
    return tuple(tasks), tuple(skipped)


def _base(task_id: str) -> str:
    return task_id.split("@")[0]  # a margin (or ladder) task shares its condition's draws


def _stream(suite: Suite, task_id: str, stream: int, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([suite.seed, zlib.crc32(_base(task_id).encode()), stream,
                                   index])


def task_seed(suite: Suite, task_id: str, stream: int = _STREAM_PLANT, index: int = 0) -> int:
    """A 31-bit seed of the task's draws: ``stream`` 0 initial states (``index`` the state),
    1 the plant, 2 the sensor noise (``index`` the plant draw)."""
    return int(_stream(suite, task_id, stream, index).generate_state(1)[0] % 2**31)


def is_random(cond: Condition) -> bool:
    """True when ``cond`` draws its plant at random (a ``random:`` perturbation)."""
    return cond.perturbation.split(":")[0].strip().lower() == "random"


def mode_state_ids(mode: Mode, states_per_plant_draw: int) -> tuple[int, ...]:
    """The state ids ``j`` a mode runs: the first ``mode.states_per_draw`` states of each of
    its first ``mode.states / mode.states_per_draw`` plant draws, in order."""
    k = mode.states_per_draw
    return tuple(d * states_per_plant_draw + i for d in range(mode.states // k)
                 for i in range(k))


def state_ids(suite: Suite, task: Task, *, quick: bool) -> tuple[int, ...]:
    """The state ids ``j`` of the task's runs, in order (a rung of a ladder: its own first
    states; else the mode's, :func:`mode_state_ids`)."""
    if task.ladder is not None:  # a rung has its own states
        return tuple(range(task.ladder.states))
    return mode_state_ids(suite.modes["quick" if quick else "full"], suite.states_per_plant_draw)


def plant_draws(suite: Suite, task: Task, *, quick: bool) -> tuple[int, ...]:
    """The plant draw of each of the task's states (:func:`state_ids`), ``(states,)``:
    ``j // states_per_plant_draw`` for a random condition, else 0."""
    ids = state_ids(suite, task, quick=quick)
    if not is_random(suite.condition(task.condition)):
        return (0,) * len(ids)
    return tuple(j // suite.states_per_plant_draw for j in ids)


def task_scenarios(suite: Suite, task: Task, controller: str, robot: Robot, *, quick: bool
                   ) -> tuple[Scenario, ...]:
    """The task's runs for ``controller`` (a name or ``module:Class`` / ``file.py:Class``), one
    per initial state (in state order; state ``j``'s plant is that of draw
    ``plant_draws(...)[j]``), every field explicit (what a result row stores, and replays)."""
    cond = suite.condition(task.condition)
    entry = suite.robot(task.robot)
    d = robot_defaults(robot)
    joints = robot.joint_names
    draws = plant_draws(suite, task, quick=quick)
    perts: dict[int, Any] = {}
    for draw in sorted(set(draws)):
        if cond.perturbation == "default":
            pert = d["perturbation"]
        else:
            spec = cond.perturbation
            if is_random(cond) and spec.count(":") < 2:
                seed = task_seed(suite, task.task_id, _STREAM_PLANT, draw)
                spec = f"{spec if ':' in spec else spec + ':0.05'}:{seed}"
            try:
                pert = pert_mod.from_spec(spec, joints)
            except ValueError as exc:
                raise BenchError(f"suite condition {cond.name!r}: {exc}") from None
        if task.factor != 1.0:
            pert = pert.scaled(task.factor)
            worst = max((abs(s.offset) + abs(s.amplitude) for lp in pert.links
                         for s in (lp.mass, lp.inertia)), default=0.0)
            if worst >= 1.0:
                raise BenchError(f"margin factor {task.factor:g} on {cond.name!r} makes a "
                                 f"link's mass or inertia <= 0 (relative change {worst:g}); "
                                 "use smaller factors")
        perts[draw] = pert
    dist = d["disturbance"] if cond.disturbance == "default" else dist_mod.zero(robot.nv)
    reference = d["reference"]
    family: dict[str, Any] = {}  # a family's Scenario fields (fxst.families.registry)
    band_rad = entry.band_rad or suite.band_rad
    if task.family != TRACKING:
        family = family_changes(family_task(task.family_task), robot, reference,
                                suite.duration(task.robot))
        reference = family.get("reference", reference)
        fam = next((f for f in suite.families if f.name == task.family), None)
        if fam is not None and fam.band_rad is not None:
            band_rad = fam.band_rad
    th0, dth0, _ = reference(0.0)
    lim = tangent_limits(robot.model)
    room = np.maximum(np.minimum(th0 - lim.lower, lim.upper - th0), 0.0)
    band = np.minimum(band_rad, 0.5 * room)
    fields = json.loads(cond.scenario)
    bases: dict[int, Scenario] = {}
    for draw, pert in perts.items():
        noise_seed = task_seed(suite, task.task_id, _STREAM_SENSOR, draw)
        sensors = (SensorModel(**dict(cond.sensors), seed=noise_seed) if cond.sensors else None)
        base = Scenario(robot=task.robot, controller=controller,
                        duration_s=suite.duration(task.robot), dt_s=suite.dt_s,
                        control_period_s=suite.dt_s, perturbation=pert, disturbance=dist,
                        reference=reference, convergence_tol_rad=suite.convergence_tol_rad,
                        accuracy_window_fraction=suite.accuracy_window_fraction,
                        saturate=cond.saturate, sensors=sensors)
        if family:
            base = base.replace(**family)
        if fields:
            try:
                base = Scenario.from_dict({**base.to_dict(), **fields})
            except (FxstError, TypeError, ValueError) as exc:
                raise BenchError(f"suite condition {cond.name!r}: scenario = {fields} is not "
                                 f"accepted: {exc}") from None
        bases[draw] = apply_rung(base, task.ladder, robot, noise_seed)  # a ladder's rung
    out = []
    for j, state in enumerate(state_ids(suite, task, quick=quick)):
        rng = np.random.default_rng(_stream(suite, task.task_id, _STREAM_STATE, state))
        e0 = rng.uniform(-1.0, 1.0, robot.nv) * band
        dv0 = rng.uniform(-1.0, 1.0, robot.nv) * suite.band_rad_s
        out.append(bases[draws[j]].replace(x0=tuple(float(x) for x in th0 + e0),
                                           v0=tuple(float(x) for x in dth0 + dv0)))
    return tuple(out)
