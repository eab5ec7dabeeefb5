"""Time the batched engine on the paper's FixTC scenario (section 5.1, 2-link, RK4, plant step
1e-4 s): µs per simulated plant step per run for N = 1, 16, 256, 1024 runs in lock-step, with 1
and with all-cores OpenMP threads, and the peak memory of a 1024-run sweep without stored
trajectories.

Targets (2-core machine): ≤ 2.3 µs per step per run at N ≥ 256; ≤ 2 GB for the 1024-run sweep.
The initial states are uniform in the box of ``fixed_time_sweep.toml``; runs keep online metrics
only (no trajectory), as a sweep does. N = 1 is also timed on the single-run path
(``fxst.simulate``: ``pin.aba`` directly), the baseline of the speed-up column. Timings are the
best of ``--repeat``; the load average is printed because other processes on the machine
distort them (OpenMP threads spin-wait: on a busy machine 2 threads can be slower than 1).

Usage: ``python benchmarks/bench_engine.py [--duration 0.2] [--repeat 3] [--sizes 1,16,256,1024]
[--memory-duration 5] [--no-memory]``.

``--chunks``: the bench's batches instead (the shipped suite's quick mode, ur5, clipped at its
limits, dt 4e-4 s, one thread, ``--duration`` s of each run), for the batch of a tracking task
(``ur5/inertial``: the tasks that differ only in the plant) and of a family's
(``ur5/line``), each holding every controller (:func:`fxst.bench.runs.runner.plan_batches`):
µs per run-step of the batch's chunks each alone (4 runs: the bench before its batches), of the
batch, and of the same runs at their own 64-run rate (each chunk's runs repeated to 64, from
states 1e-3 rad apart: its controller on its task's plant, sensor and actuator, so that a
MuJoCo plant's or a sensor's own cost is in the baseline too); the figures are the ratios to
that (target: the bench's batch within 1.5×).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.engine import Backend, run_batch
from fxst.robots.dynamics import default_threads
from fxst.scenario import resolve

LOW, HIGH = np.array([-2.0, -2.5]), np.array([2.0, 2.5])


def time_batch(robot, s: Scenario, n: int, threads: int, repeat: int) -> float:
    """Best wall time (s) of ``n`` FixTC runs in lock-step through the pool backend."""
    x0 = np.random.default_rng(0).uniform(LOW, HIGH, (n, 2)).T
    best = np.inf
    run = resolve(s, robot)
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_batch(run, x0=x0, backend=Backend("pool", threads))  # online metrics, no record
        best = min(best, time.perf_counter() - t0)
    return best


def chunk_table(duration: float, repeat: int, controllers: list[str],
                tasks: tuple[str, ...] = ("ur5/inertial", "ur5/line")) -> None:
    """Print the bench-batch table of ``--chunks`` (see the module docstring)."""
    from fxst.bench import load_suite
    from fxst.bench.runs.runner import controller_specs, plan_batches, plan_chunks
    from fxst.bench.tasks.suite import plan_tasks
    from fxst.sweep.batch import simulate_batch

    suite = load_suite()
    robot = load_robot("ur5")
    ur5 = [t for t in plan_tasks(suite, quick=True)[0] if t.robot == "ur5"]
    specs = controller_specs(controllers, suite)
    chunks = plan_chunks(suite, specs, ur5, {"ur5": robot}, quick=True)
    batches = plan_batches(chunks)
    short = [[s.replace(duration_s=duration) for s in c.scenarios] for c in chunks]

    def rate(runs) -> float:  # µs per run-step, best of `repeat`
        best = min(_timed(lambda: simulate_batch(runs, robot, threads=1)) for _ in range(repeat))
        return best / round(duration / runs[0].dt_s) / len(runs) * 1e6

    rows, worst = [], 0.0
    for task in tasks:
        first = next(c for c in chunks if c.task.task_id == task)
        wide = next(b for b in batches if first.chunk_id in b)
        batch = [s for i in wide for s in short[i]]
        # each chunk's runs at their own N = 64 rate, and the chunk alone
        at64 = chunk = 0.0
        for i in wide:
            one = short[i]
            many = [one[j % len(one)].replace(x0=tuple(x + 1e-3 * (j // len(one))
                                                      for x in one[j % len(one)].x0))
                    for j in range(64)]
            at64 += len(one) * rate(many)
            chunk += len(one) * rate(one)
        at64, chunk = at64 / len(batch), chunk / len(batch)
        controllers = {chunks[i].controller for i in wide}
        got = rate(batch)
        worst = max(worst, got / at64)
        rows.append([task, len(batch), len(controllers), len(wide), chunk, chunk / at64, got,
                     got / at64, at64])
    load = os.getloadavg()
    print(f"ur5 quick bench batches, clipped, dt 4e-4 s, {duration:g} s per run, 1 thread, best "
          f"of {repeat}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(tabulate(rows, headers=["batch of", "runs", "controllers", "chunks",
                                  "chunks alone µs/run-step", "× N=64", "batch µs/run-step",
                                  "× N=64", "N=64 µs/run-step"], floatfmt=".2f"))
    print(f"the bench's batch within {worst:.2f}× of N = 64 (target <= 1.5): "
          f"{'met' if worst <= 1.5 else 'NOT met'}")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def memory_child(n: int, duration: float) -> None:
    """Run an ``n``-run sweep (one chunk, this process) and print its peak RSS as JSON."""
    from fxst.sweep import SweepOptions, SweepSpec, run_sweep

    spec = SweepSpec.from_dict({"duration": duration, "chunk_size": n, "x0": {
        "sample": "uniform", "count": n, "low": LOW.tolist(), "high": HIGH.tolist(),
        "seed": 0}})
    with tempfile.TemporaryDirectory() as tmp, open(os.devnull, "w") as quiet:
        t0 = time.perf_counter()
        run_sweep(spec, os.path.join(tmp, "out"),
                  SweepOptions(workers=1, progress=False, plot=False), stream=quiet)
        wall = time.perf_counter() - t0
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"runs": n, "duration_s": duration, "peak_rss_MB": rss_kb / 1024,
                      "wall_s": wall}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.2, help="simulated s per timing")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="1,16,256,1024")
    ap.add_argument("--memory-duration", type=float, default=5.0,
                    help="simulated s of the 1024-run memory check")
    ap.add_argument("--no-memory", action="store_true")
    ap.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--chunks", action="store_true", help="the bench-batch table instead")
    ap.add_argument("--controllers", default="all", help="of --chunks, comma-separated (the "
                    "suite's references are added)")
    args = ap.parse_args()
    if args.chunks:
        chunk_table(args.duration, args.repeat, args.controllers.split(","))
        return
    if args.memory_child:
        memory_child(args.memory_child, args.memory_duration)
        return
    robot = load_robot("two_link")
    s = resolve(Scenario(duration_s=args.duration), robot).scenario
    steps = int(round(args.duration / s.dt_s))
    cores = default_threads()
    load = os.getloadavg()
    t_single = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate(s, robot)
        t_single = min(t_single, time.perf_counter() - t0)
    single_us = t_single / steps * 1e6
    thread_counts = sorted({1, cores})
    rows = [["1 (fxst.simulate)", "-", single_us, 1.0]]
    best_large = np.inf
    for n in (int(x) for x in args.sizes.split(",")):
        for th in thread_counts:
            us = time_batch(robot, s, n, th, args.repeat) / steps / n * 1e6
            rows.append([n, th, us, single_us / us])
            if n >= 256:
                best_large = min(best_large, us)
    print(f"two_link, section 5.1, FixTC, RK4 at dt = {s.dt_s:g} s, {args.duration:g} s "
          f"({steps} steps) per timing, best of {args.repeat}; {cores} cores, load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start, "
          f"{os.getloadavg()[0]:.2f} at end")
    print(tabulate(rows, headers=["runs N", "OpenMP threads", "µs / step / run",
                                  "speed-up vs single run"], floatfmt=".3f"))
    if np.isfinite(best_large):
        print(f"best at N >= 256: {best_large:.2f} µs per step per run (target <= 2.3): "
              f"{'met' if best_large <= 2.3 else 'NOT met'}")
    if not args.no_memory:
        n = 1024
        out = subprocess.run([sys.executable, __file__, "--memory-child", str(n),
                              "--memory-duration", str(args.memory_duration)],
                             capture_output=True, text=True, check=True)
        mem = json.loads(out.stdout.strip().splitlines()[-1])
        per_step = mem["wall_s"] / (mem["duration_s"] / s.dt_s) / n * 1e6
        print(f"{n}-run sweep of {mem['duration_s']:g} s (one chunk, one process, no "
              f"trajectories): peak RSS {mem['peak_rss_MB']:.0f} MB (target <= 2048): "
              f"{'met' if mem['peak_rss_MB'] <= 2048 else 'NOT met'}; wall "
              f"{mem['wall_s']:.1f} s = {per_step:.2f} µs per step per run")


if __name__ == "__main__":
    main()
