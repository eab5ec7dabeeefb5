"""``fxst robots``: the robots available by name, with their DOF and source.

Reads the catalogue only (:func:`fxst.robots.catalog.catalogue`): no model is built, so listing is
fast.
"""

from __future__ import annotations

import argparse

from fxst.robots.catalog import ERD, NOT_ARMS, catalogue, erd_share, erd_version

__all__ = ["add_parser", "robots_command"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst robots``."""
    p = sub.add_parser("robots", help="list the robots available by name (DOF, source)",
                       description="List the robots `fxst run --robot NAME` accepts: fxst's own "
                       f"and the fixed-base arms of {ERD}. Any other URDF works by path "
                       "(--robot path/to/arm.urdf --package-dir DIR).")
    p.add_argument("--refused", action="store_true",
                   help=f"also list the {ERD} robots that are refused and why")
    p.set_defaults(func=robots_command)


def robots_command(args: argparse.Namespace) -> int:
    """Print one row per robot."""
    from tabulate import tabulate  # only when printing a table (~20 ms)

    installed = erd_share() is not None
    version = erd_version()
    rows = []
    for e in catalogue():
        if e.source == "fxst":
            source = f"fxst robots/{e.urdf}"
        else:
            source = f"{ERD} {version}: {e.urdf}" if installed else f"{ERD} (not installed)"
        home = (f"SRDF {e.posture!r}" if e.posture else
                "paper §5.1" if e.name == "two_link" else "mid-range")
        rows.append([e.name, e.dof, e.description, home, source])
    print(tabulate(rows, headers=["name", "DOF", "robot", "home", "source"]))
    if args.refused:
        print()
        print(tabulate(sorted(NOT_ARMS.items()), headers=[f"refused ({ERD})", "why"]))
    else:
        print(f"\n{len(NOT_ARMS)} other {ERD} robots are not fixed-base arms and are refused "
              "(fxst robots --refused lists them).")
    return 0
