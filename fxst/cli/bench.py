"""``fxst bench``: run the benchmark suite, write the leaderboard; or rank bench folders."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fxst.cli.common import (
    add_dask_arguments,
    add_force_argument,
    add_no_progress_argument,
    add_run_timeout_argument,
    add_workers_argument,
    gain_pair,
    name_list,
    positive_int,
)

__all__ = ["add_parser", "bench_command", "check_gains_dir"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst bench``."""
    p = sub.add_parser(
        "bench", help="run the benchmark suite and write its leaderboard",
        description="Run the versioned benchmark suite (robot x condition tasks over seeded "
        "initial states) for some controllers into --out DIR (Parquet rows, resumable: rerun "
        "the same command after an interruption), then write DIR/leaderboard.md and "
        "DIR/leaderboard.html. With --compare DIR1 DIR2 ..., rank bench folders of the same "
        "suite together without recomputing.")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--controller", type=name_list, action="append", metavar="NAMES",
                   help="controller name(s), comma-separated, or a plug-in (./mine.py:Mine, "
                   "pkg.mod:Class); 'all' for every registered controller (default); the "
                   "suite's two reference controllers are always run")
    p.add_argument("--suite", metavar="SUITE", help="the shipped suite 'fxst-bench' (default) "
                   "or a suite .toml file")
    p.add_argument("--quick", action="store_true", help="the suite's quick mode: the first "
                   "states of the full mode's, at the same step and durations")
    p.add_argument("--task", type=name_list, action="append", metavar="TASKS",
                   help="only these tasks: robot/condition, robot/* (every task of the "
                   "robot: scored, margin, ladder rungs), */condition, robot/ladder:NAME@*")
    p.add_argument("--family", type=name_list, action="append", metavar="NAMES",
                   help="only the tasks of these task families, comma-separated: tracking, "
                   "point_to_point, cartesian_path, pick, push, speed (docs/families.md)")
    p.add_argument("--compare", nargs="+", metavar="DIR", help="rank these bench folders "
                   "together (same suite version) into --out; nothing is simulated")
    add_workers_argument(p, "")
    add_dask_arguments(p, "run")
    add_force_argument(p, "start a folder holding another bench (or a leaderboard, with "
                       "--compare) afresh; resume one computed with other library versions")
    p.add_argument("--seed", type=_seed, metavar="N", help="the suite's draws: initial "
                   "states, random plants, sensor noise (default: the suite's seed); recorded "
                   "in bench.json and every row; a folder of another seed is not resumed")
    add_no_progress_argument(p)
    add_run_timeout_argument(p)
    # the tuned track (fxst.bench.runs.tuned, docs/bench.md "Tuned track")
    p.add_argument("--tuned", type=positive_int, metavar="TRIALS", help="add the tuned track: "
                   "every controller, the two references too, tuned per robot with this many "
                   "trials (the board's aggregate, training states and plants disjoint from "
                   "the bench's), "
                   "then benched with its tuned gains (rows with track 'tuned')")
    p.add_argument("--gains-dir", metavar="DIR", help="where tuned gains are kept and reused "
                   "(DIR/<controller>/<robot>.json; default OUT/gains)")
    p.add_argument("--range", action="append", type=gain_pair, metavar="CTRL.GAIN=LOW:HIGH",
                   help="with --tuned: the search range of a controller's gain "
                   "(LOW:HIGH[:log|lin], repeatable; over its declared ranges)")
    p.set_defaults(func=bench_command)


def _seed(text: str) -> int:
    """A ``--seed`` value: an integer in ``[0, 2**63)``."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (accepted: 0 ... "
                                         "2**63 - 1)") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"{text!r} is out of range (accepted: 0 ... "
                                         "2**63 - 1)")
    return value


def _compare(args: argparse.Namespace) -> int:
    from fxst.bench.board.leaderboard import write_leaderboard
    from fxst.bench.tasks.suite import BenchError
    from fxst.bench.verdict.rows import load_results

    if args.tuned is not None or args.gains_dir or args.range:
        raise BenchError("--compare ranks existing folders: --tuned, --gains-dir and --range "
                         "do not apply")
    if args.controller or args.task or args.quick or args.suite or args.seed is not None \
            or args.family:
        raise BenchError("--compare ranks existing folders: --controller, --task, --family, "
                         "--quick, --suite and --seed do not apply")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {args.out!r} is a file, not a folder")
    if any(out.resolve() == Path(d).resolve() for d in args.compare):
        raise BenchError(f"--out {args.out!r} is one of the compared folders; choose another")
    held = [n for n in ("leaderboard.md", "leaderboard.html") if (out / n).exists()]
    if out.is_dir() and any(out.iterdir()) and not args.force:
        what = f"holds {', '.join(held)}" if held else "is not empty"
        raise BenchError(f"--out {args.out!r} {what}; use --force to overwrite or choose a new "
                         "folder")
    load_results(args.compare, stream=sys.stderr)  # refuses different suites, warns on
    # different versions, before anything is written
    out.mkdir(parents=True, exist_ok=True)
    paths = write_leaderboard(args.compare, out)
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def _tuned_options(args: argparse.Namespace) -> dict:
    """BenchOptions' tuned-track fields from ``--tuned``, ``--gains-dir``, ``--range``."""
    from fxst.bench.tasks.suite import BenchError

    if args.tuned is None:
        if args.gains_dir or args.range:
            raise BenchError("--gains-dir and --range belong to the tuned track; add --tuned "
                             "TRIALS")
        return {}
    from fxst.cli.tune import parse_range

    ranges: dict[str, dict] = {}
    for name, text in args.range or ():
        ctrl, dot, gain = name.rpartition(".")
        if not dot or not ctrl or not gain:
            raise BenchError(f"--range {name}={text}: name the controller and the gain, "
                             "CTRL.GAIN=LOW:HIGH[:log|lin] (e.g. pid.kp=10:1e5)")
        ranges.setdefault(ctrl, {})[gain] = parse_range(gain, text, None)
    if args.gains_dir is not None:
        check_gains_dir(args.gains_dir)
    return {"tuned": args.tuned, "gains_dir": args.gains_dir, "ranges": ranges}


def check_gains_dir(path: str) -> None:
    """Refuse (BenchError naming ``--gains-dir``) a gains folder that is a file, lies under a
    file, or cannot be created; nothing is written."""
    import os

    from fxst.bench.tasks.suite import BenchError

    p = Path(path)
    if not path:
        raise BenchError("--gains-dir '' is empty; give a folder (DIR/<controller>/<robot>.json)"
                         " or leave it out (default OUT/gains)")
    if p.exists() and not p.is_dir():
        raise BenchError(f"--gains-dir {path!r} is a file, not a folder; give a folder for the "
                         "tuned gains (DIR/<controller>/<robot>.json) or leave it out (default "
                         "OUT/gains)")
    if p.is_dir():
        return
    above = p.absolute().parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise BenchError(f"--gains-dir {path!r} cannot be created: {str(above)!r} is a file, "
                         "not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise BenchError(f"--gains-dir {path!r} cannot be created: {str(above)!r} is not "
                         "writable")


def bench_command(args: argparse.Namespace) -> int:
    """``fxst bench``."""
    if args.compare:
        return _compare(args)
    from fxst.bench.runs.options import BenchOptions
    from fxst.bench.runs.runner import run_bench

    controllers = tuple(c for group in (args.controller or [["all"]]) for c in group)
    tasks = tuple(t for group in (args.task or []) for t in group) or None
    families = tuple(f for group in (args.family or []) for f in group) or None
    options = BenchOptions(controllers=controllers, quick=args.quick, tasks=tasks,
                           families=families, seed=args.seed, workers=args.workers,
                           dask=args.dask, dask_workers=args.dask_workers, force=args.force,
                           progress=not args.no_progress, run_timeout_s=args.run_timeout,
                           **_tuned_options(args))
    out = run_bench(args.suite, args.out, options)
    if out.n_failed:
        print(f"{out.n_failed} of {out.n_runs} runs failed (counted and scored as failures)",
              file=sys.stderr)
    return 0
