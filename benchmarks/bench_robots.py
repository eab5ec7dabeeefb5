"""Robot loading and the n-DOF run: the figures of issue 4's performance targets.

Prints

- the time to load each catalogue robot by name, warm (in this process, best of ``--repeat``)
  and, for ur5 and panda, cold (a fresh Python process: import of fxst and Pinocchio included);
  target ≤ 1 s;
- the wall time of ``fxst robots`` in a fresh process (best of ``--repeat``); target ≤ 2 s;
- the UR5 paper-style run (FixTC, default gains and n-DOF scenario, 5 s at dt = 1e-4 s) in µs
  per plant step, against the two_link paper run measured in the same process (the ratio is
  what to compare across machines: timings are noisy on a shared machine).

Usage: ``python benchmarks/bench_robots.py [--repeat 3] [--duration 5]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import timeit

from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.robots.catalog import catalogue

COLD = ("import time; t0 = time.perf_counter(); from fxst import load_robot; "
        "load_robot({name!r}); print(time.perf_counter() - t0)")


def best_time(fn, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def cold_load_s(name: str, repeat: int) -> float:
    """Best time (s) to import fxst and load ``name`` in a fresh interpreter."""
    times = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", COLD.format(name=name)], check=True,
                             capture_output=True, text=True).stdout
        times.append(float(out.strip().splitlines()[-1]))
    return min(times)


def fxst_robots_s(repeat: int) -> float:
    """Best wall time (s) of ``fxst robots`` in a fresh interpreter."""
    def once() -> None:
        subprocess.run([sys.executable, "-m", "fxst.cli", "robots"], check=True,
                       capture_output=True)
    return best_time(once, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(timings are noisy when the machine is shared)\n")

    rows = []
    for e in catalogue():
        warm = best_time(lambda e=e: load_robot(e.name), args.repeat)
        cold = cold_load_s(e.name, args.repeat) if e.name in ("ur5", "panda") else None
        rows.append([e.name, e.dof, warm * 1e3, "" if cold is None else f"{cold:.3f}"])
    print(tabulate(rows, headers=["robot", "DOF", "load, warm (ms)", "load, cold (s)"],
                   floatfmt=("", "", ".1f", ".3f")))
    worst_cold = max(float(r[3]) for r in rows if r[3])
    print(f"cold load (ur5, panda) ≤ 1 s: {worst_cold:.3f} s, "
          f"{'met' if worst_cold <= 1.0 else 'NOT met'}")
    listing = fxst_robots_s(args.repeat)
    print(f"`fxst robots`: {listing:.3f} s (target ≤ 2 s): "
          f"{'met' if listing <= 2.0 else 'NOT met'}\n")

    steps = int(round(args.duration / 1e-4))
    runs = []
    for name in ("two_link", "ur5"):
        robot = load_robot(name)
        sc = Scenario(robot=name, controller="fixtc", duration_s=args.duration)
        result = {}

        def once(sc=sc, robot=robot, result=result) -> None:
            result["r"] = simulate(sc, robot)
        t = best_time(once, args.repeat)
        acc = max(result["r"].metrics.accuracy_rad)
        runs.append([name, robot.nv, t / steps * 1e6, t, acc])
    base = runs[0][2]
    for r in runs:
        r.append(r[2] / base)
    print(f"FixTC, default scenario, {args.duration:g} s at dt = 1e-4 s ({steps} plant steps), "
          f"best of {args.repeat}")
    print(tabulate(runs, headers=["robot", "DOF", "µs / plant step", "wall time (s)",
                                  "accuracy (rad)", "× two_link"],
                   floatfmt=("", "", ".1f", ".2f", ".2e", ".2f")))


if __name__ == "__main__":
    main()
