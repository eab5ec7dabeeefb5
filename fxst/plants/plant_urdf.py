"""The plant from a second URDF of the same kinematic tree (``Scenario.plant_urdf``).

``fxst run --plant-urdf PATH``.

The controller keeps the robot's URDF (its nominal model); the plant takes its inertials (and
its ``<dynamics>``, for ``--friction urdf``) from another file describing the same arm — one
identified on the real robot, say (``panda_identified``: :mod:`fxst.plants.identified`). The two
files must describe the same tree, checked joint by joint in the robot's file order
(:func:`check_same_tree`): the same joint names, types, parent and child links, axes and
origins (within :data:`ORIGIN_TOL_M` m and :data:`ROTATION_TOL` on the rotation matrix's
entries) and mimic relations; the first mismatch is one :class:`fxst.errors.ScenarioError`
naming it. Links' inertials, limits, meshes and anything else may differ. The plant model is
then built as the robot's was: the same joints locked at the same configuration
(:func:`fxst.robots.robot.reduce_model`), so with the robot's own URDF it is the nominal model bit
for bit.

``plant_urdf`` is a path to a ``.urdf`` file, or the name of a plant shipped in the project's
``robots/`` folder (``robots/NAME/urdf/NAME.urdf``: ``panda_identified``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.robots.robot import (
    Robot,
    build_model_quietly,
    check_dynamics,
    inspect_urdf,
    read_urdf_root,
    reduce_model,
    robots_dir,
    unlimited_where_unset,
)

__all__ = ["ORIGIN_TOL_M", "ROTATION_TOL", "AXIS_TOL", "shipped_plants", "plant_urdf_path",
           "canonical_plant_urdf", "check_same_tree", "load_plant_model"]

#: largest difference of a joint origin's translation between the two URDFs (m)
ORIGIN_TOL_M = 1e-6
#: largest difference of an entry of a joint origin's rotation matrix (rpy) between them
ROTATION_TOL = 1e-6
#: largest difference of an entry of a joint's unit axis between them
AXIS_TOL = 1e-6


def shipped_plants() -> tuple[str, ...]:
    """The plant URDFs shipped in ``robots/`` by name (``robots/NAME/urdf/NAME.urdf``)."""
    root = robots_dir()
    return tuple(sorted(p.stem for p in root.glob("*/urdf/*.urdf")
                        if p.stem == p.parent.parent.name))


def plant_urdf_path(spec: str) -> Path:
    """The URDF file ``spec`` names: a shipped plant's name or a path (made absolute).

    Raises:
        ScenarioError: neither a shipped plant nor an existing file.
    """
    text = str(spec).strip()
    if _is_name(text):
        path = robots_dir() / text / "urdf" / f"{text}.urdf"
        if path.is_file():
            return path
        raise ScenarioError(f"plant_urdf {spec!r} is neither a shipped plant ("
                            f"{', '.join(shipped_plants()) or 'none'}) nor a path to a .urdf "
                            "file")
    path = Path(text).expanduser()
    if not path.is_file():
        raise ScenarioError(f"plant_urdf {spec!r}: no such file (give a path to a .urdf file or "
                            f"a shipped plant: {', '.join(shipped_plants()) or 'none'})")
    return path.resolve()


def _is_name(text: str) -> bool:
    return bool(text) and "/" not in text and "\\" not in text \
        and not text.lower().endswith(".urdf")


def canonical_plant_urdf(spec: str) -> str:
    """``spec`` as a scenario keeps it: a shipped plant's name as given, a path made absolute
    (so a ``config.json`` reruns from any folder). ScenarioError as :func:`plant_urdf_path`."""
    path = plant_urdf_path(spec)
    return str(spec).strip() if _is_name(str(spec).strip()) else str(path)


def _numbers(el: ET.Element | None, attr: str, default: str, where: str) -> np.ndarray:
    text = el.get(attr, default) if el is not None else default
    try:
        vals = np.array([float(x) for x in text.split()], dtype=float)
    except ValueError:
        raise ScenarioError(f"{where}: {attr}={text!r} is not three numbers") from None
    if vals.shape != (3,) or not np.all(np.isfinite(vals)):
        raise ScenarioError(f"{where}: {attr}={text!r} is not three finite numbers")
    return vals


def _rotation(rpy: np.ndarray) -> np.ndarray:
    return np.asarray(pin.rpy.rpyToMatrix(float(rpy[0]), float(rpy[1]), float(rpy[2])))


def _joints(root: ET.Element) -> dict[str, ET.Element]:
    return {j.get("name", ""): j for j in root.findall("joint")}


def _link(j: ET.Element, tag: str) -> str:
    el = j.find(tag)
    return el.get("link", "") if el is not None else ""


def _mimic(j: ET.Element) -> tuple[str, str, str]:
    m = j.find("mimic")
    if m is None:
        return ("", "", "")
    return (m.get("joint", ""), m.get("multiplier", "1"), m.get("offset", "0"))


def check_same_tree(robot_urdf: str | Path, plant_urdf: str | Path) -> None:
    """ScenarioError naming the first joint where ``plant_urdf`` is not the same kinematic tree
    as ``robot_urdf``: a joint missing or extra, another type, parent or child link, mimic
    relation, an axis off by more than :data:`AXIS_TOL` (unit vectors), an origin off by more
    than :data:`ORIGIN_TOL_M` m or :data:`ROTATION_TOL` (rotation-matrix entries)."""
    where = f"plant_urdf {str(plant_urdf)!r}"
    mine, theirs = _joints(read_urdf_root(robot_urdf)), _joints(read_urdf_root(plant_urdf))
    for name, a in mine.items():
        b = theirs.get(name)
        if b is None:
            raise ScenarioError(f"{where} has no joint {name!r} (the robot's URDF has it): not "
                                "the same kinematic tree")
        pre = f"{where}: joint {name!r}"
        for what, x, y in (("type", a.get("type", ""), b.get("type", "")),
                           ("parent link", _link(a, "parent"), _link(b, "parent")),
                           ("child link", _link(a, "child"), _link(b, "child"))):
            if x != y:
                raise ScenarioError(f"{pre} has {what} {y!r}, the robot's URDF {x!r}")
        if _mimic(a) != _mimic(b):
            raise ScenarioError(f"{pre} has mimic {_mimic(b)}, the robot's URDF {_mimic(a)} "
                                "(joint, multiplier, offset)")
        oa, ob = a.find("origin"), b.find("origin")
        dx = _numbers(ob, "xyz", "0 0 0", pre) - _numbers(oa, "xyz", "0 0 0", pre)
        if np.abs(dx).max() > ORIGIN_TOL_M:
            raise ScenarioError(f"{pre}: origin xyz differs from the robot's URDF by "
                                f"{np.abs(dx).max():.3g} m (more than {ORIGIN_TOL_M:g} m)")
        dr = (_rotation(_numbers(ob, "rpy", "0 0 0", pre))
              - _rotation(_numbers(oa, "rpy", "0 0 0", pre)))
        if np.abs(dr).max() > ROTATION_TOL:
            raise ScenarioError(f"{pre}: origin rpy differs from the robot's URDF (rotation "
                                f"entries by {np.abs(dr).max():.3g}, more than {ROTATION_TOL:g})")
        if a.get("type") not in ("fixed", "floating", "planar"):
            ua = _numbers(a.find("axis"), "xyz", "1 0 0", pre)
            ub = _numbers(b.find("axis"), "xyz", "1 0 0", pre)
            na, nb = np.linalg.norm(ua), np.linalg.norm(ub)
            if not (na > 0 and nb > 0) or np.abs(ua / na - ub / nb).max() > AXIS_TOL:
                raise ScenarioError(f"{pre} has axis {ub.tolist()}, the robot's URDF "
                                    f"{ua.tolist()}")
    extra = [n for n in theirs if n not in mine]
    if extra:
        raise ScenarioError(f"{where} has joint {extra[0]!r}, which the robot's URDF does not "
                            "have: not the same kinematic tree")


def load_plant_model(robot: Robot, spec: str) -> pin.Model:
    """The plant's Pinocchio model from the URDF ``spec`` names (:func:`plant_urdf_path`):
    checked against ``robot``'s URDF (:func:`check_same_tree`), built, its limits read as
    ``robot``'s were, the same joints locked at ``robot.q_locked``; every moving link has a
    mass and ``M`` is positive definite at ``robot.home``.

    Raises:
        ScenarioError (or RobotError): the file cannot be used or is another tree.
    """
    path = plant_urdf_path(spec)
    where = f"plant_urdf {str(spec)!r}"
    inspect_urdf(path)  # XML, <robot>, the links' inertials (RobotError, one line)
    check_same_tree(robot.urdf_path, path)
    full = build_model_quietly(path, where)
    unlimited_where_unset(full)
    if robot.locked_joints:
        try:
            model = reduce_model(full, robot.locked_joints, np.asarray(robot.q_locked))
        except (RuntimeError, ValueError) as exc:  # a configuration of another size
            raise ScenarioError(f"{where}: cannot lock {', '.join(robot.locked_joints)} as the "
                                f"robot's model does: {exc}") from None
    else:
        model = full
    if tuple(model.names) != tuple(robot.model.names):
        raise ScenarioError(f"{where} gives the joints {list(model.names[1:])}, the robot "
                            f"{list(robot.model.names[1:])}")
    for jid in range(1, model.njoints):
        da = model.jointPlacements[jid].translation - robot.model.jointPlacements[jid].translation
        if not math.isfinite(float(np.abs(da).max())) or np.abs(da).max() > ORIGIN_TOL_M:
            raise ScenarioError(f"{where}: joint {model.names[jid]!r} is placed "
                                f"{np.abs(da).max():.3g} m away from the robot's")
    check_dynamics(model, robot.home, where)
    return model
