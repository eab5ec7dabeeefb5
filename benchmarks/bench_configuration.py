"""The configuration space over columns (:mod:`fxst.robots.configuration`) against Pinocchio's
per-column ``integrate`` / ``difference``, on a robot with continuous joints (kinova: ``(cos,
sin)`` configurations, ``nq = 9``, ``nv = 6``), in this process, one thread.

Prints, each as a ratio to the per-column calls measured in the same process:

- ``q ⊕ dv`` and ``q1 ⊖ q0`` of ``N`` columns (best of ``--repeat``), for each ``--sizes``
  (the loop takes fewer than :data:`fxst.robots.dynamics.SPACE_MIN_COLUMNS_INTEGRATE` /
  ``SPACE_MIN_COLUMNS_DIFFERENCE`` columns to Pinocchio's calls, more to the space where
  :func:`fxst.robots.configuration.space_like_pinocchio` finds it gives Pinocchio's bits);
- the robot's single run (``fxst.simulate`` of its default scenario, ``2 × --duration`` s at
  dt 4e-4 s: one column, so Pinocchio's calls either way, the control: ratio ~1) with and
  without, alternated ``--repeat`` times, best of each;
- the robot's tracking batch of the shipped suite's quick mode (``plan_batches``' first batch:
  every controller on the tracking tasks, ``--duration`` s of each run) simulated with the
  configuration space and with the per-column calls (:class:`fxst.robots.dynamics.Dynamics`
  told it has none), alternated ``--repeat`` times, best of each, and whether the two give the
  same metrics, failures and recorded signals bit for bit.

    python benchmarks/bench_configuration.py [--robot kinova] [--sizes 4,16,24,44,352]
        [--duration 0.1] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable
from functools import partial
from typing import Any
from unittest import mock

import numpy as np
import pinocchio as pin
from tabulate import tabulate

from fxst import load_robot
from fxst.robots.configuration import ConfigurationSpace, space_like_pinocchio
from fxst.robots.dynamics import SPACE_MIN_COLUMNS_DIFFERENCE, SPACE_MIN_COLUMNS_INTEGRATE


def _per_column(f, model, a, b):
    return np.stack([f(model, a[:, j], b[:, j]) for j in range(a.shape[1])], axis=1)


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def operations_table(robot_name: str, sizes: list[int], repeat: int) -> None:
    """µs per column of both operations, vectorised and per column."""
    model = load_robot(robot_name).model
    space = ConfigurationSpace.of(model)
    if space is None:
        raise SystemExit(f"robot {robot_name!r} has a joint the configuration space does not "
                         "cover (it keeps Pinocchio's per-column calls)")
    rng = np.random.default_rng(0)
    rows = []
    for n in sizes:
        q0 = np.stack([pin.randomConfiguration(model, -np.pi * np.ones(model.nq),
                                               np.pi * np.ones(model.nq)) for _ in range(n)], 1)
        q1 = space.integrate(q0, rng.normal(size=(model.nv, n)))
        dv = 1e-3 * rng.normal(size=(model.nv, n))
        for name, vec, loop in (
                ("integrate", partial(space.integrate, q0, dv),
                 partial(_per_column, pin.integrate, model, q0, dv)),
                ("difference", partial(space.difference, q0, q1),
                 partial(_per_column, pin.difference, model, q0, q1))):
            reps = max(repeat, 2000 // n)
            t_vec = _best(vec, reps) / n * 1e6
            t_loop = _best(loop, reps) / n * 1e6
            rows.append([name, n, t_loop, t_vec, t_vec / t_loop])
    used = space_like_pinocchio(model) is not None
    print(f"{robot_name}: nq {model.nq}, nv {model.nv}; the loop uses the space from "
          f"N = {SPACE_MIN_COLUMNS_INTEGRATE} (integrate) / {SPACE_MIN_COLUMNS_DIFFERENCE} "
          f"(difference) where it reproduces Pinocchio's bits on the probe (here: {used}); "
          "µs per column, best of the repeats")
    print(tabulate(rows, headers=["operation", "N", "per column (pin)", "vectorised",
                                  "ratio"], floatfmt=(".0f", ".0f", ".3f", ".3f", ".2f")))


def _modes() -> dict[str, object]:
    """What :func:`fxst.robots.dynamics.space_like_pinocchio` is patched with in each mode."""
    return {"per column": lambda _m: None, "vectorised": space_like_pinocchio}


def _alternated(run: Callable[[], Any], repeat: int) -> tuple[dict[str, float], dict[str, Any]]:
    """``run()`` in each of :func:`_modes`, alternated ``repeat`` times: the best wall time
    (s) and the last result of each mode."""
    times = dict.fromkeys(_modes(), np.inf)
    results: dict[str, Any] = {}
    for _ in range(repeat):
        for mode, of in _modes().items():
            with mock.patch("fxst.robots.dynamics.space_like_pinocchio", side_effect=of):
                t0 = time.perf_counter()
                results[mode] = run()
                times[mode] = min(times[mode], time.perf_counter() - t0)
    return times, results


def single_row(robot_name: str, duration: float, repeat: int) -> None:
    """The robot's single run with and without the configuration space."""
    from fxst import Scenario, simulate

    robot = load_robot(robot_name)
    s = Scenario(robot=robot_name, duration_s=duration, dt_s=4e-4)
    times, results = _alternated(partial(simulate, s, robot), repeat)
    finals = {mode: res.trajectory.q for mode, res in results.items()}
    n_steps = round(duration / s.dt_s)
    print(f"\n{robot_name} single run, {duration:g} s at dt 4e-4 s, best of {repeat} alternated")
    print(tabulate([[m, t, t / n_steps * 1e6, t / times["per column"]] for m, t in times.items()],
                   headers=["configuration space", "wall (s)", "µs / step", "ratio"],
                   floatfmt=(".0f", ".3f", ".1f", ".2f")))
    print("bit for bit the same (q at every tick): "
          f"{np.array_equal(finals['per column'], finals['vectorised'])}")


def batch_row(robot_name: str, duration: float, repeat: int) -> None:
    """The robot's tracking batch with and without the configuration space."""
    from fxst.bench.runs.runner import controller_specs, plan_batches, plan_chunks
    from fxst.bench.tasks.suite import load_suite, plan_tasks
    from fxst.sweep.batch import simulate_batch

    suite, robot = load_suite(), load_robot(robot_name)
    tasks = [t for t in plan_tasks(suite, quick=True)[0] if t.robot == robot_name]
    chunks = plan_chunks(suite, controller_specs(["all"], suite), tasks, {robot_name: robot},
                         quick=True)
    batch = plan_batches(chunks)[0]
    runs = [s.replace(duration_s=duration) for i in batch for s in chunks[i].scenarios]
    times, results = _alternated(
        partial(simulate_batch, runs, robot, threads=1, record_every=10), repeat)
    a, b = results["per column"], results["vectorised"]
    same = a.failure == b.failure and all(
        np.array_equal(np.asarray(getattr(x, f.name), dtype=float),
                       np.asarray(getattr(y, f.name), dtype=float), equal_nan=True)
        for x, y in zip(a.metrics, b.metrics, strict=True) for f in dataclasses.fields(x)
    ) and all(np.array_equal(a.trajectory[k], b.trajectory[k], equal_nan=True)
              for k in a.trajectory)
    n_steps = round(duration / runs[0].dt_s)
    print(f"\n{robot_name} tracking batch, {len(runs)} runs x {duration:g} s, one thread, "
          f"best of {repeat} alternated")
    print(tabulate([[m, t, t / len(runs) / n_steps * 1e6, t / times["per column"]]
                    for m, t in times.items()],
                   headers=["configuration space", "wall (s)", "µs / run-step", "ratio"],
                   floatfmt=(".0f", ".2f", ".1f", ".2f")))
    print(f"bit for bit the same (metrics, failures, signals every 10 ticks): {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="kinova")
    ap.add_argument("--sizes", default="4,16,24,44,352")
    ap.add_argument("--duration", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    operations_table(args.robot, [int(x) for x in args.sizes.split(",")], args.repeat)
    single_row(args.robot, 2 * args.duration, args.repeat)
    batch_row(args.robot, args.duration, args.repeat)


if __name__ == "__main__":
    main()
