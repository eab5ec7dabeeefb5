"""Time one sweep batch on a quiet machine and beside one busy process, with fxst's default
threads (the cores free of other work when the batch starts, :mod:`fxst.threads`), with the
old default (2 spinning threads whatever the load) and with 2 sleeping threads
(``OMP_WAIT_POLICY=passive``), and print the slow-down each suffers under load.

The batch: ``N`` (256) runs of the paper's FixTC scenario (2-link, RK4, plant step 1e-4 s,
``--duration`` 0.5 s), initial states uniform in the box of ``fixed_time_sweep.toml``, through
:func:`fxst.sweep.batch.simulate_batch` with the engine's default threads (the cores) — what
``fxst sweep`` does with a single chunk. Each timing runs in a fresh subprocess (the policy is
read when OpenMP is loaded), the same kind of process for both policies; the busy process is
``python -c "while True: pass"``, started before and killed after the timed one. Also printed:
µs per plant step per run, so the quiet columns give the policy's own cost, and the load
average (other work on the machine distorts every number).

Measured before the change (issue "one engine", item 6, 2 cores): 6.0 s quiet, 34.8 s beside a
busy process (5.8×) for a 256-run 1-s sweep with spinning threads.

Usage: ``python benchmarks/bench_load.py [--n 256] [--duration 0.5] [--threads T] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from tabulate import tabulate

#: name → (OMP_WAIT_POLICY or None, threads or None for fxst's default)
POLICIES = {"default (free cores)": (None, None), "old (2 spinning threads)": (None, 2),
            "2 sleeping threads (passive)": ("passive", 2)}


def child(n: int, duration: float, threads: int | None, repeat: int) -> None:
    """Time ``simulate_batch`` here; print ``{"wall_s", "steps", "policy"}`` as JSON."""
    from fxst.sweep import SweepSpec, plan, simulate_batch

    spec = SweepSpec.from_dict({"duration": duration, "chunk_size": n, "x0": {
        "sample": "uniform", "count": n, "low": [-2.0, -2.5], "high": [2.0, 2.5], "seed": 0}})
    p = plan(spec)
    scenarios = [r.scenario for r in p.runs]
    robot = p.robots["two_link"]
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate_batch(scenarios, robot, threads)
        best = min(best, time.perf_counter() - t0)
    steps = round(duration / scenarios[0].dt_s)
    print(json.dumps({"wall_s": best, "steps": steps,
                      "policy": os.environ.get("OMP_WAIT_POLICY")}))


def timed(policy: str | None, busy: bool, args: argparse.Namespace) -> dict:
    """One child run, with ``policy`` (None: fxst's default) and maybe a busy neighbour."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if policy is not None:
        env["OMP_WAIT_POLICY"] = policy
    cmd = [sys.executable, __file__, "--child", "--n", str(args.n), "--duration",
           str(args.duration), "--repeat", str(args.repeat)]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True,
                             timeout=3600)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=256, help="runs in the batch")
    ap.add_argument("--duration", type=float, default=0.5, help="simulated time (s)")
    ap.add_argument("--threads", type=int, default=None, help="OpenMP threads (default: cores)")
    ap.add_argument("--repeat", type=int, default=1, help="best of this many timings")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.n, args.duration, args.threads, args.repeat)
        return
    load_before = os.getloadavg()
    rows = []
    for name, (policy, n_threads) in POLICIES.items():
        args.threads = n_threads
        quiet = timed(policy, False, args)
        busy = timed(policy, True, args)
        per = 1e6 / (args.n * quiet["steps"])
        rows.append([name, quiet["policy"], quiet["wall_s"], busy["wall_s"],
                     busy["wall_s"] / quiet["wall_s"], quiet["wall_s"] * per,
                     busy["wall_s"] * per])
    load_after = os.getloadavg()
    print(f"N = {args.n} runs, {args.duration:g} s simulated, threads "
          f"per policy, {os.cpu_count()} cores; load average "
          f"{load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(tabulate(rows, headers=["policy", "OMP_WAIT_POLICY in the child", "quiet (s)",
                                  "1 busy process (s)", "slow-down ×", "quiet µs/run-step",
                                  "busy µs/run-step"], floatfmt=".3g"))
    print("slow-down × = beside one busy process / quiet; a fair share on 2 cores is the quiet "
          "time at 1 thread over the quiet time at 2")


if __name__ == "__main__":
    main()
