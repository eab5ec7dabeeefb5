"""Robot models: a URDF loaded into a Pinocchio ``Model`` (and geometry models when asked).

The dynamics always come from Pinocchio; this module finds and checks files and describes the
result. A robot is named either by a short name known to the catalogue (:mod:`fxst.robots.catalog`:
``two_link`` is ours, in ``robots/``, the others come from example-robot-data) or by a path to
a URDF file.

Checks made before Pinocchio builds a model (:func:`inspect_urdf`), each a one-line
:class:`RobotError`: the file exists, is XML, is a ``<robot>``; no link has a negative or
non-finite mass or an inertia that is not positive (semi-)definite or breaks the triangle
inequality of principal moments. After building (:func:`check_dynamics`): every body a joint
moves has a mass > 0 and ``M(q)`` is positive definite at the home configuration. Mesh files
that cannot be found do not stop anything (the dynamics do not need them): they are listed in
:attr:`Robot.missing_meshes` and :meth:`Robot.geometry_models` warns and leaves them out.

The URDF parse here uses the standard library's ElementTree rather than yourdfpy: yourdfpy
imports trimesh (~0.7 s), most of the 1-s budget for loading a robot by name.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TypeVar

import numpy as np
import pinocchio as pin

from fxst.errors import RobotError

__all__ = ["Robot", "RobotError", "RobotWarning", "UrdfJoint", "UrdfInfo", "robots_dir",
           "inspect_urdf", "read_urdf_root", "resolve_mesh", "check_dynamics", "reduce_model",
           "mid_range_configuration", "unlimited_where_unset", "effort_limits",
           "parser_messages", "build_model_quietly"]

T = TypeVar("T")



class RobotWarning(UserWarning):
    """Something about a robot that does not stop a run (a mesh file that cannot be found)."""


def robots_dir() -> Path:
    """Folder holding the project's own URDFs (``robots/``).

    In an installed wheel it is shipped as ``fxst/_robots``; in a source checkout or an
    editable install it is the repository's ``robots/`` folder.
    """
    shipped = Path(str(resources.files("fxst"))) / "_robots"
    if shipped.is_dir():
        return shipped
    source = Path(__file__).resolve().parents[2] / "robots"
    if source.is_dir():
        return source
    raise RobotError(f"cannot find the robots folder (looked in {shipped} and {source})")


@dataclass(frozen=True)
class Robot:
    """A fixed-base arm as Pinocchio sees it.

    Attributes:
        name: short name, or the URDF path when loaded from a file.
        urdf_path: the URDF file the model was built from.
        model: the nominal Pinocchio model (the controllers' model), ``nq`` / ``nv`` coordinates;
            after locking, only the driven joints.
        package_dirs: folders searched for ``package://`` and relative mesh URIs.
        locked_joints: names of joints removed by ``pin.buildReducedModel`` (if any).
        q_locked: configuration (rad / m) at which ``locked_joints`` were locked, full model size.
        q_home: home configuration of ``model`` (``(nq,)``, rad / m): the SRDF's reference
            posture where there is one, else mid-range (:func:`mid_range_configuration`).
            Empty: mid-range.
        missing_meshes: mesh URIs of the URDF that no package folder resolves (viewing only).
    """

    name: str
    urdf_path: Path
    model: pin.Model
    package_dirs: tuple[str, ...] = ()
    locked_joints: tuple[str, ...] = ()
    q_locked: tuple[float, ...] = field(default=(), repr=False)
    q_home: tuple[float, ...] = field(default=(), repr=False)
    missing_meshes: tuple[str, ...] = field(default=(), repr=False)

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (size of velocity, torque and error vectors)."""
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in velocity order (``universe`` excluded)."""
        return tuple(self.model.names[1:])

    @property
    def home(self) -> np.ndarray:
        """The home configuration ``(nq,)`` (rad / m): ``q_home``, or mid-range if empty."""
        if self.q_home:
            return np.array(self.q_home)
        return mid_range_configuration(self.model)

    def geometry_models(self) -> tuple[pin.GeometryModel, pin.GeometryModel]:
        """Collision and visual geometry models of the (reduced) model, for viewing.

        Meshes listed in :attr:`missing_meshes` are left out, with a :class:`RobotWarning`.
        """
        full = build_model_quietly(self.urdf_path, f"URDF {str(self.urdf_path)!r}")
        dirs = list(self.package_dirs)
        if self.missing_meshes:
            warnings.warn(f"{self.name}: {len(self.missing_meshes)} mesh file(s) not found "
                          f"(first: {self.missing_meshes[0]}), left out of the view; "
                          "give their folder with --package-dir", RobotWarning, stacklevel=2)
            text = _urdf_without_missing_meshes(self.urdf_path, dirs, set(self.missing_meshes))
            coll = pin.buildGeomFromUrdfString(full, text, pin.GeometryType.COLLISION, None, dirs)
            vis = pin.buildGeomFromUrdfString(full, text, pin.GeometryType.VISUAL, None, dirs)
        else:
            coll = pin.buildGeomFromUrdf(full, str(self.urdf_path), pin.GeometryType.COLLISION,
                                         None, dirs)
            vis = pin.buildGeomFromUrdf(full, str(self.urdf_path), pin.GeometryType.VISUAL,
                                        None, dirs)
        if self.locked_joints:
            _, (coll, vis) = reduce_model(full, self.locked_joints, np.asarray(self.q_locked),
                                          [coll, vis])
        return coll, vis


# -- the URDF as written --------------------------------------------------------------------

@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF.

    Attributes:
        name, type: as written (``revolute``, ``continuous``, ``prismatic``, ``fixed``,
            ``floating``, ``planar``).
        parent, child: link names.
        mimic: the joint this one mimics (``""`` if none), with ``q = multiplier q_m + offset``.
    """

    name: str
    type: str
    parent: str
    child: str
    mimic: str = ""
    mimic_multiplier: float = 1.0
    mimic_offset: float = 0.0


@dataclass(frozen=True)
class UrdfInfo:
    """What :func:`inspect_urdf` read from a URDF file.

    Attributes:
        robot_name: the ``<robot name>``.
        joints: every ``<joint>``, in file order.
        meshes: every distinct ``<mesh filename>``, in file order.
        missing_meshes: those that no package folder resolves.
    """

    robot_name: str
    joints: tuple[UrdfJoint, ...]
    meshes: tuple[str, ...]
    missing_meshes: tuple[str, ...]

    def joint(self, name: str) -> UrdfJoint | None:
        """The joint called ``name``, or None."""
        return next((j for j in self.joints if j.name == name), None)


def _float(el: ET.Element | None, attr: str, default: float, what: str) -> float:
    if el is None or el.get(attr) is None:
        return default
    text = el.get(attr, "")
    try:
        return float(text)
    except ValueError:
        raise RobotError(f"{what}: {attr}={text!r} is not a number") from None


def _check_inertial(link: ET.Element, where: str) -> None:
    """Mass finite and ≥ 0; rotational inertia symmetric positive semi-definite, physical."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    name = link.get("name", "?")
    mass = _float(inertial.find("mass"), "value", 0.0, f"{where}: link {name!r} mass")
    if not math.isfinite(mass) or mass < 0:
        raise RobotError(f"{where}: link {name!r} has mass {mass:g} kg; a mass must be a finite "
                         "number >= 0 kg")
    el = inertial.find("inertia")
    c = {k: _float(el, k, 0.0, f"{where}: link {name!r} inertia")
         for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[c["ixx"], c["ixy"], c["ixz"]], [c["ixy"], c["iyy"], c["iyz"]],
                        [c["ixz"], c["iyz"], c["izz"]]])
    if not np.isfinite(inertia).all():
        raise RobotError(f"{where}: link {name!r} has a non-finite inertia")
    eig = np.linalg.eigvalsh(inertia)
    tol = 1e-9 * max(1.0, float(np.abs(eig).max()))
    if eig.min() < -tol:
        raise RobotError(f"{where}: link {name!r} has an inertia that is not positive definite "
                         f"(principal moments {', '.join(f'{x:.4g}' for x in eig)} kg·m²); "
                         "every principal moment must be >= 0")
    if eig[0] + eig[1] < eig[2] - tol:
        raise RobotError(f"{where}: link {name!r} has an inertia that is not physical "
                         f"(principal moments {', '.join(f'{x:.4g}' for x in eig)} kg·m² break "
                         "the triangle inequality I1 + I2 >= I3)")
    if mass == 0 and eig.max() > tol:
        raise RobotError(f"{where}: link {name!r} has mass 0 kg but a non-zero inertia")


def _search_dirs(package_dirs: tuple[str, ...] | list[str]) -> list[Path]:
    env = [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return [Path(d) for d in (*package_dirs, *env)]


def resolve_mesh(uri: str, package_dirs: tuple[str, ...] | list[str]) -> Path | None:
    """The file a mesh URI names, searched as Pinocchio does, or None.

    ``package://P/rest`` and relative paths are looked up in each of ``package_dirs`` (then the
    folders of ``ROS_PACKAGE_PATH``); ``file://`` and absolute paths are taken as they are.
    """
    if uri.startswith("file://"):
        p = Path(uri[len("file://"):])
        return p if p.is_file() else None
    rel = uri[len("package://"):] if uri.startswith("package://") else uri
    if not uri.startswith("package://") and Path(rel).is_absolute():
        return Path(rel) if Path(rel).is_file() else None
    for d in _search_dirs(package_dirs):
        if (d / rel).is_file():
            return d / rel
    return None


def read_urdf_root(path: str | Path) -> ET.Element:
    """The ``<robot>`` element of a URDF file.

    Raises:
        RobotError: the file is missing, not XML, or its root is not ``<robot>``.
    """
    p = Path(path)
    where = f"URDF {str(path)!r}"
    if not p.is_file():
        raise RobotError(f"URDF file not found: {str(path)!r}"
                         + (" (it is a folder)" if p.is_dir() else ""))
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise RobotError(f"{where} is not XML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotError(f"cannot read {where}: {exc}") from None
    if root.tag != "robot":
        raise RobotError(f"{where} is not a URDF: its root element is <{root.tag}>, "
                         "expected <robot>")
    return root


def inspect_urdf(path: str | Path, package_dirs: tuple[str, ...] | list[str] = ()) -> UrdfInfo:
    """Read and check a URDF file before Pinocchio builds it (see the module docstring).

    Args:
        path: the URDF file.
        package_dirs: folders for ``package://`` and relative mesh URIs.
    Raises:
        RobotError: missing file, not XML, not a ``<robot>``, a link with a bad mass or inertia.
    """
    p = Path(path)
    where = f"URDF {str(path)!r}"
    root = read_urdf_root(p)
    for link in root.findall("link"):
        _check_inertial(link, where)
    joints = []
    for j in root.findall("joint"):
        mimic = j.find("mimic")
        parent, child = j.find("parent"), j.find("child")
        joints.append(UrdfJoint(
            j.get("name", ""), j.get("type", ""),
            parent.get("link", "") if parent is not None else "",
            child.get("link", "") if child is not None else "",
            mimic.get("joint", "") if mimic is not None else "",
            _float(mimic, "multiplier", 1.0, f"{where}: mimic"),
            _float(mimic, "offset", 0.0, f"{where}: mimic")))
    meshes = tuple(dict.fromkeys(m.get("filename", "") for m in root.iter("mesh")))
    missing = tuple(m for m in meshes if resolve_mesh(m, package_dirs) is None)
    return UrdfInfo(root.get("name", ""), tuple(joints), meshes, missing)


def _urdf_without_missing_meshes(path: Path, package_dirs: list[str], missing: set[str]) -> str:
    """The URDF text with the ``<visual>``/``<collision>`` elements of missing meshes removed."""
    root = ET.parse(path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                mesh = el.find("geometry/mesh")
                if mesh is not None and mesh.get("filename", "") in missing:
                    link.remove(el)
    return ET.tostring(root, encoding="unicode")


# -- Pinocchio's URDF parser, without its stderr ----------------------------------------------

def parser_messages(fn: Callable[[], T]) -> tuple[T | None, BaseException | None, list[str]]:
    """Call ``fn()`` with the process's stderr (file descriptor 2) captured: urdfdom, inside
    Pinocchio, prints its reasons (``Error: ...``) there, not in the exception it raises.

    Returns:
        ``(result, None, lines)`` or ``(None, exc, lines)`` for a ``RuntimeError`` /
        ``ValueError`` of the parser; ``lines``: what it printed, one stripped line each.
        Other exceptions propagate (after stderr is restored).
    """
    sys.stderr.flush()
    with tempfile.TemporaryFile() as tmp:
        saved = os.dup(2)
        try:
            os.dup2(tmp.fileno(), 2)
            try:
                result, error = fn(), None
            except (RuntimeError, ValueError) as exc:  # the parser's own: reported by the caller
                result, error = None, exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", errors="replace")
    return result, error, [line.strip() for line in text.splitlines() if line.strip()]


def _parser_reason(error: BaseException, lines: list[str]) -> str:
    """The parser's first ``Error:`` line without its prefix, else the exception's first line."""
    for line in lines:
        if line.lower().startswith("error:"):
            return " ".join(line[len("error:"):].split())
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def build_model_quietly(path: str | Path, where: str) -> pin.Model:
    """``pin.buildModelFromUrdf(path)`` with urdfdom's stderr lines turned into the reason.

    Raises:
        RobotError: ``cannot parse <where>: <urdfdom's reason>``, one line.
    """
    model, error, lines = parser_messages(lambda: pin.buildModelFromUrdf(str(path)))
    if error is not None or model is None:
        raise RobotError(f"cannot parse {where}: "
                         f"{_parser_reason(error or RuntimeError('no model'), lines)}")
    return model


# -- the model as Pinocchio built it ----------------------------------------------------------

def mid_range_configuration(model: pin.Model) -> np.ndarray:
    """Mid-range of each joint with finite position limits, neutral elsewhere, ``(nq,)``.

    A continuous joint (``nq = 2, nv = 1``) and a joint without limits sit at neutral (angle 0).
    """
    q = pin.neutral(model)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for j in model.joints[1:]:
        if j.nq == 1 and j.nv == 1:
            i = j.idx_q
            if np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] < hi[i]:
                q[i] = 0.5 * (lo[i] + hi[i])
    return q


def unlimited_where_unset(model: pin.Model) -> None:
    """Read the limits a URDF leaves unset as no limit, in place.

    urdfdom reads a missing ``<limit>`` as 0: a 1-DOF joint with ``lower = upper`` gets
    ``±inf`` position limits, a velocity or effort limit ``<= 0`` becomes ``inf``.
    """
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for j in model.joints[1:]:
        if j.nq == 1 and lo[j.idx_q] >= hi[j.idx_q]:
            lo[j.idx_q], hi[j.idx_q] = -np.inf, np.inf
    model.lowerPositionLimit, model.upperPositionLimit = lo, hi
    vel, eff = model.velocityLimit.copy(), model.effortLimit.copy()
    vel[~(vel > 0)] = np.inf
    eff[~(eff > 0)] = np.inf
    model.velocityLimit, model.effortLimit = vel, eff


def effort_limits(robot: Robot) -> np.ndarray:
    """The URDF effort limits of ``robot``'s driven joints as the model holds them (N·m,
    ``(nv,)``, a copy; inf where none, :func:`unlimited_where_unset`)."""
    return np.asarray(robot.model.effortLimit, dtype=float)[:robot.nv].copy()


def reduce_model(full: pin.Model, locked: tuple[str, ...] | list[str], q_locked: np.ndarray,
                 geometry_models: list[pin.GeometryModel] | None = None):
    """``pin.buildReducedModel`` locking the joints named ``locked`` at ``q_locked`` (full ``nq``).

    A locked joint that shares its name with a link (so100's ``gripper``) is renamed in a copy
    first: Pinocchio looks frames up by name and refuses the ambiguity.
    Returns the reduced model, or ``(model, [geometry models])`` when ``geometry_models`` given.
    """
    frame_names = [f.name for f in full.frames if f.type != pin.FrameType.JOINT]
    clashing = [j for j in locked if j in frame_names]
    if clashing:
        full = pin.Model(full)
        for j in clashing:
            jid = full.getJointId(j)
            full.names[jid] = f"{j}#locked_joint"
            for i, f in enumerate(full.frames):
                if f.type == pin.FrameType.JOINT and f.name == j:
                    f.name = f"{j}#locked_joint"
                    full.frames[i] = f
    ids = [full.getJointId(j if j not in clashing else f"{j}#locked_joint") for j in locked]
    q = np.asarray(q_locked, dtype=float)
    if geometry_models is None:
        return pin.buildReducedModel(full, ids, q)
    return pin.buildReducedModel(full, geometry_models, ids, q)


def check_dynamics(model: pin.Model, q_home: np.ndarray, where: str) -> None:
    """Every body a joint moves has mass > 0, and ``M(q_home)`` is positive definite.

    Raises:
        RobotError: naming the joint (or the smallest eigenvalue of M).
    """
    for jid in range(1, model.njoints):
        mass = float(model.inertias[jid].mass)
        if not mass > 0:
            child = next((f.name for f in model.frames
                          if f.parentJoint == jid and f.type == pin.FrameType.BODY), "?")
            raise RobotError(f"{where}: joint {model.names[jid]!r} moves link {child!r} of mass "
                             f"{mass:g} kg; every moving link needs a mass > 0 (or lock the "
                             "joint: --joints lists the joints to drive)")
    data = model.createData()
    upper = pin.crba(model, data, np.asarray(q_home, dtype=float))
    m = np.triu(upper) + np.triu(upper, 1).T
    try:
        np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(m).min()
        raise RobotError(f"{where}: the mass matrix M(q) is not positive definite at the home "
                         f"configuration (smallest eigenvalue {eig:.3g}); a joint moves no "
                         "inertia") from None
