"""The batched engine on scenarios: ``N`` runs that differ only in their initial state, their
plant (:data:`PLANT_FIELDS`), actuator (:data:`ACTUATOR_FIELDS`, when saturated), sensor
(:data:`SENSOR_FIELDS`) and controller (:data:`CONTROLLER_FIELDS`), in lock-step
through one call of :func:`fxst.engine.run_batch` (plant and nominal dynamics through
Pinocchio's ``ModelPool`` batch calls; consecutive runs of one plant share it, each plant on its
own columns: :class:`fxst.plants.plant.PlantStack`; each controller is called on its own
columns: :class:`fxst.loop.driver.ControllerGroups`), with metrics accumulated online.

:func:`simulate_batch` is to a batch what :func:`fxst.simulate` is to one run: each column's
metrics are those ``simulate`` gives for the same scenario, bit for bit (tested), whatever
else is in the batch. :func:`split_result` cuts a batch's result into those of consecutive
blocks of its runs (the bench's chunks simulated as one batch).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fxst.controllers.registry import is_plugin
from fxst.engine import Backend, run_batch
from fxst.errors import ScenarioError
from fxst.loop.recorder import RECORDED
from fxst.measures.metrics import Metrics
from fxst.robots.robot import Robot
from fxst.scenario import ResolvedRun, Scenario, resolve

__all__ = ["BatchResult", "simulate_batch", "batch_key", "loop_key", "plant_key",
           "controller_key", "controller_columns", "PLANT_FIELDS", "ACTUATOR_FIELDS",
           "SENSOR_FIELDS", "CONTROLLER_FIELDS", "split_result"]

#: The scenario fields that only the plant reads: runs differing in them (and in ``x0``,
#: ``v0``) still share one loop (one controller, actuator, sensor and clock). The friction
#: fields are the plant's only without ``nominal_friction`` (else the controller's model has it);
#: ``push`` is the plant's external torque (:class:`fxst.families.push.PushTorque`); ``plant``
#: the library that simulates it (a MuJoCo block of :class:`fxst.plants.plant.PlantStack`).
PLANT_FIELDS = ("perturbation", "disturbance", "payload", "armature", "friction",
                "friction_v_smooth_rad_s", "push", "plant")
_FRICTION_FIELDS = ("friction", "friction_v_smooth_rad_s")
#: The fields of the actuator before its saturation: runs of a saturated loop differing in them
#: share the loop too (each block of runs its own actuator,
#: :class:`fxst.plants.actuator.ActuatorStack`).
ACTUATOR_FIELDS = ("actuator_delay_ticks", "actuator_bandwidth_hz", "torque_noise")
#: The fields of the measurement: runs differing in them share the loop too, each block of runs
#: measured by its own sensor (:class:`fxst.plants.sensors.SensorStack`).
SENSOR_FIELDS = ("sensors",)
#: The fields of the controller: runs of fxst's own controllers differing in them share a loop
#: too, each controller on its own columns. A plug-in
#: (:func:`fxst.controllers.registry.is_plugin`) shares a loop only with runs of itself: it runs
#: in a child process of its own.
CONTROLLER_FIELDS = ("controller", "gains")


@dataclass(frozen=True)
class BatchResult:
    """``N`` runs simulated together.

    Attributes:
        metrics: per run (online, at every control tick; NaN for a failed run).
        failure: per run, "" or the reason it failed; ``t_fail_s`` its time (s, NaN if none).
        failure_kind: per run, "" or one of :data:`fxst.loop.failures.FAILURE_KINDS`.
        e0: initial tracking error ``q0 ⊖ q_ref(0)`` (rad), ``(N, nv)``.
        t: recorded times (s), ``(K,)``; ``trajectory`` the recorded arrays ``(K, n, N)``
            (``q, v, e, u, ...``); both empty unless ``record_every`` was given.
        wall_time_s: wall time of the whole batch (s).
    """

    metrics: tuple[Metrics, ...]
    failure: tuple[str, ...]
    t_fail_s: np.ndarray
    e0: np.ndarray
    t: np.ndarray
    trajectory: dict[str, np.ndarray]
    wall_time_s: float
    failure_kind: tuple[str, ...]


def batch_key(s: Scenario) -> str:
    """What runs must share to be batched: the scenario without its initial state (JSON)."""
    d = s.to_dict()
    d.pop("x0", None)
    d.pop("v0", None)
    return json.dumps(d, sort_keys=True, default=str)


def loop_key(s: Scenario) -> str:
    """What runs must share to be simulated in one batch: the scenario without its initial
    state, its :data:`PLANT_FIELDS`, :data:`SENSOR_FIELDS`, :data:`ACTUATOR_FIELDS` (when it
    saturates) and (but for a plug-in's, :func:`fxst.controllers.registry.is_plugin`) its
    :data:`CONTROLLER_FIELDS` (JSON)."""
    return _loop_key(s, s.to_dict())


def plant_key(s: Scenario) -> str:
    """The scenario's :data:`PLANT_FIELDS`, :data:`ACTUATOR_FIELDS` and :data:`SENSOR_FIELDS`
    (JSON): runs of one batch with equal keys share a plant, an actuator and a sensor."""
    return _plant_key(s.to_dict())


def controller_key(s: Scenario) -> str:
    """The scenario's :data:`CONTROLLER_FIELDS` (JSON): runs of one batch with equal keys share a
    controller."""
    return _controller_key(s.to_dict())


def _keys(s: Scenario) -> tuple[str, str, str]:
    """:func:`loop_key`, :func:`plant_key` and :func:`controller_key` of ``s``, from one
    ``to_dict``."""
    d = s.to_dict()
    plant, controller = _plant_key(d), _controller_key(d)  # before _loop_key empties d
    return _loop_key(s, d), plant, controller


def _plant_key(d: dict) -> str:
    """:func:`plant_key` from ``d``, ``s.to_dict()``."""
    return json.dumps({k: d.get(k) for k in PLANT_FIELDS + ACTUATOR_FIELDS + SENSOR_FIELDS},
                      sort_keys=True, default=str)


def _controller_key(d: dict) -> str:
    """:func:`controller_key` from ``d``, ``s.to_dict()``."""
    return json.dumps({k: d.get(k) for k in CONTROLLER_FIELDS}, sort_keys=True, default=str)


def _loop_key(s: Scenario, d: dict) -> str:
    """The loop key from ``d``, ``s.to_dict()`` (emptied of the fields left out: call last)."""
    own = () if is_plugin(s.controller) else CONTROLLER_FIELDS
    for k in (("x0", "v0") + PLANT_FIELDS + SENSOR_FIELDS + own
              + (ACTUATOR_FIELDS if s.saturate else ())):
        if not (s.nominal_friction and k in _FRICTION_FIELDS):
            d.pop(k, None)
    return json.dumps(d, sort_keys=True, default=str)


def simulate_batch(scenarios: Sequence[Scenario], robot: Robot, threads: int | None = None,
                   record_every: int | None = None, backend: str = "auto",
                   progress: Callable[[float], None] | None = None, *,
                   record_signals: tuple[str, ...] = RECORDED) -> BatchResult:
    """Simulate scenarios of ``robot`` that differ only in ``x0`` / ``v0``, their plant
    (:data:`PLANT_FIELDS`) and their controller (:data:`CONTROLLER_FIELDS`; :func:`loop_key`),
    as one batch: each run of consecutive runs with one plant (:func:`plant_key`), and of the
    runs with one controller (:func:`controller_key`), computed as in a batch of those runs
    alone.

    Args:
        scenarios: scenarios of ``robot`` (resolved or not: the first is resolved once).
        threads: OpenMP threads of the batch calls (default: the cores this process may use).
        record_every: keep every k-th control tick of the trajectories (None: keep none).
        backend: the name of a :class:`fxst.engine.Backend` (``"auto"``: ``ModelPool`` calls
            for N > 1).
        progress: called now and then with the fraction of the batch done since the last
            call (summing to 1).
        record_signals: the recorded signals kept (:data:`fxst.loop.recorder.RECORDED`, the
            default: every one).

    Raises:
        ScenarioError: no scenario, or scenarios that differ in more than their initial state
            plant and controller.
    """
    if not scenarios:
        raise ScenarioError("simulate_batch needs at least one scenario")
    run = resolve(scenarios[0], robot)
    full = [run.scenario] + [s if _is_resolved(s) else resolve(s, robot).scenario
                             for s in scenarios[1:]]
    keys = [_keys(s) for s in full]  # (loop, plant, controller) of each run
    if any(k[0] != keys[0][0] for k in keys[1:]):
        raise ScenarioError("a batch holds runs that differ only in x0, v0, their plant "
                            f"({', '.join(PLANT_FIELDS)}) and their controller; split the "
                            "others")
    plants = _plant_blocks(run, full, robot, [k[1] for k in keys])
    controllers = _controller_groups(run, full, robot, [k[2] for k in keys])
    n_ticks = run.n_ticks
    step = max(1, n_ticks // 100)
    done = [0]

    def on_tick(k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        if k and (k % step == 0 or k == n_ticks):
            assert progress is not None
            progress((k - done[0]) / n_ticks)
            done[0] = k

    x0 = np.array([s.x0 for s in full], dtype=float).T
    v0 = np.array([s.v0 for s in full], dtype=float).T
    t0 = time.perf_counter()
    res = run_batch(run, x0=x0, v0=v0, record_every=record_every,
                    backend=Backend(backend, threads),
                    on_tick=on_tick if progress is not None else None, plants=plants,
                    controllers=controllers, record_signals=record_signals)
    wall = time.perf_counter() - t0
    if progress is not None and done[0] < n_ticks:
        progress((n_ticks - done[0]) / n_ticks)
    return BatchResult(res.metrics, res.failure, res.t_fail_s, res.e0, res.t,
                       res.arrays if record_every is not None else {}, wall, res.failure_kind)


def _plant_blocks(run: ResolvedRun, full: Sequence[Scenario], robot: Robot, keys: list[str]
                  ) -> list[tuple[ResolvedRun, int]] | None:
    """The ``(run, columns)`` of each block of consecutive scenarios with one plant (their
    :func:`plant_key` ``keys``), for :func:`fxst.engine.run_batch` (None: one plant, ``run``'s,
    for all)."""
    if all(k == keys[0] for k in keys):
        return None
    blocks: list[tuple[ResolvedRun, int]] = []
    for j, k in enumerate(keys):
        if j and k == keys[j - 1]:
            blocks[-1] = (blocks[-1][0], blocks[-1][1] + 1)
        else:
            blocks.append((run if j == 0 else resolve(full[j], robot), 1))
    return blocks


def _controller_groups(run: ResolvedRun, full: Sequence[Scenario], robot: Robot,
                       keys: list[str]) -> list[tuple[ResolvedRun, list[int]]] | None:
    """The ``(run, columns)`` of each controller of the scenarios (their
    :func:`controller_key` ``keys``; in the order of their first run), for
    :func:`fxst.engine.run_batch` (None: one controller, ``run``'s, for all)."""
    groups = _columns_of(keys)
    if len(groups) == 1:
        return None
    return [(run if cols[0] == 0 else resolve(full[cols[0]], robot), cols) for cols in groups]


def controller_columns(scenarios: Sequence[Scenario]) -> list[list[int]]:
    """The runs (indices) of each controller of ``scenarios`` (:func:`controller_key`), in the
    order of their first run."""
    return _columns_of([controller_key(s) for s in scenarios])


def _columns_of(keys: Sequence[str]) -> list[list[int]]:
    """The indices of each distinct key of ``keys``, in the order of their first index."""
    groups: dict[str, list[int]] = {}
    for j, k in enumerate(keys):
        groups.setdefault(k, []).append(j)
    return list(groups.values())


def split_result(result: BatchResult, counts: Sequence[int]) -> list[BatchResult]:
    """The results of consecutive blocks of ``counts`` runs of one batch, in order, as if each
    block had been its own batch (recorded times shared; ``wall_time_s`` shared out by runs).
    ValueError when ``counts`` does not sum to the batch's runs."""
    n = len(result.metrics)
    if sum(counts) != n or min(counts, default=1) < 1:
        raise ValueError(f"blocks of {list(counts)} runs do not split a batch of {n}")
    out, lo = [], 0
    for c in counts:
        hi = lo + c
        out.append(BatchResult(result.metrics[lo:hi], result.failure[lo:hi],
                               result.t_fail_s[lo:hi].copy(), result.e0[lo:hi].copy(),
                               result.t, {k: np.ascontiguousarray(a[..., lo:hi])
                                          for k, a in result.trajectory.items()},
                               result.wall_time_s * c / n, result.failure_kind[lo:hi]))
        lo = hi
    return out


def _is_resolved(s: Scenario) -> bool:
    """True when no field of ``s`` is left for :func:`fxst.scenario.resolve` to fill in."""
    return None not in (s.x0, s.v0, s.reference, s.perturbation, s.disturbance,
                        s.control_period_s)
