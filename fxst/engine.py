"""The one engine entry: a resolved run and ``N`` initial states → the loop's parts → results.

:func:`run_batch` builds the parts of :mod:`fxst.loop.driver` from a
:class:`fxst.scenario.ResolvedRun` (nominal dynamics, plant, actuator, sensor, clock, recorder,
metrics) and runs them. A single run (:func:`fxst.simulate`) is a batch of one column; a sweep's
chunk (:func:`fxst.sweep.batch.simulate_batch`) and the reproduction's studies call the same entry.

Backends: ``"serial"`` (``pin.aba`` / ``pin.rnea`` per column), ``"pool"`` (Pinocchio's
``ModelPool`` batch calls), ``"auto"``: serial for ``N = 1``, pool for ``N > 1``. A column's
numbers are the same on either backend and in any batch (tested).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from fxst.clock import Clock
from fxst.controllers.base import Controller
from fxst.errors import ScenarioError
from fxst.loop.driver import ControllerGroups, LoopOutcome, LoopParts, OnTick, run_loop
from fxst.loop.recorder import RECORDED, Recorder, check_memory
from fxst.measures.metrics import Metrics
from fxst.measures.running_metrics import RunningMetrics
from fxst.plants.actuator import (
    Actuator,
    ActuatorStack,
    FirstOrderLag,
    Saturation,
    TorqueNoiseStage,
    TransportDelay,
)
from fxst.plants.joint_friction import JointFriction, NominalWithFriction
from fxst.plants.plant import PinocchioPlant, Plant, PlantParts, PlantStack
from fxst.plants.sensors import Sensor, SensorStack
from fxst.robots.dynamics import Dynamics, PoolDynamics
from fxst.scenario import ResolvedRun, Scenario
from fxst.threads import batch_threads

__all__ = ["EngineResult", "Backend", "run_batch", "BACKENDS"]

BACKENDS = ("auto", "serial", "pool")


@dataclass(frozen=True)
class Backend:
    """How a batch's dynamics are computed.

    Attributes:
        name: one of :data:`BACKENDS`: ``"serial"`` (``pin.aba`` / ``pin.rnea`` per column),
            ``"pool"`` (Pinocchio's ``ModelPool`` batch calls), ``"auto"`` (serial for
            ``N = 1``, pool for ``N > 1``).
        threads: OpenMP threads of the pool backend (None: the cores not busy with other
            work, at most one per 128 columns: :func:`fxst.threads.batch_threads`).
    """

    name: str = "auto"
    threads: int | None = None


@dataclass(frozen=True)
class EngineResult:
    """``N`` runs of one resolved scenario.

    Attributes:
        metrics: per column, accumulated online at every control tick (NaN for a failed run).
        failure: per column, ``""`` or why it failed; ``t_fail_s`` ``(N,)`` when (s, NaN if not).
        failure_kind: per column, ``""`` or one of :data:`fxst.loop.failures.FAILURE_KINDS`.
        e0: initial tracking error ``q0 ⊖ q_ref(0)`` (rad), ``(N, nv)``.
        t: recorded times (s), ``(K,)``; ``arrays`` the recorded signals ``(K, n, N)`` (see
            :data:`fxst.loop.recorder.RECORDED`), both empty when nothing was recorded.
        saturated_s: ``(nv, N)`` time each joint was clipped (s), None without saturation.
    """

    metrics: tuple[Metrics, ...]
    failure: tuple[str, ...]
    t_fail_s: np.ndarray
    e0: np.ndarray
    t: np.ndarray
    arrays: dict[str, np.ndarray]
    saturated_s: np.ndarray | None
    failure_kind: tuple[str, ...]


def run_batch(run: ResolvedRun, *, x0: np.ndarray | None = None, v0: np.ndarray | None = None,
              controller: Controller | ControllerGroups | None = None,
              record_every: int | None = None,
              on_tick: OnTick | None = None, backend: Backend | None = None,
              plants: Sequence[tuple[ResolvedRun, int]] | None = None,
              controllers: Sequence[tuple[ResolvedRun, Sequence[int]]] | None = None,
              record_signals: tuple[str, ...] = RECORDED) -> EngineResult:
    """Simulate ``run`` from ``N`` initial states in lock-step.

    Args:
        run: the resolved scenario (robot, controller, gains, plant, clock).
        x0: initial tangent coordinates at neutral (rad), ``(nv, N)`` or ``(nv,)``; default the
            scenario's. A square ``(nv, nv)`` array is ``(nv, N)``: one column per run.
        v0: initial velocities (rad/s), ``(nv, N)``, ``(nv, 1)`` or ``(nv,)``; default the
            scenario's.
        controller: a controller instance to use instead of the scenario's (tests, baselines,
            gains per column), or several, each on its columns
            (:class:`fxst.loop.driver.ControllerGroups`: a tuning's studies in one batch).
        record_every: keep every k-th control tick of the trajectory (None: keep none).
        record_signals: the signals kept (:data:`fxst.loop.recorder.RECORDED`, the default:
            every one; those not kept are not computed).
        on_tick: called at every control tick as ``on_tick(k, t, e, u)`` (``(nv, N)`` each).
        backend: how the dynamics are computed (:class:`Backend`; None: ``Backend()``, the
            ``"auto"`` backend).
        plants: the plant of each block of consecutive columns, as ``(run, columns)`` pairs
            whose columns sum to ``N`` (None: ``run``'s plant for every column). Each block's
            plant, actuator and sensor are built from its own run
            (:data:`fxst.sweep.batch.PLANT_FIELDS`, ``ACTUATOR_FIELDS`` and ``SENSOR_FIELDS``:
            every other part of the loop is ``run``'s), over its columns only
            (:class:`fxst.plants.plant.PlantStack`, :class:`fxst.plants.actuator.ActuatorStack`,
            :class:`fxst.plants.sensors.SensorStack`): a column's numbers are those of its
            block's run alone.
        controllers: the controller of each group of columns, as ``(run, columns)`` pairs
            whose columns are every column once, each group increasing (None: ``run``'s
            controller for every column). Each group's controller is built from its own run
            (its ``controller`` and ``gains``; every other part of the loop is ``run``'s) and
            called on its columns only (:class:`fxst.loop.driver.ControllerGroups`): a column's
            numbers are those of its group's run alone.

    Raises:
        ScenarioError: a bad backend, an initial state of another shape (e.g. ``(N, nv)``), a
            record that cannot fit in memory, or both ``controller`` and ``controllers``.
    """
    s, robot = run.scenario, run.robot
    x0, v0 = _initial_states(run, x0, v0)
    n_runs = x0.shape[1]
    backend = Backend() if backend is None else backend
    if backend.name not in BACKENDS:
        raise ScenarioError(f"backend {backend.name!r} is not one of {', '.join(BACKENDS)}")
    clock = Clock(s.dt_s, run.steps_per_period, run.n_ticks)
    check_memory(clock.n_ticks, record_every, robot.model.nq, robot.nv, n_runs,
                 clock.control_period, signals=record_signals)
    use_pool = backend.name == "pool" or (backend.name == "auto" and n_runs > 1)
    threads = backend.threads
    if use_pool and threads is None:
        threads = batch_threads(n_runs)  # the cores free now, one per 128 columns at most
    nominal = _nominal(run, use_pool, threads)
    q0 = nominal.integrate(np.repeat(pin.neutral(robot.model)[:, None], n_runs, axis=1), x0)
    plant = _batch_plant(run, plants, clock, use_pool, threads or 1, q0)
    actuator, saturation = _batch_actuator(run, plants, clock)
    sensor = _batch_sensor(run, plants, nominal)
    recorder = Recorder(robot.model.nq, robot.nv, n_runs, clock.n_ticks, record_every,
                        record_signals)
    metrics = RunningMetrics(robot.nv, n_runs, s.duration_s, s.convergence_tol_rad,
                             s.accuracy_window_fraction)
    parts = LoopParts(nominal=nominal, controller=_batch_controller(run, controller, controllers),
                      plant=plant, actuator=actuator, sensor=sensor, reference=run.reference,
                      clock=clock, recorder=recorder, metrics=metrics)
    out = run_loop(parts, q0, v0, v_max=s.v_max_rad_s, on_tick=on_tick,
                   effort_limit_Nm=None if saturation is None else saturation.limit[:, 0])
    return _result(run, parts, out)


def _batch_controller(run: ResolvedRun, controller: Controller | ControllerGroups | None,
                      controllers: Sequence[tuple[ResolvedRun, Sequence[int]]] | None
                      ) -> Controller | ControllerGroups:
    """The batch's controller: ``controller``, ``run``'s, or one of each group's run on its
    columns (ScenarioError when both ``controller`` and ``controllers`` are given)."""
    if controllers is None:
        return controller or run.make_controller()
    if controller is not None:
        raise ScenarioError("run_batch takes a controller instance or controller groups, "
                            "not both")
    if len(controllers) == 1:
        return controllers[0][0].make_controller()
    return ControllerGroups(tuple(r.make_controller() for r, _ in controllers),
                            tuple(tuple(int(j) for j in cols) for _, cols in controllers))


def _initial_states(run: ResolvedRun, x0: np.ndarray | None, v0: np.ndarray | None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, v0)`` as ``(nv, N)`` columns (rad, rad/s; None: the scenario's), ``v0``
    broadcast to ``x0``'s ``N``; ScenarioError for another shape (:func:`_columns`)."""
    nv = run.robot.nv
    x0 = _columns("x0", run.x0 if x0 is None else x0, nv, None)
    n_runs = x0.shape[1]
    v0 = np.array(np.broadcast_to(_columns("v0", run.v0 if v0 is None else v0, nv, n_runs),
                                  (nv, n_runs)))
    return x0, v0


def _nominal(run: ResolvedRun, pool: bool, threads: int | None) -> Dynamics:
    """The controller's model: the robot's, through a ``ModelPool`` of ``threads`` when
    ``pool``, with the plant's joint friction when the scenario says the controller knows it
    (``nominal_friction``)."""
    model = run.robot.model
    nominal: Dynamics = PoolDynamics(model, threads) if pool else Dynamics(model)
    friction = run.joint_friction
    if run.scenario.nominal_friction and friction is not None:
        nominal = NominalWithFriction(nominal, friction)  # type: ignore[assignment]
    return nominal


def _batch_plant(run: ResolvedRun, plants: Sequence[tuple[ResolvedRun, int]] | None,
                 clock: Clock, pool: bool, threads: int, q0: np.ndarray) -> Plant:
    """The batch's plant from the initial configurations ``q0`` ``(nq, N)``: ``run``'s (or the
    one block's), or a stack of the blocks' (:func:`_stack`)."""
    n_runs = q0.shape[1]
    if plants is None or len(plants) == 1:
        return _plant(run if plants is None else plants[0][0], clock, n_runs, pool, threads,
                      run.joint_friction, q0)
    return _stack(plants, clock, n_runs, pool, threads, q0)


def _batch_actuator(run: ResolvedRun, plants: Sequence[tuple[ResolvedRun, int]] | None,
                    clock: Clock) -> tuple[Actuator, Saturation | None]:
    """The batch's actuator and ``run``'s saturation stage (:func:`_actuator`): a stack of the
    blocks' when they differ (ScenarioError when they cannot share a loop)."""
    actuator, saturation = _actuator(run, clock)
    if plants is not None and len({_actuator_key(r.scenario) for r, _ in plants}) > 1:
        try:
            actuator = ActuatorStack([_actuator(r, clock)[0] for r, _ in plants],
                                     [c for _, c in plants])
        except ValueError as exc:
            raise ScenarioError(f"the blocks of this batch cannot share a loop: {exc}") from None
    return actuator, saturation


def _sensor(s: Scenario, nominal: Dynamics) -> Sensor | None:
    """The scenario's sensor on the controller's model (None: it sees the true state)."""
    return Sensor(s.sensors, nominal) if s.sensors is not None and not s.sensors.is_ideal \
        else None


def _batch_sensor(run: ResolvedRun, plants: Sequence[tuple[ResolvedRun, int]] | None,
                  nominal: Dynamics) -> Sensor | SensorStack | None:
    """The batch's sensor: ``run``'s, or a stack of the blocks' when they differ
    (:data:`fxst.sweep.batch.SENSOR_FIELDS`)."""
    if plants is None or len({repr(r.scenario.sensors) for r, _ in plants}) == 1:
        return _sensor(run.scenario, nominal)
    return SensorStack([_sensor(r.scenario, nominal) for r, _ in plants],
                       [int(c) for _, c in plants])


def _result(run: ResolvedRun, parts: LoopParts, out: LoopOutcome) -> EngineResult:
    """The batch's :class:`EngineResult` from the loop's outcome and its parts (the metrics
    of a failed run undefined)."""
    s, nv = run.scenario, run.robot.nv
    sat = parts.actuator.saturated_s()
    per_run = []
    for j, failed in enumerate(out.failed):
        if failed:
            per_run.append(Metrics.undefined(nv, s.convergence_tol_rad,
                                             s.accuracy_window_fraction, sat is not None))
        else:
            per_run.append(parts.metrics.metrics(j, sat[:, j] if sat is not None else None))
    return EngineResult(tuple(per_run), out.failed, out.t_fail, out.e0.T.copy(),
                        parts.recorder.t, parts.recorder.arrays(), sat, out.kinds)


def _columns(name: str, value: np.ndarray | tuple[float, ...], nv: int,
             n_runs: int | None) -> np.ndarray:
    """``value`` as ``(nv, N)`` columns: given as ``(nv, N)``, or ``(nv,)`` for one column;
    ``n_runs`` (the batch's ``N``, known for ``v0``) also allows ``(nv, 1)``. A square ``(nv,
    nv)`` array is taken as ``(nv, N)``: columns are states. ScenarioError for another shape."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 1 and a.shape[0] == nv:
        return a.reshape(nv, 1)
    if a.ndim == 2 and a.shape[0] == nv and a.shape[1] >= 1 and (
            n_runs is None or a.shape[1] in (1, n_runs)):
        return a
    cols = f"({nv}, N)" if n_runs is None else f"({nv}, {n_runs}), ({nv}, 1)"
    hint = (f"; a ({a.shape[0]}, {nv}) array holds one state per row: pass its transpose"
            if a.ndim == 2 and a.shape[1] == nv else "")
    raise ScenarioError(f"{name} has shape {a.shape}; accepted: {cols} (one column per run) "
                        f"or ({nv},){hint}")


def _actuator_key(s: Scenario) -> tuple:
    """What an actuator is made of (runs with equal keys have equal actuators)."""
    noise = s.torque_noise.to_dict() if s.torque_noise is not None else None
    return (s.actuator_delay_ticks, s.actuator_bandwidth_hz, repr(noise))


def _actuator(run: ResolvedRun, clock: Clock) -> tuple[Actuator, Saturation | None]:
    """The run's actuator (delay -> lag -> torque noise -> saturation, :mod:`fxst.plants.actuator`)
    and its saturation stage (None: the run does not saturate)."""
    s = run.scenario
    saturation = (Saturation(run.effort_limit, clock.n_ticks)
                  if run.effort_limit is not None else None)
    stages: list = []
    if s.actuator_delay_ticks:
        stages.append(TransportDelay(s.actuator_delay_ticks))
    if s.actuator_bandwidth_hz is not None:
        stages.append(FirstOrderLag(s.actuator_bandwidth_hz))
    if s.torque_noise is not None and not s.torque_noise.is_zero:  # ladders (task L)
        stages.append(TorqueNoiseStage(s.torque_noise))
    if saturation is not None:
        stages.append(saturation)
    return Actuator(stages), saturation


def _stack(plants: Sequence[tuple[ResolvedRun, int]], clock: Clock, n_runs: int, pool: bool,
           threads: int, q0: np.ndarray) -> Plant:
    """A :class:`fxst.plants.plant.PlantStack` of each block's plant (with its own friction and
    armature) over its columns of ``q0`` ``(nq, N)``; ScenarioError when the blocks' columns do
    not sum to ``N``."""
    counts = [int(c) for _, c in plants]
    if sum(counts) != n_runs or min(counts) < 1:
        raise ScenarioError(f"plants cover {sum(counts)} columns in blocks {counts}; the batch "
                            f"has {n_runs} (each block >= 1 column)")
    built: list[Plant] = []
    lo = 0
    for r, c in plants:
        built.append(_plant(r, clock, c, pool, threads, r.joint_friction,
                            np.ascontiguousarray(q0[:, lo:lo + c])))
        lo += c
    return PlantStack(built, counts)


def _plant(run: ResolvedRun, clock: Clock, n_runs: int, pool: bool, threads: int,
           friction: JointFriction | None, q0: np.ndarray) -> Plant:
    """The scenario's plant (``Scenario.plant``) with its friction, armature and payload; its
    RK4 stiffness check at the initial configurations ``q0`` ``(nq, N)``."""
    s = run.scenario
    assert s.perturbation is not None and s.disturbance is not None
    armature = run.armature_kgm2
    if s.plant == "pinocchio":
        external = None
        if s.push is not None:  # a force pulse at the end-effector: Jᵀ F (fxst.families.push)
            from fxst.families.push import PushTorque

            external = PushTorque(run.robot.model, s.push)
        parts = PlantParts(s.perturbation, s.disturbance, friction=friction,
                           armature_kgm2=armature, payload=s.payload, external=external)
        return PinocchioPlant(run.plant_base_model, parts, clock, n_runs=n_runs, pool=pool,
                              threads=threads, q0=q0)
    from fxst.plants.mujoco_plant import MujocoPlant

    parts = PlantParts(s.perturbation, s.disturbance, friction=friction,
                       armature_kgm2=armature, payload=s.payload)
    return MujocoPlant(run.robot, parts, clock, n_runs=n_runs,
                       native=s.plant == "mujoco-native", q0=q0, model=run.plant_base_model)
