"""What a finished study leaves in ``DIR``: ``tuned.json`` (a plain JSON object of gains, for
``fxst run --gains-file``), ``report.md`` (train vs held-out side by side, trial history, gains
beside the defaults), ``objective.png`` (objective over trials, train vs held-out) and
``summary.json`` (every number of the report)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fxst.rundir import atomic_write_text

__all__ = ["Judgement", "TuneResult", "set_row", "write_outputs", "TUNE_FILES"]

#: the files a finished study writes (besides tune.json and study.db)
TUNE_FILES = ("tuned.json", "report.md", "objective.png", "summary.json")


@dataclass(frozen=True)
class Judgement:
    """One set of gains on one set: the objective and what it is made of.

    Attributes:
        gains: label (``"default"``, ``"tuned"``, ``"trial 17"``); ``set_name`` the set.
        value: the objective; ``by_condition`` per condition label.
        fail_rate: failed runs / runs; ``converged_rate``: runs with every joint converged.
        mean_error_integral, worst_error_integral: over the runs that did not fail (rad·s,
            or rad·s² for ``itae``); ``mean_energy`` N²·m²·s; ``median_chattering`` N·m.
        runs: number of runs.
    """

    gains: str
    set_name: str
    value: float
    by_condition: dict[str, float]
    fail_rate: float
    converged_rate: float
    mean_error_integral: float
    worst_error_integral: float
    mean_energy: float
    median_chattering: float
    runs: int


@dataclass(frozen=True)
class TuneResult:
    """A finished study: the best gains and their judgement beside the defaults'.

    Attributes:
        best_gains: the gains written to ``tuned.json``; ``default_gains`` the defaults.
        best_trial: its trial number; ``trials`` the completed and pruned trials.
        judgements: default/tuned on train/held-out, and held-out checkpoints.
        history: per trial ``(number, state, train value or NaN)``.
        checkpoints: ``(trial number, train value, held-out value)`` of best-so-far trials.
    """

    best_gains: dict[str, Any]
    default_gains: dict[str, Any]
    best_trial: int
    trials: int
    judgements: tuple[Judgement, ...]
    history: tuple[tuple[int, str, float], ...]
    checkpoints: tuple[tuple[int, float, float], ...]

    def judgement(self, gains: str, set_name: str) -> Judgement:
        """The judgement of ``gains`` on ``set_name``."""
        for j in self.judgements:
            if j.gains == gains and j.set_name == set_name:
                return j
        raise KeyError((gains, set_name))


def set_row(label: str, set_name: str, score: Any) -> Judgement:
    """A :class:`Judgement` of a :class:`fxst.tune.study.SetScore`."""
    c = score.costs
    ok = ~c.failed

    def stat(fn: Any, x: np.ndarray) -> float:
        return float(fn(x[ok])) if np.any(ok) else float("nan")

    return Judgement(label, set_name, float(score.value), dict(score.by_condition),
                     float(np.mean(c.failed)), float(np.mean(c.converged)),
                     stat(np.mean, c.error_integral), stat(np.max, c.error_integral),
                     stat(np.mean, c.energy), stat(np.median, c.chattering), int(c.failed.size))


def _fmt(x: Any) -> str:
    if isinstance(x, (list, tuple)):
        return "(" + ", ".join(_fmt(v) for v in x) + ")"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def _figure(result: TuneResult, path: Path, objective: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    num = [h[0] for h in result.history if h[1] == "COMPLETE"]
    val = [h[2] for h in result.history if h[1] == "COMPLETE"]
    ax.plot(num, val, "o", ms=3, color="0.6", label="trial (train)")
    pr = [(h[0], h[2]) for h in result.history if h[1] == "PRUNED" and math.isfinite(h[2])]
    if pr:
        ax.plot([p[0] for p in pr], [p[1] for p in pr], "x", ms=4, color="0.75",
                label="pruned (value when stopped)")
    best, xs, ys = math.inf, [], []
    for n, v in zip(num, val, strict=True):
        if v < best:
            best = v
        xs.append(n)
        ys.append(best)
    ax.step(xs, ys, where="post", color="C0", label="best so far (train)")
    if result.checkpoints:
        ax.plot([c[0] for c in result.checkpoints], [c[2] for c in result.checkpoints], "s-",
                color="C3", label="best so far (held-out)")
    ax.axhline(result.judgement("default", "train").value, color="C0", ls=":", lw=1,
               label="defaults (train)")
    ax.axhline(result.judgement("default", "held-out").value, color="C3", ls=":", lw=1,
               label="defaults (held-out)")
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"objective ({objective})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name("." + path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def write_outputs(out_dir: Path, config: Any, result: TuneResult) -> None:
    """Write ``tuned.json``, ``summary.json``, ``objective.png`` and ``report.md``."""
    out_dir = Path(out_dir)
    tuned = {k: list(v) if isinstance(v, tuple) else v for k, v in result.best_gains.items()}
    atomic_write_text(out_dir / "tuned.json", json.dumps(tuned, indent=2) + "\n")
    summary = {"config": config.to_dict(), "best_trial": result.best_trial,
               "trials": result.trials, "best_gains": tuned,
               "default_gains": {k: list(v) if isinstance(v, tuple) else v
                                 for k, v in result.default_gains.items()},
               "judgements": [j.__dict__ for j in result.judgements],
               "checkpoints": [list(c) for c in result.checkpoints],
               "history": [list(h) for h in result.history]}
    atomic_write_text(out_dir / "summary.json",
                      json.dumps(summary, indent=2, default=float, allow_nan=True) + "\n")
    _figure(result, out_dir / "objective.png", config.objective.name)
    atomic_write_text(out_dir / "report.md", _markdown(config, result))


def _markdown(config: Any, result: TuneResult) -> str:
    obj = config.objective
    tr, ho = config.train, config.heldout
    if obj.name == "bench":
        what = (f"the bench's run cost, tracking + {obj.effort_weight:g} × effort over the "
                f"effort limits; a run failed when its final accuracy is above "
                f"{obj.band_rad:g} rad; minus the board score: the mean over conditions of "
                "the bench's task scores, a failed run scored as cost +inf")
    else:
        what = (f"λ = {obj.energy_weight:g} rad/(N²·m²) on Σ∫u²dt, a failed run costs "
                f"{obj.fail_penalty:g}·‖e0‖·T")
    lines = [f"# fxst tune: {config.controller} on {config.robot}", "",
             f"{result.trials} trials (completed or pruned), best: trial {result.best_trial}. "
             f"Objective `{obj.name}` ({what}), {config.duration_s:g}-s runs, "
             f"dt {config.dt_s:g} s, sampler {config.sampler} (seed {config.seed}).", "",
             "Sets (initial errors and velocity errors a Latin hypercube in ±band, "
             f"±{tr.band_rad_s:g} rad/s around the reference at t = 0, the held-out errors "
             "outside the training box; conditions P:D are factors on the robot's default "
             "perturbation and disturbance, random:F a random plant of the set's seed):", "",
             "| set | band (rad) | states | seed | conditions | runs |",
             "|---|---|---|---|---|---|",
             f"| train | {tr.band_rad:g} | {tr.count} | {tr.seed} | "
             f"{', '.join(c.label for c in tr.conditions)} | {tr.runs} |",
             f"| held-out | {ho.band_rad:g} | {ho.count} | {ho.seed} | "
             f"{', '.join(c.label for c in ho.conditions)} | {ho.runs} |", "",
             "## Train vs held-out", "",
             "| gains | set | objective | failed | converged | mean ∫‖e‖ | worst ∫‖e‖ "
             "| mean Σ∫u² | median chattering (N·m) |", "|---|---|---|---|---|---|---|---|---|"]
    for j in result.judgements:
        lines.append(f"| {j.gains} | {j.set_name} | {_fmt(j.value)} | {j.fail_rate:.1%} | "
                     f"{j.converged_rate:.1%} | {_fmt(j.mean_error_integral)} | "
                     f"{_fmt(j.worst_error_integral)} | {_fmt(j.mean_energy)} | "
                     f"{_fmt(j.median_chattering)} |")
    lines += ["", "Per condition (objective):", "",
              "| gains | set | " + " | ".join(c.label for c in ho.conditions) + " |",
              "|---|---|" + "---|" * len(ho.conditions)]
    for j in result.judgements:
        if j.gains in ("default", "tuned"):
            lines.append(f"| {j.gains} | {j.set_name} | " + " | ".join(
                _fmt(j.by_condition[c.label]) if c.label in j.by_condition else "—"
                for c in ho.conditions) + " |")
    lines += ["", "## Gains", "", "| gain | range | log | default | tuned |",
              "|---|---|---|---|---|"]
    for r in config.search:
        lines.append(f"| {r.name} | {r.low:g} – {r.high:g} | {'yes' if r.log else 'no'} | "
                     f"{_fmt(result.default_gains.get(r.name))} | "
                     f"{_fmt(result.best_gains.get(r.name))} |")
    for k, v in config.fixed_gains.items():
        lines.append(f"| {k} | fixed | | | {_fmt(v)} |")
    lines += ["", "`tuned.json` runs as `fxst run --controller "
              f"{config.controller} --robot {config.robot} --gains-file tuned.json`.", "",
              "## Trial history", "", "![objective over trials](objective.png)", "",
              "| checkpoint trial | train | held-out |", "|---|---|---|"]
    for c in result.checkpoints:
        lines.append(f"| {c[0]} | {_fmt(c[1])} | {_fmt(c[2])} |")
    lines += ["", "| trial | state | train objective |", "|---|---|---|"]
    for h in result.history:
        lines.append(f"| {h[0]} | {h[1].lower()} | {_fmt(h[2])} |")
    return "\n".join(lines) + "\n"
