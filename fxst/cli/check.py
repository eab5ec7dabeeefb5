"""``fxst check URDF``: check a URDF file before simulating it (see :mod:`fxst.robots.urdf_check`);
``fxst check NAME`` checks the URDF of a robot of the catalogue (``fxst check two_link``).

One line per finding, ``error`` / ``warning`` / ``info``, then a summary. Exit status 0 when fxst
can drive the arm, 1 when it cannot, 2 for a file that is not there or is not a URDF.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "check_command", "urdf_of"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst check``."""
    p = sub.add_parser("check", help="check a URDF: meshes, limits, inertias, floating joints, "
                       "whether Pinocchio and fxst load it",
                       description="Check a URDF file with yourdfpy, fxst's own checks and "
                       "Pinocchio: missing meshes, joints without limits, links with a bad mass "
                       "or inertia, mimic and floating joints. Exit status 0: fxst can drive it; "
                       "1: it cannot; 2: not a file or not a URDF.")
    p.add_argument("urdf", metavar="URDF", help="the URDF file, or the name of a robot of "
                   "the catalogue (fxst robots: two_link, ur5, ...) to check its URDF")
    p.add_argument("--package-dir", action="append", default=None, metavar="DIR",
                   help="folder for package:// meshes (repeatable; the URDF's folder is "
                   "searched after them)")
    p.set_defaults(func=check_command)


def urdf_of(name_or_path: str) -> tuple[Path, tuple[str, ...]]:
    """The URDF file ``fxst check`` reads and the package folders it adds: an existing path as
    it is (no folder added); a catalogue name (:func:`fxst.robots.catalog.find_entry`) as the file
    fxst loads for it (fxst's ``robots/``, shipped in the wheel, or example-robot-data's, with
    its share folder); anything else as given (check_urdf says it is not there).

    Raises:
        RobotError: an example-robot-data name without example-robot-data installed; a path
            that is not there and names a robot of the catalogue (the name is the hint), or a
            bare word that is neither a file nor a name.
    """
    from fxst.errors import RobotError
    from fxst.robots.catalog import ERD, erd_share, find_entry
    from fxst.robots.robot import robots_dir

    p = Path(name_or_path)
    entry = None if p.exists() else find_entry(name_or_path)
    if entry is None:
        if not p.exists() and find_entry(p.stem) is not None:  # robots/two_link/two_link.urdf
            raise RobotError(f"URDF file not found: {name_or_path!r}; fxst ships it: fxst "
                             f"check {p.stem}")
        if not p.exists() and len(p.parts) == 1 and p.suffix.lower() != ".urdf":
            from fxst.robots.catalog import catalogue

            raise RobotError(f"no URDF file or robot named {name_or_path!r}; give a .urdf "
                             "file or a robot of the catalogue: "
                             f"{', '.join(e.name for e in catalogue())}")
        return p, ()
    if entry.source == "fxst":
        return robots_dir() / entry.urdf, ()
    share = erd_share()
    if share is None:
        raise RobotError(f"robot {name_or_path!r} comes from {ERD}, which is not installed "
                         f"(pip install '{ERD}>=6'); or give the path of a URDF file")
    return share / ERD / "robots" / entry.urdf, (str(share),)


def check_command(args: argparse.Namespace) -> int:
    """Print the findings of :func:`fxst.robots.urdf_check.check_urdf`; 0 if loadable, else 1."""
    from fxst.robots.urdf_check import check_urdf  # Pinocchio and yourdfpy: only when checking

    urdf, dirs = urdf_of(args.urdf)
    report = check_urdf(urdf, package_dirs=tuple(args.package_dir or ()) + dirs)
    for f in report.findings:
        print(f"{f.severity}: {f.message}")
    verdict = "fxst can drive it" if report.loadable else "fxst cannot drive it"
    print(f"{report.path}: {report.count('error')} error(s), {report.count('warning')} "
          f"warning(s); {verdict}")
    return 0 if report.loadable else 1
