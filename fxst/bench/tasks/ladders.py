"""Robustness ladders: for each perturbation type a list of severities (rungs, the mildest
first), each rung a bench task ``"robot/ladder:NAME@VALUE"`` that is not scored.

A suite's ``[ladders]`` table (``fxst/bench/tasks/suite.toml``) names the condition the rungs start
from (``base``, e.g. ``"nominal"``: its perturbation, disturbance, saturation and scenario
fields), the initial states per rung (``states`` full, ``quick_states`` quick: the same states
for every rung of a ladder and every controller, drawn with the ladder's seed), the success
rate a rung needs to count as passed (``pass_rate``), the robots (``robots`` / ``quick_robots``,
default all) and one ``[[ladders.ladder]]`` table per perturbation type:

- ``name``, ``kind`` (one of :data:`LADDER_KINDS`), ``rungs`` (the mildest first: strictly
  increasing values, strictly decreasing for ``lag``; a ladder out of order is refused;
  ``quick_rungs``: the quick mode's, default the same), ``about``; ``scenario``: Scenario
  fields set on every rung (their ``config.json`` form); ``requires``: Scenario fields
  needed (the ladder is skipped with a note where this fxst lacks one, or where it needs
  MuJoCo and the extra is absent).
- kinds and the rung's unit (what one rung value ``r`` sets, on top of the base condition):

  ============== ======================= ===================================================
  kind           unit of ``r``           the rung
  ============== ======================= ===================================================
  link_mass      relative                one ladder per link ``mass_jN`` (N the joint, 1-based,
                                         that carries the link): its mass and rotational
                                         inertia × (1 + r), the others nominal
  mass_all       relative                every link's mass and inertia × (1 + r)
  payload        kg                      a point mass ``r`` at the end-effector
  friction       × the URDF's            joint friction ``urdf*r``; an arm whose URDF has none
                                         gets ``stated`` (``"B,F"``, N·m·s/rad and N·m) × r
  delay          control ticks           actuator transport delay of ``r`` ticks
  lag            Hz (decreasing)         a first-order actuator lag of bandwidth ``r``
  encoder_noise  rad                     white noise of std ``r`` on the measured ``q``
  torque_noise   σ_m (fraction)          :class:`fxst.plants.actuator.TorqueNoise` with
                                         ``multiplicative = r``, ``additive_Nm = r ×
                                         additive_Nm`` (the ladder's key, N·m at r = 1)
  mujoco         relative                MuJoCo as the plant with every link × (1 + r)
                                         (``r = 0``: MuJoCo on the nominal model)
  ============== ======================= ===================================================

Noise seeds (encoder, torque) are the task's seed (:func:`fxst.bench.tasks.suite.task_seed`, shared
by the rungs of a ladder: common random numbers along the ladder).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import json
import math
from dataclasses import dataclass
from typing import Any

from fxst.bench.tasks.tables import table_value
from fxst.errors import FxstError
from fxst.plants.actuator import TorqueNoise
from fxst.plants.perturbation import NO_PERTURBATION, LinkPerturbation, Perturbation
from fxst.plants.sensors import SensorModel
from fxst.robots.robot import Robot
from fxst.scenario import Scenario
from fxst.schedule import Sinusoid

__all__ = ["LADDER_KINDS", "UNITS", "DEFAULT_PASS_RATE", "LadderError", "LadderSpec", "Ladders",
           "Rung", "parse_ladders", "ladder_tasks", "apply_rung", "ladder_columns"]

#: the perturbation types a ladder can step through
LADDER_KINDS = ("link_mass", "mass_all", "payload", "friction", "delay", "lag",
                "encoder_noise", "torque_noise", "mujoco")
#: the unit of a rung value, per kind
UNITS = {"link_mass": "× (1 + r) of one link", "mass_all": "× (1 + r) of every link",
         "payload": "kg", "friction": "× URDF friction (or stated B,F)",
         "delay": "control ticks", "lag": "Hz", "encoder_noise": "rad",
         "torque_noise": "σ_m (fraction of τ)", "mujoco": "MuJoCo plant, × (1 + r) every link"}
#: a rung is passed when this fraction of its runs succeed (a suite's ``pass_rate`` default)
DEFAULT_PASS_RATE = 0.75
_TABLE_KEYS = {"base", "states", "quick_states", "pass_rate", "robots", "quick_robots",
               "ladder"}
_LADDER_KEYS = {"name", "kind", "rungs", "quick_rungs", "about", "scenario", "requires",
                "stated", "additive_Nm"}


class LadderError(FxstError):
    """A ``[ladders]`` table of a suite that is not accepted."""


@dataclass(frozen=True)
class LadderSpec:
    """One ``[[ladders.ladder]]`` table (see the module docstring for each key and unit)."""

    name: str
    kind: str
    rungs: tuple[float, ...]
    quick_rungs: tuple[float, ...]
    about: str = ""
    scenario: str = "{}"
    requires: tuple[str, ...] = ()
    stated: str = ""
    additive_Nm: float = 0.0


@dataclass(frozen=True)
class Ladders:
    """A suite's ``[ladders]`` table: base condition, states per rung (full / quick), the pass
    rate, the robots (empty: all; quick empty: the full list) and the ladders."""

    base: str
    states: int
    quick_states: int
    pass_rate: float
    robots: tuple[str, ...]
    quick_robots: tuple[str, ...]
    specs: tuple[LadderSpec, ...]


@dataclass(frozen=True)
class Rung:
    """One rung of one ladder on one robot: what a ladder task carries (``Task.ladder``).

    Attributes:
        task_id: ``"robot/ladder:NAME@VALUE"``; ``robot``; ``base``: the condition it starts
            from; ``ladder``: the ladder's name (``mass_j2`` for a link_mass ladder);
            ``kind``: its :data:`LADDER_KINDS` entry; ``rung``: the severity (its unit in
            :data:`UNITS`); ``rung_index``: 0 for the mildest; ``n_rungs``; ``states``: initial
            states of the rung; ``joint``: the link's joint (link_mass); ``spec``: the ladder.
    """

    task_id: str
    robot: str
    base: str
    ladder: str
    kind: str
    rung: float
    rung_index: int
    n_rungs: int
    states: int
    joint: str
    spec: LadderSpec


def _get(table: dict, key: str, typ: type | tuple[type, ...], where: str, default: Any = ...
         ) -> Any:
    return table_value(table, key, typ, where, default, error=LadderError)


def _rungs(values: list, kind: str, where: str) -> tuple[float, ...]:
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool)
                             and math.isfinite(v) for v in values):
        raise LadderError(f"suite {where}: rungs = {values!r} must be a non-empty list of "
                          "finite numbers")
    r = tuple(float(v) for v in values)
    if len(set(r)) != len(r):
        raise LadderError(f"suite {where}: rungs = {values!r} gives a value twice")
    low = {"link_mass": -1.0, "mass_all": -1.0, "mujoco": -1.0}.get(kind, 0.0)
    if kind in ("link_mass", "mass_all", "mujoco"):
        bad = [v for v in r if not v > low]
    elif kind == "lag":
        bad = [v for v in r if not v > 0]
    else:
        bad = [v for v in r if v < 0]
    if kind == "delay":
        bad += [v for v in r if v != int(v)]
    if bad:
        what = {"lag": "> 0 Hz", "delay": "whole ticks >= 0"}.get(
            kind, "> -1 (a mass > 0)" if low < 0 else ">= 0")
        raise LadderError(f"suite {where}: rung {bad[0]:g} is not accepted; {kind} rungs are "
                          f"{what}")
    # the mildest first: a lag's bandwidth decreases along the ladder, every other value grows
    milder = (lambda a, b: a > b) if kind == "lag" else (lambda a, b: a < b)
    wrong = next((i for i in range(1, len(r)) if not milder(r[i - 1], r[i])), None)
    if wrong is not None:
        order = "decreasing (Hz, the mildest first)" if kind == "lag" else \
            "increasing (the mildest first)"
        raise LadderError(f"suite {where}: rungs = {values!r} are not in order: "
                          f"{r[wrong - 1]:g} before {r[wrong]:g}; {kind} rungs are given "
                          f"{order}")
    return r


def parse_ladders(table: Any, source: str, robots: tuple[str, ...],
                  conditions: tuple[str, ...]) -> Ladders | None:
    """The suite's ``[ladders]`` table (None when absent), every key checked.

    Args:
        table: the parsed TOML table (or None); ``source``: the suite's name for messages;
        robots, conditions: the suite's robot and condition names (``robots`` and ``base``
            must be among them).
    Raises:
        LadderError: an unknown key, kind, robot or condition, or a rung out of range.
    """
    if table is None:
        return None
    if not isinstance(table, dict):
        raise LadderError(f"suite {source!r}: [ladders] must be a table")
    unknown = set(table) - _TABLE_KEYS
    if unknown:
        raise LadderError(f"suite {source!r}: unknown key(s) {', '.join(sorted(unknown))} in "
                          f"[ladders]; accepted: {', '.join(sorted(_TABLE_KEYS))}")
    base = _get(table, "base", str, "[ladders]")
    if base not in conditions:
        raise LadderError(f"suite [ladders]: base = {base!r} is not a condition; accepted: "
                          f"{', '.join(conditions)}")
    states = _get(table, "states", int, "[ladders]", 4)
    quick_states = _get(table, "quick_states", int, "[ladders]", 2)
    for key, n, least in (("states", states, 1), ("quick_states", quick_states, 0)):
        if n < least:
            raise LadderError(f"suite [ladders]: {key} = {n} must be >= {least}"
                              + (" (0: no ladders in the quick mode)" if least == 0 else ""))
    pass_rate = _get(table, "pass_rate", float, "[ladders]", DEFAULT_PASS_RATE)
    if not 0 < pass_rate <= 1:
        raise LadderError(f"suite [ladders]: pass_rate = {pass_rate!r} must be in (0, 1]")
    sel = []
    for key in ("robots", "quick_robots"):
        names = tuple(_get(table, key, list, "[ladders]", []))
        bad = [r for r in names if r not in robots]
        if bad:
            raise LadderError(f"suite [ladders]: {key} names {bad[0]!r}, not a robot of the "
                              f"suite; accepted: {', '.join(robots)}")
        sel.append(names)
    specs: list[LadderSpec] = []
    for i, lad in enumerate(_get(table, "ladder", list, "[ladders]")):
        if not isinstance(lad, dict):
            raise LadderError(f"suite [[ladders.ladder]] #{i + 1} must be a table")
        name = _get(lad, "name", str, f"[[ladders.ladder]] #{i + 1}")
        where = f"[[ladders.ladder]] {name}"
        unknown = set(lad) - _LADDER_KEYS
        if unknown:
            raise LadderError(f"suite {where}: unknown key(s) {', '.join(sorted(unknown))}; "
                              f"accepted: {', '.join(sorted(_LADDER_KEYS))}")
        if not name or not all(c.isalnum() or c == "_" for c in name):
            raise LadderError(f"suite {where}: name {name!r} must be letters, digits and _")
        kind = _get(lad, "kind", str, where)
        if kind not in LADDER_KINDS:
            raise LadderError(f"suite {where}: kind = {kind!r}; accepted: "
                              f"{', '.join(LADDER_KINDS)}")
        rungs = _rungs(_get(lad, "rungs", list, where), kind, where)
        quick = _rungs(_get(lad, "quick_rungs", list, where, list(rungs)), kind, where)
        req = _get(lad, "requires", (str, list), where, [])
        fields = _get(lad, "scenario", dict, where, {})
        additive = _get(lad, "additive_Nm", float, where, 0.0)
        if not (math.isfinite(additive) and additive >= 0):
            raise LadderError(f"suite {where}: additive_Nm = {additive!r} must be >= 0")
        specs.append(LadderSpec(name, kind, rungs, quick, _get(lad, "about", str, where, ""),
                                json.dumps(fields, sort_keys=True),
                                tuple([req] if isinstance(req, str) else req),
                                _get(lad, "stated", str, where, ""), additive))
    given = [s.name for s in specs]
    dup = sorted({n for n in given if given.count(n) > 1})
    if dup:
        raise LadderError(f"suite [ladders]: ladder {', '.join(dup)} given twice")
    return Ladders(base, states, quick_states, pass_rate, sel[0], sel[1], tuple(specs))


@functools.lru_cache(maxsize=32)
def _joint_names(robot: str) -> tuple[str, ...]:
    from fxst.robots.catalog import load_robot

    return tuple(load_robot(robot).joint_names)


def _missing(spec: LadderSpec) -> str:
    """"" or why the ladder cannot run in this fxst."""
    have = {f.name for f in dataclasses.fields(Scenario)}
    missing = [f for f in spec.requires if f not in have]
    if missing:
        return (f"ladder {spec.name!r} needs Scenario.{', Scenario.'.join(missing)}, which this "
                "fxst does not have yet: skipped")
    plant = json.loads(spec.scenario).get("plant", "pinocchio")
    if (spec.kind == "mujoco" or plant != "pinocchio") and \
            importlib.util.find_spec("mujoco") is None:
        return (f"ladder {spec.name!r} needs the MuJoCo plant, and the extra is not installed "
                "(pip install \"fxst[mujoco]\"): skipped")
    return ""


def ladder_tasks(ladders: Ladders | None, robots: tuple[str, ...], *, quick: bool
                 ) -> tuple[tuple[Rung, ...], tuple[tuple[str, str], ...]]:
    """The rungs to run (robot-major, then ladder, then rung) and those skipped (task id,
    reason). ``robots``: the suite's robot names (the ladders' robots default to them)."""
    if ladders is None or (quick and ladders.quick_states == 0):
        return (), ()  # quick_states = 0: the ladders run in the full mode only
    chosen = (ladders.quick_robots or ladders.robots) if quick else ladders.robots
    out: list[Rung] = []
    skipped: list[tuple[str, str]] = []
    n_states = ladders.quick_states if quick else ladders.states
    for robot in chosen or robots:
        for spec in ladders.specs:
            values = spec.quick_rungs if quick else spec.rungs
            names = [(spec.name, "")]
            if spec.kind == "link_mass":
                names = [(f"{spec.name}_j{i + 1}", j)
                         for i, j in enumerate(_joint_names(robot))]
            why = _missing(spec)
            for name, joint in names:
                for i, r in enumerate(values):
                    tid = f"{robot}/ladder:{name}@{r:g}"
                    if why:
                        skipped.append((tid, why))
                    else:
                        out.append(Rung(tid, robot, ladders.base, name, spec.kind, r, i,
                                        len(values), n_states, joint, spec))
    ids = [r.task_id for r in out] + [t for t, _ in skipped]
    dup = sorted({t for t in ids if ids.count(t) > 1})
    if dup:  # e.g. a ladder named mass_j1 next to a link_mass ladder named mass
        raise LadderError(f"suite [ladders]: task {dup[0]!r} comes from two ladders; rename one")
    return tuple(out), tuple(skipped)


def _scaled(joints: tuple[str, ...], r: float, name: str) -> Perturbation:
    """The links of ``joints`` with mass and inertia × (1 + r) (any ``r`` > −1)."""
    if not r:
        return NO_PERTURBATION
    s = Sinusoid(offset=r)
    return Perturbation(tuple(LinkPerturbation(j, s, s) for j in joints), f"{name}*{1 + r:g}")


def apply_rung(base: Scenario, rung: Rung | None, robot: Robot, seed: int) -> Scenario:
    """``base`` (the base condition's scenario of the task) with the rung's perturbation set
    (``base`` itself when ``rung`` is None); ``seed``: the task's, for the noise generators.

    Raises:
        LadderError: the ladder's ``scenario`` fields are not accepted.
    """
    if rung is None:
        return base
    spec, r, joints = rung.spec, rung.rung, robot.joint_names
    fields = json.loads(spec.scenario)
    if fields:
        try:
            base = Scenario.from_dict({**base.to_dict(), **fields})
        except (FxstError, TypeError, ValueError) as exc:
            raise LadderError(f"suite ladder {spec.name!r}: scenario = {fields} is not "
                              f"accepted: {exc}") from None
    kind, s = rung.kind, seed % 2**31
    if kind == "link_mass":
        return base.replace(perturbation=_scaled((rung.joint,), r, rung.joint))
    if kind == "mass_all":
        return base.replace(perturbation=_scaled(joints, r, "all"))
    if kind == "mujoco":
        return base.replace(plant="mujoco", perturbation=_scaled(joints, r, "all"))
    if kind == "payload":
        from fxst.plants.payload import Payload

        return base.replace(payload=Payload(r))
    if kind == "friction":
        from fxst.plants.joint_friction import JointFriction

        urdf = not JointFriction.from_model(robot.model).is_zero
        if not urdf and not spec.stated:
            raise LadderError(f"suite ladder {spec.name!r}: robot {robot.name!r} has no URDF "
                              "friction; give the ladder a stated = \"B,F\"")
        return base.replace(friction=f"{'urdf' if urdf else spec.stated}*{r:g}")
    if kind == "delay":
        return base.replace(actuator_delay_ticks=int(r))
    if kind == "lag":
        return base.replace(actuator_bandwidth_hz=r)
    if kind == "encoder_noise":
        old = base.sensors or SensorModel()
        return base.replace(sensors=dataclasses.replace(old, q_noise_rad=r, seed=s))
    assert kind == "torque_noise", kind
    return base.replace(torque_noise=TorqueNoise(r, r * spec.additive_Nm, (s + 1) % 2**31))


def ladder_columns(rung: Rung | None, scored: bool) -> dict[str, Any]:
    """A row's ``kind_of_task``, ``ladder``, ``rung``, ``rung_index`` (rows.md): ``"ladder"``
    and the rung, else ``"scored"`` / ``"margin"`` and nulls."""
    if rung is None:
        return {"kind_of_task": "scored" if scored else "margin", "ladder": None, "rung": None,
                "rung_index": None}
    return {"kind_of_task": "ladder", "ladder": rung.ladder, "rung": float(rung.rung),
            "rung_index": int(rung.rung_index)}
