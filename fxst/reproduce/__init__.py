"""``fxst reproduce``: the paper's Figures 2–13 and Table 3, beside the paper's numbers, with
the differences explained, and the studies that go beyond the paper.

>>> from fxst.reproduce import reproduce
>>> summary = reproduce("results/paper", studies=False)   # doctest: +SKIP
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from fxst.blocks.sliding import lemma3_bound, simulate_surface
from fxst.measures.metrics import convergence_time
from fxst.reproduce import analysis, figures, plants_study, studies
from fxst.reproduce.paper import FIGURES, INITIAL_STATES, PEAK_TORQUE_NM, TABLE3
from fxst.reproduce.report import write_report
from fxst.reproduce.runs import run_many
from fxst.reproduce.table3 import table3_rows, write_table3
from fxst.robots.catalog import load_robot
from fxst.rundir import atomic_write_text, prepare_out_dir, versions
from fxst.scenario import Scenario
from fxst.simulation import RunResult

__all__ = ["reproduce", "PAPER_FILES", "STUDY_FILES", "ACCURACY_STEPS"]

PAPER_FILES = tuple(name for name, _ in FIGURES.values()) + (
    "table3.csv", "table3.md", "REPORT.md", "summary.json")
STUDY_FILES = ("fig_ablations.png", "fig_observer.png", "fig_fixed_time.png",
               "fig_step_size.png", "fig_realism.png", "fig_plants.png")
#: Plant step = control period of the accuracy-floor experiment (s).
ACCURACY_STEPS = (2e-4, 1e-4, 5e-5, 2e-5)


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
    summary: dict[str, Any] = {"versions": versions(), "wall_time_s": timings,
                               "settings": {"duration_s": duration_s, "dt_s": 1e-4,
                                            "control_period_s": 1e-4, "studies": studies_on,
                                            "quick": quick}}
    stages = ["paper runs", "figures 2-13", "disagreements", "report"]
    if studies_on:
        stages[3:3] = ["ablations", "observer", "fixed-time sweep", "step sizes", "sensors",
                       "plants"]
    bar = tqdm(stages, desc="fxst reproduce", unit="stage", disable=not progress)
    clock = {"t": time.perf_counter()}

    def stage_done(name: str) -> None:
        now = time.perf_counter()
        timings[name] = now - clock["t"]
        clock["t"] = now
        say(f"  {name}: {timings[name]:.1f} s")
        bar.update()

    # -- the runs the paper shows, plus the accuracy-floor and control-period experiments ----
    base = Scenario(duration_s=duration_s)
    paper_names = ["fixtc", "pid", "finitetc"]
    scen = [base.replace(controller=c) for c in paper_names]
    others = [x0 for x0 in INITIAL_STATES if x0 != (1.5, 0.2)]  # (1.5, 0.2) is the paper run
    ic_scen = [base.replace(controller=c, x0=x0) for c in ("fixtc", "finitetc") for x0 in others]
    floor_dur = min(duration_s, 1.0)
    floor_scen = [Scenario(duration_s=floor_dur, dt_s=h, control_period_s=h)
                  for h in ACCURACY_STEPS]
    coarse = Scenario(duration_s=floor_dur, control_period_s=1e-3)
    results = run_many(scen + ic_scen + floor_scen + [coarse], workers, "paper runs", progress)
    paper = dict(zip(paper_names, results[:3], strict=True))
    ic_runs = results[3:3 + len(ic_scen)]
    floor_runs = results[3 + len(ic_scen):-1]
    coarse_run = results[-1]
    by_ic = {"fixtc": [paper["fixtc"]] + ic_runs[:len(others)],
             "finitetc": [paper["finitetc"]] + ic_runs[len(others):]}
    # order as the paper lists them
    for k in by_ic:
        by_ic[k].sort(key=lambda r: INITIAL_STATES.index(tuple(r.scenario.x0 or ())))
    summary["runs"] = {k: _summary_of(r) for k, r in paper.items()}
    summary["initial_states"] = {k: [_summary_of(r) for r in v] for k, v in by_ic.items()}
    stage_done("paper runs")

    # -- figures 2-13 ----------------------------------------------------------------------
    e0 = [20.0, 2.0, -2.0, -20.0]
    t_s, e_s = simulate_surface(np.array(e0 + [2000.0, -2000.0]), 5, 5, 5 / 3, 3 / 5, 1.0, 1e-5)
    ct = convergence_time(t_s, e_s, 1e-3)
    bound = lemma3_bound(5, 5, 5, 3, 5, 3)
    summary["surface"] = {"e0_rad": e0 + [2000.0, -2000.0], "convergence_time_s": ct.tolist(),
                          "tol_rad": 1e-3, "lemma3_bound_s": bound}
    F = {n: out / f for n, (f, _) in FIGURES.items()}
    cap = {n: f"Fig. {n} — {c}" for n, (_, c) in FIGURES.items()}
    figures.fig_surface(t_s, e_s[:, :4], e0, ct[:4], bound, F[2])
    fix = {"fixtc": paper["fixtc"]}
    figures.fig_tracking(fix, F[3], cap[3])
    figures.fig_error(fix, F[4], cap[4])
    figures.fig_sliding(fix, F[5], cap[5])
    figures.fig_control(fix, F[6], cap[6])
    figures.fig_tracking(paper, F[7], cap[7])
    figures.fig_error(paper, F[8], cap[8])
    figures.fig_sliding({k: paper[k] for k in ("finitetc", "fixtc")}, F[9], cap[9])
    figures.fig_control(paper, F[10], cap[10])
    figures.fig_by_initial_state(by_ic, "e", F[11], cap[11])
    figures.fig_by_initial_state(by_ic, "s", F[12], cap[12])
    figures.fig_by_initial_state(by_ic, "u", F[13], cap[13])
    write_table3(paper, out)
    summary["table3"] = table3_rows(paper)
    stage_done("figures 2-13")

    # -- the differences, and the experiments that explain them -----------------------------
    summary["disagreements"] = {
        "peak_torque": {"paper_Nm": list(PEAK_TORQUE_NM),
                        "ours_Nm": list(paper["fixtc"].metrics.peak_torque_Nm),
                        **analysis.initial_torque(base, robot, PEAK_TORQUE_NM[0])},
        "energy": {k: analysis.energy_breakdown(r, robot) for k, r in paper.items()},
        "oscillation": analysis.oscillation(
            {**paper, **{f"fixtc_dt={r.scenario.dt_s:g}": r for r in floor_runs}}),
        "accuracy_floor": [_summary_of(r) for r in floor_runs],
        "accuracy_floor_fit": analysis.step_power_law(
            [r.scenario.control_period_s or r.scenario.dt_s for r in floor_runs],
            [r.metrics.accuracy_rad[0] for r in floor_runs], TABLE3["fixtc"]["accuracy_rad"][0]),
        "control_period_1ms": _summary_of(coarse_run),
    }
    stage_done("disagreements")

    # -- beyond the paper -------------------------------------------------------------------
    if studies_on:
        sizes = studies.StudySizes.quick() if quick else studies.StudySizes(duration_s=duration_s)
        base_run = paper["fixtc"] if sizes.duration_s == duration_s else None
        st: dict[str, Any] = {}
        st["ablations"], abl_runs = studies.ablations(sizes, workers, progress, base_run)
        figures.fig_error_variants(abl_runs, studies.ABLATIONS,
                                   out / "fig_ablations.png",
                                   "Ablations: each of the paper's three contributions removed")
        stage_done("ablations")
        st["observer"], obs_runs = studies.observer_quality(paper["fixtc"], sizes, workers,
                                                            progress)
        figures.fig_observer(paper["fixtc"], obs_runs, out / "fig_observer.png")
        stage_done("observer")
        st["fixed_time"] = studies.fixed_time_claim(robot, sizes)
        figures.fig_fixed_time(st["fixed_time"], out / "fig_fixed_time.png")
        stage_done("fixed-time sweep")
        st["step_size"] = studies.step_size_study(sizes, workers, progress)
        figures.fig_step_size(st["step_size"], out / "fig_step_size.png")
        stage_done("step sizes")
        st["realism"], real_runs = studies.realism(sizes, workers, progress, base_run)
        figures.fig_error_variants(real_runs, {}, out / "fig_realism.png",
                                   "FixTC with encoder quantisation and measurement noise")
        stage_done("sensors")
        # plants that are not the model: quick = FixTC and CTC on the paper arm, one case a part
        st["plants"] = plants_study.plants_study(
            robots=("two_link",) if quick else plants_study.ROBOTS,
            controllers=("fixtc", "ctc") if quick else plants_study.CONTROLLERS,
            duration_s=0.5 if quick else 1.0, quick=quick, workers=workers, progress=progress)
        plants_study.plants_figure(st["plants"], out / "fig_plants.png")
        stage_done("plants")
        summary["studies"] = st

    summary = _clean(summary)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    write_report(summary, out)
    stage_done("report")
    bar.close()
    timings["total"] = sum(timings.values())
    summary["wall_time_s"] = dict(timings)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    say(f"  total: {summary['wall_time_s']['total']:.1f} s → {out}")
    return summary
