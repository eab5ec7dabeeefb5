"""``fxst check``: what is wrong with a URDF file, before you simulate it.

A URDF you wrote or exported is read three ways, as a CI job checks robot descriptions:

1. by yourdfpy (``yourdfpy.URDF.load(path, build_scene_graph=True, load_meshes=False)``, its own
   validation too): every ``<mesh filename>`` it read is looked up as Pinocchio would
   (:func:`fxst.robots.robot.resolve_mesh`; ``--package-dir`` folders, then the URDF's folder, then
   ``ROS_PACKAGE_PATH``); joints without limits, mimic joints, floating or planar joints and
   massless links are listed;
2. by fxst's own checks (:func:`fxst.robots.robot.inspect_urdf`: masses and inertias, and through
   :func:`fxst.robots.catalog.load_robot` the floating-base and wheel refusals, ``mass > 0`` for
   every moving body and ``M(q)`` positive definite, :func:`fxst.robots.robot.check_dynamics`);
3. by Pinocchio (``pin.buildModelFromUrdf``).

Each finding has a severity: ``error`` (fxst cannot drive it), ``warning`` (it runs, but
something is probably not what you meant: a missing mesh only leaves the view without it),
``info`` (what fxst will do with it). yourdfpy is imported inside :func:`check_urdf` only: it
imports trimesh (~0.5–1 s), which robot loading never pays.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from fxst.errors import RobotError
from fxst.robots.catalog import load_robot
from fxst.robots.robot import Robot, inspect_urdf, read_urdf_root, resolve_mesh

__all__ = ["SEVERITIES", "Finding", "UrdfReport", "check_urdf"]

SEVERITIES = ("error", "warning", "info")


@dataclass(frozen=True)
class Finding:
    """One thing :func:`check_urdf` found.

    Attributes:
        severity: ``"error"``, ``"warning"`` or ``"info"`` (:data:`SEVERITIES`).
        message: one line, naming the link, joint or file concerned.
    """

    severity: str
    message: str


@dataclass(frozen=True)
class UrdfReport:
    """The result of :func:`check_urdf`.

    Attributes:
        path: the URDF file checked.
        findings: every finding, errors first, then warnings, then infos (each in file order).
        loadable: True when ``fxst run --robot PATH`` can build the arm (no ``error``).
        robot: the arm fxst built (None when not loadable).
    """

    path: Path
    findings: tuple[Finding, ...]
    loadable: bool
    robot: Robot | None = None

    def count(self, severity: str) -> int:
        """How many findings have ``severity``."""
        return sum(f.severity == severity for f in self.findings)


def _yourdfpy_findings(path: Path, dirs: tuple[str, ...]) -> list[Finding]:
    """Meshes, limits, mimic and floating joints, massless links, as yourdfpy reads the file."""
    import yourdfpy  # ~0.5 s with trimesh: only here, never at ``import fxst``

    found: list[Finding] = []
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)  # its findings are reported below, as findings
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
        valid = urdf.validate()
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        return [Finding("error", f"yourdfpy cannot read it: {type(exc).__name__}: {exc}")]
    finally:
        log.setLevel(level)
    if not valid:
        for err in urdf.errors:
            found.append(Finding("warning", f"yourdfpy: {err}"))
    robot = urdf.robot
    for link in robot.links:
        for kind, elements in (("visual", link.visuals), ("collision", link.collisions)):
            for el in elements:
                mesh = el.geometry.mesh if el.geometry is not None else None
                if mesh is not None and resolve_mesh(mesh.filename, dirs) is None:
                    found.append(Finding(
                        "warning", f"link {link.name!r}: {kind} mesh {mesh.filename!r} not "
                        "found (runs without it; the view leaves it out; give its folder with "
                        "--package-dir)"))
    massless = [link.name for link in robot.links
                if link.inertial is None or not link.inertial.mass > 0]
    if massless:
        found.append(Finding("info", f"link(s) with no <inertial> or mass 0 kg: "
                             f"{', '.join(massless)} (fine for a link no joint moves alone)"))
    for j in robot.joints:
        if j.type in ("floating", "planar"):
            found.append(Finding("error", f"joint {j.name!r} is {j.type}: a floating-base or "
                                 "mobile robot; fxst drives fixed-base arms only"))
        if j.type in ("revolute", "prismatic"):
            lim = j.limit
            if lim is None:  # urdfdom refuses it; Pinocchio's error says so below
                found.append(Finding("error", f"joint {j.name!r} ({j.type}) has no <limit>: "
                                     "urdfdom, Pinocchio's parser, requires one"))
            elif lim.lower is None or lim.upper is None or lim.lower >= lim.upper:
                found.append(Finding("warning", f"joint {j.name!r} ({j.type}) has no position "
                                     "limits (lower >= upper): fxst reads it as unlimited"))
        if j.type in ("revolute", "prismatic", "continuous"):
            lim = j.limit
            if lim is None or not (lim.effort or 0) > 0:
                found.append(Finding("info", f"joint {j.name!r} has no effort limit: "
                                     "--saturate leaves its torque unclipped"))
        if j.mimic is not None:
            found.append(Finding("info", f"joint {j.name!r} mimics {j.mimic.joint!r} "
                                 f"(q = {j.mimic.multiplier:g} q_m + {j.mimic.offset:g}): fxst "
                                 "locks it at home unless --joints drives it"))
    return found


def check_urdf(path: str | Path, *, package_dirs: tuple[str, ...] = ()) -> UrdfReport:
    """Check a URDF file with yourdfpy, fxst's own checks and Pinocchio.

    Args:
        path: the URDF file.
        package_dirs: folders for ``package://`` and relative mesh URIs (the URDF's folder is
            searched after them).
    Returns:
        the findings and whether fxst can drive the arm (:class:`UrdfReport`).
    Raises:
        RobotError: the file is not there, is not XML, or its root is not ``<robot>``.
    """
    p = Path(path)
    read_urdf_root(p)
    dirs = tuple(str(d) for d in package_dirs) + (str(p.resolve().parent),)
    found = _yourdfpy_findings(p, dirs)

    inspect_error = ""
    try:
        inspect_urdf(p, dirs)
    except RobotError as exc:
        inspect_error = str(exc)
        found.append(Finding("error", inspect_error))

    try:
        full = pin.buildModelFromUrdf(str(p))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        found.append(Finding("error", f"Pinocchio cannot build it: {first}"))
    else:
        found.append(Finding("info", f"Pinocchio builds it: {full.njoints - 1} joint(s), "
                             f"nq = {full.nq}, nv = {full.nv}"))

    robot: Robot | None = None
    try:
        robot = load_robot(str(p), package_dirs=tuple(package_dirs))
    except RobotError as exc:
        msg = str(exc)  # already reported when it is inspect_urdf's or the floating joint's
        floating = "floating-base" in msg and any("floating-base" in f.message for f in found)
        if msg != inspect_error and not floating:
            found.append(Finding("error", f"fxst cannot drive it: {msg}"))
    else:
        locked = (f"; locked at home: {', '.join(robot.locked_joints)}"
                  if robot.locked_joints else "")
        found.append(Finding("info", f"fxst drives {robot.nv} joint(s): "
                             f"{', '.join(robot.joint_names)}{locked}"))
    order = {s: i for i, s in enumerate(SEVERITIES)}
    findings = tuple(sorted(found, key=lambda f: order[f.severity]))  # stable: file order kept
    return UrdfReport(path=p, findings=findings, loadable=robot is not None, robot=robot)
