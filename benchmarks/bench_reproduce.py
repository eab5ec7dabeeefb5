"""Wall time of ``fxst reproduce``: the paper part (target ≤ 60 s) and the full report with the
studies (target ≤ 10 min), on this machine, with the time of each stage.

Usage: ``python benchmarks/bench_reproduce.py [--skip-studies]``. The ratio column compares
each stage with one single 5-s FixTC run measured first in the same process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.reproduce import reproduce


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-studies", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    simulate(Scenario(), load_robot("two_link"))
    one_run = time.perf_counter() - t0
    print(f"one 5-s FixTC run: {one_run:.2f} s")
    cases = [("paper figures + table", False)]
    if not args.skip_studies:
        cases.append(("full report with studies", True))
    for label, studies_on in cases:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            s = reproduce(Path(tmp) / "out", studies_on=studies_on, progress=False,
                          log=lambda _: None)
            total = time.perf_counter() - t0
        rows = [[k, v, v / one_run] for k, v in s["wall_time_s"].items() if k != "total"]
        rows.append(["total", total, total / one_run])
        target = 600.0 if studies_on else 60.0
        print(f"\n{label}: {total:.1f} s (target ≤ {target:g} s: "
              f"{'met' if total <= target else 'NOT met'})")
        print(tabulate(rows, headers=["stage", "wall time (s)", "× one run"], floatfmt=".1f"))


if __name__ == "__main__":
    main()
