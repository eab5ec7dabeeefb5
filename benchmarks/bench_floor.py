"""How much of the bench's time is spent inside Pinocchio and MuJoCo: the floor below which no
change to fxst's own Python code can bring the board while its runs call the libraries as they
do (the same numbers).

Every batch of the shipped suite's quick mode (``plan_batches``: every controller) is
simulated in this process, one thread, ``--duration`` s of each run, with every call into the
libraries timed (``pin.abaInParallel``, ``rneaInParallel``, ``aba``, ``rnea``, ``crba``,
``integrate``, ``difference``, … and ``mujoco.mj_step``, ``mj_forward``); each batch's figures
are scaled to its runs' own horizon. Prints per robot the wall time, the time inside the
libraries and its share (a ratio measured in the same process), then the whole board's: its
CPU time, its library time, and the board's wall time at that floor on ``--workers`` workers
(the library time shared out evenly: a lower bound).

    python benchmarks/bench_floor.py [--duration 0.1] [--robots two_link,ur5,...]
        [--workers 2]
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from typing import Any

import mujoco
import pinocchio as pin
from tabulate import tabulate

from fxst import load_robot
from fxst.bench import load_suite
from fxst.bench.runs.runner import controller_specs, plan_batches, plan_chunks
from fxst.bench.tasks.suite import plan_tasks
from fxst.sweep.batch import simulate_batch

PINOCCHIO_CALLS = ("abaInParallel", "rneaInParallel", "aba", "rnea", "crba",
                   "computeGeneralizedGravity", "computeCoriolisMatrix", "nonLinearEffects",
                   "integrate", "difference", "forwardKinematics", "computeJointJacobians",
                   "getFrameJacobian", "updateFramePlacements")
MUJOCO_CALLS = ("mj_step", "mj_forward")


class LibraryClock:
    """Wraps the library functions so that their time in this process adds up in ``s``."""

    def __init__(self) -> None:
        self.s = 0.0

    def wrap(self, module: Any, names: tuple[str, ...]) -> None:
        for name in names:
            f = getattr(module, name, None)
            if f is not None:
                setattr(module, name, self._timed(f))

    def _timed(self, f: Callable) -> Callable:
        @functools.wraps(f)
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                self.s += time.perf_counter() - t0
        return timed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=0.1)
    ap.add_argument("--robots", default="two_link,ur5,panda,kinova,xarm7,so101")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    clock = LibraryClock()
    clock.wrap(pin, PINOCCHIO_CALLS)
    clock.wrap(mujoco, MUJOCO_CALLS)
    suite = load_suite()
    all_tasks = plan_tasks(suite, quick=True)[0]
    rows, total, library = [], 0.0, 0.0
    for name in args.robots.split(","):
        robot = load_robot(name)
        tasks = [t for t in all_tasks if t.robot == name]
        chunks = plan_chunks(suite, controller_specs(["all"], suite), tasks, {name: robot},
                             quick=True)
        wall = lib = 0.0
        for batch in plan_batches(chunks):
            full = [s for i in batch for s in chunks[i].scenarios]
            runs = [s.replace(duration_s=args.duration) for s in full]
            clock.s = 0.0
            t0 = time.perf_counter()
            simulate_batch(runs, robot, threads=1)
            scale = full[0].duration_s / args.duration
            wall += (time.perf_counter() - t0) * scale
            lib += clock.s * scale
        rows.append([name, robot.nv, wall, lib, lib / wall])
        total, library = total + wall, library + lib
    print(f"quick board's batches, {args.duration:g} s of each run scaled to its horizon, one "
          "thread, in this process")
    print(tabulate(rows + [["board", "", total, library, library / total]],
                   headers=["robot", "nv", "batches (s)", "in Pinocchio / MuJoCo (s)", "share"],
                   floatfmt=(".0f", ".0f", ".1f", ".1f", ".0%")))
    print(f"the board's floor on {args.workers} workers at these library calls: "
          f"{library / args.workers:.0f} s (its batches: {total / args.workers:.0f} s)")


if __name__ == "__main__":
    main()
