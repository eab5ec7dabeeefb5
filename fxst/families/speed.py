"""The ``speed`` family: the tracking family's sinusoids at another speed.

``θ_i(t) = offset_i + amplitude_i sin(k ω_i t + phase_i)``: the same path at ``k`` times the
speed (``k`` of :data:`FACTORS`), so the velocities scale by ``k`` and the accelerations by
``k²`` and, at ``k = 2``, the torque limits start to bind.
"""

from __future__ import annotations

import dataclasses

from fxst.reference import Reference

__all__ = ["at_speed", "FACTORS", "task_name"]

#: the speeds of the family's tasks (1 is the tracking task itself)
FACTORS = (0.5, 1.0, 2.0)


def at_speed(reference: Reference, factor: float) -> Reference:
    """``reference`` with every frequency times ``factor`` (> 0)."""
    if not factor > 0:
        raise ValueError(f"speed factor {factor!r} must be > 0")
    joints = tuple(dataclasses.replace(s, frequency_rad_s=s.frequency_rad_s * factor)
                   for s in reference.joints)
    return Reference(joints, f"{reference.name}*speed{factor:g}")


def task_name(factor: float) -> str:
    """The task name of a speed: ``speed0.5x``, ``speed2x``."""
    return f"speed{factor:g}x"
