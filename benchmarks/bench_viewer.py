"""Time and size of the HTML export (``fxst view RUN --html FILE``) for a 5-s run.

Runs, once each: two_link (the paper's section 5.1, plant step 1e-4 s: 50 001 samples) and ur5
(its default scenario, step 1e-3 s), writes their run directories to a temporary folder, then
times the export (reading the run, loading the robot and its meshes, building the scene and
animation, ``static_html()``, writing the file; best of ``--repeat``) and prints the file size.
Targets: two_link ≤ 3 s and ≤ 5 MB; ur5 ≤ 15 MB (its meshes are inlined).
Usage: ``python benchmarks/bench_viewer.py [--repeat 3] [--duration 5]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from tabulate import tabulate

from fxst import Scenario, simulate
from fxst.rundir import prepare_out_dir, write_run
from fxst.viewer import load_motion, write_html

CASES = {
    "two_link": (Scenario(), 3.0, 5.0),
    "ur5": (Scenario(robot="ur5", dt_s=1e-3, control_period_s=1e-3), None, 15.0),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, (scenario, max_s, max_mb) in CASES.items():
            run_dir = Path(tmp) / name
            result = simulate(scenario.replace(duration_s=args.duration))
            write_run(result, prepare_out_dir(run_dir, force=False))
            html = Path(tmp) / f"{name}.html"
            best = float("inf")
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                info = write_html(load_motion(run_dir), html, force=True)
                best = min(best, time.perf_counter() - t0)
            size_mb = os.path.getsize(html) / 1e6
            rows.append([name, len(result.trajectory.t), info.frames, best,
                         f"≤ {max_s:g}" if max_s else "-", size_mb, f"≤ {max_mb:g}",
                         "ok" if (max_s is None or best <= max_s) and size_mb <= max_mb
                         else "OVER"])
    print(tabulate(rows, headers=["robot", "samples", "frames", "export (s)", "target (s)",
                                  "size (MB)", "target (MB)", ""], floatfmt=".3g"))
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
