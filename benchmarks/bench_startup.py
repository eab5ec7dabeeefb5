"""Start-up of every ``fxst`` command beside ``python -c "import pinocchio"``, side by side.

Each command is started ``--repeat`` times (default 5) as a fresh process, interleaved with the
``import pinocchio`` baseline so that both see the same load; prints the median wall time of
each and the ratio to the baseline's median. Goal (issue 19.4): every ratio ≤ 2. A command's
start-up is ``fxst COMMAND --help`` (interpreter, ``import fxst.cli``, the full parser);
``fxst run --duration 0.01`` and the listings ``fxst controllers`` / ``fxst robots`` also do
their (small) work. Usage: ``python benchmarks/bench_startup.py [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from fxst.cli import COMMANDS

BASELINE = [sys.executable, "-c", "import pinocchio"]


def wall(cmd: list[str]) -> float:
    """Wall time of one run of ``cmd``, s (its output discarded)."""
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    fxst = [sys.executable, "-m", "fxst"]
    commands = {"fxst --help": [*fxst, "--help"]}
    commands.update({f"fxst {c} --help": [*fxst, c, "--help"] for c in COMMANDS})
    commands["fxst run --duration 0.01"] = [*fxst, "run", "--duration", "0.01"]
    commands["fxst controllers"] = [*fxst, "controllers"]
    commands["fxst robots"] = [*fxst, "robots"]
    print(f"median of {args.repeat} starts, each beside a start of `python -c \"import "
          f"pinocchio\"` ({sys.executable})")
    print(f"{'command':34} {'median (s)':>10} {'pinocchio (s)':>13} {'ratio':>6}")
    worst = 0.0
    for name, cmd in commands.items():
        times, base = [], []
        for _ in range(args.repeat):
            base.append(wall(BASELINE))
            times.append(wall(cmd))
        t, b = statistics.median(times), statistics.median(base)
        worst = max(worst, t / b)
        print(f"{name:34} {t:10.3f} {b:13.3f} {t / b:6.2f}")
    print(f"largest ratio {worst:.2f} (goal ≤ 2)")


if __name__ == "__main__":
    main()
