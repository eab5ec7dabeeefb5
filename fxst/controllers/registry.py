"""The registry of controllers by name, and the look-up of any controller spec.

:func:`get_controller` takes a registered name (built-ins, presets, :func:`register`-ed
classes), an installed entry point of group ``fxst.controllers``, or a spec
``package.module:Class`` / ``path/to/file.py:Class`` (loaded by :mod:`fxst.controllers.plugins`,
which this module sits above).
"""

from __future__ import annotations

from typing import Any

from fxst.controllers import plugins
from fxst.controllers.protocol import Controller
from fxst.errors import ControllerError

__all__ = ["register", "get_controller", "controller_names", "make_controller",
           "is_plugin"]

_REGISTRY: dict[str, type] = {}


def register(cls: type) -> type:
    """Class decorator: register a controller class under its ``name``."""
    name = getattr(cls, "name", "")
    if not name or not isinstance(name, str):
        raise ControllerError(f"{cls.__qualname__} has no 'name' to register under")
    _REGISTRY[name] = cls
    return cls


def controller_names() -> list[str]:
    """Names of the registered controllers and of the installed ``fxst.controllers`` plug-ins."""
    return sorted(set(_REGISTRY) | set(plugins.plugin_entry_points()))


def get_controller(name: str) -> type:
    """The controller class for ``name``: registered, an installed entry point, or a spec
    ``package.module:Class`` / ``path/to/file.py:Class`` (see :mod:`fxst.controllers.plugins`).

    Raises:
        ControllerError: an unknown name or a spec that cannot be loaded.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]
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
    instance: Controller = get_controller(name)(**gains)
    return instance


def is_plugin(spec: str) -> bool:
    """True when the controller ``spec`` is code from outside fxst: a ``path/to/file.py:Class``,
    a ``module:Class`` of another package than ``fxst``, or an installed entry point whose class
    is not fxst's. Such a controller runs in a child process of its own
    (:func:`fxst.sweep.execute.isolated`) and shares a batch with no other controller."""
    if getattr(_REGISTRY.get(spec), "__module__", "").startswith("fxst."):
        return False  # fxst's own, registered: what get_controller gives (no entry point read)
    if plugins.is_spec(spec):
        where = spec.rpartition(":")[0].strip()
        return where.endswith(".py") or where.split(".")[0] != "fxst"
    if spec not in plugins.plugin_entry_points():
        return False
    return not getattr(get_controller(spec), "__module__", "").startswith("fxst.")
