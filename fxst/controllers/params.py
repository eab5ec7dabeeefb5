"""A controller's gains: its frozen ``Params`` dataclass, how values are parsed and checked, and
each gain's search range for ``fxst tune``.

A ``Params`` field is a gain (a float, or one value per joint: :data:`Gain`) or an option (a
bool, a str with ``metadata["choices"]``, or a fixed float). A gain that ``fxst tune`` may search
declares its range in the field's metadata::

    ks1: Gain = field(default=500.0, metadata={"range": (10.0, 5000.0), "log": True})

``range`` is ``(low, high)`` in the gain's own unit with ``0 <= low < high`` finite (``low > 0``
when ``log``); ``log`` (default False) searches ``log(gain)`` uniformly. Plug-ins declare theirs
the same way. This module is a leaf of :mod:`fxst.controllers` (it imports only
:mod:`fxst.errors`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fxst.errors import ControllerError

__all__ = ["Gain", "GainRange", "NoParams", "default_params", "set_params", "params_to_dict",
           "check_positive", "check_nonnegative", "gain_range", "gain_ranges", "tunable"]

#: A gain: one value for every joint, or one value per joint.
Gain = float | tuple[float, ...]


@dataclass(frozen=True)
class GainRange:
    """The search range of one gain (unit: the gain's own).

    Attributes:
        name: the ``Params`` field.
        low, high: bounds, ``0 <= low < high`` (``low > 0`` when ``log``).
        log: sample ``log(gain)`` uniformly instead of the gain.
        default: the field's default value (a float or one per joint).
    """

    name: str
    low: float
    high: float
    log: bool
    default: Any

    def __post_init__(self) -> None:
        low, high = self.low, self.high
        if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
            raise ControllerError(f"gain {self.name} has the empty or invalid range "
                                  f"({low:g}, {high:g}); need finite 0 <= low < high")
        if self.log and low <= 0:
            raise ControllerError(f"gain {self.name} has a log range from {low:g}; a log "
                                  "range needs low > 0")


@dataclasses.dataclass(frozen=True)
class NoParams:
    """The (empty) gains of a controller that declares no ``Params``."""


def _params_cls(cls: type) -> type | None:
    params_cls = getattr(cls, "Params", None)
    if isinstance(params_cls, type) and dataclasses.is_dataclass(params_cls):
        return params_cls
    return None


def default_params(cls: type) -> Any:
    """The default ``Params`` of controller class ``cls`` (``NoParams()`` when it has none)."""
    params_cls = _params_cls(cls)
    return params_cls() if params_cls is not None else NoParams()


def params_to_dict(params: Any) -> dict[str, Any]:
    """A Params dataclass as a JSON-ready dict (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(params):
        val = getattr(params, f.name)
        out[f.name] = list(val) if isinstance(val, tuple) else val
    return out


def check_positive(params: object, names: tuple[str, ...]) -> None:
    """Raise :class:`ControllerError` unless every value of each gain in ``names`` is > 0."""
    for n in names:
        vals = np.atleast_1d(np.asarray(getattr(params, n), dtype=float))
        if not np.all(vals > 0):
            raise ControllerError(f"gain {n}={getattr(params, n)!r} must be > 0")


def check_nonnegative(params: object, names: tuple[str, ...]) -> None:
    """Raise :class:`ControllerError` unless every value of each gain in ``names`` is >= 0."""
    for n in names:
        vals = np.atleast_1d(np.asarray(getattr(params, n), dtype=float))
        if not np.all(vals >= 0):
            raise ControllerError(f"gain {n}={getattr(params, n)!r} must be >= 0")


def _coerce(field: dataclasses.Field, default: Any, raw: Any) -> Any:
    """Convert a user value (string from the CLI, or a Python value) to the field's type."""
    name = field.name
    if isinstance(default, bool):
        if isinstance(raw, bool):
            return raw
        text = str(raw).strip().lower()
        if text in ("1", "true", "yes", "on"):
            return True
        if text in ("0", "false", "no", "off"):
            return False
        raise ControllerError(f"option {name}={raw!r} is not a boolean (true/false)")
    if isinstance(default, str):
        choices = field.metadata.get("choices")
        text = str(raw)
        if choices and text not in choices:
            raise ControllerError(f"option {name}={raw!r} is not one of {', '.join(choices)}")
        return text
    # numeric: scalar or per-joint tuple
    if isinstance(raw, str):
        parts = [p for p in raw.split(",") if p.strip()]
        try:
            vals = tuple(float(p) for p in parts)
        except ValueError:
            raise ControllerError(f"gain {name}={raw!r} is not a number or comma-separated "
                                  "numbers") from None
    else:
        try:
            vals = tuple(float(x) for x in np.atleast_1d(np.asarray(raw, dtype=float)).ravel())
        except (TypeError, ValueError):
            raise ControllerError(f"gain {name}={raw!r} is not a number or a list of "
                                  "numbers") from None
    if not vals or not all(np.isfinite(vals)):
        raise ControllerError(f"gain {name}={raw!r} must be finite number(s)")
    return vals[0] if len(vals) == 1 else vals


def set_params(params: Any, overrides: dict[str, Any]) -> Any:
    """A copy of ``params`` with ``overrides`` applied; unknown names are refused clearly."""
    fields = {f.name: f for f in dataclasses.fields(params)}
    changes = {}
    for key, raw in overrides.items():
        if key not in fields:
            raise ControllerError(f"unknown gain {key!r} for {type(params).__qualname__}; "
                                  f"accepted: {', '.join(fields)}")
        changes[key] = _coerce(fields[key], getattr(params, key), raw)
    try:
        return dataclasses.replace(params, **changes)
    except ControllerError:
        raise
    except (ValueError, TypeError) as exc:
        raise ControllerError(str(exc)) from None


def _is_gain(default: Any) -> bool:
    if isinstance(default, bool):
        return False
    if isinstance(default, (int, float)):
        return True
    return isinstance(default, tuple) and all(isinstance(x, (int, float))
                                              and not isinstance(x, bool) for x in default)


def _range_of(owner: str, f: dataclasses.Field) -> GainRange:
    meta = f.metadata
    raw = meta["range"]
    try:
        low, high = (float(x) for x in raw)
    except (TypeError, ValueError):
        raise ControllerError(f"{owner}: gain {f.name} has range={raw!r}; give (low, high), "
                              "two numbers") from None
    log = bool(meta.get("log", False))
    default = f.default if f.default is not dataclasses.MISSING else None
    try:
        return GainRange(f.name, low, high, log, default)
    except ControllerError as exc:
        raise ControllerError(f"{owner}: {exc}") from None


def gain_ranges(cls: type) -> dict[str, GainRange]:
    """The declared search ranges of controller class ``cls``'s gains, by field name, in field
    order; gains (and options) without a ``range`` are not in it.

    Raises:
        ControllerError: a declared range that is not ``(low, high)`` with ``0 <= low < high``
            (``low > 0`` for ``log``), or a range on a field that is not numeric.
    """
    params_cls = _params_cls(cls)
    if params_cls is None:
        return {}
    owner = getattr(cls, "name", "") or cls.__qualname__
    out = {}
    for f in dataclasses.fields(params_cls):
        if "range" not in f.metadata:
            continue
        if f.default is not dataclasses.MISSING and not _is_gain(f.default):
            raise ControllerError(f"{owner}: field {f.name}={f.default!r} has a range but is "
                                  "not a numeric gain")
        out[f.name] = _range_of(owner, f)
    return out


def gain_range(cls: type, name: str) -> GainRange:
    """The search range of gain ``name`` of controller class ``cls``.

    Raises:
        ControllerError: ``name`` is not a field, or declares no range (the message lists the
            gains that do).
    """
    params_cls = _params_cls(cls)
    fields = [f.name for f in dataclasses.fields(params_cls)] if params_cls else []
    owner = getattr(cls, "name", "") or cls.__qualname__
    if name not in fields:
        raise ControllerError(f"unknown gain {name!r} for {owner}; accepted: "
                              f"{', '.join(fields) or '(none)'}")
    ranges = gain_ranges(cls)
    if name not in ranges:
        raise ControllerError(f"gain {name!r} of {owner} declares no search range (metadata "
                              "'range'); gains with one: "
                              f"{', '.join(ranges) or '(none)'}")
    return ranges[name]


def tunable(default: Gain, low: float, high: float, *, log: bool = True) -> Any:
    """A dataclass field for a gain with search range ``(low, high)`` (``log`` scale by
    default): ``ks1: Gain = tunable(500.0, 10.0, 5000.0)`` is
    ``field(default=500.0, metadata={"range": (10.0, 5000.0), "log": True})``."""
    return dataclasses.field(default=default, metadata={"range": (float(low), float(high)),
                                                        "log": log})
