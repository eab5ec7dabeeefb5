"""Peak memory of one run against its simulated horizon: a long run needs no more memory than a
short one, apart from what it records.

Each case runs in a fresh subprocess (peak RSS from ``getrusage``): the paper arm with computed
torque (``ctc``, smooth at a 1 ms step) for 5 s and for ``--long`` s, without a record, and the
long run with one tick in 1000 recorded. The old engine sampled the reference, ``d(t)`` and the
perturbed inertials for the whole horizon up front (``(2 n_steps + 1) × (2 + 2·9)`` floats: 1.9 GB
for a 1-hour run at 1e-4 s); now they are sampled in blocks. Usage:
``python benchmarks/bench_memory.py [--long 600]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def child(duration: float, record_every: int | None) -> None:
    """One run; prints peak RSS (MB) and wall time (s) as JSON."""
    from fxst import Scenario, load_robot
    from fxst.engine import run_batch
    from fxst.scenario import resolve

    robot = load_robot("two_link")
    run = resolve(Scenario(controller="ctc", dt_s=1e-3, duration_s=duration), robot)
    t0 = time.perf_counter()
    res = run_batch(run, record_every=record_every)
    wall = time.perf_counter() - t0
    assert res.failure == ("",), res.failure
    print(json.dumps({"peak_rss_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "wall_s": wall, "recorded_ticks": len(res.t)}))


def measure(duration: float, record_every: int | None) -> dict:
    args = [sys.executable, __file__, "--child", str(duration)]
    if record_every:
        args += ["--record-every", str(record_every)]
    out = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--long", type=float, default=600.0, help="the long horizon, s")
    ap.add_argument("--child", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--record-every", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        child(a.child, a.record_every)
        return
    rows = [("5 s, no record", measure(5.0, None)),
            (f"{a.long:g} s, no record", measure(a.long, None)),
            (f"{a.long:g} s, every 1000th tick", measure(a.long, 1000))]
    base = rows[0][1]["peak_rss_MB"]
    print("two_link, ctc, dt = 1e-3 s, one run per fresh process")
    for label, r in rows:
        print(f"{label:28s} peak RSS {r['peak_rss_MB']:7.1f} MB ({r['peak_rss_MB'] / base:.3f}× "
              f"the 5-s run), {r['recorded_ticks']} ticks recorded, wall {r['wall_s']:.1f} s")


if __name__ == "__main__":
    main()
