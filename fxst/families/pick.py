"""The ``pick`` family: a point mass attached at the end-effector part-way through a move.

The reference is one rest-to-rest minimum-jerk move (:class:`fxst.families.point_to_point.
PointToPoint`) of :data:`MOVE_DISTANCE_RAD` over :data:`MOVE_S`, then a hold; the plant's
payload (:class:`fxst.plants.payload.Payload`, a point mass of :data:`MASS_FRACTION` of the arm's
mass at the end-effector frame, never known to the controller) appears as a step at the
move's mid-point. Its figures (:mod:`fxst.families.ee_figures`): the largest end-effector
deviation after the pick and the time to return within the band.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fxst.families.point_to_point import PointToPoint
from fxst.plants.payload import Payload
from fxst.robots.joint_limits import tangent_limits

__all__ = ["pick_reference", "pick_payload", "MOVE_DISTANCE_RAD", "MOVE_S", "REST_BEFORE_S",
           "HOLD_S", "MASS_FRACTION", "pick_duration_s"]

#: the move's largest joint displacement (rad), its duration, the rest before and hold after (s)
MOVE_DISTANCE_RAD = 0.3
MOVE_S = 0.4
REST_BEFORE_S = 0.3
HOLD_S = 0.6
#: the payload's mass as a fraction of the arm's total link mass
MASS_FRACTION = 0.05


def pick_reference(model: pin.Model, start: np.ndarray) -> PointToPoint:
    """The move from ``start`` (rad, ``(nv,)``): every joint by ±:data:`MOVE_DISTANCE_RAD`
    (alternating signs, within 80 % of the room to its limits) over :data:`MOVE_S` after
    :data:`REST_BEFORE_S` at rest."""
    start = np.asarray(start, dtype=float).reshape(-1)
    lim = tangent_limits(model)
    sign = np.where(np.arange(model.nv) % 2 == 0, 1.0, -1.0)
    lo = np.where(np.isfinite(lim.lower), start + 0.8 * (lim.lower - start), -np.inf)
    hi = np.where(np.isfinite(lim.upper), start + 0.8 * (lim.upper - start), np.inf)
    target = np.clip(start + sign * MOVE_DISTANCE_RAD, lo, hi)
    return PointToPoint((tuple(map(float, start)), tuple(map(float, target))),
                        (REST_BEFORE_S,), (MOVE_S,), "pick")


def pick_payload(model: pin.Model, reference: PointToPoint) -> Payload:
    """The family's payload on ``model``: :data:`MASS_FRACTION` of its link mass (kg, rounded to
    1 g) at the end-effector, attached at the mid-point of ``reference``'s first move."""
    mass = MASS_FRACTION * float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    t_pick = reference.starts_s[0] + 0.5 * reference.durations_s[0]
    return Payload(round(mass, 3), None, t0_s=t_pick)


def pick_duration_s(reference: PointToPoint) -> float:
    """The run's duration (s): the move's end plus :data:`HOLD_S`."""
    return round(float(reference.ends_s[-1] + HOLD_S), 6)
