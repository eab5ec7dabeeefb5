"""The scenario sets a tuning study is judged on: seeded initial errors in a band, under
perturbation conditions.

An :class:`EvalSet` is ``count`` initial states drawn as one seeded Latin hypercube in
``2 nv`` dimensions around the reference at ``t = 0``: ``x0 = θ_ref(0) + e0`` with ``e0`` in
``[−band, band]^nv`` (rad) and ``v0 = θ̇_ref(0) + dv0`` with ``dv0`` in
``[−band_rad_s, band_rad_s]^nv`` (rad/s, like the bench's ``band_rad_s``). A set with
``outside_rad`` (the held-out set: the training band) has its ``e0`` pushed out of that box:
each ``e0`` is scaled along its ray so that its max-norm ``r ∈ [0, band]`` becomes
``outside + r (band − outside) / band`` — every held-out state lies outside the training box.

Each state is simulated under every :class:`Condition`: factors ``P:D`` on the robot's default
perturbation and disturbance (as ``fxst sweep``'s ``perturbation_scale`` /
``disturbance_scale``), or ``random:F``, a random plant (every link's mass and inertia × its
own constant factor in ``[1 − F, 1 + F]``, with the default disturbance) drawn from the set's
seed and the condition's position — so two sets of different seeds never share a random
plant. A condition is one batch of :func:`fxst.sweep.batch.simulate_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.errors import UsageError
from fxst.plants import perturbation as pert_mod
from fxst.scenario import ResolvedRun, Scenario, resolve, robot_defaults

__all__ = ["Condition", "EvalSet", "parse_conditions", "initial_errors", "initial_states",
           "condition_plants", "random_seed", "batches", "check_disjoint_sets"]


@dataclass(frozen=True)
class Condition:
    """Factors on the robot's default perturbation (link masses and inertias) and disturbance:
    ``1:1`` is the robot's default scenario, ``0:0`` the exact model with no disturbance."""

    perturbation_scale: float = 1.0
    disturbance_scale: float = 1.0
    random_fraction: float = 0.0

    @property
    def label(self) -> str:
        """``P:D`` or ``random:F`` as given on the command line."""
        if self.random_fraction:
            return f"random:{self.random_fraction:g}"
        return f"{self.perturbation_scale:g}:{self.disturbance_scale:g}"


def parse_conditions(text: str, *, option: str = "--conditions") -> tuple[Condition, ...]:
    """``"1:1,2:0,random:0.2"`` → conditions; each ``P:D`` (``P`` alone means ``P:1``), factors
    >= 0, or ``random:F`` with ``0 < F < 1``.

    Raises:
        UsageError: an empty list, a factor that is not a finite number >= 0, or a bad ``F``.
    """
    out = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if part.lower().startswith("random:"):
            try:
                frac = float(part.split(":", 1)[1])
            except ValueError:
                frac = math.nan
            if not 0 < frac < 1:
                raise UsageError(f"{option} {part!r}: random:F needs 0 < F < 1 (e.g. "
                                 "random:0.2, every link's mass and inertia × [0.8, 1.2])")
            out.append(Condition(1.0, 1.0, frac))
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
        seed: seed of the Latin hypercube and of the random plants.
        conditions: the perturbation conditions (one batch each).
        band_rad_s: half-width of the initial velocity errors (rad/s), >= 0.
        outside_rad: the box ``e0`` is pushed out of (rad, < ``band_rad``; None: none).
    """

    name: str
    band_rad: float
    count: int
    seed: int
    conditions: tuple[Condition, ...]
    band_rad_s: float = 0.0
    outside_rad: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.band_rad, (int, float)) and math.isfinite(self.band_rad)
                and self.band_rad > 0):
            raise UsageError(f"{self.name} band {self.band_rad!r} must be a number of rad > 0")
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise UsageError(f"{self.name} count {self.count!r} must be an integer >= 1")
        if not self.conditions:
            raise UsageError(f"{self.name} set has no condition")
        if not (math.isfinite(self.band_rad_s) and self.band_rad_s >= 0):
            raise UsageError(f"{self.name} velocity band {self.band_rad_s!r} must be a number "
                             "of rad/s >= 0")
        if self.outside_rad is not None and not 0 < self.outside_rad < self.band_rad:
            raise UsageError(f"{self.name} band {self.band_rad!r} rad must be wider than the "
                             f"training band {self.outside_rad!r} rad (its states lie outside "
                             "the training box)")

    @property
    def runs(self) -> int:
        """Runs in the set: ``count`` × conditions."""
        return self.count * len(self.conditions)

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"name": self.name, "band_rad": self.band_rad, "count": self.count,
                "seed": self.seed, "conditions": [c.label for c in self.conditions],
                "band_rad_s": self.band_rad_s, "outside_rad": self.outside_rad}


def initial_errors(evalset: EvalSet, nv: int) -> np.ndarray:
    """The set's initial errors ``e0`` (rad), ``(count, nv)``: a seeded, scrambled Latin
    hypercube in ``[−band, band]^nv`` (pushed out of ``outside_rad``'s box, see the module
    docstring), the same on every machine."""
    return initial_states(evalset, nv)[0]


def initial_states(evalset: EvalSet, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """The set's initial errors ``e0`` (rad) and velocity errors ``dv0`` (rad/s),
    ``(count, nv)`` each (see the module docstring)."""
    from scipy.stats import qmc  # ~1 s to import: only when a set is drawn, not for --help

    unit = qmc.LatinHypercube(d=2 * nv, seed=evalset.seed).random(evalset.count)
    e0 = (2.0 * unit[:, :nv] - 1.0) * evalset.band_rad
    dv0 = (2.0 * unit[:, nv:] - 1.0) * evalset.band_rad_s
    if evalset.outside_rad is not None:
        b, big = evalset.outside_rad, evalset.band_rad
        r = np.max(np.abs(e0), axis=1)
        zero = r == 0
        e0[zero, 0], r[zero] = big, big
        e0 = e0 * ((b + r * (big - b) / big) / r)[:, None]
    return e0, dv0


def condition_plants(evalset: EvalSet) -> list[str]:
    """Per condition, what its plant is (for checking that two sets share none): ``P:D``, or
    ``random:F:SEED`` with the draw's seed."""
    out = []
    for i, c in enumerate(evalset.conditions):
        if c.random_fraction:
            out.append(f"random:{c.random_fraction:g}:{random_seed(evalset, i)}")
        else:
            out.append(c.label)
    return out


def random_seed(evalset: EvalSet, index: int) -> int:
    """The seed of the random plant of condition ``index`` of ``evalset``."""
    seq = np.random.SeedSequence([int(evalset.seed) % 2**32, index, 0x706C])
    return int(seq.generate_state(1)[0] % 2**31)


def batches(base: ResolvedRun, evalset: EvalSet, gains: dict) -> list[tuple[Condition,
                                                                            list[Scenario]]]:
    """One list of resolved scenarios per condition: ``base`` with ``gains``, the condition's
    perturbation and disturbance, and each initial state of the set (``x0 = θ_ref(0) + e0``,
    ``v0 = θ̇_ref(0) + dv0``).

    Raises:
        ControllerError: a gain value the controller refuses.
    """
    robot = base.robot
    defaults = robot_defaults(robot)
    s0 = base.scenario
    assert s0.reference is not None
    q_ref0, v_ref0, _ = s0.reference(0.0)
    e0, dv0 = initial_states(evalset, robot.nv)
    out = []
    for i, cond in enumerate(evalset.conditions):
        pert = defaults["perturbation"]
        dist = defaults["disturbance"]
        if cond.random_fraction:
            pert = pert_mod.seeded_random(robot.joint_names, cond.random_fraction,
                                          random_seed(evalset, i))
        elif cond.perturbation_scale != 1:
            pert = pert.scaled(cond.perturbation_scale)
        s = s0.replace(gains=dict(gains), perturbation=pert,
                       disturbance=dist if cond.disturbance_scale == 1 else
                       dist.scaled(cond.disturbance_scale))
        s = resolve(s, robot).scenario
        out.append((cond, [s.replace(x0=tuple(float(x) for x in q_ref0 + e),
                                     v0=tuple(float(x) for x in v_ref0 + d))
                           for e, d in zip(e0, dv0, strict=True)]))
    return out


def check_disjoint_sets(train: EvalSet, heldout: EvalSet) -> None:
    """Refuse a held-out set that could repeat a training state or plant: the seeds must
    differ, the held-out band must be wider than the training one (its states are pushed out
    of the training box), and no plant (a ``P:D`` condition, or a random draw) may be in both.

    Raises:
        UsageError: naming what repeats.
    """
    if train.seed == heldout.seed:
        raise UsageError(f"--heldout-seed {heldout.seed} is the training seed; the held-out "
                         "set needs another seed")
    if heldout.outside_rad is None or heldout.outside_rad < train.band_rad:
        raise UsageError(f"the held-out set must lie outside the training box ±{train.band_rad:g}"
                         " rad (outside_rad = the training band)")
    both = sorted(set(condition_plants(train)) & set(condition_plants(heldout)))
    if both:
        raise UsageError(f"--heldout-conditions repeats the training plant(s) "
                         f"{', '.join(both)}; give the held-out set other conditions (e.g. "
                         "2:2,random:0.2)")
