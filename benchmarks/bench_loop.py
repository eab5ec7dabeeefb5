"""Time the paper scenario (section 5.1, 5 s, plant step 1e-4 s) for each controller.

Prints µs per plant step and the wall time of the 5-s run (best of ``--repeat`` runs), and
the ratio against a plant-only baseline measured in the same process (the loop with a zero
torque "controller", which no controller can beat). Target for FixTC: ≤ 60 µs per step on a
2-core machine. Usage: ``python benchmarks/bench_loop.py [--repeat 3] [--duration 5]``.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.controllers import ControlOutput
from fxst.engine import run_batch
from fxst.scenario import resolve


class ZeroTorque:
    """The cheapest possible controller: the loop's own cost, the baseline of the ratios."""

    name = "zero"

    def reset(self, nominal, q, v, e, de):
        self.u = np.zeros_like(v)
        return np.zeros((0, v.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        return ControlOutput(self.u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


def best_time(fn, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls."""
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    args = ap.parse_args()
    robot = load_robot("two_link")
    base = Scenario(duration_s=args.duration)
    steps = int(round(args.duration / base.dt_s))
    run = resolve(base, robot)

    def baseline() -> None:
        run_batch(run, controller=ZeroTorque(), record_every=1)

    t_base = best_time(baseline, args.repeat)
    rows = [["plant only (zero torque)", t_base / steps * 1e6, t_base, 1.0]]
    for name in ("fixtc", "pid", "finitetc"):
        sc = base.replace(controller=name)
        t = best_time(lambda sc=sc: simulate(sc, robot), args.repeat)
        rows.append([name, t / steps * 1e6, t, t / t_base])
    print(f"two_link, section 5.1, {args.duration:g} s at dt = 1e-4 s ({steps} plant steps), "
          f"best of {args.repeat}")
    print(tabulate(rows, headers=["controller", "µs / plant step", "wall time (s)",
                                  "× plant only"], floatfmt=".2f"))
    fix = rows[1][1]
    print(f"FixTC: {fix:.1f} µs per step (target ≤ 60): {'met' if fix <= 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
