"""Time the paper scenario (section 5.1, 5 s, plant step 1e-4 s) for each controller.

Prints µs per plant step and the wall time of the 5-s run (best of ``--repeat`` runs), and
the ratio against a plant-only baseline measured in the same process (the loop with a zero
torque "controller", which no controller can beat). Target for FixTC: ≤ 60 µs per step on a
2-core machine. Usage: ``python benchmarks/bench_loop.py [--repeat 3] [--duration 5]``.

``--plants``: FixTC's µs per plant step with each plant part (``docs/plants.md``: friction,
armature, payload, delay, lag, the MuJoCo plant) beside the plain plant, one run and per
run-step in a ``--batch``-run batch (targets: friction, armature, payload ≤ +10 %; delay and
lag nothing measurable).
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.controllers import ControlOutput
from fxst.loop.engine import run_batch
from fxst.plants.payload import Payload
from fxst.scenario import resolve
from fxst.sweep.batch import simulate_batch

#: FixTC on the paper's scenario with each plant part (name → Scenario changes)
PLANT_PARTS = {
    "plain": {},
    "friction 5,2 (viscous + Coulomb)": {"friction": "5,2"},
    "armature 0.05 kg·m²": {"armature": "0.05"},
    "payload 1 kg (constant)": {"payload": Payload(1.0)},
    "payload 1 kg (ramp, with perturbation)": {"payload": Payload(1.0, t0_s=0.0, t1_s=1.0)},
    "delay 2 ticks": {"actuator_delay_ticks": 2},
    "lag 100 Hz": {"actuator_bandwidth_hz": 100.0},
    "plant mujoco (RK4 on mj_forward)": {"plant": "mujoco"},
    "plant mujoco-native (mj_step)": {"plant": "mujoco-native"},
}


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


def plants_table(duration: float, repeat: int, batch: int) -> None:
    """Print µs per plant step of FixTC with each of :data:`PLANT_PARTS`. The parts are timed
    round-robin, ``repeat`` rounds, best of each kept: on a machine shared with other work, a
    burst of load then falls on every part alike."""
    robot = load_robot("two_link")
    base = Scenario(duration_s=duration)
    steps = int(round(duration / base.dt_s))
    single = dict.fromkeys(PLANT_PARTS, float("inf"))
    many = dict.fromkeys(PLANT_PARTS, float("inf"))
    for _ in range(repeat):
        for name, changes in PLANT_PARTS.items():
            sc = base.replace(**changes)
            single[name] = min(single[name], best_time(lambda sc=sc: simulate(sc, robot), 1))
            if batch:
                x0 = [sc.replace(x0=(1.5 + 0.001 * i, 0.2)) for i in range(batch)]
                many[name] = min(many[name], best_time(
                    lambda x0=x0: simulate_batch(x0, robot, threads=1), 1))
    rows = []
    for name in PLANT_PARTS:
        a, b = single[name] / steps * 1e6, many[name] / steps / max(batch, 1) * 1e6
        rows.append([name, a, a / (single["plain"] / steps * 1e6) - 1, b,
                     b / (many["plain"] / steps / max(batch, 1) * 1e6) - 1])
    print(f"two_link FixTC, {duration:g} s at dt = 1e-4 s, best of {repeat} rounds; "
          f"batch of {batch} runs, 1 thread")
    print(tabulate(rows, headers=["plant", "µs / step (1 run)", "vs plain",
                                  f"µs / run-step ({batch})", "vs plain"],
                   floatfmt=(".0f", ".1f", "+.0%", ".2f", "+.0%")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--plants", action="store_true", help="the plant-parts table instead")
    ap.add_argument("--batch", type=int, default=256, help="runs per batch of --plants")
    args = ap.parse_args()
    if args.plants:
        plants_table(args.duration, args.repeat, args.batch)
        return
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
