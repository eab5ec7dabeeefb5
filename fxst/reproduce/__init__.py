"""``fxst reproduce``: the paper's Figures 2–13 and Table 3, beside the paper's numbers, with
the differences explained, and the studies that go beyond the paper.

>>> from fxst.reproduce import reproduce
>>> summary = reproduce("results/paper", studies=False)   # doctest: +SKIP
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from fxst.blocks.sliding import lemma3_bound, simulate_surface
from fxst.measures.metrics import convergence_time
from fxst.reproduce import analysis, figures, plants_study, studies
from fxst.reproduce.paper import FIGURES, PEAK_TORQUE_NM, TABLE3
from fxst.reproduce.paper_runs import ACCURACY_STEPS, PaperRuns, paper_runs
from fxst.reproduce.report import write_report
from fxst.reproduce.runs import default_workers
from fxst.reproduce.table3 import table3_rows, write_table3
from fxst.robots.catalog import load_robot
from fxst.robots.robot import Robot
from fxst.rundir import atomic_write_text, prepare_out_dir, versions
from fxst.simulation import RunResult

__all__ = ["reproduce", "PAPER_FILES", "STUDY_FILES", "ACCURACY_STEPS"]

PAPER_FILES = tuple(name for name, _ in FIGURES.values()) + (
    "table3.csv", "table3.md", "REPORT.md", "summary.json")
STUDY_FILES = ("fig_ablations.png", "fig_observer.png", "fig_fixed_time.png",
               "fig_step_size.png", "fig_realism.png", "fig_plants.png")
#: The stages of a reproduction without the studies, and the studies' (inserted before
#: "report"), as the progress bar and ``summary["wall_time_s"]`` name them.
PAPER_STAGES = ("paper runs", "figures 2-13", "disagreements", "report")
STUDY_STAGES = ("ablations", "observer", "fixed-time sweep", "step sizes", "sensors", "plants")


def _summary_of(r: RunResult) -> dict[str, Any]:
    m = r.metrics.to_dict()
    m.pop("definitions")
    return {"x0": list(r.scenario.x0 or ()), "duration_s": r.scenario.duration_s,
            "dt_s": r.scenario.dt_s,
            "control_period_s": r.scenario.control_period_s, "ok": r.ok,
            "failure": r.trajectory.failure, "wall_time_s": r.wall_time_s, **m}


def _clean(obj: Any) -> Any:
    """JSON-ready: floats finite or None, tuples as lists, numpy scalars as floats."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def reproduce(out: str | Path, *, duration_s: float = 5.0, studies_on: bool = True,
              quick: bool = False, force: bool = False, workers: int | None = None,
              progress: bool = True, log: Callable[[str], None] | None = None) -> dict:
    """Regenerate the paper's evidence into ``out``; returns the summary (also ``summary.json``).

    Args:
        out: output folder; refused if it is a file or holds other files, unless ``force``.
        duration_s: horizon of the paper runs (the paper: 5 s); shorter for a quick look.
        studies_on: also run the beyond-the-paper studies (ablations, observer, fixed-time
            sweep, step sizes, sensors, plants that are not the model).
        quick: small versions of the studies (tests, notebooks).
        workers: processes for independent runs (default: one per core).
        log: where stage timings go (default ``tqdm.write``).
    """
    out = prepare_out_dir(out, force, owned=(), refuse_other_files=True)
    say = log or tqdm.write
    robot = load_robot("two_link")
    timings: dict[str, float] = {}
    summary = _start_summary(duration_s, studies_on, quick, timings)
    stages = PAPER_STAGES[:3] + (STUDY_STAGES if studies_on else ()) + PAPER_STAGES[3:]
    clock = _StageClock(stages, timings, say, progress)
    runs = paper_runs(duration_s, workers, progress)
    summary.update(_runs_summary(runs))
    clock.done("paper runs")
    summary.update(_paper_figures(runs, out, workers or default_workers()))
    clock.done("figures 2-13")
    summary["disagreements"] = _disagreements_summary(runs, robot)
    clock.done("disagreements")
    if studies_on:
        ctx = _StudyContext(out=out, robot=robot, runs=runs, duration_s=duration_s, quick=quick,
                            workers=workers, progress=progress)
        summary["studies"] = _studies_summary(ctx, clock)
    summary = _write_outputs(summary, out, clock)
    say(f"  total: {summary['wall_time_s']['total']:.1f} s → {out}")
    return summary


class _StageClock:
    """The wall time of each stage (s) into ``timings``, said as each ends, with a progress
    bar over ``stages``."""

    def __init__(self, stages: tuple[str, ...], timings: dict[str, float],
                 say: Callable[[str], None], progress: bool) -> None:
        self.timings = timings
        self._say = say
        self._bar = tqdm(list(stages), desc="fxst reproduce", unit="stage", disable=not progress)
        self._t = time.perf_counter()

    def done(self, name: str) -> None:
        """Stage ``name`` ended now: its time since the previous stage ended."""
        now = time.perf_counter()
        self.timings[name] = now - self._t
        self._t = now
        self._say(f"  {name}: {self.timings[name]:.1f} s")
        self._bar.update()

    def close(self) -> None:
        """The last stage ended: close the bar."""
        self._bar.close()


def _start_summary(duration_s: float, studies_on: bool, quick: bool,
                   timings: dict[str, float]) -> dict[str, Any]:
    """The summary's head: library versions, the stage timings (s, filled as they end), the
    settings of the paper runs (s)."""
    return {"versions": versions(), "wall_time_s": timings,
            "settings": {"duration_s": duration_s, "dt_s": 1e-4, "control_period_s": 1e-4,
                         "studies": studies_on, "quick": quick}}


def _runs_summary(runs: PaperRuns) -> dict[str, Any]:
    """The summary of the paper runs, by controller, and of the runs by initial state."""
    return {"runs": {k: _summary_of(r) for k, r in runs.paper.items()},
            "initial_states": {k: [_summary_of(r) for r in v]
                               for k, v in runs.by_initial_state.items()}}


def _paper_figures(runs: PaperRuns, out: Path, processes: int) -> dict[str, Any]:
    """Write Figures 2–13 and Table 3 into ``out`` (with ``processes ≥ 2``, Figures 8–13 in a
    second process: :func:`fxst.reproduce.figures.draw_all`); their numbers (``surface``,
    ``table3``)."""
    F = {n: out / f for n, (f, _) in FIGURES.items()}
    cap = {n: f"Fig. {n} — {c}" for n, (_, c) in FIGURES.items()}
    paper, by_ic = runs.paper, runs.by_initial_state
    fix = {"fixtc": paper["fixtc"]}
    # Figure 2 (its own simulation) and 3–7 here, 8–13 in a second process: ~ half the time each
    here: list[figures.FigureJob] = [
        (_surface_figure, (F[2],)),
        (figures.fig_tracking, (fix, F[3], cap[3])),
        (figures.fig_error, (fix, F[4], cap[4])),
        (figures.fig_sliding, (fix, F[5], cap[5])),
        (figures.fig_control, (fix, F[6], cap[6])),
        (figures.fig_tracking, (paper, F[7], cap[7])),
    ]
    there: list[figures.FigureJob] = [
        (figures.fig_error, (paper, F[8], cap[8])),
        (figures.fig_sliding, ({k: paper[k] for k in ("finitetc", "fixtc")}, F[9], cap[9])),
        (figures.fig_control, (paper, F[10], cap[10])),
        (figures.fig_by_initial_state, (by_ic, "e", F[11], cap[11])),
        (figures.fig_by_initial_state, (by_ic, "s", F[12], cap[12])),
        (figures.fig_by_initial_state, (by_ic, "u", F[13], cap[13])),
    ]
    surface = figures.draw_all(here, there, processes=processes)[0]
    write_table3(paper, out)
    return {"surface": surface, "table3": table3_rows(paper)}


def _surface_figure(path: Path) -> dict[str, Any]:
    """Figure 2: the dynamics on S = 0 alone from e(0) = ±2, ±20 (and ±2000) rad, to ``path``;
    the convergence times (s) to 1e-3 rad beside the Lemma 3 bound (s)."""
    e0 = [20.0, 2.0, -2.0, -20.0]
    t_s, e_s = simulate_surface(np.array(e0 + [2000.0, -2000.0]), 5, 5, 5 / 3, 3 / 5, 1.0, 1e-5)
    ct = convergence_time(t_s, e_s, 1e-3)
    bound = lemma3_bound(5, 5, 5, 3, 5, 3)
    figures.fig_surface(t_s, e_s[:, :4], e0, ct[:4], bound, path)
    return {"e0_rad": e0 + [2000.0, -2000.0], "convergence_time_s": ct.tolist(),
            "tol_rad": 1e-3, "lemma3_bound_s": bound}


def _disagreements_summary(runs: PaperRuns, robot: Robot) -> dict[str, Any]:
    """The differences from the paper, and the experiments that explain them: the peak torque
    (N·m), the energy, the oscillation, the accuracy floor against the step, the 1-ms period."""
    paper, floor_runs = runs.paper, runs.accuracy_floor
    return {
        "peak_torque": {"paper_Nm": list(PEAK_TORQUE_NM),
                        "ours_Nm": list(paper["fixtc"].metrics.peak_torque_Nm),
                        **analysis.initial_torque(runs.base, robot, PEAK_TORQUE_NM[0])},
        "energy": {k: analysis.energy_breakdown(r, robot) for k, r in paper.items()},
        "oscillation": analysis.oscillation(
            {**paper, **{f"fixtc_dt={r.scenario.dt_s:g}": r for r in floor_runs}}),
        "accuracy_floor": [_summary_of(r) for r in floor_runs],
        "accuracy_floor_fit": analysis.step_power_law(
            [r.scenario.control_period_s or r.scenario.dt_s for r in floor_runs],
            [r.metrics.accuracy_rad[0] for r in floor_runs], TABLE3["fixtc"]["accuracy_rad"][0]),
        "control_period_1ms": _summary_of(runs.control_period_1ms),
    }


@dataclass(frozen=True)
class _StudyContext:
    """What every study of :func:`_studies_summary` reads: the output folder, the paper's arm,
    the paper runs, their horizon (s), the study sizes' switch, processes and progress bars."""

    out: Path
    robot: Robot
    runs: PaperRuns
    duration_s: float
    quick: bool
    workers: int | None
    progress: bool

    @property
    def sizes(self) -> studies.StudySizes:
        """The studies' sizes: :meth:`~fxst.reproduce.studies.StudySizes.quick` or full."""
        return (studies.StudySizes.quick() if self.quick
                else studies.StudySizes(duration_s=self.duration_s))

    @property
    def base_run(self) -> RunResult | None:
        """The paper's FixTC run when the studies share its horizon (else they run their own)."""
        return self.runs.paper["fixtc"] if self.sizes.duration_s == self.duration_s else None


def _studies_summary(ctx: _StudyContext, clock: _StageClock) -> dict[str, Any]:
    """Run the studies beyond the paper, each with its figure, timing each as a stage."""
    steps = (("ablations", _ablations), ("observer", _observer),
             ("fixed_time", _fixed_time), ("step_size", _step_size), ("realism", _realism),
             ("plants", _plants))
    st: dict[str, Any] = {}
    for (key, step), stage in zip(steps, STUDY_STAGES, strict=True):
        st[key] = step(ctx)
        clock.done(stage)
    return st


def _ablations(ctx: _StudyContext) -> dict[str, Any]:
    """Each of the paper's three contributions removed; ``fig_ablations.png``."""
    numbers, abl_runs = studies.ablations(ctx.sizes, ctx.workers, ctx.progress, ctx.base_run)
    figures.fig_error_variants(abl_runs, studies.ABLATIONS, ctx.out / "fig_ablations.png",
                               "Ablations: each of the paper's three contributions removed")
    return numbers


def _observer(ctx: _StudyContext) -> dict[str, Any]:
    """The I&I observer's estimate against the true uncertainty; ``fig_observer.png``."""
    fixtc = ctx.runs.paper["fixtc"]
    numbers, obs_runs = studies.observer_quality(fixtc, ctx.sizes, ctx.workers, ctx.progress)
    figures.fig_observer(fixtc, obs_runs, ctx.out / "fig_observer.png")
    return numbers


def _fixed_time(ctx: _StudyContext) -> dict[str, Any]:
    """The fixed-time claim over many initial states; ``fig_fixed_time.png``."""
    numbers = studies.fixed_time_claim(ctx.robot, ctx.sizes)
    figures.fig_fixed_time(numbers, ctx.out / "fig_fixed_time.png")
    return numbers


def _step_size(ctx: _StudyContext) -> dict[str, Any]:
    """The plant step and the control period varied; ``fig_step_size.png``."""
    numbers = studies.step_size_study(ctx.sizes, ctx.workers, ctx.progress)
    figures.fig_step_size(numbers, ctx.out / "fig_step_size.png")
    return numbers


def _realism(ctx: _StudyContext) -> dict[str, Any]:
    """FixTC with encoder quantisation and measurement noise; ``fig_realism.png``."""
    numbers, real_runs = studies.realism(ctx.sizes, ctx.workers, ctx.progress, ctx.base_run)
    figures.fig_error_variants(real_runs, {}, ctx.out / "fig_realism.png",
                               "FixTC with encoder quantisation and measurement noise")
    return numbers


def _plants(ctx: _StudyContext) -> dict[str, Any]:
    """Plants that are not the model; ``fig_plants.png``. Quick: FixTC and CTC on the paper
    arm, one case a part."""
    quick = ctx.quick
    numbers = plants_study.plants_study(
        robots=("two_link",) if quick else plants_study.ROBOTS,
        controllers=("fixtc", "ctc") if quick else plants_study.CONTROLLERS,
        duration_s=0.5 if quick else 1.0, quick=quick, workers=ctx.workers,
        progress=ctx.progress)
    plants_study.plants_figure(numbers, ctx.out / "fig_plants.png")
    return numbers


def _write_outputs(summary: dict[str, Any], out: Path, clock: _StageClock) -> dict[str, Any]:
    """Write ``summary.json`` and ``REPORT.md`` (its stage times without the report's), then
    ``summary.json`` again with every stage's time and the total (s); returns that summary."""
    summary = _clean(summary)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    write_report(summary, out)
    clock.done("report")
    clock.close()
    timings = clock.timings
    timings["total"] = sum(timings.values())
    summary["wall_time_s"] = dict(timings)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary
