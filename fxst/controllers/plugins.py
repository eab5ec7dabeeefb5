"""Controllers from outside fxst: ``module:Class``, ``path/to/file.py:Class``, entry points.

A controller spec (``Scenario.controller``, ``fxst run --controller``) is one of

- a registered name (the built-ins, their presets, anything passed to
  :func:`fxst.controllers.register`);
- the name of an entry point of group ``fxst.controllers`` of an installed package, declared in
  its ``pyproject.toml`` as ``[project.entry-points."fxst.controllers"] mine = "pkg.mod:Class"``;
- ``package.module:Class``: imported from ``sys.path``, with the working folder on it while
  importing (as ``python -m`` has it), so a package in the working folder needs no
  ``PYTHONPATH=.``;
- ``path/to/file.py:Class`` (relative to the working folder, or absolute): the file is executed
  as a module of its own (once per file version: a changed file is loaded again).

The class must have the methods of :class:`fxst.controllers.Controller` (``reset``, ``law``,
``derivative``); gains given with ``--gain`` need a frozen ``Params`` dataclass, as
:class:`fxst.controllers.ControllerBase` subclasses have. Every problem is one
:class:`ControllerError` line naming the spec (and the file, for a file spec) — also a
plug-in that calls ``sys.exit()`` (or raises any ``BaseException`` but ``KeyboardInterrupt``)
while it is imported.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path

from fxst.controllers.protocol import PROTOCOL_METHODS
from fxst.errors import ControllerError

__all__ = ["ENTRY_POINT_GROUP", "FILE_MODULE_PREFIX", "is_spec", "canonical_spec", "load_spec",
           "plugin_entry_points", "load_entry_point", "check_controller_class"]

ENTRY_POINT_GROUP = "fxst.controllers"

#: ``sys.modules`` names of controller files start with this
FILE_MODULE_PREFIX = "fxst_plugin_"

#: ``sys.modules`` names of controller files loaded so far, by (path, mtime, size)
_FILE_MODULES: dict[tuple[str, int, int], str] = {}


def is_spec(text: str) -> bool:
    """True when ``text`` is ``module:Class`` or ``file.py:Class`` rather than a name."""
    return ":" in text


def _split(spec: str) -> tuple[str, str]:
    where, _, attr = spec.rpartition(":")
    if not where.strip() or not attr.strip() or not attr.replace(".", "").isidentifier():
        raise ControllerError(f"controller {spec!r} is not NAME, package.module:Class or "
                              "path/to/file.py:Class")
    return where.strip(), attr.strip()


def _is_file(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def canonical_spec(spec: str) -> str:
    """``spec`` with a controller file's path made absolute (so a rerun finds the same file);
    names and ``module:Class`` specs are returned unchanged."""
    if not is_spec(spec):
        return spec
    where, attr = _split(spec)
    if not _is_file(where):
        return spec
    return f"{Path(where).expanduser().resolve()}:{attr}"


def check_controller_class(obj: object, spec: str) -> type:
    """``obj`` if it is a class with the controller protocol's methods, else ControllerError."""
    if not isinstance(obj, type):
        raise ControllerError(f"controller {spec!r} is a {type(obj).__name__}, not a class "
                              "(the class itself is instantiated with the gains)")
    missing = [m for m in PROTOCOL_METHODS if not callable(getattr(obj, m, None))]
    if missing:
        raise ControllerError(f"controller {spec!r} ({obj.__qualname__}) has no "
                              f"{', '.join(missing)} method; a controller needs reset, law and "
                              "derivative (see fxst.controllers.Controller)")
    return obj


def _candidates(module: object) -> str:
    names = sorted(n for n, v in vars(module).items() if isinstance(v, type)
                   and not n.startswith("_")
                   and all(callable(getattr(v, m, None)) for m in PROTOCOL_METHODS))
    return f"; it defines {', '.join(names)}" if names else "; it defines no controller class"


def _attribute(module: object, attr: str, spec: str, where: str) -> object:
    """``module.attr``; ``where`` names the module or file in the message."""
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ControllerError(f"controller {spec!r}: {where} has no {attr!r}"
                                  f"{_candidates(module)}") from None
    return obj


def _import_failed(spec: str, what: str, exc: BaseException) -> ControllerError:
    """The one-line error of user code that failed (or exited) while ``what`` was imported."""
    if isinstance(exc, SystemExit):
        return ControllerError(f"controller {spec!r}: importing {what} called "
                               f"sys.exit({exc.code!r}); a controller module must not exit")
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return ControllerError(f"controller {spec!r}: importing {what} failed: "
                           f"{type(exc).__name__}: {msg}")


def _import_with_cwd(where: str) -> object:
    """``importlib.import_module(where)`` with the working folder first on ``sys.path`` while
    importing (as ``python -m`` does), and ``sys.path`` restored afterwards."""
    cwd = os.getcwd()
    added = cwd not in sys.path and "" not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        return importlib.import_module(where)
    finally:
        if added and cwd in sys.path:
            sys.path.remove(cwd)


def _load_module(where: str, spec: str) -> object:
    try:
        return _import_with_cwd(where)
    except ModuleNotFoundError as exc:
        if exc.name and (where == exc.name or where.startswith(exc.name + ".")):
            raise ControllerError(f"controller {spec!r}: no module named {exc.name!r} (is it "
                                  "installed, or on PYTHONPATH? a file is given as "
                                  "path/to/file.py:Class)") from None
        raise _import_failed(spec, where, exc) from None
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the module's own code failed, or called sys.exit()
        raise _import_failed(spec, where, exc) from None


def _load_file(where: str, spec: str) -> object:
    path = Path(where).expanduser()
    if path.suffix != ".py":
        raise ControllerError(f"controller file {where!r} in {spec!r} is not a .py file")
    if not path.is_file():
        raise ControllerError(f"controller file {where!r} in {spec!r} not found")
    path = path.resolve()
    stat = path.stat()
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    if key in _FILE_MODULES and _FILE_MODULES[key] in sys.modules:
        return sys.modules[_FILE_MODULES[key]]
    digest = hashlib.sha1(repr(key).encode()).hexdigest()[:12]
    mod_name = f"{FILE_MODULE_PREFIX}{path.stem}_{digest}"
    mod_spec = importlib.util.spec_from_file_location(mod_name, path)
    if mod_spec is None or mod_spec.loader is None:
        raise ControllerError(f"controller file {where!r} in {spec!r} cannot be loaded")
    module = importlib.util.module_from_spec(mod_spec)
    sys.modules[mod_name] = module  # dataclasses and pickle look classes up here
    try:
        mod_spec.loader.exec_module(module)
    except BaseException as exc:  # incl. SystemExit; KeyboardInterrupt is re-raised
        del sys.modules[mod_name]
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise _import_failed(spec, str(path), exc) from None
    _FILE_MODULES[key] = mod_name
    return module


def load_spec(spec: str) -> type:
    """The controller class named by ``package.module:Class`` or ``path/to/file.py:Class``."""
    where, attr = _split(spec)
    if _is_file(where):
        module = _load_file(where, spec)
        label = f"file {str(Path(where).expanduser().resolve())!r}"
    else:
        module = _load_module(where, spec)
        label = f"module {where!r}"
    return check_controller_class(_attribute(module, attr, spec, label), spec)


def plugin_entry_points() -> dict[str, EntryPoint]:
    """The installed entry points of group ``fxst.controllers``, by name (first one wins)."""
    out: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep)
    return out


def load_entry_point(name: str) -> type | None:
    """The controller class of the installed entry point ``name`` (None when there is none)."""
    ep = plugin_entry_points().get(name)
    if ep is None:
        return None
    label = f"{name} = {ep.value}"
    try:
        obj = ep.load()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # incl. SystemExit at import
        raise _import_failed(label, ep.value, exc) from None
    return check_controller_class(obj, label)
