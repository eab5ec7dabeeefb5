"""Wall time of ``fxst tune``'s trials on the paper's arm, extrapolated to the speed target
(100 trials × 64 initial states × 2 s ≤ 5 min on a 2-core machine).

Measures 10 trials × 64 initial states (one condition, the paper's perturbation and
disturbance) × 0.5 s with 2 worker processes, FixTC's gains searched (pruning on), and
extrapolates linearly in trials and horizon (the engine's cost is per step per run).

    python benchmarks/bench_tune.py [--trials 10] [--duration 0.5] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fxst.controllers import gain_ranges, get_controller
from fxst.tune import Condition, EvalSet, Objective, TuneConfig, tune
from fxst.tune.study import base_run, completed_trials, evaluate, open_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controller", default="fixtc")
    args = ap.parse_args()
    cls = get_controller(args.controller)
    config = TuneConfig(controller=args.controller, robot="two_link",
                        search=tuple(gain_ranges(cls).values()),
                        train=EvalSet("train", 0.3, 64, 0, (Condition(1.0, 1.0),)),
                        heldout=EvalSet("held-out", 0.6, 64, 1000, (Condition(2.0, 2.0),),
                                        outside_rad=0.3),
                        objective=Objective("iae"), duration_s=args.duration,
                        trials=args.trials)
    base = base_run(config)
    t0 = time.perf_counter()
    evaluate(config, base, config.default_gains(base), config.train)
    one = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        t0 = time.perf_counter()
        result = tune(config, out, workers=args.workers)
        total = time.perf_counter() - t0
        done = completed_trials(open_study(out, config))
        # the trial phase: from the first trial's start to the last one's end (both workers)
        starts = [t.datetime_start for t in done]
        ends = [t.datetime_complete for t in done]
        wall = (max(ends) - min(starts)).total_seconds()
    pruned = sum(t.state.name == "PRUNED" for t in done)
    scale = (100 / args.trials) * (2.0 / args.duration)
    print(f"{args.controller}: {len(done)} trials ({pruned} pruned) × 64 states × "
          f"{args.duration:g} s, {args.workers} workers: {wall:.1f} s wall "
          f"({wall / len(done):.2f} s per trial)")
    print(f"one trial in this process (64 × {args.duration:g} s, FixTC defaults): {one:.2f} s; "
          f"with {args.workers} free cores 100 × 64 × 2 s would take "
          f"{one * scale * args.trials / args.workers / 60:.1f} min")
    print(f"extrapolated to 100 trials × 64 × 2 s: {wall * scale / 60:.1f} min "
          f"(target ≤ 5 min); whole command incl. start-up and held-out judgement "
          f"({config.heldout.runs} runs × 2 gains + checkpoints): {total:.1f} s; best trial "
          f"{result.best_trial}")


if __name__ == "__main__":
    main()
