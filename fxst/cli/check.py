"""``fxst check URDF``: check a URDF file before simulating it (see :mod:`fxst.urdf_check`).

One line per finding, ``error`` / ``warning`` / ``info``, then a summary. Exit status 0 when fxst
can drive the arm, 1 when it cannot, 2 for a file that is not there or is not a URDF.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "check_command"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst check``."""
    p = sub.add_parser("check", help="check a URDF: meshes, limits, inertias, floating joints, "
                       "whether Pinocchio and fxst load it",
                       description="Check a URDF file with yourdfpy, fxst's own checks and "
                       "Pinocchio: missing meshes, joints without limits, links with a bad mass "
                       "or inertia, mimic and floating joints. Exit status 0: fxst can drive it; "
                       "1: it cannot; 2: not a file or not a URDF.")
    p.add_argument("urdf", metavar="URDF", help="the URDF file")
    p.add_argument("--package-dir", action="append", default=None, metavar="DIR",
                   help="folder for package:// meshes (repeatable; the URDF's folder is "
                   "searched after them)")
    p.set_defaults(func=check_command)


def check_command(args: argparse.Namespace) -> int:
    """Print the findings of :func:`fxst.urdf_check.check_urdf`; 0 if loadable, else 1."""
    from fxst.urdf_check import check_urdf  # Pinocchio and yourdfpy: only when checking

    report = check_urdf(args.urdf, package_dirs=tuple(args.package_dir or ()))
    for f in report.findings:
        print(f"{f.severity}: {f.message}")
    verdict = "fxst can drive it" if report.loadable else "fxst cannot drive it"
    print(f"{report.path}: {report.count('error')} error(s), {report.count('warning')} "
          f"warning(s); {verdict}")
    return 0 if report.loadable else 1
