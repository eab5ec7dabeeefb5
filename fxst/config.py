"""A run's ``config.json`` is input: its schema, checked before a :class:`Scenario` is built.

``config.json`` (written by :func:`fxst.rundir.write_run`) is ``{"scenario": {...}, "versions":
{...}}``. :func:`scenario_from_config` checks every key of ``scenario`` against
:data:`SCHEMA` — its type, its range, the nested perturbation / disturbance / reference /
sensor objects — and refuses a file that lacks a key a run's ``config.json`` always has
(:data:`REQUIRED_KEYS`): ``{"scenario": {}}`` is refused, never run with the defaults. Each
refusal is one :class:`~fxst.errors.ScenarioError` naming the key (``scenario.x0``), the value
and what is accepted. The checked dict is then built by :meth:`Scenario.from_dict`.

Checks are explicit (no schema library): the accepted values are those of the dataclasses,
JSON's ``null`` where a field is optional.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from fxst.errors import ScenarioError
from fxst.families.push import Push
from fxst.families.registry import reference_from_dict
from fxst.plants.payload import Payload
from fxst.scenario import Scenario

__all__ = ["REQUIRED_KEYS", "OPTIONAL_KEYS", "TOP_LEVEL_KEYS", "SCHEMA", "scenario_from_config",
           "check_scenario_dict"]

Check = Callable[[str, Any], None]
"""A check of one value: ``check(key, value)`` raises :class:`ScenarioError` or returns."""

TOP_LEVEL_KEYS = ("scenario", "versions")
"""The keys of a ``config.json`` (``scenario`` is required)."""


def _fail(key: str, value: Any, accepted: str) -> ScenarioError:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return ScenarioError(f"{key} = {text} is not accepted; expected {accepted}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(*, low: float | None = None, high: float | None = None, low_open: bool = False,
            what: str = "a finite number") -> Check:
    def check(key: str, value: Any) -> None:
        ok = _is_number(value) and math.isfinite(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value <= high
        if not ok:
            raise _fail(key, value, what)
    return check


def _integer(*, low: int, what: str) -> Check:
    def check(key: str, value: Any) -> None:
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
            raise _fail(key, value, what)
    return check


def _string(*, nonempty: bool = True) -> Check:
    def check(key: str, value: Any) -> None:
        if not isinstance(value, str) or (nonempty and not value.strip()):
            raise _fail(key, value, "a non-empty string" if nonempty else "a string")
    return check


def _boolean(key: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise _fail(key, value, "true or false")


def _nullable(check: Check, what: str) -> Check:
    def nullable(key: str, value: Any) -> None:
        if value is None:
            return
        try:
            check(key, value)
        except ScenarioError as exc:
            if str(exc).startswith(f"{key} = "):  # this value, not one nested in it
                raise _fail(key, value, f"{what} or null") from None
            raise
    return nullable


def _list_of(item: Check, what: str, *, nonempty: bool = False, unique: bool = False) -> Check:
    def check(key: str, value: Any) -> None:
        if not isinstance(value, list) or (nonempty and not value):
            raise _fail(key, value, what)
        for i, x in enumerate(value):
            item(f"{key}[{i}]", x)
        if unique and len(set(value)) != len(value):
            dup = next(x for x in value if value.count(x) > 1)
            raise ScenarioError(f"{key} gives {dup!r} twice; expected {what} without repeats")
    return check


def _object(fields: dict[str, Check], *, required: tuple[str, ...] = ()) -> Check:
    """A JSON object whose keys are among ``fields`` (each checked), with ``required`` present."""
    def check(key: str, value: Any) -> None:
        accepted = ", ".join(fields)
        if not isinstance(value, dict):
            raise _fail(key, value, f"an object with keys {accepted}")
        unknown = [k for k in value if k not in fields]
        if unknown:
            raise ScenarioError(f"{key}.{unknown[0]} is not a known key; accepted: {accepted}")
        missing = [k for k in required if k not in value]
        if missing:
            raise ScenarioError(f"{key} has no {missing[0]!r}; required: {', '.join(required)}")
        for k, v in value.items():
            fields[k](f"{key}.{k}", v)
    return check


_FINITE = _number()
_SINUSOID = _object({"amplitude": _FINITE, "frequency_rad_s": _FINITE, "phase_rad": _FINITE,
                     "offset": _FINITE})
_PERTURBATION = _object({
    "name": _string(nonempty=False),
    "links": _list_of(_object({"joint": _string(), "mass": _SINUSOID, "inertia": _SINUSOID},
                              required=("joint",)), "a list of {joint, mass, inertia} objects"),
}, required=("links",))
_DISTURBANCE = _object({
    "name": _string(nonempty=False),
    "terms": _list_of(_object({k: _FINITE for k in ("amplitude", "frequency_rad_s", "phase_rad",
                                                     "offset", "rise", "rate_per_s")}),
                      "a list of disturbance terms, one per joint"),
}, required=("terms",))
_REFERENCE = _object({
    "name": _string(nonempty=False),
    "joints": _list_of(_SINUSOID, "a list of sinusoids, one per joint", nonempty=True),
}, required=("joints",))
_SINUSOIDS = _REFERENCE


def _reference(key: str, value: Any) -> None:
    """The sinusoids (no ``kind``), or a reference of a ``kind`` of
    :data:`fxst.families.registry.REFERENCE_KINDS`, read by its own ``from_dict``."""
    if not isinstance(value, dict) or "kind" not in value:
        _SINUSOIDS(key, value)
        return
    try:
        reference_from_dict(value)
    except ScenarioError as exc:
        raise ScenarioError(f"{key}: {exc}") from None
    except (KeyError, TypeError, ValueError, IndexError):
        raise _fail(key, value, f"a reference of kind {value.get('kind')!r} as its to_dict "
                    "writes it (docs/families.md)") from None


def _part(key: str, value: Any, keys: tuple[str, ...], from_dict: Callable[[dict], Any],
          types: str) -> None:
    """A plant part's object: ``keys[0]`` required, the others optional, accepted by
    ``from_dict`` (its ScenarioError prefixed with ``key``; a wrong type: ``types``)."""
    if not isinstance(value, dict) or keys[0] not in value or set(value) - set(keys):
        raise _fail(key, value, f"an object with {keys[0]} and optionally "
                    f"{', '.join(keys[1:])}")
    try:
        from_dict(value)
    except ScenarioError as exc:
        raise ScenarioError(f"{key}: {exc}") from None
    except (TypeError, ValueError):
        raise _fail(key, value, types) from None


def _push(key: str, value: Any) -> None:
    _part(key, value, ("impulse_Ns", "direction", "t0_s", "duration_s", "frame"),
          Push.from_dict, "impulse_Ns a number >= 0, direction 3 numbers, t0_s and "
          "duration_s numbers, frame a name or null")


_SENSORS = _object({
    "encoder_counts_per_rev": _integer(low=0, what="an integer >= 0 (0: no quantisation)"),
    "q_noise_rad": _number(low=0, what="a finite number >= 0 (rad)"),
    "v_noise_rad_s": _number(low=0, what="a finite number >= 0 (rad/s)"),
    "seed": _integer(low=0, what="an integer >= 0"),
})
_TORQUE_NOISE = _object({
    "multiplicative": _number(low=0, what="a finite number >= 0 (σ_m, a fraction)"),
    "additive_Nm": _number(low=0, what="a finite number >= 0 (σ_a, N·m)"),
    "seed": _integer(low=0, what="an integer >= 0"),
})


def _gain_value(key: str, value: Any) -> None:
    if isinstance(value, bool | str) or (_is_number(value) and math.isfinite(value)):
        return
    if isinstance(value, list) and value and all(_is_number(x) and math.isfinite(x)
                                                  for x in value):
        return
    raise _fail(key, value, "a finite number, a list of finite numbers (one per joint), a string "
                "or true/false")


def _gains(key: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise _fail(key, value, 'an object of gains, e.g. {"ks1": 300, "ke1": [1, 2]}')
    for k, v in value.items():
        if not k.strip():
            raise ScenarioError(f"{key} has an empty gain name")
        _gain_value(f"{key}.{k}", v)


def _payload(key: str, value: Any) -> None:
    _part(key, value, ("mass_kg", "frame", "offset_m", "inertia_kgm2", "t0_s", "t1_s"),
          Payload.from_dict, "mass_kg a number >= 0, frame a name or null, offset_m 3 "
          "numbers, inertia_kgm2 9 numbers, t0_s/t1_s numbers (t1_s may be null)")


_VECTOR = _nullable(_list_of(_FINITE, "a list of finite numbers", nonempty=True),
                    "a list of finite numbers (one per joint)")
_POSITIVE_S = _number(low=0, low_open=True, what="a positive number of seconds")

SCHEMA: dict[str, Check] = {
    "robot": _string(),
    "joints": _nullable(_list_of(_string(), "a list of joint names", nonempty=True, unique=True),
                        "a list of joint names"),
    "controller": _string(),
    "gains": _gains,
    "x0": _VECTOR,
    "v0": _VECTOR,
    "duration_s": _POSITIVE_S,
    "dt_s": _POSITIVE_S,
    "control_period_s": _nullable(_POSITIVE_S, "a positive number of seconds"),
    "perturbation": _nullable(_PERTURBATION, 'an object {"name", "links": [...]}'),
    "disturbance": _nullable(_DISTURBANCE, 'an object {"name", "terms": [...]}'),
    "reference": _nullable(_reference, 'an object {"name", "joints": [...]} or a reference '
                           'with a "kind" (docs/families.md)'),
    "package_dirs": _list_of(_string(), "a list of folder names"),
    "convergence_tol_rad": _number(low=0, low_open=True, what="a positive number of rad"),
    "accuracy_window_fraction": _number(low=0, low_open=True, high=1,
                                        what="a fraction in (0, 1]"),
    "v_max_rad_s": _number(low=0, low_open=True, what="a positive number of rad/s"),
    "record_every": _integer(low=1, what="an integer >= 1"),
    "saturate": _boolean,
    "sensors": _nullable(_SENSORS, "an object {encoder_counts_per_rev, q_noise_rad, "
                         "v_noise_rad_s, seed}"),
    # the plant's own parts (docs/plants.md); their values are checked again by resolve
    "friction": _string(),
    "friction_v_smooth_rad_s": _number(low=0, low_open=True,
                                       what="a positive number of rad/s"),
    "armature": _string(),
    "payload": _nullable(_payload, "an object {mass_kg, frame, offset_m, inertia_kgm2, t0_s, "
                         "t1_s}"),
    "actuator_delay_ticks": _integer(low=0, what="an integer >= 0"),
    "actuator_bandwidth_hz": _nullable(_number(low=0, low_open=True,
                                               what="a positive number of Hz"),
                                       "a positive number of Hz"),
    "torque_noise": _nullable(_TORQUE_NOISE, "an object {multiplicative, additive_Nm, seed}"),
    "plant": _string(),
    "nominal_friction": _boolean,
    "plant_urdf": _nullable(_string(), "a path to a .urdf file or a shipped plant's name"),
    "push": _nullable(_push, "an object {impulse_Ns, direction, t0_s, duration_s, frame}"),
}
"""The check of each key of ``scenario`` (every field of :class:`Scenario`)."""

REQUIRED_KEYS = ("robot", "controller", "gains", "x0", "v0", "duration_s", "dt_s",
                 "control_period_s", "perturbation", "disturbance", "reference")
"""The keys every run's ``config.json`` has (what defines the run); the others (``joints``,
``package_dirs``, the metric settings, ``record_every``, ``saturate``, ``sensors``) default as in
:class:`Scenario` when absent."""

OPTIONAL_KEYS = tuple(k for k in SCHEMA if k not in REQUIRED_KEYS)


def check_scenario_dict(d: Any, key: str = "scenario") -> None:
    """Check a scenario dict (as :meth:`Scenario.to_dict` writes it) against :data:`SCHEMA`.

    Raises:
        ScenarioError: not an object, a key of :data:`REQUIRED_KEYS` missing, an unknown key, or
            a value of the wrong type or range (naming ``scenario.<key>``).
    """
    if not isinstance(d, dict):
        raise _fail(key, d, "an object with the keys of a run's config.json")
    unknown = [k for k in d if k not in SCHEMA]
    if unknown:
        raise ScenarioError(f"{key}.{unknown[0]} is not a known key; accepted: "
                            f"{', '.join(SCHEMA)}")
    missing = [k for k in REQUIRED_KEYS if k not in d]
    if missing:
        raise ScenarioError(f"{key} has no {', '.join(missing)}: not a run's config.json, which "
                            "has every field of the run (write one with fxst run --out DIR)")
    for k, v in d.items():
        SCHEMA[k](f"{key}.{k}", v)


def scenario_from_config(data: Any) -> Scenario:
    """The :class:`Scenario` of a parsed ``config.json``, every value checked first.

    Args:
        data: the JSON document: an object with ``scenario`` (required) and ``versions``.
    Raises:
        ScenarioError: the first key that is missing, unknown or wrong, named.
    """
    if not isinstance(data, dict):
        raise _fail("config", data, 'an object {"scenario": {...}, "versions": {...}}')
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise ScenarioError(f"{unknown[0]!r} is not a key of a config.json; accepted: "
                            f"{', '.join(TOP_LEVEL_KEYS)}")
    if "scenario" not in data:
        raise ScenarioError("no 'scenario' object; a run's config.json holds "
                            '{"scenario": {...}, "versions": {...}}')
    check_scenario_dict(data["scenario"])
    versions = data.get("versions", {})
    if not isinstance(versions, dict):
        raise _fail("versions", versions, "an object of package versions")
    return Scenario.from_dict(data["scenario"])
