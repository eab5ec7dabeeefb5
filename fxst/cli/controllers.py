"""``fxst controllers``: the controllers (built-ins, presets, installed plug-ins) and their gains.

``fxst controllers`` lists them, one row each; ``fxst controllers NAME`` (or a spec
``package.module:Class`` / ``path/to/file.py:Class``) prints that controller's equations (its
module's docstring), default gains and where it comes from.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import sys

from fxst.controllers import (
    ControllerError,
    controller_names,
    default_params,
    gain_ranges,
    get_controller,
)
from fxst.controllers.base import params_to_dict
from fxst.controllers.plugins import FILE_MODULE_PREFIX, plugin_entry_points

__all__ = ["add_parser", "controllers_command", "controller_source", "plain_text"]

_RST_ROLE = re.compile(r":[a-z]+(?::[a-z]+)?:`~?([^`]+)`")
_RST_LITERAL = re.compile(r"``(.+?)``", re.DOTALL)


def plain_text(doc: str) -> str:
    """A docstring as a terminal shows it: RST literals ````x```` and roles ``:func:`x``` →
    ``x``."""
    return _RST_LITERAL.sub(r"\1", _RST_ROLE.sub(r"\1", doc))


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst controllers``."""
    p = sub.add_parser("controllers", help="list the controllers and their gains",
                       description="List the controllers (built-ins, FixTC presets, installed "
                       "plug-ins of entry-point group fxst.controllers), or describe one.")
    p.add_argument("controller", nargs="?", metavar="NAME",
                   help="describe one controller: a name, package.module:Class or "
                   "path/to/file.py:Class")
    p.set_defaults(func=controllers_command)


def controller_source(name: str, cls: type) -> str:
    """Where controller ``name`` comes from: built-in, preset of X, or the plug-in's package."""
    preset_of = getattr(cls, "preset_of", None)
    if preset_of:
        return f"preset of {preset_of}"
    ep = plugin_entry_points().get(name)
    module = getattr(cls, "__module__", "") or ""
    if module.startswith("fxst.") and getattr(cls, "name", None) == name:
        return "built-in"
    if ep is not None:
        dist = getattr(ep, "dist", None)
        return f"plug-in ({dist.name})" if dist is not None else "plug-in"
    if module.startswith(FILE_MODULE_PREFIX):  # loaded from path/to/file.py:Class
        return f"file {getattr(sys.modules.get(module), '__file__', '?')}"
    return f"{module}:{cls.__qualname__}"


def _gains(cls: type) -> str:
    preset_of = getattr(cls, "preset_of", None)
    if preset_of:
        options = getattr(cls, "preset_options", {})
        changed = ", ".join(f"{k}={v}" for k, v in options.items())
        return f"those of {preset_of}, with {changed}"
    params = default_params(cls)
    return ", ".join(f"{f.name}={getattr(params, f.name)}" for f in dataclasses.fields(params))


def _first_line(text: str | None) -> str:
    """The first paragraph of a docstring, on one line."""
    text = plain_text(inspect.cleandoc(text or ""))
    return " ".join(text.split("\n\n")[0].split())


def controllers_command(args: argparse.Namespace) -> int:
    """Print one row per controller, or describe the one asked for."""
    from tabulate import tabulate  # only when printing a table (~20 ms)

    if args.controller:
        return _describe(args.controller)
    rows = []
    for name in controller_names():
        try:
            cls = get_controller(name)
        except ControllerError as exc:  # a broken plug-in: say so, list the others
            rows.append([name, f"cannot load: {exc}", "plug-in", ""])
            continue
        rows.append([name, _first_line(cls.__doc__), controller_source(name, cls), _gains(cls)])
    print(tabulate(rows, headers=["name", "what", "from", "gains and options (defaults)"],
                   maxcolwidths=[None, 40, 28, 56]))
    print("\nfxst controllers NAME: equations and defaults of one; fxst run --controller "
          "NAME | package.module:Class | path/to/file.py:Class")
    return 0


def _describe(spec: str) -> int:
    from tabulate import tabulate  # only when printing a table (~20 ms)

    cls = get_controller(spec)
    module = sys.modules.get(cls.__module__)
    print(f"{spec} — {_first_line(cls.__doc__)} [{controller_source(spec, cls)}]\n")
    preset_of = getattr(cls, "preset_of", None)
    doc: str | None
    if preset_of:  # the preset's note, then its base's equations
        base = sys.modules.get(get_controller(preset_of).__module__)
        doc = f"{inspect.getdoc(cls)}\n\n{inspect.getdoc(base) if base else ''}"
    elif module is not None and cls.__module__.startswith("fxst.controllers."):
        doc = inspect.getdoc(module)  # the built-ins state their equations there
    else:
        doc = inspect.getdoc(cls)
    if doc:
        print(plain_text(doc) + "\n")
    params = params_to_dict(default_params(cls))
    ranges = gain_ranges(cls)
    if params:
        rows = [[k, v, (f"{ranges[k].low:g} – {ranges[k].high:g}"
                        f" ({'log' if ranges[k].log else 'linear'})") if k in ranges else "—"]
                for k, v in params.items()]
        print(tabulate(rows, headers=["gain / option", "default", "search range (fxst tune)"]))
    else:
        print("(no gains)")
    return 0
