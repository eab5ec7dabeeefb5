"""A scenario: everything that defines one closed-loop run, serialisable to ``config.json``.

Fields left ``None`` take the robot's defaults in :func:`resolve`; for ``two_link`` these are the
paper's section 5.1 (Table 1 perturbation and disturbance, ``xd = [sin 3t, cos 3t]``,
``x0 = [1.5, 0.2]``, ``v0 = [0.1, 0.1]``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import pinocchio as pin

from fxst.clock import control_ticks, steps_per_period
from fxst.controllers.base import default_params, get_controller, set_params
from fxst.controllers.plugins import canonical_spec
from fxst.errors import ScenarioError
from fxst.families.push import Push
from fxst.families.registry import AnyReference, reference_from_dict
from fxst.loop.recorder import check_memory
from fxst.plants import disturbance as dist_mod
from fxst.plants import perturbation as pert_mod
from fxst.plants.actuator import TorqueNoise
from fxst.plants.disturbance import Disturbance
from fxst.plants.joint_friction import (
    DEFAULT_V_SMOOTH_RAD_S,
    JointFriction,
    armature_from_spec,
    check_rk4_step,
    friction_from_spec,
    with_armature,
)
from fxst.plants.payload import Payload
from fxst.plants.perturbation import Perturbation
from fxst.plants.plant_urdf import canonical_plant_urdf, load_plant_model
from fxst.plants.sensors import SensorModel
from fxst.reference import section51
from fxst.robots import joint_limits
from fxst.robots.catalog import load_robot
from fxst.robots.robot import Robot

__all__ = ["Scenario", "ScenarioError", "ResolvedRun", "resolve", "robot_defaults", "PLANTS"]

#: the plants a scenario can name: Pinocchio's ABA, MuJoCo's forward dynamics under the loop's
#: RK4, MuJoCo's own integrator (exact Coulomb friction); see ``docs/plants.md``
PLANTS = ("pinocchio", "mujoco", "mujoco-native")



@dataclass(frozen=True)
class Scenario:
    """One run. Times in s; ``x0`` in rad (tangent coordinates at neutral), ``v0`` in rad/s.

    ``control_period_s``: the control period, a whole multiple of ``dt_s`` (``None``: equal to
    ``dt_s``, the same rule as ``fxst sweep``). ``saturate``: clip the applied torque at the
    URDF's effort limits (the time spent saturated
    is reported in the metrics). ``sensors``: what the controller measures (encoder
    quantisation, noise); ``None`` is the true state. ``joints``: the joints to drive, the
    others locked (``None``: the catalogue's choice, see :mod:`fxst.robots.catalog`).

    The plant's own parts (``docs/plants.md``; the controller's nominal model knows none of them,
    except the friction with ``nominal_friction``): ``friction`` a spec of
    :func:`fxst.plants.joint_friction.friction_from_spec` (``none``, ``urdf``, ``urdf*K``, ``B,F``,
    ``gaz2019``) with
    the Coulomb smoothing velocity ``friction_v_smooth_rad_s``; ``armature`` (``none``, or
    kg·m² for every joint or one per joint joined by ``/``); ``payload``
    (:class:`fxst.plants.payload.Payload`); the actuator's ``actuator_delay_ticks`` (whole control
    ticks) and ``actuator_bandwidth_hz`` (a first-order lag, ``None``: none); ``torque_noise``
    (:class:`fxst.plants.actuator.TorqueNoise`: multiplicative and additive white noise on the
    applied torque, ``None``: none); ``plant``, one of :data:`PLANTS`; ``plant_urdf``: the plant's
    inertials (and ``<dynamics>``) from a second URDF of the same kinematic tree, a path or a
    plant shipped in ``robots/`` (``panda_identified``; :mod:`fxst.plants.plant_urdf`), ``None``:
    the robot's URDF.
    """

    robot: str = "two_link"
    joints: tuple[str, ...] | None = None
    controller: str = "fixtc"
    gains: dict[str, Any] = field(default_factory=dict)
    x0: tuple[float, ...] | None = None
    v0: tuple[float, ...] | None = None
    duration_s: float = 5.0
    dt_s: float = 1e-4
    control_period_s: float | None = None
    perturbation: Perturbation | None = None
    disturbance: Disturbance | None = None
    reference: AnyReference | None = None
    package_dirs: tuple[str, ...] = ()
    convergence_tol_rad: float = 1e-3
    accuracy_window_fraction: float = 0.2
    v_max_rad_s: float = 1e4
    record_every: int = 1
    saturate: bool = False
    sensors: SensorModel | None = None
    friction: str = "none"
    friction_v_smooth_rad_s: float = DEFAULT_V_SMOOTH_RAD_S
    armature: str = "none"
    payload: Payload | None = None
    actuator_delay_ticks: int = 0
    actuator_bandwidth_hz: float | None = None
    torque_noise: TorqueNoise | None = None
    plant: str = "pinocchio"
    nominal_friction: bool = False
    plant_urdf: str | None = None
    push: Push | None = None

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` applied."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (perturbation, disturbance, reference as nested dicts)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for k in ("perturbation", "disturbance", "reference"):
            d[k] = d[k].to_dict() if d[k] is not None else None
        d["sensors"] = dataclasses.asdict(self.sensors) if self.sensors is not None else None
        d["payload"] = self.payload.to_dict() if self.payload is not None else None
        d["torque_noise"] = (self.torque_noise.to_dict() if self.torque_noise is not None
                             else None)
        for k in ("x0", "v0", "package_dirs", "joints"):
            d[k] = list(d[k]) if d[k] is not None else None
        d["gains"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.gains.items()}
        if self.push is None:
            del d["push"]  # a run without a push keeps the config.json it had before pushes
        else:
            d["push"] = self.push.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Scenario:
        """Inverse of :meth:`to_dict` (unknown keys are refused)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ScenarioError(f"unknown scenario key(s) {', '.join(sorted(unknown))}; "
                                f"accepted: {', '.join(sorted(names))}")
        kw = dict(d)
        for k, typ in (("perturbation", Perturbation), ("disturbance", Disturbance)):
            if kw.get(k) is not None:
                kw[k] = typ.from_dict(kw[k])
        if kw.get("reference") is not None:
            kw["reference"] = reference_from_dict(kw["reference"])  # by its "kind"
        if kw.get("push") is not None:
            kw["push"] = Push.from_dict(kw["push"])
        for k in ("x0", "v0", "package_dirs", "joints"):
            if kw.get(k) is not None:
                kw[k] = tuple(kw[k])
        if kw.get("sensors") is not None:
            kw["sensors"] = SensorModel(**kw["sensors"])
        if kw.get("payload") is not None:
            kw["payload"] = Payload.from_dict(kw["payload"])
        if kw.get("torque_noise") is not None:
            kw["torque_noise"] = TorqueNoise.from_dict(kw["torque_noise"])
        if "gains" in kw:
            kw["gains"] = {k: tuple(v) if isinstance(v, list) else v
                           for k, v in kw["gains"].items()}
        return cls(**kw)


def robot_defaults(robot: Robot) -> dict[str, Any]:
    """Default ``x0, v0, reference, perturbation, disturbance`` for a robot.

    ``two_link``: the paper's section 5.1. Any other arm (:mod:`fxst.robots.joint_limits`):
    per-joint sinusoids around the home configuration (the SRDF posture, else mid-range), amplitude
    and frequency inside the URDF's position and velocity limits; ``x0`` 0.2 rad (0.01 m) off the
    reference, ``v0 = 0``; every link's mass and inertia ×(1 + 0.05 sin t)
    (:func:`fxst.plants.perturbation.sinusoidal`); no disturbance.
    """
    if robot.name == "two_link" and robot.nv == 2:
        return {"x0": (1.5, 0.2), "v0": (0.1, 0.1), "reference": section51(),
                "perturbation": pert_mod.table1(), "disturbance": dist_mod.table1()}
    reference = joint_limits.default_reference(robot.model, robot.home)
    theta_ref0 = reference(0.0)[0]
    x0 = theta_ref0 + joint_limits.default_initial_offset(robot.model, robot.home)
    return {
        "x0": tuple(float(x) for x in x0), "v0": tuple([0.0] * robot.nv),
        "reference": reference,
        "perturbation": pert_mod.sinusoidal(robot.joint_names, 0.05),
        "disturbance": dist_mod.zero(robot.nv),
    }


def _vector(name: str, value: tuple[float, ...], nv: int) -> tuple[float, ...]:
    vals = tuple(float(x) for x in value)
    if len(vals) != nv:
        raise ScenarioError(f"{name} has {len(vals)} values {list(vals)}; the robot has {nv} "
                            f"joints, so give {nv} comma-separated values")
    if not all(math.isfinite(x) for x in vals):
        raise ScenarioError(f"{name}={list(vals)} must be finite numbers")
    return vals


@dataclass(frozen=True)
class ResolvedRun:
    """A scenario checked once and completed: what the engine takes.

    Attributes:
        scenario: every field filled in (no ``None`` left but ``sensors``), checked.
        robot: the loaded robot (its nominal Pinocchio model is the controller's).
        controller_cls: the controller class (built-in, entry point or plug-in).
        params: the controller's parsed ``Params`` (its defaults with ``scenario.gains``).
        steps_per_period: plant steps per control period ``m`` (``T_c = m dt``).
        n_ticks: control periods in the horizon (``duration = n_ticks T_c``).
        x0, v0, reference, perturbation, disturbance, control_period_s: the scenario's
            fields, filled in (typed without ``None``).
        plant_model: the plant's model from ``scenario.plant_urdf`` (None: the robot's).
    """

    scenario: Scenario
    robot: Robot
    controller_cls: type
    params: Any
    steps_per_period: int
    n_ticks: int
    x0: tuple[float, ...]
    v0: tuple[float, ...]
    reference: AnyReference
    perturbation: Perturbation
    disturbance: Disturbance
    control_period_s: float
    plant_model: pin.Model | None = None

    @property
    def plant_base_model(self) -> pin.Model:
        """The model the plant starts from (before perturbation, payload, armature): the
        ``plant_urdf``'s, else the robot's nominal model."""
        return self.plant_model if self.plant_model is not None else self.robot.model

    def make_controller(self) -> Any:
        """A fresh controller instance with the resolved gains."""
        from fxst.controllers.base import ControllerBase

        if isinstance(self.controller_cls, type) and issubclass(self.controller_cls,
                                                                ControllerBase):
            return self.controller_cls(self.params)
        return self.controller_cls(**self.scenario.gains)

    @property
    def joint_friction(self) -> JointFriction | None:
        """The plant's joint friction (None: none), from ``scenario.friction``."""
        return friction_from_spec(self.scenario.friction, self.plant_base_model,
                                  v_smooth_rad_s=self.scenario.friction_v_smooth_rad_s)

    @property
    def armature_kgm2(self) -> np.ndarray | None:
        """The plant's rotor inertia per joint ``(nv,)`` (kg·m²; None: none)."""
        return armature_from_spec(self.scenario.armature, self.robot.nv)

    @property
    def effort_limit(self) -> tuple[float, ...] | None:
        """The URDF effort limits (N·m) when the scenario saturates, else ``None``."""
        if not self.scenario.saturate:
            return None
        return tuple(float(x) for x in self.robot.model.effortLimit)


T = TypeVar("T")


def _given(value: T | None) -> T:
    """A field that :func:`resolve` has filled in (never ``None`` there)."""
    assert value is not None
    return value


def resolve(scenario: Scenario, robot: Robot | None = None, *, check_record: bool = False
            ) -> ResolvedRun:
    """Load the robot, fill in defaults and check every value, once.

    ``check_record``: also refuse a ``record_every`` whose trajectory cannot fit in memory
    (:func:`fxst.loop.recorder.check_memory`), for a single run that records it
    (:func:`fxst.simulate`, ``fxst run``); batches record per their own setting, which the engine
    checks.

    Raises:
        ScenarioError (or RobotError / ControllerError, all :class:`fxst.errors.FxstError`):
        a bad value.
    """
    robot = robot or load_robot(scenario.robot, scenario.package_dirs, scenario.joints)
    defaults = robot_defaults(robot)
    changes: dict[str, Any] = {k: defaults[k] for k in defaults if getattr(scenario, k) is None}
    s = scenario.replace(**changes)
    nv = robot.nv
    x0, v0 = _vector("x0", _given(s.x0), nv), _vector("v0", _given(s.v0), nv)
    s = s.replace(x0=x0, v0=v0)
    cls = get_controller(s.controller)
    s = s.replace(controller=canonical_spec(s.controller))  # a plug-in file's absolute path
    params = set_params(default_params(cls), s.gains)  # validates names and values
    period = s.dt_s if s.control_period_s is None else s.control_period_s
    s = s.replace(control_period_s=period)
    for name in ("duration_s", "dt_s", "control_period_s"):
        val = getattr(s, name)
        if isinstance(val, bool) or not (isinstance(val, (int, float)) and math.isfinite(val)
                                         and val > 0):
            raise ScenarioError(f"{name}={val!r} must be a positive number of seconds")
    m = steps_per_period(s.dt_s, period)
    n_ticks = control_ticks(s.duration_s, period)
    if isinstance(s.record_every, bool) or not isinstance(s.record_every, int) \
            or s.record_every < 1:
        raise ScenarioError(f"record_every={s.record_every!r} must be an integer >= 1")
    plant_model = None
    if s.plant_urdf is not None:
        if not isinstance(s.plant_urdf, str) or not s.plant_urdf.strip():
            raise ScenarioError(f"plant_urdf={s.plant_urdf!r} must be a path to a .urdf file or "
                                "a shipped plant's name")
        plant_model = load_plant_model(robot, s.plant_urdf)
        s = s.replace(plant_urdf=canonical_plant_urdf(s.plant_urdf))
    _check_plant_parts(s, robot, plant_model if plant_model is not None else robot.model)
    if check_record:
        check_memory(n_ticks, s.record_every, robot.model.nq, nv, 1, period,
                     option="record_every (fxst run --record-every)")
    reference = s.reference
    assert reference is not None
    return ResolvedRun(s, robot, cls, params, m, n_ticks, x0, v0, reference,
                       _given(s.perturbation), _given(s.disturbance), float(period), plant_model)


def _check_plant_parts(s: Scenario, robot: Robot, plant_model: pin.Model) -> None:
    """ScenarioError (MissingExtraError for MuJoCo) on a plant part that cannot be used."""
    from fxst.plants.actuator import FirstOrderLag, TransportDelay

    if s.plant not in PLANTS:
        raise ScenarioError(f"unknown plant {s.plant!r}; accepted: {', '.join(PLANTS)}")
    if s.plant != "pinocchio":
        from fxst.plants.mujoco_plant import check_compiles, import_mujoco

        import_mujoco()
        check_compiles(robot)
    friction = friction_from_spec(s.friction, plant_model,
                                  v_smooth_rad_s=s.friction_v_smooth_rad_s)
    armature = armature_from_spec(s.armature, robot.nv)
    if s.nominal_friction and friction is None:
        raise ScenarioError("nominal_friction (--nominal-friction) needs a friction "
                            "(--friction); the scenario has none")
    if friction is not None and friction.has_sigmoid and s.plant == "mujoco-native":
        raise ScenarioError(f"friction {s.friction!r} (a sigmoid law) cannot be MuJoCo's "
                            "native damping and friction loss; use plant pinocchio or mujoco")
    if friction is not None and s.plant != "mujoco-native":
        model = with_armature(plant_model, armature) if armature is not None else plant_model
        check_rk4_step(model, robot.home, friction, s.dt_s, f"robot {robot.name!r}")
    if s.payload is not None:
        s.payload.frame_name(robot.model)  # an unknown frame, no end-effector: ScenarioError
    if s.push is not None:
        if not isinstance(s.push, Push):
            raise ScenarioError(f"push {s.push!r} must be a Push (impulse_Ns, direction, t0_s, "
                                "duration_s, frame) or None")
        if s.plant != "pinocchio":
            raise ScenarioError(f"a push acts through the Pinocchio plant only; plant "
                                f"{s.plant!r} does not take one (accepted: pinocchio)")
        s.push.frame_name(robot.model)

    TransportDelay(s.actuator_delay_ticks)
    if s.actuator_bandwidth_hz is not None:
        FirstOrderLag(s.actuator_bandwidth_hz)
    if s.torque_noise is not None and not isinstance(s.torque_noise, TorqueNoise):
        raise ScenarioError(f"torque_noise {s.torque_noise!r} must be a TorqueNoise "
                            "(multiplicative, additive_Nm, seed) or None")
