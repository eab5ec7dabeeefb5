"""What a tuning study minimises: one number per set of runs, from each run's metrics.

``bench`` (the default) is the board's own aggregate, shared with ``fxst bench`` and its tuned
track: per run the :func:`fxst.measures.cost.run_cost` total (tracking + ``w`` × effort, the effort
scaled by the robot's effort limits; ``w`` = ``effort_weight``), a run failed when it diverged,
its controller failed, or its accuracy over the final window is above ``band_rad`` on a joint
(cost ``+inf``); each condition of the set is a task, and the objective is ``−``
:func:`fxst.bench.verdict.aggregate.board_score` of the conditions (the mean over them of the task
scores, higher is better: :meth:`Objective.aggregate_sets`).

The older objectives, per run ``j`` (with ``‖·‖`` the 2-norm over joints, ``T`` the horizon in
s):

- ``iae``: cost ``c_j = ∫‖e‖ dt + λ Σ_i ∫u_i² dt`` (rad·s; ``λ`` in rad/(N²·m²), default
  1e-8); the objective is the mean of ``c_j``;
- ``cvar``: the same cost, the objective is the mean of the worst 10 % of runs (at least one;
  the conditional value at risk at 90 %): robust tuning, a bad corner is not averaged away;
- ``itae``: ``c_j = ∫t‖e‖ dt + λ Σ_i ∫u_i² dt`` (rad·s²), mean: late error weighs more.

A failed run (diverged, non-finite torque, controller error) costs
``fail_penalty · ‖e0_j‖ · T`` (default ``fail_penalty = 10``: ten times the IAE of an arm that
never moves). IAE/ITAE are the engine's ``Metrics.iae_norm_rad_s`` / ``itae_norm_rad_s2``,
accumulated at every control tick (no trajectory is recorded).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fxst.errors import UsageError
from fxst.measures.cost import DEFAULT_EFFORT_WEIGHT
from fxst.measures.cost import converged as within_band
from fxst.robots.robot import Robot, effort_limits
from fxst.sweep.batch import BatchResult

__all__ = ["OBJECTIVES", "Objective", "RunCosts", "run_costs", "DEFAULT_EFFORT_WEIGHT",
           "effort_scales"]


def effort_scales(robot: Robot) -> np.ndarray:
    """``τ_max,i`` (N·m) ``(nv,)``, the run cost's effort scales: the robot's effort limits (a
    joint without a finite, positive limit is scaled by the largest limit of the others, else
    by 1 N·m)."""
    lim = effort_limits(robot)
    ok = np.isfinite(lim) & (lim > 0)
    lim[~ok] = float(lim[ok].max()) if ok.any() else 1.0
    return lim


#: objective name → what it is (``fxst tune --objective``)
OBJECTIVES = {
    "bench": "the board's aggregate: minus the mean over conditions of the bench's task "
             "scores of the run costs (tracking + w·effort, unit-free; a failed run +inf)",
    "iae": "mean over runs of ∫‖e‖dt + λ·Σ∫u²dt, failures penalised",
    "cvar": "mean of the worst 10 % of runs of ∫‖e‖dt + λ·Σ∫u²dt, failures penalised",
    "itae": "mean over runs of ∫t‖e‖dt + λ·Σ∫u²dt, failures penalised",
}

#: how each objective aggregates its runs, recorded in ``tune.json`` (``bench`` was
#: ``f·1000 + IQM`` before it was the board's aggregate: such a study is not resumed)
AGGREGATES = {"bench": "board_score", "iae": "mean", "cvar": "cvar", "itae": "mean"}

#: the engine's metric field each objective's error integral uses
_FIELD = {"bench": "iae_norm_rad_s", "iae": "iae_norm_rad_s", "cvar": "iae_norm_rad_s",
          "itae": "itae_norm_rad_s2"}


@dataclass(frozen=True)
class Objective:
    """An objective and its weights (see the module docstring).

    Attributes:
        name: one of :data:`OBJECTIVES`.
        energy_weight: ``λ`` (rad/(N²·m²)) on ``Σ_i ∫u_i² dt``, >= 0 (not ``bench``).
        fail_penalty: factor on ``‖e0‖ T`` for a failed run, > 0 (not ``bench``).
        cvar_fraction: the worst fraction of runs ``cvar`` averages, in (0, 1].
        effort_weight: ``bench``: ``w`` on the unit-free effort of the run cost, >= 0.
        band_rad: ``bench``: a run whose final-window accuracy is above it failed (rad), > 0.
    """

    name: str = "bench"
    energy_weight: float = 1e-8
    fail_penalty: float = 10.0
    cvar_fraction: float = 0.1
    effort_weight: float = DEFAULT_EFFORT_WEIGHT
    band_rad: float = 0.1

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVES:
            raise UsageError(f"unknown objective {self.name!r}; accepted: "
                             f"{', '.join(OBJECTIVES)}")
        if not (math.isfinite(self.energy_weight) and self.energy_weight >= 0):
            raise UsageError(f"energy weight {self.energy_weight!r} must be a number >= 0")
        if not (math.isfinite(self.fail_penalty) and self.fail_penalty > 0):
            raise UsageError(f"fail penalty {self.fail_penalty!r} must be a number > 0")
        if not 0 < self.cvar_fraction <= 1:
            raise UsageError(f"cvar fraction {self.cvar_fraction!r} must be in (0, 1]")
        if not (math.isfinite(self.effort_weight) and self.effort_weight >= 0):
            raise UsageError(f"effort weight {self.effort_weight!r} must be a number >= 0")
        if not (math.isfinite(self.band_rad) and self.band_rad > 0):
            raise UsageError(f"band {self.band_rad!r} must be a number of rad > 0")

    def aggregate(self, costs: np.ndarray) -> float:
        """The objective of per-run costs ``costs`` (``(N,)``; ``bench``: NaN = failed, the
        runs one task)."""
        return self.aggregate_sets([costs])

    def aggregate_sets(self, costs: Sequence[np.ndarray]) -> float:
        """The objective of the runs of several conditions, ``(m_c,)`` costs each: ``bench``
        ``−`` :func:`fxst.bench.verdict.aggregate.board_score` of the conditions as tasks (NaN =
        failed, scored as ``+inf``); the others of every run together."""
        if self.name == "bench":
            from fxst.bench.verdict.aggregate import board_score  # not for fxst tune --help

            return -board_score([np.where(np.isnan(c), np.inf, c) for c in
                                 (np.asarray(x, dtype=float) for x in costs)])
        c = np.concatenate([np.asarray(x, dtype=float) for x in costs])
        if self.name == "cvar":
            k = max(1, int(math.ceil(self.cvar_fraction * c.size)))
            return float(np.mean(np.sort(c)[-k:]))
        return float(np.mean(c))

    def to_dict(self) -> dict:
        """JSON-ready, with ``aggregate``: how the runs' costs become the value
        (:data:`AGGREGATES`; a study of another aggregate is another study)."""
        return {"name": self.name, "energy_weight": self.energy_weight,
                "fail_penalty": self.fail_penalty, "cvar_fraction": self.cvar_fraction,
                "effort_weight": self.effort_weight, "band_rad": self.band_rad,
                "aggregate": AGGREGATES[self.name]}

    @classmethod
    def from_dict(cls, d: dict) -> Objective:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: v for k, v in d.items() if k != "aggregate"})


@dataclass(frozen=True)
class RunCosts:
    """Per-run numbers of one batch, ``(N,)`` each.

    Attributes:
        cost: the objective's per-run cost (failures penalised; ``bench``: NaN when failed).
        error_integral: ``∫‖e‖dt`` (rad·s) or ``∫t‖e‖dt`` (rad·s², ``itae``); NaN if failed.
        energy: ``Σ_i ∫u_i² dt`` (N²·m²·s); NaN if failed.
        failed: the run failed.
        converged: every joint reached the convergence tolerance (and stayed).
        chattering: the largest per-joint chattering index (N·m); NaN if failed.
    """

    cost: np.ndarray
    error_integral: np.ndarray
    energy: np.ndarray
    failed: np.ndarray
    converged: np.ndarray
    chattering: np.ndarray


def run_costs(objective: Objective, batch: BatchResult, duration_s: float,
              effort_scale_Nm: np.ndarray | None = None) -> RunCosts:
    """Per-run costs of a :class:`fxst.sweep.batch.BatchResult` (from its metrics);
    ``effort_scale_Nm`` ``(nv,)``: the effort limits ``bench`` scales the effort by."""
    metrics = batch.metrics
    failed = np.array([bool(f) for f in batch.failure], dtype=np.bool_)
    if objective.name == "bench":
        from fxst.measures.cost import run_cost

        if effort_scale_Nm is None:
            raise ValueError("the bench objective needs the effort scales")
        failed |= np.array([not within_band(m, objective.band_rad) for m in metrics])
        e0n = np.linalg.norm(np.asarray(batch.e0, dtype=np.float64), axis=1)
        rc = [run_cost(m, failed=bool(f), e0_norm_rad=float(e), duration_s=duration_s,
                       effort_scale_Nm=effort_scale_Nm, effort_weight=objective.effort_weight)
              for m, f, e in zip(metrics, failed, e0n, strict=True)]
        failed |= ~np.isfinite([r.total for r in rc])
    n = failed.size
    field = _FIELD[objective.name]
    integral = np.array([float(getattr(m, field)) for m in metrics], dtype=np.float64)
    energy = np.array([float(np.sum(m.energy_N2m2s)) for m in metrics])
    e0 = np.linalg.norm(np.asarray(batch.e0, dtype=np.float64), axis=1)
    bad = failed | ~np.isfinite(integral) | ~np.isfinite(energy)
    penalty = objective.fail_penalty * np.where(np.isfinite(e0), e0, 1.0) * duration_s
    if objective.name == "bench":
        cost = np.where(bad, np.nan, np.array([r.total for r in rc], dtype=float))
    else:
        cost = np.where(bad, penalty, integral + objective.energy_weight * energy)
    integral = np.where(bad, np.nan, integral)
    energy = np.where(bad, np.nan, energy)
    converged = np.array([not b and bool(np.all(np.isfinite(m.convergence_time_s)))
                          for b, m in zip(bad, metrics, strict=True)])
    chat = np.array([np.nan if b else float(np.max(m.chattering_index_Nm))
                     for b, m in zip(bad, metrics, strict=True)])
    assert cost.shape == (n,)
    return RunCosts(cost, integral, energy, bad, converged, chat)
