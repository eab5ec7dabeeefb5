"""Time the paper scenario (section 5.1, 5 s, plant step 1e-4 s) for each controller.

Prints µs per plant step and the wall time of the 5-s run (best of ``--repeat`` runs), and
the ratio against a plant-only baseline measured in the same process (the loop with a zero
torque "controller", which no controller can beat). Target for FixTC: ≤ 60 µs per step on a
2-core machine. Usage: ``python benchmarks/bench_loop.py [--repeat 3] [--duration 5]``.

``--plants``: FixTC's µs per plant step with each plant part (``docs/plants.md``: friction,
armature, payload, delay, lag, the MuJoCo plant) beside the plain plant, one run and per
run-step in a ``--batch``-run batch (targets: friction, armature, payload ≤ +10 %; delay and
lag nothing measurable).

``--cpp``: after the table, FixTC's single run beside the same run in C++ on Pinocchio's C++ API
(``benchmarks/cpp/fixtc_loop.cpp``, built once by ``benchmarks/cpp_loop.py``), both timed in
this run, and the two runs' states compared tick by tick (target: fxst ≤ 8× the C++ loop).
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
from tabulate import tabulate

from fxst import Scenario, load_robot, simulate
from fxst.controllers import ControlOutput
from fxst.engine import run_batch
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


def cpp_section(duration: float, repeat: int) -> None:
    """Print FixTC's single run (``simulate``) in µs per plant step beside the C++ loop's and
    their ratio, both timed in this run: ``repeat`` rounds, each one C++ call (best of
    ``repeat`` runs inside it) then one fxst run, the best of each kept (a burst of load falls
    on both), in wall time and in process CPU time. Then the two runs compared: final q, v
    (verdicts of :func:`fxst.measures.tolerance.compare`) and the largest difference of q, v, u
    over every control tick. No compiler or headers: one line on stderr, exit status 2."""
    import sys
    import tempfile
    import time
    from pathlib import Path

    import cpp_loop  # benchmarks/cpp_loop.py, beside this script
    import pinocchio as pin

    from fxst.measures.tolerance import compare

    try:
        exe = cpp_loop.build(cpp_loop.find_toolchain())
    except cpp_loop.CppLoopUnavailable as exc:
        print(f"bench_loop.py --cpp: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    robot = load_robot("two_link")
    sc = Scenario(duration_s=duration)
    run = resolve(sc, robot)
    steps = run.n_ticks * run.steps_per_period
    c_wall = c_cpu = f_wall = f_cpu = float("inf")
    with tempfile.TemporaryDirectory(prefix="fxst-bench-cpp-") as tmp:
        scenario_file = Path(tmp) / "scenario.txt"
        cpp_loop.write_scenario(run, scenario_file)
        ref = cpp_loop.run_cpp(exe, scenario_file, 1, robot.nv, trajectory=True)
        for _ in range(repeat):
            c = cpp_loop.run_cpp(exe, scenario_file, repeat, robot.nv)
            c_wall, c_cpu = min(c_wall, c.wall_s), min(c_cpu, c.cpu_s)
            w0, p0 = time.perf_counter(), time.process_time()
            tr = simulate(sc, robot).trajectory
            f_wall = min(f_wall, time.perf_counter() - w0)
            f_cpu = min(f_cpu, time.process_time() - p0)
    us = 1e6 / steps
    rows = [["C++ loop (fixtc_loop.cpp)", c_wall * us, c_cpu * us, c_wall, 1.0, 1.0],
            ["fxst simulate, FixTC", f_wall * us, f_cpu * us, f_wall, f_wall / c_wall,
             f_cpu / c_cpu]]
    print()
    print(f"C++ loop: {' '.join(cpp_loop.CXXFLAGS)}, Pinocchio {pin.__version__}; two_link "
          f"FixTC, section 5.1, {duration:g} s at dt = 1e-4 s ({steps} plant steps), best of "
          f"{repeat} rounds (the C++ loop best of {repeat} runs in each)")
    print(tabulate(rows, headers=["loop", "µs / plant step", "CPU µs / step", "wall time (s)",
                                  "× C++ loop", "× C++ (CPU)"],
                   floatfmt=("", ".2f", ".2f", ".3f", ".2f", ".2f")))
    ratio = rows[1][4]
    print(f"FixTC single run: {ratio:.1f} × the C++ loop (target ≤ 8): "
          f"{'met' if ratio <= 8 else 'NOT met'}")
    assert ref.trajectory is not None
    gaps = {name: float(np.abs(ref.trajectory[:, i] - want).max()) for i, (name, want) in
            enumerate((("q", tr.q), ("v", tr.v), ("u", tr.u)))}
    print(f"same run: final q C++ {np.array2string(ref.q, precision=12)} fxst "
          f"{np.array2string(tr.q[-1], precision=12)} ({compare('q_final', ref.q, tr.q[-1])}); "
          f"final v C++ {np.array2string(ref.v, precision=9)} fxst "
          f"{np.array2string(tr.v[-1], precision=9)} ({compare('v_final', ref.v, tr.v[-1])})")
    print(f"largest difference over the {len(tr.t)} control ticks: q {gaps['q']:.3g} rad, "
          f"v {gaps['v']:.3g} rad/s, u {gaps['u']:.3g} N·m"
          + (" (bit for bit)" if not any(gaps.values()) else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--plants", action="store_true", help="the plant-parts table instead")
    ap.add_argument("--batch", type=int, default=256, help="runs per batch of --plants")
    ap.add_argument("--cpp", action="store_true",
                    help="then FixTC's single run against the C++ loop (benchmarks/cpp/)")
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
    if args.cpp:
        cpp_section(args.duration, args.repeat)


if __name__ == "__main__":
    main()
