"""Time ``fxst bench`` on the shipped suite: wall time of the whole bench, plant run-steps per
second of the whole bench (planning, workers, Parquet, leaderboard included) beside
``simulate_batch``'s raw figure for the same batches (the steps over the summed wall time of
the batch calls, per worker process, and × the workers: the ceiling).

Budgets (this project's 2-core machine, every built-in controller), each printed as met or
not: the quick board ≤ 3 min and the full one ≤ 25 min (the task families' budget), ≤ 75 s and
≤ 8 min (the speed goal). ``--mode both`` times the quick board, then the full one.
``--controllers a,b`` runs a fraction (the suite's two references are always added) and
``--tasks`` a fraction of the tasks; the wall time is extrapolated to the whole bench by the
number of (controller, task) chunks. The load average is printed: other processes on the
machine distort the timings.

Usage: ``python benchmarks/bench_suite.py [--mode quick|full|both] [--controllers all|a,b]
[--tasks ur5/*] [--workers N] [--keep DIR]`` (``--full``: ``--mode full``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from tabulate import tabulate

from fxst.bench import BenchOptions, load_suite, run_bench
from fxst.bench.runs.runner import controller_specs
from fxst.bench.tasks.suite import plan_tasks
from fxst.sweep.execute import local_layout

#: the budgets of each mode's whole board (s): the task families' and the speed goal's
BUDGETS_S = {"quick": (("families", 180.0), ("speed", 75.0)),
             "full": (("families", 25 * 60.0), ("speed", 8 * 60.0))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", choices=("quick", "full", "both"), default="quick")
    ap.add_argument("--full", action="store_true", help="the full suite: --mode full")
    ap.add_argument("--controllers", default="all", help="'all' or a comma-separated list")
    ap.add_argument("--tasks", default=None, help="a fraction of the tasks (robot/condition, "
                    "robot/*, */condition; comma-separated), extrapolated by chunk count")
    ap.add_argument("--workers", type=int, default=None, help="local worker processes")
    ap.add_argument("--keep", metavar="DIR", help="write the bench here (default: a temp dir)")
    args = ap.parse_args()
    modes = ("quick", "full") if args.mode == "both" else ("full",) if args.full else (args.mode,)
    for mode in modes:
        time_mode(args, full=mode == "full")


def time_mode(args: argparse.Namespace, *, full: bool) -> None:
    """Run and time one mode's board; print its table and its budgets."""
    suite = load_suite()
    names = args.controllers.split(",")
    tasks = args.tasks.split(",") if args.tasks else None
    n_run = len(controller_specs(names, suite))
    n_all = len(controller_specs(["all"], suite))
    t_all, _ = plan_tasks(suite, quick=not full)
    t_run, _ = plan_tasks(suite, quick=not full, only=tuple(tasks) if tasks else None)
    share = (n_run * len(t_run)) / (n_all * len(t_all))
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        keep = args.keep and (os.path.join(args.keep, "full" if full else "quick")
                              if args.mode == "both" else args.keep)
        out = keep or os.path.join(tmp, "bench")
        t0 = time.perf_counter()
        res = run_bench(None, out, BenchOptions(controllers=tuple(names), quick=not full,
                                                workers=args.workers,
                                                tasks=tuple(tasks) if tasks else None,
                                                progress=False))
        wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    workers, _ = local_layout(res.n_runs, args.workers, 1)
    rows = [
        ["mode", "full" if full else "quick"],
        ["controllers run (with the references)", f"{n_run} of {n_all}"],
        ["tasks run", f"{len(t_run)} of {len(t_all)}"],
        ["runs", res.n_runs],
        ["failed runs", res.n_failed],
        ["wall time (s)", f"{wall:.1f}"],
        ["extrapolated to the whole bench, by chunks (s)", f"{wall / share:.1f}"],
        ["plant run-steps", f"{res.run_steps:.3e}"],
        ["whole bench, run-steps/s", f"{res.run_steps / wall:.3e}"],
        ["simulate_batch raw, run-steps/s per worker",
         f"{res.run_steps / res.batch_wall_s:.3e}" if res.batch_wall_s else "—"],
        [f"simulate_batch raw × {workers} workers",
         f"{workers * res.run_steps / res.batch_wall_s:.3e}" if res.batch_wall_s else "—"],
        ["load average before / after", f"{load0[0]:.2f} / {load1[0]:.2f}"],
    ]
    print(tabulate(rows, headers=["quantity", "value"], tablefmt="github"))
    whole = wall / share
    for goal, limit in BUDGETS_S["full" if full else "quick"]:
        print(f"{'full' if full else 'quick'} board {whole:.0f} s against the {goal} budget of "
              f"{limit:.0f} s: {'met' if whole <= limit else 'NOT met'}")


if __name__ == "__main__":
    main()
