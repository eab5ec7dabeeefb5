"""Write ``tests/golden/golden.json``: the numbers of today's engine, frozen before a refactor.

Run from the repository root: ``python tests/golden/make_golden.py``. The cases: the paper's
section 5.1 scenario (5 s) with FixTC, PID and FiniteTC, ``fxst run --robot ur5`` (FixTC, 5 s),
and a 64-run batch (FixTC on the paper arm, x0 seeded uniform in ±2 rad, 1 s). Floats are
written with ``repr`` (JSON round-trips them bit for bit); inf/NaN as strings.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from fxst import Scenario, load_robot, simulate
from fxst.scenario import resolve
from fxst.sweep.batch import simulate_batch

METRICS = ("convergence_time_s", "accuracy_rad", "energy_N2m2s", "peak_torque_Nm",
           "chattering_index_Nm")
OUT = Path(__file__).with_name("golden.json")


def enc(x: float) -> float | str:
    """A float for JSON: finite as is, else its name."""
    return float(x) if math.isfinite(x) else repr(float(x))


def run_case(scenario: Scenario) -> dict:
    """Metrics and the final state of one run."""
    r = simulate(scenario)
    m = r.metrics
    tr = r.trajectory
    return {"failure": tr.failure,
            **{k: [enc(x) for x in getattr(m, k)] for k in METRICS},
            "q_final": [enc(x) for x in tr.q[-1]], "v_final": [enc(x) for x in tr.v[-1]],
            "u_sum": enc(float(np.abs(tr.u).sum())), "e_sum": enc(float(np.abs(tr.e).sum()))}


def batch_scenarios() -> tuple[list[Scenario], object]:
    """The 64 scenarios of the batch case (resolved) and their robot."""
    robot = load_robot("two_link")
    rng = np.random.default_rng(20261215)
    x0s = rng.uniform(-2.0, 2.0, (64, 2))
    scen = [resolve(Scenario(controller="fixtc", duration_s=1.0,
                             x0=(float(a), float(b))), robot).scenario for a, b in x0s]
    return scen, robot


def batch_case() -> list[dict]:
    """Per-run metrics of the 64-run batch."""
    scen, robot = batch_scenarios()
    res = simulate_batch(scen, robot)
    return [{"failure": f, **{k: [enc(x) for x in getattr(m, k)] for k in METRICS}}
            for m, f in zip(res.metrics, res.failure, strict=True)]


CASES = {
    "paper_fixtc": Scenario(controller="fixtc"),
    "paper_pid": Scenario(controller="pid"),
    "paper_finitetc": Scenario(controller="finitetc"),
    "ur5_fixtc": Scenario(robot="ur5"),
}


def all_cases() -> dict:
    """Every case's numbers, as written to ``golden.json``."""
    data = {name: run_case(s) for name, s in CASES.items()}
    data["batch64"] = batch_case()
    return data


def main() -> int:
    """Write ``golden.json``; with ``--print``, print the numbers as JSON instead."""
    data = all_cases()
    if "--print" in sys.argv[1:]:
        print(json.dumps(data))
        return 0
    OUT.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
