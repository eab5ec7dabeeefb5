"""The scenario sets a tuning study is judged on: seeded initial errors in a band, under
perturbation conditions.

An :class:`EvalSet` is ``count`` initial errors ``e0`` drawn as a Latin hypercube in
``[−band, band]^nv`` (rad, seeded) around the reference at ``t = 0`` — ``x0 = θ_ref(0) + e0``,
``v0 = θ̇_ref(0)`` (no initial velocity error) — each simulated under every
:class:`Condition` (factors on the robot's default perturbation and disturbance, as
``fxst sweep``'s ``perturbation_scale`` / ``disturbance_scale``). A condition is one batch of
:func:`fxst.sweep.batch.simulate_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.errors import UsageError
from fxst.scenario import ResolvedRun, Scenario, resolve, robot_defaults

__all__ = ["Condition", "EvalSet", "parse_conditions", "initial_errors", "batches"]


@dataclass(frozen=True)
class Condition:
    """Factors on the robot's default perturbation (link masses and inertias) and disturbance:
    ``1:1`` is the robot's default scenario, ``0:0`` the exact model with no disturbance."""

    perturbation_scale: float = 1.0
    disturbance_scale: float = 1.0

    @property
    def label(self) -> str:
        """``P:D`` as given on the command line."""
        return f"{self.perturbation_scale:g}:{self.disturbance_scale:g}"


def parse_conditions(text: str, *, option: str = "--conditions") -> tuple[Condition, ...]:
    """``"1:1,2:0"`` → conditions; each ``P:D`` (``P`` alone means ``P:1``), factors >= 0.

    Raises:
        UsageError: an empty list or a factor that is not a finite number >= 0.
    """
    out = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        bits = part.split(":")
        try:
            vals = [float(b) for b in bits]
        except ValueError:
            vals = []
        if len(vals) not in (1, 2) or not all(math.isfinite(v) and v >= 0 for v in vals):
            raise UsageError(f"{option} {part!r} is not P:D with factors >= 0 (e.g. 1:1 for "
                             "the default perturbation and disturbance, 0:0 for none)")
        out.append(Condition(vals[0], vals[1] if len(vals) == 2 else 1.0))
    if not out:
        raise UsageError(f"{option} {text!r} names no condition; give e.g. 1:1,2:0")
    return tuple(out)


@dataclass(frozen=True)
class EvalSet:
    """Initial states and conditions of one set (training or held-out).

    Attributes:
        name: ``"train"`` or ``"held-out"`` (for the report).
        band_rad: half-width of the initial-error box (rad), > 0.
        count: initial states per condition, >= 1.
        seed: seed of the Latin hypercube.
        conditions: the perturbation conditions (one batch each).
    """

    name: str
    band_rad: float
    count: int
    seed: int
    conditions: tuple[Condition, ...]

    def __post_init__(self) -> None:
        if not (isinstance(self.band_rad, (int, float)) and math.isfinite(self.band_rad)
                and self.band_rad > 0):
            raise UsageError(f"{self.name} band {self.band_rad!r} must be a number of rad > 0")
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise UsageError(f"{self.name} count {self.count!r} must be an integer >= 1")
        if not self.conditions:
            raise UsageError(f"{self.name} set has no condition")

    @property
    def runs(self) -> int:
        """Runs in the set: ``count`` × conditions."""
        return self.count * len(self.conditions)

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"name": self.name, "band_rad": self.band_rad, "count": self.count,
                "seed": self.seed, "conditions": [c.label for c in self.conditions]}


def initial_errors(evalset: EvalSet, nv: int) -> np.ndarray:
    """The set's initial errors ``e0`` (rad), ``(count, nv)``: a seeded, scrambled Latin
    hypercube in ``[−band, band]^nv``, the same on every machine."""
    from scipy.stats import qmc  # ~1 s to import: only when a set is drawn, not for --help

    unit = qmc.LatinHypercube(d=nv, seed=evalset.seed).random(evalset.count)
    return (2.0 * unit - 1.0) * evalset.band_rad


def batches(base: ResolvedRun, evalset: EvalSet, gains: dict) -> list[tuple[Condition,
                                                                            list[Scenario]]]:
    """One list of resolved scenarios per condition: ``base`` with ``gains``, the condition's
    perturbation and disturbance, and each initial state of the set (``x0 = θ_ref(0) + e0``,
    ``v0 = θ̇_ref(0)``).

    Raises:
        ControllerError: a gain value the controller refuses.
    """
    robot = base.robot
    defaults = robot_defaults(robot)
    s0 = base.scenario
    assert s0.reference is not None
    q_ref0, v_ref0, _ = s0.reference(0.0)
    e0 = initial_errors(evalset, robot.nv)
    out = []
    for cond in evalset.conditions:
        pert = defaults["perturbation"]
        dist = defaults["disturbance"]
        s = s0.replace(gains=dict(gains),
                       perturbation=pert if cond.perturbation_scale == 1 else
                       pert.scaled(cond.perturbation_scale),
                       disturbance=dist if cond.disturbance_scale == 1 else
                       dist.scaled(cond.disturbance_scale))
        s = resolve(s, robot).scenario
        v0 = tuple(float(x) for x in v_ref0)
        out.append((cond, [s.replace(x0=tuple(float(x) for x in q_ref0 + e), v0=v0)
                           for e in e0]))
    return out
