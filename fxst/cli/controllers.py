"""``fxst controllers``: the registered controllers with their default gains and options."""

from __future__ import annotations

import argparse
import dataclasses

from tabulate import tabulate

from fxst.controllers import controller_names, get_controller

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst controllers``."""
    p = sub.add_parser("controllers", help="list the controllers and their gains")
    p.set_defaults(func=controllers_command)


def controllers_command(args: argparse.Namespace) -> int:
    """Print one row per controller."""
    rows = []
    for name in controller_names():
        cls = get_controller(name)
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        params = cls.Params()
        gains = ", ".join(f"{f.name}={getattr(params, f.name)}"
                          for f in dataclasses.fields(params))
        rows.append([name, doc, gains])
    print(tabulate(rows, headers=["name", "what", "gains and options (defaults)"],
                   maxcolwidths=[None, 40, 70]))
    return 0
