"""The controller protocol, its output, and the registry of controllers by name.

A controller sees only the *nominal* model (a :class:`fxst.dynamics.Dynamics`), the measured
state and the reference. The loop calls, with every array column-batched (``(nv, N)``):

1. ``reset(nominal, q, v, e, de)`` once → the controller's own initial state ``x`` (``(m, N)``);
2. each control period, ``law(t, q, v, e, de, a_ref, x)`` → a :class:`ControlOutput`;
3. then ``derivative(t, q, v, e, de, u, x, out)`` → ``ẋ`` (``(m, N)``), with ``u`` the torque
   actually applied (it differs from ``out.u`` only under saturation); the loop advances
   ``x ← x + T_c ẋ`` on the control clock (zero-order hold).

Here ``e = q ⊖ q_ref`` (rad, via ``pin.difference``), ``de = v − v_ref`` (rad/s), ``a_ref`` is
the reference acceleration (rad/s²), ``t`` in s and torques in N·m.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from fxst.dynamics import Dynamics
from fxst.errors import ControllerError

__all__ = ["ControlOutput", "Controller", "ControllerBase", "ControllerError", "register",
           "get_controller", "controller_names", "make_controller", "NoParams", "default_params"]



class ControlOutput(NamedTuple):
    """What a control law returns for one control period (an immutable named tuple).

    Attributes:
        u: torque (N·m), ``(nv, N)``, without the disturbance.
        s: sliding variable (rad/s), ``(nv, N)``, or None where the controller has none.
        eta_hat: the observer's estimate of ``η`` (rad/s²), or None.
        a_cmd: the acceleration (rad/s²) with ``u = rnea_nominal(q, v, a_cmd)``, or None when
            the law is not of that form; the loop then computes ``aba_nominal(q, v, u)``.
        aux: anything the law hands on to its own ``derivative`` (not recorded).
    """

    u: np.ndarray
    s: np.ndarray | None = None
    eta_hat: np.ndarray | None = None
    a_cmd: np.ndarray | None = None
    aux: Any = None


@runtime_checkable
class Controller(Protocol):
    """What the loop needs from a controller (see the module docstring)."""

    name: str

    def reset(self, nominal: Dynamics, q: np.ndarray, v: np.ndarray, e: np.ndarray,
              de: np.ndarray) -> np.ndarray: ...

    def law(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
            a_ref: np.ndarray, x: np.ndarray) -> ControlOutput: ...

    def derivative(self, t: float, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                   u: np.ndarray, x: np.ndarray, out: ControlOutput) -> np.ndarray: ...


@dataclasses.dataclass(frozen=True)
class NoParams:
    """The (empty) gains of a controller that declares no ``Params``."""


def default_params(cls: type) -> Any:
    """The default ``Params`` of controller class ``cls`` (``NoParams()`` when it has none)."""
    params_cls = getattr(cls, "Params", None)
    if isinstance(params_cls, type) and dataclasses.is_dataclass(params_cls):
        return params_cls()
    return NoParams()


class ControllerBase:
    """Convenience base: a frozen ``Params`` dataclass of gains and options, and per-joint gains.

    Subclasses set ``name`` and ``Params``; numeric gains may be a scalar or one value per joint
    (a tuple), and :meth:`gain` turns them into ``(nv, 1)`` arrays that broadcast over columns.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams

    def __init__(self, params: Any = None, **overrides: Any) -> None:
        base = params if params is not None else self.Params()
        self.params = set_params(base, overrides) if overrides else base
        self.nominal: Dynamics | None = None

    def gain(self, name: str, nv: int) -> np.ndarray:
        """Gain ``name`` as a ``(nv, 1)`` array (scalar repeated, or one value per joint)."""
        value = np.atleast_1d(np.asarray(getattr(self.params, name), dtype=float))
        if value.size == 1:
            return np.full((nv, 1), float(value[0]))
        if value.size != nv:
            raise ControllerError(f"gain {name}={getattr(self.params, name)!r} has {value.size} "
                                  f"values; the robot has {nv} joints (give 1 or {nv})")
        return value.reshape(nv, 1)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"


def params_to_dict(params: Any) -> dict[str, Any]:
    """A Params dataclass as a JSON-ready dict (tuples become lists)."""
    out = {}
    for f in dataclasses.fields(params):
        val = getattr(params, f.name)
        out[f.name] = list(val) if isinstance(val, tuple) else val
    return out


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
        vals = tuple(float(x) for x in np.atleast_1d(np.asarray(raw, dtype=float)))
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
    except (ValueError, TypeError) as exc:
        raise ControllerError(str(exc)) from None


_REGISTRY: dict[str, type] = {}


def register(cls: type) -> type:
    """Class decorator: register a controller class under its ``name``."""
    if not getattr(cls, "name", ""):
        raise ControllerError(f"{cls.__qualname__} has no 'name' to register under")
    _REGISTRY[cls.name] = cls
    return cls


def controller_names() -> list[str]:
    """Names of the registered controllers and of the installed ``fxst.controllers`` plug-ins."""
    from fxst.controllers.plugins import plugin_entry_points

    return sorted(set(_REGISTRY) | set(plugin_entry_points()))


def get_controller(name: str) -> type:
    """The controller class for ``name``: registered, an installed entry point, or a spec
    ``package.module:Class`` / ``path/to/file.py:Class`` (see :mod:`fxst.controllers.plugins`).
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
    from fxst.controllers import plugins

    if plugins.is_spec(name):
        return plugins.load_spec(name)
    cls = plugins.load_entry_point(name)
    if cls is None:
        raise ControllerError(f"unknown controller {name!r}; accepted: "
                              f"{', '.join(controller_names())}, or package.module:Class, "
                              "or path/to/file.py:Class")
    return cls


def make_controller(name: str, **gains: Any) -> Controller:
    """An instance of the controller ``name`` with ``gains`` overriding its defaults."""
    return get_controller(name)(**gains)
