"""The runs ``fxst reproduce`` starts from: the paper's three controllers on its scenario, FixTC
and FiniteTC from the paper's other initial states, and the accuracy-floor and control-period
experiments, simulated in one batch of independent runs."""

from __future__ import annotations

from dataclasses import dataclass

from fxst.reproduce.paper import INITIAL_STATES
from fxst.reproduce.runs import run_many
from fxst.scenario import Scenario
from fxst.simulation import RunResult

__all__ = ["PaperRuns", "paper_runs", "PAPER_CONTROLLERS", "INITIAL_STATE_CONTROLLERS",
           "ACCURACY_STEPS"]

#: The paper's controllers, in the order of its Table 3.
PAPER_CONTROLLERS = ("fixtc", "pid", "finitetc")
#: The controllers run from every initial state of the paper (Figures 11–13).
INITIAL_STATE_CONTROLLERS = ("fixtc", "finitetc")
#: Plant step = control period of the accuracy-floor experiment (s).
ACCURACY_STEPS = (2e-4, 1e-4, 5e-5, 2e-5)


@dataclass(frozen=True)
class PaperRuns:
    """The results of :func:`paper_runs`.

    Attributes:
        base: the paper's scenario (section 5.1) at the reproduction's horizon.
        paper: the runs of the paper's scenario, by controller name (``PAPER_CONTROLLERS``).
        by_initial_state: FixTC's and FiniteTC's runs from each of ``INITIAL_STATES``, in the
            paper's order (the paper's own run among them).
        accuracy_floor: FixTC with plant step = control period = each of ``ACCURACY_STEPS``.
        control_period_1ms: FixTC with a 1e-3 s control period (plant step 1e-4 s).
    """

    base: Scenario
    paper: dict[str, RunResult]
    by_initial_state: dict[str, list[RunResult]]
    accuracy_floor: list[RunResult]
    control_period_1ms: RunResult


def paper_runs(duration_s: float, workers: int | None, progress: bool) -> PaperRuns:
    """Simulate every run of :class:`PaperRuns`: the paper runs over ``duration_s`` (s), the
    accuracy-floor and control-period runs over at most 1 s, on ``workers`` processes."""
    base = Scenario(duration_s=duration_s)
    others = [x0 for x0 in INITIAL_STATES if x0 != (1.5, 0.2)]  # (1.5, 0.2) is the paper run
    scen = [base.replace(controller=c) for c in PAPER_CONTROLLERS]
    ic_scen = [base.replace(controller=c, x0=x0) for c in INITIAL_STATE_CONTROLLERS
               for x0 in others]
    floor_dur = min(duration_s, 1.0)
    floor_scen = [Scenario(duration_s=floor_dur, dt_s=h, control_period_s=h)
                  for h in ACCURACY_STEPS]
    coarse = Scenario(duration_s=floor_dur, control_period_s=1e-3)
    results = run_many(scen + ic_scen + floor_scen + [coarse], workers, "paper runs", progress)
    n_paper, n_ic = len(scen), len(ic_scen)
    paper = dict(zip(PAPER_CONTROLLERS, results[:n_paper], strict=True))
    ic_runs = results[n_paper:n_paper + n_ic]
    return PaperRuns(base=base, paper=paper,
                     by_initial_state=_by_initial_state(paper, ic_runs, len(others)),
                     accuracy_floor=results[n_paper + n_ic:-1],
                     control_period_1ms=results[-1])


def _by_initial_state(paper: dict[str, RunResult], ic_runs: list[RunResult],
                      per_controller: int) -> dict[str, list[RunResult]]:
    """The paper run and ``per_controller`` runs from the other initial states, per controller
    of ``INITIAL_STATE_CONTROLLERS``, ordered as the paper lists the initial states."""
    by_ic = {c: [paper[c]] + ic_runs[i * per_controller:(i + 1) * per_controller]
             for i, c in enumerate(INITIAL_STATE_CONTROLLERS)}
    for k in by_ic:
        by_ic[k].sort(key=lambda r: INITIAL_STATES.index(tuple(r.scenario.x0 or ())))
    return by_ic
