"""The tuned track's trials as columns: one study, its trials evaluated one by one against
``K`` at a time (one batch of ``K × states`` columns per plant draw), on one robot of the
shipped suite's quick mode, in this process, one thread.

Prints, each as a ratio to the one-by-one figure measured in the same process:

- the same 20 gain sets (the study's own, at every fidelity level) evaluated on every training
  task one set at a time and ``K`` at a time (the same runs: :func:`fxst.bench.runs.tuned.
  trial_costs` gives each set's numbers bit for bit, checked here);
- one whole study of ``--trials`` trials with ``trials_per_batch`` 1 and ``K`` (the studies
  differ: a batch's trials are sampled before any of them is told, and pruned differently).

    python benchmarks/bench_tuned_batch.py [--robot ur5] [--controller fixtc] [--trials 20]
        [--batch 5] [--tasks N] [--rounds R] [--no-study]

(``--tasks``: the first N training tasks only in the first figure; ``--rounds``: that figure
measured R times, one by one and batched alternating, so that a change of load falls on both.)
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from fxst.bench.runs import tuned
from fxst.bench.runs.options import BenchOptions
from fxst.bench.runs.runner import controller_label, controller_specs, plan_chunks
from fxst.bench.tasks.suite import load_suite, plan_tasks
from fxst.robots.catalog import load_robot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="ur5")
    ap.add_argument("--controller", default="fixtc")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--batch", type=int, default=tuned.TRIALS_PER_BATCH)
    ap.add_argument("--tasks", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--no-study", action="store_true")
    args = ap.parse_args()
    st = load_suite()
    tasks, _ = plan_tasks(st, quick=True, only=(f"{args.robot}/*",))
    robots = {args.robot: load_robot(args.robot)}
    specs = controller_specs([args.controller], st)
    chunks = plan_chunks(st, specs, tasks, robots, quick=True)
    labels = {s: controller_label(s) for s in specs}
    plan = tuned.plan_tuning(st, chunks, robots, labels,
                             BenchOptions(quick=True, tuned=args.trials, run_timeout_s=None))
    (job,) = [j for j in plan.jobs if j.label == args.controller]
    n_runs = sum(len(s) for _, s in job.training)
    print(f"{args.controller} on {args.robot}: {len(job.training)} training tasks, {n_runs} "
          f"runs a trial, {len(job.search)} gains searched, {args.trials} trials")

    rng = np.random.default_rng(0)
    sets = [{r.name: float(np.exp(rng.uniform(np.log(r.low), np.log(r.high)))) if r.log
             else float(rng.uniform(r.low, r.high)) for r in job.search}
            for _ in range(args.trials)]
    tasks = range(len(job.training) if args.tasks is None else args.tasks)
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        alone = [[tuned.task_costs(job, g, i) for g in sets] for i in tasks]
        t_alone = time.perf_counter() - t0
        t0 = time.perf_counter()
        together = [sum((tuned.trial_costs(job, sets[k:k + args.batch], i)
                         for k in range(0, len(sets), args.batch)), [])
                    for i in tasks]
        t_together = time.perf_counter() - t0
        same = all(np.array_equal(a[0], b[0], equal_nan=True) and np.array_equal(a[1], b[1])
                   for ta, tb in zip(alone, together, strict=True)
                   for a, b in zip(ta, tb, strict=True))
        print(f"{args.trials} gain sets x {len(tasks)} training tasks, full fidelity: one by "
              f"one {t_alone:.1f} s, {args.batch} at a time {t_together:.1f} s: ratio "
              f"{t_together / t_alone:.2f} (bit-equal: {same})")
    if args.no_study:
        return
    walls = {}
    for k in (1, args.batch):
        t0 = time.perf_counter()
        g = tuned.tune_pair(dataclasses.replace(job, trials_per_batch=k))
        walls[k] = time.perf_counter() - t0
        print(f"study, trials_per_batch {k}: {walls[k]:.1f} s ({g.complete} complete, "
              f"{g.pruned} pruned; best value {g.value:.4f}, trial {g.best_trial})")
    print(f"study ratio batched / one by one: {walls[args.batch] / walls[1]:.2f}")


if __name__ == "__main__":
    main()
