"""The robots available by name, and how a URDF becomes the arm the controllers drive.

By name: ``two_link`` (the paper's arm, ours, in ``robots/``) and the fixed-base arms shipped in
example-robot-data (ur3/ur5/ur10 and their joint-limited variants, panda, kinova, xarm7, z1,
so100, so101, the double pendulums, the TwoDofs arm, one arm of baxter, talos' left arm,
finger_edu). example-robot-data 6 has no Python module: its files are found from the installed
distribution's metadata, and its meshes resolve with ``package_dirs=[<its share folder>]``.
Listing (:func:`catalogue`) reads no URDF: the DOF of each entry is written here (a test checks
it against the built model). A name that is not in the catalogue is taken as a path to a URDF.

From a URDF to the driven arm (:func:`load_path`):

1. :func:`fxst.robots.robot.inspect_urdf` checks the file; a ``floating`` or ``planar`` joint (a
   floating-base robot) is refused, and so are wheels (a joint or child link named ``wheel`` or
   ``caster``: a mobile base) unless ``joints`` leaves them out.
2. Pinocchio builds the full model (fixed base); unset limits are read as no limit.
3. The home configuration: the SRDF's reference posture where example-robot-data has one, else
   mid-range of each joint's position limits (neutral where there are none). An SRDF angle
   outside its revolute joint's limits is wrapped by 2π into them (kinova's ``arm_up``), else
   replaced by mid-range.
4. Joints the controller should not drive are locked at the home configuration with
   ``pin.buildReducedModel``: ``joints`` lists the driven ones explicitly; by default mimic
   joints and gripper/finger joints (name matching :data:`GRIPPER_PATTERN`) are locked, unless
   that would lock every joint; a catalogue entry may list its own. A locked mimic joint sits at
   ``multiplier · q_master + offset``.
5. :func:`fxst.robots.robot.check_dynamics`: every moving body has mass, ``M`` positive definite.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numpy as np
import pinocchio as pin

from fxst.robots.robot import (
    Robot,
    RobotError,
    UrdfInfo,
    build_model_quietly,
    check_dynamics,
    inspect_urdf,
    mid_range_configuration,
    reduce_model,
    robots_dir,
    unlimited_where_unset,
)

__all__ = ["CatalogEntry", "ERD_ARMS", "NOT_ARMS", "GRIPPER_PATTERN", "catalogue",
           "available_robots", "find_entry", "erd_share", "erd_version", "load", "load_path",
           "auto_locked_joints", "load_robot", "load_urdf"]

ERD = "example-robot-data"

#: joint names locked by default (case-insensitive search): grippers and fingers
GRIPPER_PATTERN = re.compile(r"finger|gripper|claw|jaw|thumb|knuckle", re.IGNORECASE)
#: joint or child-link names that mark a mobile base
WHEEL_PATTERN = re.compile(r"wheel|caster", re.IGNORECASE)


@dataclass(frozen=True)
class CatalogEntry:
    """A robot loadable by name.

    Attributes:
        name: the short name (``fxst run --robot NAME``).
        urdf: the URDF, relative to the source's ``robots`` folder.
        dof: number of driven joints (``nv`` after locking).
        description: one line for ``fxst robots``.
        source: ``"fxst"`` (``robots/``) or ``"example-robot-data"``.
        srdf: SRDF relative to the same folder ("" if none), and ``posture``, the name of its
            ``group_state`` used as the home configuration.
        locked: joints locked by default; None: the automatic rule (gripper, finger, mimic).
    """

    name: str
    urdf: str
    dof: int
    description: str
    source: str = ERD
    srdf: str = ""
    posture: str = ""
    locked: tuple[str, ...] | None = None


def _baxter(side: str) -> CatalogEntry:
    other = "right" if side == "left" else "left"
    locked = ("head_pan",
              *(f"{s}_gripper_{f}_finger_joint" for s in "lr" for f in "lr"),
              *(f"{other}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")))
    return CatalogEntry(f"baxter_{side}_arm", "baxter_description/urdf/baxter.urdf", 7,
                        f"Rethink Baxter, {side} arm (head, other arm and grippers locked)",
                        locked=locked)


#: the fixed-base arms of example-robot-data 6 (names as its loaders call them where they exist)
ERD_ARMS: tuple[CatalogEntry, ...] = (
    CatalogEntry("ur3", "ur_description/urdf/ur3_robot.urdf", 6, "Universal Robots UR3"),
    CatalogEntry("ur5", "ur_description/urdf/ur5_robot.urdf", 6, "Universal Robots UR5"),
    CatalogEntry("ur10", "ur_description/urdf/ur10_robot.urdf", 6, "Universal Robots UR10"),
    CatalogEntry("ur3_limited", "ur_description/urdf/ur3_joint_limited_robot.urdf", 6,
                 "UR3, joint limits ±π"),
    CatalogEntry("ur5_limited", "ur_description/urdf/ur5_joint_limited_robot.urdf", 6,
                 "UR5, joint limits ±π"),
    CatalogEntry("ur10_limited", "ur_description/urdf/ur10_joint_limited_robot.urdf", 6,
                 "UR10, joint limits ±π"),
    CatalogEntry("panda", "panda_description/urdf/panda.urdf", 7,
                 "Franka Emika Panda (fingers locked)", srdf="panda_description/srdf/panda.srdf",
                 posture="default"),
    CatalogEntry("kinova", "kinova_description/robots/kinova.urdf", 6,
                 "Kinova Jaco j2s6s200 (3 continuous joints)",
                 srdf="kinova_description/srdf/kinova.srdf", posture="arm_up"),
    CatalogEntry("xarm7", "xarm_description/urdf/xarm7.urdf", 7, "UFactory xArm7",
                 srdf="xarm_description/srdf/xarm7.srdf", posture="home"),
    CatalogEntry("z1", "z1_description/urdf/z1.urdf", 6, "Unitree Z1 (gripper locked)",
                 srdf="z1_description/srdf/z1.srdf", posture="arm_up"),
    CatalogEntry("so100", "so_arm_description/urdf/so100.urdf", 5,
                 "SO-ARM100 (gripper locked)"),
    CatalogEntry("so101", "so_arm_description/urdf/so101.urdf", 5,
                 "SO-ARM101 (gripper locked)"),
    CatalogEntry("double_pendulum", "double_pendulum_description/urdf/double_pendulum.urdf", 2,
                 "double pendulum (no limits in the URDF)"),
    CatalogEntry("double_pendulum_continuous",
                 "double_pendulum_description/urdf/double_pendulum_continuous.urdf", 2,
                 "double pendulum, continuous joints (nq = 4, nv = 2)"),
    CatalogEntry("double_pendulum_simple",
                 "double_pendulum_description/urdf/double_pendulum_simple.urdf", 2,
                 "double pendulum, simple geometry"),
    CatalogEntry("asr_twodof", "asr_twodof_description/urdf/TwoDofs.urdf", 2,
                 "ASR TwoDofs planar arm"),
    _baxter("left"),
    _baxter("right"),
    CatalogEntry("talos_arm", "talos_data/robots/talos_left_arm.urdf", 6,
                 "PAL Talos left arm (gripper locked)"),
    CatalogEntry("finger_edu", "finger_edu_description/robots/finger_edu.urdf", 3,
                 "TriFinger finger_edu, one 3-DOF finger", locked=()),
)

_LEGGED = "a legged robot with a floating base"
_HUMANOID = "a humanoid with a floating base"
_FLYING = "a flying robot with a floating base"
_MOBILE = "a mobile robot (wheels)"
#: robots of example-robot-data that are not fixed-base arms, and why they are refused
NOT_ARMS: dict[str, str] = {
    **dict.fromkeys(("a1", "b1", "b1_z1", "go1", "go2", "anymal", "anymal_c", "anymal_kinova",
                     "hyq", "laikago", "solo", "solo8", "solo12", "bolt", "quadruped"), _LEGGED),
    **dict.fromkeys(("talos", "talos_box", "talos_full", "talos_full_box", "talos_legs", "icub",
                     "icub_reduced", "romeo", "simple_humanoid", "simple_humanoid_classical",
                     "g1", "alex", "alexander", "cassie", "human"), _HUMANOID),
    **dict.fromkeys(("hector", "iris", "borinot", "hextilt"), _FLYING),
    **dict.fromkeys(("tiago", "tiago_dual", "tiago_no_hand", "tiago_pro", "pr2", "centauro"),
                    _MOBILE),
    **dict.fromkeys(("allegro_right_hand", "allegro_left_hand"),
                    "a hand, not an arm (load its URDF by path with --joints to drive it)"),
}


@lru_cache(maxsize=1)
def erd_share() -> Path | None:
    """The ``share`` folder of the installed example-robot-data (holding
    ``example-robot-data/robots``), from the distribution's file list; None if not installed."""
    try:
        dist = distribution(ERD)
    except PackageNotFoundError:
        return None
    for f in dist.files or ():
        parts = f.parts
        for i in range(len(parts) - 2):
            if parts[i:i + 3] == ("share", ERD, "robots"):
                return Path(str(dist.locate_file(Path(*parts[:i + 1])))).resolve()
    return None


def erd_version() -> str:
    """The installed example-robot-data version ("" if none)."""
    try:
        return distribution(ERD).version
    except PackageNotFoundError:
        return ""


def _own_entries() -> tuple[CatalogEntry, ...]:
    """Our URDFs in ``robots/``: DOF counted from the XML's non-fixed joints (no model built)."""
    import xml.etree.ElementTree as ET

    root = robots_dir()
    out = []
    for p in sorted(root.glob("*/*.urdf")):
        joints = ET.parse(p).getroot().findall("joint")
        dof = sum(j.get("type") not in ("fixed", None) for j in joints)
        out.append(CatalogEntry(p.stem, f"{p.parent.name}/{p.name}", dof,
                                "the paper's arm (Table 1)" if p.stem == "two_link" else p.stem,
                                source="fxst"))
    return tuple(out)


def catalogue() -> tuple[CatalogEntry, ...]:
    """Every robot loadable by name: ours first, then example-robot-data's arms."""
    return _own_entries() + ERD_ARMS


def available_robots() -> dict[str, str]:
    """Names of the robots loadable by name, each with a one-line description of its source."""
    version = erd_version()
    return {e.name: (f"fxst robots/{e.urdf}" if e.source == "fxst"
                     else f"{ERD} {version or '(not installed)'}: {e.urdf}")
            for e in catalogue()}


def find_entry(name: str) -> CatalogEntry | None:
    """The catalogue entry called ``name``, or None."""
    return next((e for e in catalogue() if e.name == name), None)


def _arms_hint() -> str:
    return "arms that work: " + ", ".join(e.name for e in catalogue())


def _entry_files(entry: CatalogEntry) -> tuple[Path, Path | None, tuple[str, ...]]:
    """URDF path, SRDF path (or None) and package folders of a catalogue entry."""
    if entry.source == "fxst":
        urdf = robots_dir() / entry.urdf
        return urdf, None, (str(urdf.parent),)
    share = erd_share()
    if share is None:
        raise RobotError(f"robot {entry.name!r} comes from {ERD}, which is not installed "
                         f"(pip install '{ERD}>=6')")
    robots = share / ERD / "robots"
    urdf = robots / entry.urdf
    if not urdf.is_file():
        raise RobotError(f"robot {entry.name!r}: {ERD} {erd_version()} has no {entry.urdf} "
                         f"(fxst's catalogue is that of {ERD} 6)")
    srdf = robots / entry.srdf if entry.srdf else None
    return urdf, srdf, (str(share),)


def load(name_or_path: str, package_dirs: tuple[str, ...] = (),
         joints: tuple[str, ...] | None = None) -> Robot:
    """Load a robot by name, or by path when the string is not a catalogue name.

    Args:
        name_or_path: a catalogue name (``fxst robots``) or a URDF path.
        package_dirs: extra folders for ``package://`` meshes.
        joints: the joints to drive (the others are locked); None: the default choice.
    Raises:
        RobotError: unknown name (with the close matches), a robot that is not a fixed-base
            arm, a URDF that cannot be used, a package folder that does not exist, a joint
            named twice.
    """
    check_package_dirs(package_dirs)
    check_joint_names(joints)
    entry = find_entry(name_or_path)
    if entry is not None:
        urdf, srdf, dirs = _entry_files(entry)
        return load_path(urdf, name=entry.name, package_dirs=tuple(package_dirs) + dirs,
                         joints=joints, locked=entry.locked, srdf=srdf, posture=entry.posture)
    if name_or_path in NOT_ARMS:
        raise RobotError(f"robot {name_or_path!r} is {NOT_ARMS[name_or_path]}: fxst drives "
                         f"fixed-base arms only; {_arms_hint()}")
    p = Path(name_or_path)
    if p.suffix.lower() == ".urdf" or p.exists() or len(p.parts) > 1:
        return load_path(p, package_dirs=tuple(package_dirs), joints=joints)
    names = [e.name for e in catalogue()]
    close = difflib.get_close_matches(name_or_path, names, n=3, cutoff=0.5)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise RobotError(f"unknown robot {name_or_path!r}{hint}; known: {', '.join(names)}, "
                     "or a path to a .urdf file")


def check_package_dirs(package_dirs: tuple[str, ...] | list[str]) -> None:
    """Every folder given for meshes exists.

    Raises:
        RobotError: naming the first that is not a folder.
    """
    for d in package_dirs:
        if not str(d).strip() or not Path(d).is_dir():
            what = "is a file" if Path(d).is_file() else "does not exist"
            raise RobotError(f"--package-dir {str(d)!r} {what}; give a folder that holds the "
                             "meshes' packages")


def check_joint_names(joints: tuple[str, ...] | list[str] | None) -> None:
    """The joints to drive are named once each.

    Raises:
        RobotError: naming the joint given twice (or an empty name).
    """
    if joints is None:
        return
    seen: set[str] = set()
    for j in joints:
        if not isinstance(j, str) or not j.strip():
            raise RobotError(f"--joints {list(joints)!r} has an empty joint name")
        if j in seen:
            raise RobotError(f"--joints {','.join(joints)} names joint {j!r} twice; give each "
                             "joint to drive once")
        seen.add(j)


def auto_locked_joints(info: UrdfInfo, movable: list[str]) -> tuple[str, ...]:
    """The joints locked by default: mimic joints and gripper/finger joints, unless that would
    be every one of ``movable`` (then none)."""
    locked = []
    for name in movable:
        j = info.joint(name)
        if (j is not None and j.mimic) or GRIPPER_PATTERN.search(name):
            locked.append(name)
    return tuple(locked) if len(locked) < len(movable) else ()


def _is_revolute(jm: pin.JointModel) -> bool:
    """A 1-DOF revolute joint (RX, RY, RZ, RevoluteUnaligned; not a continuous one)."""
    return jm.nq == 1 and jm.shortname().startswith("JointModelR")


def _fit_into_limits(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Each 1-DOF revolute/prismatic coordinate inside its limits: wrapped by 2π when that
    brings a revolute angle inside, else mid-range."""
    q = q.copy()
    mid = mid_range_configuration(model)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for j in model.joints[1:]:
        if j.nq != 1:
            continue
        i = j.idx_q
        if lo[i] <= q[i] <= hi[i]:
            continue
        if _is_revolute(j):
            k = np.ceil((lo[i] - q[i]) / (2 * np.pi))
            wrapped = q[i] + 2 * np.pi * k
            if lo[i] <= wrapped <= hi[i]:
                q[i] = wrapped
                continue
        q[i] = mid[i]
    return q


def load_path(path: str | Path, name: str | None = None, package_dirs: tuple[str, ...] = (),
              joints: tuple[str, ...] | None = None, locked: tuple[str, ...] | None = None,
              srdf: Path | None = None, posture: str = "") -> Robot:
    """Build the driven arm from a URDF file (the steps of the module docstring).

    Args:
        path: the URDF file; its folder is searched for meshes after ``package_dirs``.
        name: the robot's name (default: the path as given).
        package_dirs: folders for ``package://`` and relative mesh URIs.
        joints: the joints to drive, all others locked; None: ``locked``, else the automatic
            rule.
        locked: the joints to lock when ``joints`` is None (None: automatic).
        srdf, posture: an SRDF and the name of its reference posture (the home configuration).
    """
    path = Path(path)
    where = f"robot {name!r}" if name else f"URDF {str(path)!r}"
    dirs = tuple(package_dirs) + (str(path.resolve().parent),)
    info = inspect_urdf(path, dirs)
    _check_fixed_base(info, where)
    full = build_model_quietly(path, where)
    unlimited_where_unset(full)
    movable = list(full.names[1:])
    if not movable:
        raise RobotError(f"{where} has no moving joint")
    if joints is not None:
        lock, driven = _lock_all_but(info, movable, joints, where)
    else:
        lock, driven = _lock_these(info, movable, locked, where)
    _check_no_wheels(info, driven, where)
    q_full = _home_configuration(full, srdf, posture)
    _follow_mimic_masters(full, info, lock, q_full)
    model = reduce_model(full, lock, q_full) if lock else full
    kept = [full.joints[full.getJointId(n)] for n in model.names[1:]]
    q_home = np.concatenate([q_full[j.idx_q:j.idx_q + j.nq] for j in kept])
    check_dynamics(model, q_home, where)
    return Robot(name=name or str(path), urdf_path=path.resolve(), model=model,
                 package_dirs=dirs, locked_joints=lock, q_locked=tuple(map(float, q_full)),
                 q_home=tuple(map(float, q_home)), missing_meshes=info.missing_meshes)


# -- load_path's steps ---------------------------------------------------------------------

def _check_fixed_base(info: UrdfInfo, where: str) -> None:
    """Refuse a ``floating`` or ``planar`` joint (a floating-base or mobile robot)."""
    floating = [j for j in info.joints if j.type in ("floating", "planar")]
    if floating:
        fj = floating[0]
        raise RobotError(f"{where} has a {fj.type} joint {fj.name!r}: a floating-base or mobile "
                         f"robot; fxst drives fixed-base arms only; {_arms_hint()}")


def _lock_all_but(info: UrdfInfo, movable: list[str], joints: tuple[str, ...],
                  where: str) -> tuple[tuple[str, ...], list[str]]:
    """The joints locked and driven when ``joints`` names the driven ones (each a movable
    joint of the URDF, named once)."""
    check_joint_names(joints)
    driven = list(joints)
    if not driven:
        raise RobotError(f"--joints is empty; {where} has joints {', '.join(movable)}")
    for j in driven:
        if j not in movable:
            ju = info.joint(j)
            why = (f"is a {ju.type} joint" if ju is not None else "does not exist")
            close = difflib.get_close_matches(j, movable, n=3, cutoff=0.5)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise RobotError(f"joint {j!r} {why} in {where}{hint}; joints that can be "
                             f"driven: {', '.join(movable)}")
    return tuple(j for j in movable if j not in driven), driven


def _lock_these(info: UrdfInfo, movable: list[str], locked: tuple[str, ...] | None,
                where: str) -> tuple[tuple[str, ...], list[str]]:
    """The joints locked (in model order) and driven: ``locked`` (a catalogue entry's), or
    the automatic rule (:func:`auto_locked_joints`) when None."""
    lock = tuple(locked) if locked is not None else auto_locked_joints(info, movable)
    unknown = [j for j in lock if j not in movable]
    if unknown:
        raise RobotError(f"{where}: the catalogue locks joint(s) {', '.join(unknown)}, "
                         "which the URDF does not have")
    lock = tuple(j for j in movable if j in lock)  # model order
    return lock, [j for j in movable if j not in lock]


def _check_no_wheels(info: UrdfInfo, driven: list[str], where: str) -> None:
    """Refuse driven wheel joints (a joint or child link named like :data:`WHEEL_PATTERN`)."""
    wheels = [j.name for j in info.joints if j.name in driven
              and (WHEEL_PATTERN.search(j.name) or WHEEL_PATTERN.search(j.child))]
    if wheels:
        raise RobotError(f"{where} has wheel joint(s) {', '.join(wheels)}: a mobile robot; fxst "
                         "drives fixed-base arms only (--joints lists the arm joints to drive, "
                         f"locking the wheels); {_arms_hint()}")


def _home_configuration(full: pin.Model, srdf: Path | None, posture: str) -> np.ndarray:
    """The full model's home configuration, shape ``(nq,)``: the SRDF's ``posture`` if given,
    else mid-range; fitted into the position limits (:func:`_fit_into_limits`)."""
    q_full = mid_range_configuration(full)
    if srdf is not None and posture:
        pin.loadReferenceConfigurations(full, str(srdf), False)
        if posture not in full.referenceConfigurations:
            raise RobotError(f"SRDF {str(srdf)!r} has no group_state {posture!r}")
        q_full = np.array(full.referenceConfigurations[posture], dtype=float)
    return _fit_into_limits(full, q_full)


def _follow_mimic_masters(full: pin.Model, info: UrdfInfo, lock: tuple[str, ...],
                          q_full: np.ndarray) -> None:
    """Set, in place in ``q_full``, each locked 1-DOF mimic joint at ``multiplier · q_master +
    offset`` of its (locked or driven) master, clipped into its limits."""
    for name_j in lock:
        uj = info.joint(name_j)
        if uj is None or not uj.mimic or not full.existJointName(uj.mimic):
            continue
        jm, mm = full.joints[full.getJointId(name_j)], full.joints[full.getJointId(uj.mimic)]
        if jm.nq == 1 and mm.nq == 1:
            i = jm.idx_q
            val = uj.mimic_multiplier * q_full[mm.idx_q] + uj.mimic_offset
            q_full[i] = np.clip(val, full.lowerPositionLimit[i], full.upperPositionLimit[i])


def load_urdf(path: str | Path, name: str | None = None,
              package_dirs: tuple[str, ...] | list[str] = (),
              joints: tuple[str, ...] | list[str] | None = None) -> Robot:
    """Build a :class:`Robot` from a URDF file (fixed base: the URDF's root is welded to the world).

    The URDF's folder is searched for relative mesh paths after ``package_dirs``. Gripper, finger
    and mimic joints are locked unless ``joints`` names the joints to drive
    (see :func:`fxst.robots.catalog.load`).

    Raises:
        RobotError: the file is missing, not a URDF, has a bad inertial, a floating base or
            wheels, or Pinocchio cannot parse it.
    """
    return load_path(path, name=name, package_dirs=tuple(package_dirs),
                             joints=tuple(joints) if joints is not None else None)


def load_robot(name_or_path: str | Path, package_dirs: tuple[str, ...] | list[str] = (),
               joints: tuple[str, ...] | list[str] | None = None) -> Robot:
    """Load a robot by catalogue name (``"two_link"``, ``"ur5"``, ...) or by URDF path.

    Args:
        name_or_path: a name from :func:`fxst.robots.catalog.available_robots` or a ``.urdf`` path.
        package_dirs: extra folders for ``package://`` mesh URIs.
        joints: the joints to drive (the others are locked); None: the catalogue's choice.
    """
    return load(str(name_or_path), package_dirs=tuple(package_dirs),
                        joints=tuple(joints) if joints is not None else None)
