"""The task families and their tasks, and the reference kinds a scenario can carry.

A *family* is a kind of task: ``tracking`` (each joint follows one sinusoid, the suite's task
since version 1), ``point_to_point``, ``cartesian_path``, ``pick``, ``push``, ``speed``
(:data:`FAMILIES`). A family has one or more *tasks* (:data:`FAMILY_TASKS`: ``line`` and
``circle`` for ``cartesian_path``, ``speed0.5x`` and ``speed2x`` for ``speed``), each a set of
Scenario fields on top of the robot's tracking scenario (:func:`family_changes`).

:func:`reference_from_dict` reads a reference dict by its ``kind``: none (the sinusoids of
:class:`fxst.reference.Reference`, every dict written before the families), ``point_to_point``
(:class:`fxst.families.point_to_point.PointToPoint`) or ``joint_spline``
(:class:`fxst.families.cartesian_path.JointSpline`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.families import cartesian_path, pick, point_to_point, push, speed
from fxst.families.cartesian_path import JointSpline
from fxst.families.point_to_point import PointToPoint
from fxst.reference import Reference
from fxst.robots.robot import Robot

__all__ = ["FAMILIES", "FAMILY_TASKS", "FamilyTask", "TRACKING", "family_task",
           "family_changes", "reference_from_dict", "AnyReference", "REFERENCE_KINDS",
           "family_names", "PATH_REST_S", "PATH_HOLD_S"]

TRACKING = "tracking"
#: the families, in the order of the board
FAMILIES = (TRACKING, "point_to_point", "cartesian_path", "pick", "push", "speed")
#: each family's tasks (a task name is the last part of its suite task id, ``ur5/line``);
#: ``tracking``'s task is the suite's condition itself (``ur5/nominal``)
FAMILY_TASKS: dict[str, tuple[str, ...]] = {
    TRACKING: (TRACKING,), "point_to_point": ("point_to_point",),
    "cartesian_path": cartesian_path.SHAPES, "pick": ("pick",), "push": ("push",),
    "speed": tuple(speed.task_name(k) for k in speed.FACTORS if k != 1.0)}
#: a Cartesian path's rest before it starts and its hold after it ends (s)
PATH_REST_S, PATH_HOLD_S = 0.3, 0.35
#: the reference kinds (``kind`` of a reference dict) beside the sinusoids
REFERENCE_KINDS = {point_to_point.KIND: PointToPoint, cartesian_path.KIND: JointSpline}

#: any joint reference a scenario can carry
AnyReference = Reference | PointToPoint | JointSpline


@dataclass(frozen=True)
class FamilyTask:
    """A family and one of its tasks (``cartesian_path``, ``circle``)."""

    family: str
    task: str


def family_names() -> tuple[str, ...]:
    """Every name :func:`family_task` accepts: the families, then the tasks."""
    tasks = [t for ts in FAMILY_TASKS.values() for t in ts if t not in FAMILIES]
    return FAMILIES + tuple(tasks)


def family_task(name: str) -> FamilyTask:
    """A family's name (its first task) or a task's name (``line``, ``speed2x``) as a
    :class:`FamilyTask`; ScenarioError naming the accepted ones otherwise."""
    if name in FAMILY_TASKS:
        return FamilyTask(name, FAMILY_TASKS[name][0])
    for fam, tasks in FAMILY_TASKS.items():
        if name in tasks:
            return FamilyTask(fam, name)
    raise ScenarioError(f"unknown family {name!r}; accepted: {', '.join(family_names())}")


def reference_from_dict(d: dict[str, Any]) -> AnyReference:
    """A reference from its dict (:meth:`to_dict` of any kind): by its ``kind`` key, none for
    the sinusoids; ScenarioError for an unknown kind."""
    kind = d.get("kind")
    if kind is None:
        return Reference.from_dict(d)
    if kind not in REFERENCE_KINDS:
        raise ScenarioError(f"unknown reference kind {kind!r}; accepted: none (sinusoids), "
                            f"{', '.join(REFERENCE_KINDS)}")
    return REFERENCE_KINDS[kind].from_dict(d)  # type: ignore[attr-defined]


def family_changes(task: FamilyTask, robot: Robot, reference: Reference, duration_s: float
                   ) -> dict[str, Any]:
    """The Scenario fields (``reference``, ``duration_s``, ``payload``, ``push``) of ``task``
    on ``robot`` whose tracking scenario has the sinusoid ``reference`` over ``duration_s``
    (s); the other fields stay the tracking scenario's. Every task starts at the tracking
    reference's start pose ``θ_ref(0)``; ``tracking`` changes nothing."""
    model = robot.model
    th0 = reference(0.0)[0]
    q0 = pin.integrate(model, pin.neutral(model), th0)
    if task.family == TRACKING:
        return {}
    if task.family == "point_to_point":
        ref = point_to_point.point_to_point_reference(model, th0)
        return {"reference": ref, "duration_s": point_to_point.total_duration_s(ref)}
    if task.family == "cartesian_path":
        spline = cartesian_path.path_reference(
            model, q0, task.task, t_offset_s=PATH_REST_S,
            robot_key=(robot.name, robot.joint_names, model.nq))
        return {"reference": spline,
                "duration_s": round(float(spline.times_s[-1]) + PATH_HOLD_S, 6)}
    if task.family == "pick":
        ref = pick.pick_reference(model, th0)
        return {"reference": ref, "duration_s": pick.pick_duration_s(ref),
                "payload": pick.pick_payload(model, ref)}
    if task.family == "push":
        t_push = round(0.5 * duration_s, 6)
        th = reference(t_push)[0]
        return {"push": push.push_for(model, pin.integrate(model, pin.neutral(model), th),
                                      t_push)}
    if task.family == "speed":
        factor = float(task.task.removeprefix("speed").removesuffix("x"))
        return {"reference": speed.at_speed(reference, factor)}
    raise ScenarioError(f"unknown family {task.family!r}; accepted: {', '.join(FAMILIES)}")


def reference_start(reference: AnyReference) -> np.ndarray:
    """``θ_ref(0)`` (rad, ``(nv,)``) of any reference."""
    return reference(0.0)[0]
