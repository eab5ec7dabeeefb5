"""A sweep specification: the axes whose product (or zip) is the set of runs.

Read from TOML (``tomllib``) or built from ``fxst sweep`` flags, into one canonical form (what
``sweep.json`` holds, compared on resume). Keys (times in s, states in rad and rad/s):

=====================  =====================================================================
``duration``           horizon (s), default 5
``dt``                 plant step (s): a number or a list (an axis), default 1e-4
``control_period``     control period (s), a whole multiple of every ``dt``; default ``= dt``
``robot``              robot name or URDF path, or a list (an axis); default ``two_link``
``controller``         controller name or a list (an axis); default ``fixtc``
``perturbation_scale`` factor on the robot's default perturbation (Table 1 for ``two_link``):
                       a number or a list; default 1
``disturbance_scale``  factor on the robot's default disturbance; default 1
``payload``            a point mass (kg) at the end-effector: a number or a list; default 0
``friction``           joint friction spec (``"none"``, ``"urdf"``, ``"urdf*2"``, ``"B,F"``) or a
                       list; default ``"none"`` (``docs/plants.md``)
``actuator_delay``     actuator delay (whole control ticks): an integer or a list; default 0
``actuator_bandwidth`` actuator first-order lag (Hz): a number or a list, ``inf`` or ``"none"``
                       for none; default none
``plant``              ``"pinocchio"``, ``"mujoco"``, ``"mujoco-native"`` or a list; default
                       ``"pinocchio"``
``[gains]``            ``name = value`` (fixed) or ``name = [v1, v2]`` (an axis), for every
                       controller of the sweep; a per-joint value is a string ``"300,400"`` or a
                       nested list ``[[300, 400]]``; ``[gains.<controller>]`` for one controller
``[x0]``, ``[v0]``     initial states: ``sample = "grid" | "uniform" | "lhs"`` with ``low``,
                       ``high``, ``count``, ``seed``; or a vector ``x0 = [1.5, 0.2]``, or a list
                       of vectors; default the robot's
``combine``            ``"product"`` (default) or ``"zip"`` (axes of equal length, or 1)
``saturate``           clip torques at the URDF effort limits (default false)
``convergence_tol``    tolerance of the convergence time (rad), default 1e-3
``accuracy_window``    final fraction of the run for accuracy and chattering, default 0.2
``v_max``              ``|v|`` (rad/s) beyond which a run is marked diverged, default 1e4
``trajectory_every``   keep every k-th control tick of each run's trajectory (0: none)
``chunk_size``         runs per batch (and per Parquet part), default 256
``package_dirs``       folders for ``package://`` meshes
``family``             a task family's task on every run (``docs/families.md``): its reference,
                       payload or push, and its own duration where it has one
                       (``point_to_point``, ``line``, ``circle``, ``pick``); ``x0``, ``v0``
                       default to its start, at rest on the reference; default ``tracking``
``description``        free text
=====================  =====================================================================

Run ids are the positions in the expansion (product: ``robot`` slowest, then ``controller``,
``dt``, ``perturbation_scale``, ``disturbance_scale``, ``payload``, ``friction``,
``actuator_delay``, ``actuator_bandwidth``, ``plant``, gains by name, ``v0``, ``x0`` fastest).
Runs that differ only in their initial state share a plant and a controller and are batched
together, ``chunk_size`` at a time: the chunks are a function of the spec alone, so a resumed
sweep computes exactly the chunks an uninterrupted one does.

Size: a sweep has at most :data:`MAX_RUNS` (10⁶) runs, counted from the axes' sizes before
anything is expanded (:func:`count_runs`); a larger one is refused naming its axes and their
sizes. The expansion holds every run's scenario in memory (~1.3 kB and ~25 µs of planning per
run, measured: 1.3 GB and ~25 s at the cap), and 10⁶ runs of 5 s at 1.7 µs per run-step are
already a day of computing on two cores; split a larger study into several sweeps.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fxst.controllers.base import ControllerError, get_controller, set_params
from fxst.errors import FxstError, SweepError
from fxst.loop.recorder import check_memory
from fxst.plants.payload import Payload
from fxst.robots.catalog import load_robot
from fxst.robots.robot import Robot
from fxst.scenario import Scenario, robot_defaults
from fxst.sweep.sampling import SamplingError, StateSet

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["SweepError", "SweepSpec", "RunPoint", "Chunk", "Plan", "load_spec", "plan",
           "count_runs", "MAX_RUNS", "SHIPPED_SPECS", "specs_dir", "spec_path"]

#: The most runs a sweep may have (see the module docstring).
MAX_RUNS = 10 ** 6

COMBINE = ("product", "zip")
_KEYS = ("description", "duration", "dt", "control_period", "robot", "controller",
         "perturbation_scale", "disturbance_scale", "gains", "x0", "v0", "combine", "saturate",
         "convergence_tol", "accuracy_window", "v_max", "trajectory_every", "chunk_size",
         "package_dirs", "payload", "friction", "actuator_delay", "actuator_bandwidth", "plant",
         "family")
#: the plant axes (``docs/plants.md``): spec key → SweepSpec field, and their defaults; written
#: by ``to_dict`` only when not the default (the canonical form of older sweeps is unchanged)
PLANT_AXES = {"payload": "payload_kg", "friction": "friction",
              "actuator_delay": "actuator_delay_ticks",
              "actuator_bandwidth": "actuator_bandwidth_hz", "plant": "plant"}



def _number(key: str, raw: Any, positive: bool = True) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
        raise SweepError(f"{key}={raw!r} must be a finite number")
    if positive and not raw > 0:
        raise SweepError(f"{key}={raw!r} must be > 0")
    return float(raw)


def _axis(key: str, raw: Any) -> tuple:
    """A value or a list of values → a non-empty tuple."""
    vals = tuple(raw) if isinstance(raw, list | tuple) else (raw,)
    if not vals:
        raise SweepError(f"axis {key!r} is empty; give at least one value")
    return vals


def _number_axis(key: str, raw: Any, positive: bool = True, nonneg: bool = False) -> tuple:
    vals = tuple(_number(key, x, positive and not nonneg) for x in _axis(key, raw))
    if nonneg and any(x < 0 for x in vals):
        raise SweepError(f"{key}={list(vals)} must be >= 0")
    return vals


def _str_axis(key: str, raw: Any) -> tuple[str, ...]:
    vals = _axis(key, raw)
    if not all(isinstance(x, str) and x.strip() for x in vals):
        raise SweepError(f"{key}={list(vals)!r} must be names (strings)")
    if len(set(vals)) != len(vals):
        raise SweepError(f"{key}={list(vals)!r} lists a value twice")
    return tuple(x.strip() for x in vals)


def _int(key: str, raw: Any, low: int) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int) or raw < low:
        raise SweepError(f"{key}={raw!r} must be an integer >= {low}")
    return raw


def _gain_value(name: str, raw: Any) -> Any:
    """One gain value: number, string, bool, or a per-joint list of numbers (a tuple)."""
    if isinstance(raw, list | tuple):
        if not raw or not all(isinstance(x, int | float) and not isinstance(x, bool)
                              for x in raw):
            raise SweepError(f"gain {name}={raw!r}: a per-joint value is a list of numbers")
        return tuple(float(x) for x in raw)
    if isinstance(raw, bool | str):
        return raw
    if isinstance(raw, int | float):
        return float(raw)
    raise SweepError(f"gain {name}={raw!r} is not a number, string, boolean or list")


def _gain_axes(where: str, table: Any) -> dict[str, tuple]:
    if not isinstance(table, dict):
        raise SweepError(f"{where} must be a table of name = value(s)")
    out = {}
    for name, raw in table.items():
        out[name] = tuple(_gain_value(name, v) for v in _axis(f"{where}.{name}", raw))
    return out


def _json_value(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


@dataclass(frozen=True)
class SweepSpec:
    """The canonical sweep specification (see the module docstring for the keys)."""

    duration_s: float = 5.0
    dt_s: tuple[float, ...] = (1e-4,)
    control_period_s: float | None = None
    robot: tuple[str, ...] = ("two_link",)
    controller: tuple[str, ...] = ("fixtc",)
    perturbation_scale: tuple[float, ...] = (1.0,)
    disturbance_scale: tuple[float, ...] = (1.0,)
    gains: dict[str, tuple] = field(default_factory=dict)
    controller_gains: dict[str, dict[str, tuple]] = field(default_factory=dict)
    x0: StateSet | None = None
    v0: StateSet | None = None
    combine: str = "product"
    saturate: bool = False
    convergence_tol_rad: float = 1e-3
    accuracy_window_fraction: float = 0.2
    v_max_rad_s: float = 1e4
    trajectory_every: int = 0
    chunk_size: int = 256
    package_dirs: tuple[str, ...] = ()
    description: str = ""
    payload_kg: tuple[float, ...] = (0.0,)
    friction: tuple[str, ...] = ("none",)
    actuator_delay_ticks: tuple[int, ...] = (0,)
    actuator_bandwidth_hz: tuple[float, ...] = (math.inf,)
    plant: tuple[str, ...] = ("pinocchio",)
    family: str = "tracking"

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SweepSpec:
        """From a TOML table (or :meth:`to_dict`); unknown keys and bad values are refused
        (checked in the order of the steps below: the first bad key is the one named)."""
        _check_keys(d)
        kw: dict[str, Any] = {}
        for step in (_time_fields, _axis_fields, _gain_fields, _state_fields, _setting_fields,
                     _plant_fields, _family_field):
            kw.update(step(d))
        spec = cls(**kw)
        _check_controller_gains(spec)
        return spec

    def to_dict(self) -> dict[str, Any]:
        """The canonical JSON-ready form, every key present (``from_dict`` inverts it)."""
        gains: dict[str, Any] = {k: [_json_value(x) for x in v] for k, v in self.gains.items()}
        for c, table in self.controller_gains.items():
            gains[c] = {k: [_json_value(x) for x in v] for k, v in table.items()}
        return {
            "description": self.description, "duration": self.duration_s,
            "dt": list(self.dt_s), "control_period": self.control_period_s,
            "robot": list(self.robot), "controller": list(self.controller),
            "perturbation_scale": list(self.perturbation_scale),
            "disturbance_scale": list(self.disturbance_scale), "gains": gains,
            "x0": self.x0.to_dict() if self.x0 else None,
            "v0": self.v0.to_dict() if self.v0 else None,
            "combine": self.combine, "saturate": self.saturate,
            "convergence_tol": self.convergence_tol_rad,
            "accuracy_window": self.accuracy_window_fraction, "v_max": self.v_max_rad_s,
            "trajectory_every": self.trajectory_every, "chunk_size": self.chunk_size,
            "package_dirs": list(self.package_dirs),
        } | self._plant_axes_dict() | ({} if self.family == "tracking"
                                       else {"family": self.family})  # older sweeps unchanged

    def _plant_axes_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, name in PLANT_AXES.items():
            vals = getattr(self, name)
            if vals != getattr(SweepSpec, name):
                out[key] = [None if v == math.inf else v for v in vals]
        return out

    def canonical_json(self) -> str:
        """:meth:`to_dict` as sorted JSON: equal strings ⇔ the same sweep."""
        return json.dumps(self.to_dict(), sort_keys=True)


# -- from_dict's steps: each reads some keys of the table into SweepSpec fields ------------

def _check_keys(d: Any) -> None:
    """``d`` is a table of known keys."""
    if not isinstance(d, dict):
        raise SweepError("a sweep spec is a table of keys")
    unknown = sorted(set(d) - set(_KEYS))
    if unknown:
        raise SweepError(f"unknown sweep key{'s' if len(unknown) > 1 else ''} "
                         f"{', '.join(map(repr, unknown))} (not an axis or a setting); "
                         f"accepted: {', '.join(_KEYS)}")


def _time_fields(d: dict[str, Any]) -> dict[str, Any]:
    """``description``, ``duration`` (s), ``dt`` (s, an axis), ``control_period`` (s)."""
    kw: dict[str, Any] = {}
    if "description" in d:
        if not isinstance(d["description"], str):
            raise SweepError(f"description={d['description']!r} must be a string")
        kw["description"] = d["description"]
    if "duration" in d:
        kw["duration_s"] = _number("duration", d["duration"])
    if "dt" in d:
        kw["dt_s"] = _number_axis("dt", d["dt"])
    if d.get("control_period") is not None:
        kw["control_period_s"] = _number("control_period", d["control_period"])
    return kw


def _axis_fields(d: dict[str, Any]) -> dict[str, Any]:
    """The axes ``robot``, ``controller`` (names) and the two scales (factors >= 0)."""
    kw: dict[str, Any] = {}
    for key in ("robot", "controller"):
        if key in d:
            kw[key] = _str_axis(key, d[key])
    for key in ("perturbation_scale", "disturbance_scale"):
        if key in d:
            kw[key] = _number_axis(key, d[key], nonneg=True)
    return kw


def _gain_fields(d: dict[str, Any]) -> dict[str, Any]:
    """``[gains]``: the shared gain axes and the ``[gains.<controller>]`` tables."""
    if "gains" not in d:
        return {}
    table = d["gains"]
    if not isinstance(table, dict):
        raise SweepError("gains must be a table of name = value(s)")
    shared = {k: v for k, v in table.items() if not isinstance(v, dict)}
    per = {k: v for k, v in table.items() if isinstance(v, dict)}
    return {"gains": _gain_axes("gains", shared),
            "controller_gains": {c: _gain_axes(f"gains.{c}", t) for c, t in per.items()}}


def _state_fields(d: dict[str, Any]) -> dict[str, Any]:
    """``[x0]``, ``[v0]``: the initial states (rad, rad/s)."""
    kw: dict[str, Any] = {}
    try:
        for key in ("x0", "v0"):
            if d.get(key) is not None:
                kw[key] = StateSet.from_spec(key, d[key])
    except SamplingError as exc:
        raise SweepError(str(exc)) from None
    return kw


def _setting_fields(d: dict[str, Any]) -> dict[str, Any]:
    """The settings that are not axes: ``combine``, ``saturate``, the metrics' tolerances,
    ``trajectory_every``, ``chunk_size``, ``package_dirs``."""
    kw: dict[str, Any] = {}
    if "combine" in d:
        if d["combine"] not in COMBINE:
            raise SweepError(f"combine={d['combine']!r} is not one of {', '.join(COMBINE)}")
        kw["combine"] = d["combine"]
    if "saturate" in d:
        if not isinstance(d["saturate"], bool):
            raise SweepError(f"saturate={d['saturate']!r} must be true or false")
        kw["saturate"] = d["saturate"]
    if "convergence_tol" in d:
        kw["convergence_tol_rad"] = _number("convergence_tol", d["convergence_tol"])
    if "accuracy_window" in d:
        w = _number("accuracy_window", d["accuracy_window"])
        if not w <= 1:
            raise SweepError(f"accuracy_window={w!r} must be a fraction in (0, 1]")
        kw["accuracy_window_fraction"] = w
    if "v_max" in d:
        kw["v_max_rad_s"] = _number("v_max", d["v_max"])
    if "trajectory_every" in d:
        kw["trajectory_every"] = _int("trajectory_every", d["trajectory_every"], 0)
    if "chunk_size" in d:
        kw["chunk_size"] = _int("chunk_size", d["chunk_size"], 1)
    if "package_dirs" in d:
        dirs = _axis("package_dirs", d["package_dirs"]) if d["package_dirs"] else ()
        if not all(isinstance(x, str) for x in dirs):
            raise SweepError(f"package_dirs={d['package_dirs']!r} must be folder paths")
        kw["package_dirs"] = tuple(dirs)
    return kw


def _plant_fields(d: dict[str, Any]) -> dict[str, Any]:
    """The plant axes (:data:`PLANT_AXES`): payload (kg), friction, plant, actuator delay
    (ticks) and bandwidth (Hz; ``inf`` or ``"none"``: none)."""
    kw: dict[str, Any] = {}
    if "payload" in d:
        kw["payload_kg"] = _number_axis("payload", d["payload"], nonneg=True)
    for key in ("friction", "plant"):
        if key in d:
            kw[PLANT_AXES[key]] = _str_axis(key, d[key])
    if "actuator_delay" in d:
        kw["actuator_delay_ticks"] = tuple(_int("actuator_delay", x, 0)
                                           for x in _axis("actuator_delay",
                                                          d["actuator_delay"]))
    if "actuator_bandwidth" in d:
        kw["actuator_bandwidth_hz"] = tuple(
            math.inf if x is None or x == "none" or x == math.inf
            else _number("actuator_bandwidth", x)
            for x in _axis("actuator_bandwidth", d["actuator_bandwidth"]))
    return kw


def _family_field(d: dict[str, Any]) -> dict[str, Any]:
    """``family``: a task family's (or task's) name, checked against the registry."""
    if "family" not in d:
        return {}
    from fxst.families.registry import family_task

    if not isinstance(d["family"], str):
        raise SweepError(f"family={d['family']!r} must be a family or task name")
    try:
        family_task(d["family"])
    except FxstError as exc:
        raise SweepError(str(exc)) from None
    return {"family": d["family"]}


def _check_controller_gains(spec: SweepSpec) -> None:
    """Every ``[gains.<controller>]`` names a controller of the sweep's axis."""
    for c in spec.controller_gains:
        if c not in spec.controller:
            raise SweepError(f"[gains.{c}] names controller {c!r}, which is not in the "
                             f"sweep's controller axis {list(spec.controller)}")


#: the sweep specs shipped with fxst, by name (``fxst sweep fixed_time_sweep``): the files
#: ``benchmarks/NAME.toml`` of the repository, in a wheel ``fxst/_specs/NAME.toml``
SHIPPED_SPECS = ("fixed_time_sweep",)


def specs_dir() -> Path:
    """The folder of the shipped specs (:data:`SHIPPED_SPECS`): ``fxst/_specs`` in an installed
    wheel, the repository's ``benchmarks/`` in a checkout or an editable install."""
    from importlib import resources

    shipped = Path(str(resources.files("fxst"))) / "_specs"
    if shipped.is_dir():
        return shipped
    source = Path(__file__).resolve().parents[2] / "benchmarks"
    if source.is_dir():
        return source
    raise SweepError(f"cannot find the shipped sweep specs (looked in {shipped} and {source})")


def spec_path(name_or_path: str | Path) -> Path:
    """The spec file ``name_or_path`` names: an existing path as it is, a shipped spec's name
    (:data:`SHIPPED_SPECS`, with or without ``.toml``) as its file in :func:`specs_dir`.

    Raises:
        SweepError: neither a file nor a shipped name (the names listed).
    """
    p = Path(name_or_path)
    if p.exists():
        return p
    stem = p.name.removesuffix(".toml")
    if stem in SHIPPED_SPECS:
        if len(p.parts) == 1:
            return specs_dir() / f"{stem}.toml"
        raise SweepError(f"sweep spec not found: {str(name_or_path)!r}; the shipped spec is "
                         f"run by its name, from anywhere: fxst sweep {stem}")
    raise SweepError(f"sweep spec not found: {str(name_or_path)!r}; give a TOML file or a "
                     f"shipped spec: {', '.join(SHIPPED_SPECS)}")


def load_spec(path: str | Path) -> SweepSpec:
    """Read a TOML spec file, or a shipped spec by name (:func:`spec_path`); a missing file or
    one that is not TOML is a :class:`SweepError`."""
    p = spec_path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"sweep spec not found: {str(path)!r}") from None
    except IsADirectoryError:
        raise SweepError(f"sweep spec {str(path)!r} is a folder, not a TOML file") from None
    except UnicodeDecodeError:
        raise SweepError(f"sweep spec {str(path)!r} is not TOML (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"sweep spec {str(path)!r} is not TOML: {exc}") from None
    return SweepSpec.from_dict(data)


# -- expansion -----------------------------------------------------------------------------

@dataclass(frozen=True)
class RunPoint:
    """One run of the sweep: its id, the scenario (resolved), and its axis values.

    ``key`` is what the run shares with the others of its batch (all but the initial state).
    """

    run_id: int
    scenario: Scenario
    values: dict[str, Any]
    key: tuple


@dataclass(frozen=True)
class Chunk:
    """Runs computed together in one batch (same plant and controller), by run id."""

    chunk_id: int
    run_ids: tuple[int, ...]
    robot: str


@dataclass(frozen=True)
class Plan:
    """The expanded sweep: runs in id order, their chunks, the robots they use, the gain
    names (column ``gain_<name>`` each) and the largest number of joints."""

    spec: SweepSpec
    runs: tuple[RunPoint, ...]
    chunks: tuple[Chunk, ...]
    robots: dict[str, Robot]
    gain_names: tuple[str, ...]
    nv_max: int


def _check_gains(spec: SweepSpec) -> None:
    for c in spec.controller:
        try:
            params = typing.cast(Any, get_controller(c)).Params()
        except ControllerError as exc:
            raise SweepError(str(exc)) from None
        axes = {**spec.gains, **spec.controller_gains.get(c, {})}
        accepted = [f for f in getattr(params, "__dataclass_fields__", {})]
        for name, values in axes.items():
            if name not in accepted:
                where = "gains" if name in spec.gains else f"gains.{c}"
                hint = ""
                if where == "gains" and len(spec.controller) > 1:
                    hint = (f" (a gain of one controller goes under [gains.<controller>], "
                            f"flag --gain <controller>.{name}=VALUE)")
                raise SweepError(f"unknown gain {name!r} in [{where}] for controller {c!r}"
                                 f"{hint}; accepted: {', '.join(accepted)}")
            for v in values:
                try:
                    set_params(params, {name: v})
                except ControllerError as exc:
                    raise SweepError(f"controller {c!r}: {exc}") from None


def _default_scaled(defaults: dict, key: str, factor: float) -> Any:
    base = defaults[key]
    return base if factor == 1.0 else base.scaled(factor)


def _state_size(states: StateSet | None) -> str:
    if states is None:
        return "1"
    if states.sample == "grid":
        counts = states.count * states.dim if len(states.count) == 1 else states.count
        return f"{len(states)} ({' × '.join(map(str, counts))} grid)"
    return f"{len(states)} ({states.sample})"


def count_runs(spec: SweepSpec) -> tuple[int, dict[str, str]]:
    """The number of runs of ``spec`` and each axis's size (text), without expanding anything.

    Product: the sum over robots and controllers of ``dt × perturbation_scale ×
    disturbance_scale × gains (that controller's) × v0 × x0``; zip: the longest axis.
    """
    sizes = {"robot": str(len(spec.robot)), "controller": str(len(spec.controller)),
             "dt": str(len(spec.dt_s)), "perturbation_scale": str(len(spec.perturbation_scale)),
             "disturbance_scale": str(len(spec.disturbance_scale))}
    sizes.update({f"gains.{n}": str(len(v)) for n, v in spec.gains.items()})
    sizes.update({f"gains.{c}.{n}": str(len(v)) for c, t in spec.controller_gains.items()
                  for n, v in t.items()})
    sizes["v0"], sizes["x0"] = _state_size(spec.v0), _state_size(spec.x0)
    n_x0 = len(spec.x0) if spec.x0 is not None else 1
    n_v0 = len(spec.v0) if spec.v0 is not None else 1
    if spec.combine == "zip":
        lengths = [len(spec.robot), len(spec.controller), len(spec.dt_s),
                   len(spec.perturbation_scale), len(spec.disturbance_scale), n_x0, n_v0]
        lengths += [len(v) for v in spec.gains.values()]
        lengths += [len(v) for t in spec.controller_gains.values() for v in t.values()]
        return max(lengths), sizes
    common = len(spec.dt_s) * len(spec.perturbation_scale) * len(spec.disturbance_scale)
    total = 0
    for c in spec.controller:
        table = {**spec.gains, **spec.controller_gains.get(c, {})}
        total += common * math.prod(len(v) for v in table.values()) * n_v0 * n_x0
    return total * len(spec.robot), sizes


def plan(spec: SweepSpec, robots: dict[str, Robot] | None = None, *,
         max_runs: int = MAX_RUNS) -> Plan:
    """Expand ``spec`` into runs and chunks, checking every value first.

    Raises:
        SweepError: an axis or value that is not accepted (the message names it), or more than
            ``max_runs`` runs (counted before anything is expanded).
    """
    n_runs = _check_size(spec, max_runs)
    _check_gains(spec)
    robots = _load_robots(spec, robots)
    _check_state_sizes(spec, robots)
    x0s = spec.x0.points() if spec.x0 else None
    v0s = spec.v0.points() if spec.v0 else None
    combos = _product_combos(spec, x0s, v0s) if spec.combine == "product" \
        else _zip_combos(spec, x0s, v0s)
    runs = _run_points(spec, robots, combos, n_runs)
    nv_max = max(robots[r].nv for r in spec.robot)
    return Plan(spec, runs, _chunks(spec, runs), {r: robots[r] for r in spec.robot},
                _gain_names(spec), nv_max)


# -- plan's steps --------------------------------------------------------------------------

def _check_size(spec: SweepSpec, max_runs: int) -> int:
    """The number of runs of ``spec``, refused above ``max_runs`` (naming the axes' sizes)."""
    n_runs, sizes = count_runs(spec)
    if n_runs > max_runs:
        listed = ", ".join(f"{k} {v}" for k, v in sizes.items() if v != "1")
        raise SweepError(f"the sweep has {n_runs} runs, more than the {max_runs} accepted "
                         f"(axes: {listed}); make an axis smaller or split the sweep")
    return n_runs


def _load_robots(spec: SweepSpec, robots: dict[str, Robot] | None) -> dict[str, Robot]:
    """``robots`` and every other robot of ``spec.robot``, loaded (by name or URDF path)."""
    robots = dict(robots or {})
    for r in spec.robot:
        if r not in robots:
            try:
                robots[r] = load_robot(r, spec.package_dirs)
            except ValueError as exc:
                raise SweepError(str(exc)) from None
    return robots


def _check_state_sizes(spec: SweepSpec, robots: dict[str, Robot]) -> None:
    """The x0 and v0 vectors have one value per joint of every robot."""
    for state_key in ("x0", "v0"):
        states = getattr(spec, state_key)
        for r in spec.robot:
            if states is not None and states.dim != robots[r].nv:
                raise SweepError(f"{state_key} vectors have {states.dim} values; robot {r!r} has "
                                 f"{robots[r].nv} joints")


def _gain_names(spec: SweepSpec) -> tuple[str, ...]:
    """Every gain of the sweep (shared, then per controller), once each, in order."""
    return tuple(dict.fromkeys([*spec.gains, *(n for t in spec.controller_gains.values()
                                               for n in t)]))


def _axes(spec: SweepSpec, ctrl: str, x0s: np.ndarray | None,
          v0s: np.ndarray | None) -> dict[str, tuple]:
    """Every axis as an ordered dict name → values, for one controller (x0 fastest)."""
    axes: dict[str, tuple] = {"dt_s": spec.dt_s,
                              "perturbation_scale": spec.perturbation_scale,
                              "disturbance_scale": spec.disturbance_scale,
                              **{name: getattr(spec, name) for name in PLANT_AXES.values()}}
    table = {**spec.gains, **spec.controller_gains.get(ctrl, {})}
    for name in sorted(table):
        axes[f"gain_{name}"] = table[name]
    axes["v0"] = tuple(map(tuple, v0s)) if v0s is not None else (None,)
    axes["x0"] = tuple(map(tuple, x0s)) if x0s is not None else (None,)
    return axes


def _product_combos(spec: SweepSpec, x0s: np.ndarray | None,
                    v0s: np.ndarray | None) -> list[dict[str, Any]]:
    """The axis values of every run of ``combine = "product"``, in run-id order."""
    combos: list[dict[str, Any]] = []
    for r, c in itertools.product(spec.robot, spec.controller):
        axes = _axes(spec, c, x0s, v0s)
        for vals in itertools.product(*axes.values()):
            combos.append({"robot": r, "controller": c, **dict(zip(axes, vals, strict=True))})
    return combos


def _zip_combos(spec: SweepSpec, x0s: np.ndarray | None,
                v0s: np.ndarray | None) -> list[dict[str, Any]]:
    """The axis values of every run of ``combine = "zip"``: the i-th value of every axis (of
    one length, or of length 1: its one value)."""
    lengths = {"robot": len(spec.robot), "controller": len(spec.controller),
               "dt": len(spec.dt_s), "perturbation_scale": len(spec.perturbation_scale),
               "disturbance_scale": len(spec.disturbance_scale),
               **{k: len(getattr(spec, n)) for k, n in PLANT_AXES.items()},
               "x0": len(x0s) if x0s is not None else 1,
               "v0": len(v0s) if v0s is not None else 1}
    lengths.update({f"gains.{n}": len(v) for n, v in spec.gains.items()})
    lengths.update({f"gains.{c}.{n}": len(v) for c, t in spec.controller_gains.items()
                    for n, v in t.items()})
    n = max(lengths.values())
    bad = {k: m for k, m in lengths.items() if m not in (1, n)}
    if bad:
        raise SweepError(f"combine = 'zip' needs axes of one length ({n}) or of length 1; "
                         f"these differ: {', '.join(f'{k} ({m})' for k, m in bad.items())}")

    def at(values: tuple, i: int) -> Any:
        return values[0] if len(values) == 1 else values[i]

    combos: list[dict[str, Any]] = []
    for i in range(n):
        r, c = at(spec.robot, i), at(spec.controller, i)
        axes = _axes(spec, c, x0s, v0s)
        combos.append({"robot": r, "controller": c, **{k: at(v, i) for k, v in axes.items()}})
    return combos


def _combo_gains(combo: dict[str, Any]) -> dict[str, Any]:
    """The gains of one run's axis values (``gain_<name>`` → ``name``)."""
    return {k[5:]: v for k, v in combo.items() if k.startswith("gain_")}


def _batch_key(combo: dict[str, Any]) -> tuple:
    """What a run shares with the others of its batch: every axis value but the initial
    state."""
    return (combo["robot"], combo["controller"], combo["dt_s"], combo["perturbation_scale"],
            combo["disturbance_scale"], tuple(sorted(_combo_gains(combo).items())),
            *(combo[n] for n in PLANT_AXES.values()))


def _scenario(spec: SweepSpec, robot: Robot, combo: dict[str, Any]) -> Scenario:
    """The scenario of one run's axis values (before :func:`fxst.scenario.resolve`)."""
    defaults = robot_defaults(robot)
    dt = combo["dt_s"]
    s = Scenario(robot=combo["robot"], controller=combo["controller"],
                 gains=_combo_gains(combo), duration_s=spec.duration_s,
                 dt_s=dt, control_period_s=spec.control_period_s or dt,
                 perturbation=_default_scaled(defaults, "perturbation",
                                              combo["perturbation_scale"]),
                 disturbance=_default_scaled(defaults, "disturbance",
                                             combo["disturbance_scale"]),
                 package_dirs=spec.package_dirs,
                 convergence_tol_rad=spec.convergence_tol_rad,
                 accuracy_window_fraction=spec.accuracy_window_fraction,
                 v_max_rad_s=spec.v_max_rad_s, saturate=spec.saturate,
                 payload=Payload(combo["payload_kg"]) if combo["payload_kg"] else None,
                 friction=combo["friction"],
                 actuator_delay_ticks=combo["actuator_delay_ticks"],
                 actuator_bandwidth_hz=(None if combo["actuator_bandwidth_hz"] == math.inf
                                        else combo["actuator_bandwidth_hz"]),
                 plant=combo["plant"])
    if spec.family != "tracking":  # a task family (fxst.families): its fields
        s = _with_family(s, robot, spec.family)
    return s


def _resolved(spec: SweepSpec, robot: Robot, combo: dict[str, Any], n_runs: int) -> Scenario:
    """The resolved scenario of one batch's axis values, and the memory its trajectories
    need checked; a value that is refused is a :class:`SweepError` naming the batch."""
    from fxst.scenario import ScenarioError, resolve

    s = _scenario(spec, robot, combo)  # its own errors are not wrapped
    try:
        resolved_run = resolve(s, robot, check_record=False)
        if spec.trajectory_every:  # one chunk's trajectories at a time
            check_memory(resolved_run.n_ticks, spec.trajectory_every, robot.model.nq,
                         robot.nv, min(spec.chunk_size, n_runs),
                         resolved_run.control_period_s,
                         option="trajectory_every (--trajectory-every)")
    except (ScenarioError, ControllerError, FxstError, ValueError) as exc:
        raise SweepError(f"runs with robot={combo['robot']!r}, controller="
                         f"{combo['controller']!r}, dt={combo['dt_s']:g}: {exc}") from None
    return resolved_run.scenario


def _run_points(spec: SweepSpec, robots: dict[str, Robot], combos: list[dict[str, Any]],
                n_runs: int) -> tuple[RunPoint, ...]:
    """Every run: its batch's scenario (resolved once per batch) at the run's initial state
    (the scenario's where the sweep gives none)."""
    runs: list[RunPoint] = []
    resolved: dict[tuple, Scenario] = {}
    for run_id, combo in enumerate(combos):
        key = _batch_key(combo)
        base = resolved.get(key)
        if base is None:
            base = resolved[key] = _resolved(spec, robots[combo["robot"]], combo, n_runs)
        x0 = combo["x0"] if combo["x0"] is not None else (base.x0 or ())  # resolved: set
        v0 = combo["v0"] if combo["v0"] is not None else (base.v0 or ())
        combo["x0"], combo["v0"] = tuple(float(x) for x in x0), tuple(float(x) for x in v0)
        runs.append(RunPoint(run_id, base.replace(x0=combo["x0"], v0=combo["v0"]), combo, key))
    return tuple(runs)


def _chunks(spec: SweepSpec, runs: tuple[RunPoint, ...]) -> tuple[Chunk, ...]:
    """The runs of each batch key (in id order), ``spec.chunk_size`` at a time."""
    groups: dict[tuple, list[int]] = {}
    for run in runs:
        groups.setdefault(run.key, []).append(run.run_id)
    chunks: list[Chunk] = []
    for key, ids in groups.items():
        for i in range(0, len(ids), spec.chunk_size):
            chunks.append(Chunk(len(chunks), tuple(ids[i:i + spec.chunk_size]), key[0]))
    return tuple(chunks)


def _with_family(s: Scenario, robot: Robot, name: str) -> Scenario:
    """``s`` with the fields of the task family (or task) ``name`` on ``robot``, its ``x0``,
    ``v0`` at the family reference's start."""
    from fxst.families.registry import family_changes, family_task

    base = robot_defaults(robot)["reference"]
    changes = family_changes(family_task(name), robot, base, s.duration_s)
    th0, dth0, _ = changes.get("reference", base)(0.0)
    return s.replace(**changes, x0=tuple(float(x) for x in th0),
                     v0=tuple(float(x) for x in dth0))
