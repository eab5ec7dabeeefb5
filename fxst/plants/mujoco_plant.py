"""MuJoCo as an independent plant: the same URDF compiled by MuJoCo, its forward dynamics in
place of Pinocchio's ABA, or its own integrator (with exact, set-valued Coulomb friction).

Needs the ``mujoco`` package (the extra ``fxst[mujoco]``); it is imported inside the functions
here only, and its absence is a :class:`fxst.errors.MissingExtraError` naming the extra.

What the compiled model gets, set explicitly (MuJoCo's URDF import would otherwise bring its own):

- **Geometry**: none. ``<visual>`` and ``<collision>`` are dropped before MuJoCo reads the URDF
  (``MjModel.from_xml_path`` fails on example-robot-data's ``package://`` paths and kinova's
  ``.dae`` meshes, and the dynamics do not need them); so there are no contacts.
- **Locked joints** (``Robot.locked_joints``): turned into fixed joints at the configuration
  where fxst locked them (the joint's origin rotated, or shifted, by its value), and the static
  bodies fused (``fusestatic``) — the same bodies as Pinocchio's reduced model.
- **Inertials**: copied from a Pinocchio model (:meth:`MujocoModel.set_inertials`), the plant's
  — so a perturbation or a payload applied there is applied here. MuJoCo keeps a body's
  inertia as principal moments ``body_inertia`` in the frame ``body_iquat`` at ``body_ipos``:
  each joint's ``pin.Inertia`` (expressed in its joint frame, which is the MuJoCo body frame of
  the URDF import) is diagonalised into those.
- **Joint dynamics**: damping, friction loss and armature zero (MuJoCo imports the URDF's
  ``<dynamics>``; fxst's plant applies them only when asked), joint limits off (URDF limits
  become constraint forces in MuJoCo; fxst's Pinocchio plant has none), gravity Pinocchio's.

Joints are mapped by name onto fxst's order; a continuous joint is ``(cos θ, sin θ)`` in
Pinocchio and the angle ``θ`` in MuJoCo. Torques go in through ``data.qfrc_applied``
(example-robot-data's URDFs define no actuators).

Two uses: :meth:`MujocoModel.aba` is ``qacc = f(q, v, τ)`` from ``mj_forward`` with every
constraint disabled, for the loop's own RK4 (``--plant mujoco``); :meth:`MujocoModel.step`
advances ``(q, v)`` with MuJoCo's own integrator at its timestep, constraints on, joint
friction as ``dof_damping`` and ``dof_frictionloss`` (``--plant mujoco-native``), MuJoCo's
auto-reset off: a column whose state goes bad comes back as NaN (``docs/plants.md``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.errors import MissingExtraError, RobotError
from fxst.plants.integrator import Accel, RK4Plant, rk4_zoh
from fxst.plants.joint_friction import with_armature
from fxst.plants.plant import (
    PlantParts,
    PlantSchedule,
    check_friction_step,
    plant_inertials,
    staged_accel,
)
from fxst.robots.dynamics import Dynamics
from fxst.robots.robot import Robot

__all__ = ["import_mujoco", "urdf_for_mujoco", "check_compiles", "MujocoModel", "MujocoPlant",
           "NATIVE_INTEGRATOR", "FRICTION_SOLIMP"]

#: MuJoCo's integrator in the native mode (``mjINT_IMPLICITFAST``: damping implicit)
NATIVE_INTEGRATOR = "implicitfast"
#: ``dof_solimp`` of the friction loss in the native mode (MuJoCo's ``solimpfriction``)
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)


def import_mujoco() -> Any:
    """The ``mujoco`` module, or MissingExtraError naming the extra to install."""
    try:
        import mujoco
    except ImportError:
        raise MissingExtraError("the MuJoCo plant needs the 'mujoco' package: pip install "
                                "'fxst[mujoco]'") from None
    return mujoco


def _floats(text: str | None, n: int = 3) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.zeros(n)


def _locked_values(robot: Robot) -> dict[str, float]:
    """Each locked 1-DOF joint's value (rad or m) in the configuration fxst locked it at."""
    if not robot.locked_joints:
        return {}
    full = pin.buildModelFromUrdf(str(robot.urdf_path))
    q = np.asarray(robot.q_locked)
    out = {}
    for name in robot.locked_joints:
        j = full.joints[full.getJointId(name)]
        i = j.idx_q
        out[name] = float(math.atan2(q[i + 1], q[i]) if j.nq == 2 else q[i])
    return out


def urdf_for_mujoco(robot: Robot) -> str:
    """The robot's URDF as MuJoCo should read it (module docstring): no geometry, its locked
    joints fixed at their locked values, a ``<mujoco><compiler>`` element; as text."""
    root = ET.parse(robot.urdf_path).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for tag in ("mujoco", "gazebo", "transmission"):
        for el in root.findall(tag):
            root.remove(el)
    locked = _locked_values(robot)
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        if name not in locked:
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz, rpy = _floats(origin.get("xyz")), _floats(origin.get("rpy"))
        axis_el = joint.find("axis")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else "1 0 0")
        axis = axis / np.linalg.norm(axis)
        rot = pin.rpy.rpyToMatrix(*rpy)
        value = locked[name]
        if joint.get("type") == "prismatic":
            xyz = xyz + rot @ axis * value
        else:
            rot = rot @ pin.AngleAxis(value, axis).matrix()
        origin.set("xyz", " ".join(f"{x:.17g}" for x in xyz))
        origin.set("rpy", " ".join(f"{x:.17g}" for x in pin.rpy.matrixToRpy(rot)))
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
            for el in joint.findall(tag):
                joint.remove(el)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", fusestatic="true", discardvisual="true", strippath="false")
    return ET.tostring(root, encoding="unicode")


_COMPILED: dict[tuple, str] = {}


def check_compiles(robot: Robot) -> None:
    """RobotError (MuJoCo's reason, one line) when MuJoCo cannot compile the robot; the answer
    is remembered per URDF and locked configuration (a sweep resolves many scenarios)."""
    key = (str(robot.urdf_path), robot.locked_joints, robot.q_locked, robot.joint_names)
    if key not in _COMPILED:
        try:
            MujocoModel(robot)
            _COMPILED[key] = ""
        except RobotError as exc:
            _COMPILED[key] = str(exc)
    if _COMPILED[key]:
        raise RobotError(_COMPILED[key])


def _compile(mujoco: Any, robot: Robot) -> Any:
    """The robot's ``MjModel`` from :func:`urdf_for_mujoco`; RobotError with MuJoCo's reason
    (its first line) when it cannot compile."""
    try:
        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(robot))
        return spec.compile()
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(f"MuJoCo cannot compile robot {robot.name!r}: {first}") from None


class MujocoModel:
    """A robot compiled by MuJoCo, its joints in fxst's order (module docstring).

    Args:
        robot: the fxst robot (its URDF, locked joints and nominal model).
        inertials: the Pinocchio model whose link inertials MuJoCo gets (default the robot's
            nominal model); :meth:`set_inertials` copies them again after a change.
        armature_kgm2: rotor inertia per joint ``(nv,)`` (kg·m²), default zero.
        damping_Nms_rad, frictionloss_Nm: MuJoCo's ``dof_damping`` and ``dof_frictionloss``
            per joint ``(nv,)``, default zero; they act in :meth:`step` (the native mode)
            only: :meth:`aba` has every constraint disabled and ignores them.
        timestep_s: MuJoCo's timestep for :meth:`step` (s).
    Raises:
        MissingExtraError: mujoco is not installed.
        RobotError: MuJoCo cannot compile the URDF (its reason), or a joint it does not map.
    """

    def __init__(self, robot: Robot, *, inertials: pin.Model | None = None,
                 armature_kgm2: np.ndarray | None = None,
                 damping_Nms_rad: np.ndarray | None = None,
                 frictionloss_Nm: np.ndarray | None = None, timestep_s: float = 1e-3) -> None:
        mujoco = import_mujoco()
        self.mujoco = mujoco
        self.robot = robot
        pmodel = robot.model
        self.nv = pmodel.nv
        self.model = _compile(mujoco, robot)
        m = self.model
        self.data = mujoco.MjData(m)
        self._map_joints(pmodel)
        self._set_joint_dynamics(armature_kgm2, damping_Nms_rad, frictionloss_Nm, timestep_s)
        self._set_options(pmodel, timestep_s)
        self._const_data = mujoco.MjData(m)  # mj_setConst's scratch
        self._bad_state = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                                 mujoco.mjtWarning.mjWARN_BADQVEL,
                                                 mujoco.mjtWarning.mjWARN_BADQACC))
        self._clear_compiled_inertials()
        self.set_inertials(inertials if inertials is not None else pmodel)
        self._all_flags = int(m.opt.disableflags)
        self._datas: list = []
        self._warnings: list[np.ndarray] = []
        self._warned: list[int] = []
        self._idx_cos = np.array([pmodel.joints[j].idx_q for j in range(1, pmodel.njoints)])
        self._euclidean = pmodel.nq == pmodel.nv
        order = np.arange(self.nv)
        self._identity = bool(np.array_equal(self.qpos_adr, order)
                              and np.array_equal(self.dof_adr, order) and m.nq == self.nv)

    def _map_joints(self, pmodel: pin.Model) -> None:
        """Map MuJoCo's joints by name onto fxst's (Pinocchio's) order: :attr:`qpos_adr`,
        :attr:`dof_adr` ``(nv,)``, :attr:`angle` (Pinocchio's ``(cos, sin)`` joints) and
        :attr:`body_of_joint`; RobotError for a joint MuJoCo lacks, one it cannot map, or one
        fxst does not drive."""
        mujoco, m, robot = self.mujoco, self.model, self.robot
        self.qpos_adr = np.zeros(self.nv, dtype=int)
        self.dof_adr = np.zeros(self.nv, dtype=int)
        self.angle = np.zeros(self.nv, dtype=bool)  # Pinocchio's (cos, sin) joints
        self.body_of_joint: dict[int, int] = {}
        mapped = set()
        one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        for jid in range(1, pmodel.njoints):
            name = pmodel.names[jid]
            mj_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mj_id < 0:
                raise RobotError(f"MuJoCo's model of robot {robot.name!r} has no joint {name!r}")
            jm = pmodel.joints[jid]
            if jm.nv != 1 or int(m.jnt_type[mj_id]) not in one_dof:
                raise RobotError(f"joint {name!r} of robot {robot.name!r}: the MuJoCo plant "
                                 "maps 1-DOF revolute and prismatic joints only")
            self.qpos_adr[jm.idx_v] = m.jnt_qposadr[mj_id]
            self.dof_adr[jm.idx_v] = m.jnt_dofadr[mj_id]
            self.angle[jm.idx_v] = jm.nq == 2
            self.body_of_joint[jid] = int(m.jnt_bodyid[mj_id])
            mapped.add(mj_id)
        if m.njnt != len(mapped) or m.nv != self.nv:
            extra = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)
                     if i not in mapped]
            raise RobotError(f"MuJoCo's model of robot {robot.name!r} has joints fxst does not "
                             f"drive: {', '.join(map(str, extra))}")

    def _set_joint_dynamics(self, armature_kgm2: np.ndarray | None,
                            damping_Nms_rad: np.ndarray | None,
                            frictionloss_Nm: np.ndarray | None, timestep_s: float) -> None:
        """Joint limits off; armature (kg·m²), damping (N·m·s/rad) and friction loss (N·m) the
        given ones, ``(nv,)`` each (None: zero); the friction loss's soft constraint as hard as
        the timestep ``timestep_s`` (s) allows."""
        m = self.model
        m.jnt_limited[:] = 0
        m.dof_armature[:] = 0.0
        m.dof_damping[:] = 0.0
        m.dof_frictionloss[:] = 0.0
        for arr, val in ((m.dof_armature, armature_kgm2), (m.dof_damping, damping_Nms_rad),
                         (m.dof_frictionloss, frictionloss_Nm)):
            if val is not None:
                arr[self.dof_adr] = np.asarray(val, dtype=float).reshape(self.nv)
        # friction loss as hard as MuJoCo's soft constraints allow: time constant 2 timesteps,
        # impedance 0.9999 (a joint held below f_c creeps at ~1e-7 rad/s, not ~1e-3 with the
        # defaults 0.02 s, 0.9-0.95)
        m.dof_solref[:] = (2.0 * float(timestep_s), 1.0)
        m.dof_solimp[:] = FRICTION_SOLIMP

    def _set_options(self, pmodel: pin.Model, timestep_s: float) -> None:
        """Pinocchio's gravity, the timestep ``timestep_s`` (s), the native integrator; no
        contacts and no auto-reset."""
        mujoco, m = self.mujoco, self.model
        m.opt.gravity[:] = pmodel.gravity.linear
        m.opt.timestep = float(timestep_s)
        m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{NATIVE_INTEGRATOR.upper()}")
        # no contacts; no silent reset of an MjData whose state went bad (step() fails it)
        m.opt.disableflags |= (int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
                               | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET))

    def _clear_compiled_inertials(self) -> None:
        """No mass on a body without a mapped joint, and none of the compiler's shortcuts that
        assume the inertials it saw (before :meth:`set_inertials`)."""
        m = self.model
        # bodies without a mapped joint (the world, static bodies fusestatic kept) carry no mass
        moving = set(self.body_of_joint.values())
        for b in range(m.nbody):
            if b not in moving:
                m.body_mass[b] = 0.0
                m.body_inertia[b] = 0.0
        # the compiler's shortcuts assume the inertials it saw: COM at the body origin
        # (body_sameframe), a diagonal mass matrix (body_simple, dof_simplenum); off
        m.body_sameframe[:] = 0
        m.body_simple[:] = 0
        m.dof_simplenum[:] = 0

    def set_inertials(self, model: pin.Model, joint_ids: tuple[int, ...] | None = None) -> None:
        """Copy the link inertials of the Pinocchio ``model`` (joints ``joint_ids``, default
        all) into MuJoCo's bodies: mass, COM, principal moments and their frame; then
        ``mj_setConst`` (the constants the compiler derived from the inertials, e.g.
        ``dof_invweight0``, which scales the friction-loss constraint: as if MuJoCo had
        compiled the model with them)."""
        m, mujoco = self.model, self.mujoco
        ids = list(self.body_of_joint if joint_ids is None else joint_ids)
        bodies = [self.body_of_joint[jid] for jid in ids]
        inertias = [model.inertias[jid] for jid in ids]
        # every body's principal moments and axes at once (LAPACK per matrix, as one by one)
        moments, axes = np.linalg.eigh(np.array([i.inertia for i in inertias]))
        axes[np.linalg.det(axes) < 0, :, 2] *= -1.0  # right-handed
        quat = np.zeros(4)
        for b, inertia, moment, axis in zip(bodies, inertias, moments, axes, strict=True):
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(axis).ravel())
            m.body_mass[b] = inertia.mass
            m.body_ipos[b] = inertia.lever
            m.body_iquat[b] = quat
            m.body_inertia[b] = moment
        mujoco.mj_setConst(m, self._const_data)

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's ``qpos`` of fxst configurations: ``(nv,)`` of one ``q`` ``(nq,)``, or
        ``(nv, N)`` of ``(nq, N)`` columns (an angle from each ``(cos, sin)`` joint, elementwise:
        a column gets the same bits alone or among others)."""
        if self._euclidean:
            return q
        idx = self._idx_cos
        cos = q[idx]
        sin = q[np.minimum(idx + 1, q.shape[0] - 1)]
        angle = self.angle if q.ndim == 1 else self.angle[:, None]
        return np.where(angle, np.arctan2(sin, cos), cos)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``qacc = f(q, v, τ)`` from ``mj_forward`` with every constraint disabled, in rad/s²,
        ``(nv, N)`` for ``q`` ``(nq, N)``, ``v`` and ``τ`` (N·m) ``(nv, N)``."""
        mujoco, m, d = self.mujoco, self.model, self.data
        m.opt.disableflags = self._all_flags | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        out = np.empty((self.nv, tau.shape[1]))
        forward, qpos = mujoco.mj_forward, self.qpos
        if self._identity:  # MuJoCo's coordinates are fxst's, in the same order
            dq, dv, df, da = d.qpos, d.qvel, d.qfrc_applied, d.qacc
            pos = qpos(q)
            for j in range(tau.shape[1]):
                dq[:] = pos[:, j]
                dv[:] = v[:, j]
                df[:] = tau[:, j]
                forward(m, d)
                out[:, j] = da
            return out
        pos = qpos(q)  # every column's angles at once
        qpos_adr, dof_adr = self.qpos_adr, self.dof_adr
        for j in range(tau.shape[1]):
            d.qpos[qpos_adr] = pos[:, j]
            d.qvel[dof_adr] = v[:, j]
            d.qfrc_applied[dof_adr] = tau[:, j]
            forward(m, d)
            out[:, j] = d.qacc[dof_adr]
        return out

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n_steps: int = 1
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n_steps`` MuJoCo timesteps with ``τ`` held (N·m), MuJoCo's own integrator
        and constraints on (friction loss): the new ``(q, v)``, shapes as given. Each column has
        its own ``MjData`` (its solver's warm start), so a column's result does not depend on
        the others.

        A column whose state MuJoCo finds bad during the steps (a ``mjWARN_BADQPOS``,
        ``mjWARN_BADQVEL`` or ``mjWARN_BADQACC`` warning: NaN, infinite or above ``mjMAXVAL``,
        e.g. from a NaN or huge torque) comes back as NaN, which the loop fails as diverged;
        its ``MjData`` is reset for the next call. (MuJoCo's own auto-reset, which would put
        the arm back at ``qpos0`` and go on, is disabled.)"""
        mujoco, m = self.mujoco, self.model
        m.opt.disableflags = self._all_flags
        n = tau.shape[1]
        if len(self._datas) != n:
            self._datas = [mujoco.MjData(m) for _ in range(n)]
            self._warnings = [d.warning.number for d in self._datas]  # live views, (mjNWARNING,)
            self._warned = [0] * n  # bad-state warnings seen per column
        q_out, v_out = np.empty_like(q, dtype=float), np.empty_like(v, dtype=float)
        pos, vel, acc = self._bad_state
        warnings, warned = self._warnings, self._warned
        mj_step, same = mujoco.mj_step, self._identity and self._euclidean
        qpos_adr, dof_adr = self.qpos_adr, self.dof_adr
        if not same:  # the joint map: every column's angles in, at once, and out after
            pos_in = self.qpos(q)
            th_out = np.zeros((self.nv, n))
        bad = []
        for j, d in enumerate(self._datas):
            if same:  # MuJoCo's coordinates are fxst's: the columns as they are
                d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q[:, j], v[:, j], tau[:, j]
            else:
                d.qpos[qpos_adr] = pos_in[:, j]
                d.qvel[dof_adr] = v[:, j]
                d.qfrc_applied[dof_adr] = tau[:, j]
            for _ in range(n_steps):
                mj_step(m, d)
            counts = warnings[j]
            seen = int(counts[pos] + counts[vel] + counts[acc])
            if seen != warned[j]:
                bad.append(j)
                kept = counts.copy()
                mujoco.mj_resetData(m, d)
                counts[:] = kept  # MuJoCo prints a warning the first time only
                warned[j] = seen
                continue
            if same:
                q_out[:, j], v_out[:, j] = d.qpos, d.qvel
                continue
            th_out[:, j] = d.qpos[qpos_adr]
            v_out[:, j] = d.qvel[dof_adr]
        if not same:
            idx, angle = self._idx_cos, self.angle
            q_out[idx] = np.where(angle[:, None], np.cos(th_out), th_out)
            q_out[idx[angle] + 1] = np.sin(th_out[angle])
        if bad:
            q_out[:, bad] = np.nan
            v_out[:, bad] = np.nan
        return q_out, v_out


class MujocoPlant:
    """A :class:`fxst.plants.plant.Plant` simulated by MuJoCo (``--plant mujoco`` /
    ``mujoco-native``).

    The same parts as :class:`fxst.plants.plant.PinocchioPlant`, over the same
    :class:`fxst.plants.plant.PlantSchedule` — perturbed inertials (copied into MuJoCo's bodies at
    each stage where they change), ``d(t)``, friction, armature, payload — with MuJoCo in place of
    Pinocchio's ABA:

    - ``native=False`` (``mujoco``): the loop's RK4 under the zero-order hold on MuJoCo's
      forward dynamics, friction the smooth ``τ_f(v)`` added to the torque: with no friction it
      is Pinocchio's plant computed by another library (equal to ~1e-12 over a run).
    - ``native=True`` (``mujoco-native``): MuJoCo's own integrator (``implicitfast``) at the plant
      step ``dt``, ``d`` and the inertials taken at each step's start, viscous friction as
      ``dof_damping`` (implicit) and Coulomb friction as ``dof_frictionloss`` (a constraint:
      exact stick–slip). :meth:`accel` (the loop's ``η`` record) is then MuJoCo's forward
      dynamics with the damping but without the friction loss (a constraint force). A column
      MuJoCo finds unstable (:meth:`MujocoModel.step`) comes back as NaN: the loop fails it.

    Args:
        robot: the fxst robot; its nominal model is the base of the plant's inertials.
        parts: what the plant adds to the model (:class:`fxst.plants.plant.PlantParts`; no
            ``external`` torque: ValueError).
        clock: the run's clock (stage times).
        n_runs: columns ``N``.
        native: MuJoCo's own integrator (see above).
        q0: as :class:`fxst.plants.plant.PinocchioPlant` (the RK4 stiffness check only without
            ``native``).
        model: the Pinocchio model the plant's inertials start from, of ``robot``'s kinematic
            tree (``--plant-urdf``; None: ``robot.model``).

    Attributes:
        stage_accel: the :data:`fxst.plants.integrator.Accel` that :meth:`accel` calls and the RK4
        of
            ``native=False`` integrates.
    """

    def __init__(self, robot: Robot, parts: PlantParts, clock: Clock, *, n_runs: int,
                 native: bool = False, q0: np.ndarray | None = None,
                 model: pin.Model | None = None) -> None:
        if parts.external is not None:
            raise ValueError("the MuJoCo plant takes no external torque (the Pinocchio plant's)")
        model = robot.model if model is None else model
        self.nq, self.nv, self.clock, self.native = model.nq, model.nv, clock, native
        self.friction = parts.acting_friction
        armature_kgm2 = parts.armature_kgm2
        # the armature goes to MuJoCo's dof_armature; on the Pinocchio copy for the check only
        inertial_model, inertials = plant_inertials(
            with_armature(model, armature_kgm2) if armature_kgm2 is not None else model,
            parts.perturbation, parts.payload)
        if self.friction is not None and q0 is not None and not native:
            check_friction_step(inertial_model, inertials, self.friction, q0, clock.dt)
        if inertials is not None:
            inertials.at(0.0)
        fr = self.friction if native else None
        self.mujoco_model = MujocoModel(
            robot, inertials=inertial_model, armature_kgm2=armature_kgm2,
            damping_Nms_rad=None if fr is None else np.asarray(fr.viscous_Nms_rad),
            frictionloss_Nm=None if fr is None else np.asarray(fr.coulomb_Nm),
            timestep_s=clock.dt)
        sync = None
        if inertials is not None:
            mm, ids = self.mujoco_model, inertials.joint_ids

            def sync() -> None:
                mm.set_inertials(inertial_model, ids)
        self.schedule = PlantSchedule(clock, parts.disturbance, self.nv, inertials, sync)
        self._dynamics = Dynamics(model)  # q ⊕ dv
        self.stage_accel: Accel = staged_accel(
            self.schedule, self.mujoco_model.aba, None if native else self.friction)
        self._rk4 = RK4Plant(self.stage_accel, self.integrate, clock.dt)

    def accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True acceleration (rad/s², ``(nv, N)``) at stage ``h`` under the applied ``tau``."""
        return self.stage_accel(h, q, v, tau)

    def first_accel(self, h: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray
                    ) -> np.ndarray | None:
        """:meth:`accel` for the RK4 of ``native=False``; None with MuJoCo's own integrator,
        which reuses none."""
        return None if self.native else self.stage_accel(h, q, v, tau)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """``q ⊕ dv`` (``pin.integrate``), ``(nq, N)``."""
        return self._dynamics.integrate(q, dv)

    def advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h0: int, m: int,
                a_first: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``m`` plant steps from stage ``h0`` under the held torque ``u`` (N·m)."""
        if not self.native:
            return rk4_zoh(self._rk4, q, v, u, h0, m, a_first)
        schedule, stage, step = self.schedule, self.schedule.stage, self.mujoco_model.step
        for j in range(m):
            i = stage(h0 + 2 * j)
            q, v = step(q, v, u + schedule.d[i], 1)
        return q, v
