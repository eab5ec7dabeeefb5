"""``fxst sweep``: many runs from a TOML spec or flags, into a resumable Parquet dataset.

    fxst sweep sweep.toml --out results/ic-sweep
    fxst sweep fixed_time_sweep --out results/fixed-time      # a spec shipped with fxst
    fxst sweep --controller fixtc,finitetc --x0-uniform -2:2,-2.5:2.5 --count 1000 --seed 0 \\
        --out results/ic-sweep

Flags override the keys of the spec file (see :mod:`fxst.sweep.spec`). Rerunning the same
command resumes an interrupted sweep; a different spec against the same ``--out``, or a second
sweep while one runs in it, is refused.

Exit status: 0 when every run is ok, 1 when some runs failed (the summary says how many; see
the ``status`` / ``failure`` columns), 2 for bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

from fxst.cli.common import (
    add_dask_arguments,
    add_force_argument,
    add_no_progress_argument,
    add_run_timeout_argument,
    add_workers_argument,
    float_list,
    name_list,
    nonnegative_int,
    positive_float,
)
from fxst.errors import UsageError

__all__ = ["add_parser", "spec_from_args", "options_from_args", "size_note", "RUN_STEP_S",
           "LONG_SWEEP_S"]


def _ranges(text: str) -> tuple[list[float], list[float]]:
    """``"-2:2,-2.5:2.5"`` → ``([-2, -2.5], [2, 2.5])``."""
    low, high = [], []
    for part in text.split(","):
        lo, sep, hi = part.partition(":")
        try:
            a, b = float(lo), float(hi)
        except ValueError:
            a = b = float("nan")
        if not sep or not (math.isfinite(a) and math.isfinite(b)):
            raise argparse.ArgumentTypeError(f"{part!r} in {text!r} is not LOW:HIGH (e.g. "
                                             "-2:2,-2.5:2.5, one range per joint)")
        low.append(a)
        high.append(b)
    return low, high


def _counts(text: str) -> list[int]:
    try:
        vals = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (or, for a grid, "
                                         "integers per dimension)") from None
    return vals


def _gain(text: str) -> tuple[str, Any]:
    """``ks1=300`` → ``("ks1", 300.0)``; ``ks1=300,400`` → ``("ks1", [300.0, 400.0])`` (one
    value per joint); ``fixtc.kII=5`` for one controller; other values stay strings."""
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name or not value:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE (e.g. ks1=300, "
                                         "ks1=300,400 per joint, fixtc.kII=5)")
    try:
        nums = [float(x) for x in value.split(",")]
    except ValueError:
        return name, value
    return name, nums[0] if len(nums) == 1 else nums


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst sweep``."""
    p = sub.add_parser(
        "sweep", help="run a sweep of many runs into a resumable Parquet dataset",
        description="Run the product (or zip) of axes — initial state, controller, gains, "
        "perturbation and disturbance scale, plant step, robot — with the batched engine. "
        "Writes DIR/runs.parquet (one row per run), DIR/sweep.json and DIR/convergence.png. "
        "Rerun the same command to resume; flags override the spec file's keys. Exit status: "
        "0 every run ok, 1 some runs failed, 2 bad input.")
    # values such as -2:2,-2.5:2.5 start with "-digit": arguments, not options (as in 3.13)
    p._negative_number_matcher = re.compile(r"^-\.?\d")
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="sweep spec: a TOML file, or "
                   "the name of a spec shipped with fxst (fixed_time_sweep)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    g = p.add_argument_group("axes (comma-separated lists are axes)")
    g.add_argument("--duration", type=positive_float, help="simulated time, s (default 5)")
    g.add_argument("--dt", type=float_list, help="plant step(s), s (default 1e-4)")
    g.add_argument("--control-period", type=positive_float,
                   help="control period, s (default: the plant step)")
    g.add_argument("--robot", type=name_list, help="robot name(s) or URDF path(s)")
    g.add_argument("--controller", type=name_list, help="controller name(s)")
    g.add_argument("--gain", action="append", type=_gain, metavar="NAME=VALUE",
                   help="a gain; repeat a name for an axis (--gain ks1=300 --gain ks1=500); "
                   "NAME=V1,V2 is one value per joint; CONTROLLER.NAME=VALUE for one controller")
    g.add_argument("--perturbation-scale", type=float_list,
                   help="factor(s) on the robot's default perturbation (default 1)")
    g.add_argument("--disturbance-scale", type=float_list,
                   help="factor(s) on the robot's default disturbance (default 1)")
    for key, unit in (("x0", "rad"), ("v0", "rad/s")):
        g.add_argument(f"--{key}", type=float_list, action="append", metavar="VECTOR",
                       help=f"a fixed initial {key} ({unit}); repeat for a list")
        for sample in ("grid", "uniform", "lhs"):
            g.add_argument(f"--{key}-{sample}", type=_ranges, metavar="LOW:HIGH,...",
                           help=f"{key} {sample} samples in these ranges ({unit}, per joint)")
    g.add_argument("--count", type=_counts, help="x0 samples (grid: per dimension)")
    g.add_argument("--seed", type=nonnegative_int, help="seed of the x0 samples (default 0)")
    g.add_argument("--v0-count", type=_counts, help="v0 samples (grid: per dimension)")
    g.add_argument("--v0-seed", type=nonnegative_int, help="seed of the v0 samples (default 0)")
    g.add_argument("--zip", action="store_true", help="zip the axes instead of their product")
    g.add_argument("--saturate", action="store_true", default=None,
                   help="clip torques at the URDF effort limits")
    g.add_argument("--convergence-tol", type=positive_float, help="rad (default 1e-3)")
    g.add_argument("--accuracy-window", type=positive_float,
                   help="final fraction for accuracy and chattering (default 0.2)")
    g.add_argument("--v-max", type=positive_float, help="divergence bound, rad/s (default 1e4)")
    g.add_argument("--trajectory-every", type=nonnegative_int, metavar="K",
                   help="store every K-th control tick of each trajectory (default 0: none)")
    g.add_argument("--chunk-size", type=nonnegative_int, help="runs per batch (default 256)")
    g.add_argument("--package-dir", action="append", metavar="DIR",
                   help="folder for package:// meshes (repeatable)")
    e = p.add_argument_group("execution (does not change the results)")
    add_workers_argument(e, ", fewer if there are fewer chunks", nonnegative_int)
    e.add_argument("--threads", type=nonnegative_int, help="OpenMP threads per worker (default: "
                   "cores / workers locally, 1 on Dask)")
    add_dask_arguments(e, "run the chunks", nonnegative_int)
    e.add_argument("--dask-timeout", type=positive_float, default=10.0, metavar="S",
                   help="give up connecting to the --dask scheduler after S seconds (default 10)")
    add_run_timeout_argument(e)
    add_no_progress_argument(e)
    e.add_argument("--no-plot", action="store_true", help="do not write convergence.png")
    add_force_argument(e, "start afresh a folder holding a sweep of another format (an older "
                       "fxst): its rows are removed")
    p.set_defaults(func=sweep_command)


def _states(args: argparse.Namespace, key: str, base: Any) -> Any:
    """The x0 / v0 entry of the spec dict after the flags."""
    samplers = [(s, getattr(args, f"{key}_{s}")) for s in ("grid", "uniform", "lhs")]
    given = [(s, r) for s, r in samplers if r is not None]
    fixed = getattr(args, key)
    if len(given) + (fixed is not None) > 1:
        raise UsageError(f"give one of --{key}, --{key}-grid, --{key}-uniform, --{key}-lhs")
    out = base
    if fixed is not None:
        out = [list(v) for v in fixed]
    elif given:
        sample, (low, high) = given[0]
        out = {"sample": sample, "low": low, "high": high}
        if isinstance(base, dict):
            out.update({k: base[k] for k in ("count", "seed") if k in base})
    count = args.count if key == "x0" else args.v0_count
    seed = args.seed if key == "x0" else args.v0_seed
    flag = "--count" if key == "x0" else "--v0-count"
    if count is not None or seed is not None:
        if not isinstance(out, dict) or out.get("sample", "list") == "list":
            raise UsageError(f"{flag} / seed need sampled {key} (--{key}-grid, -uniform or "
                             "-lhs, or a [x0] table with sample =)")
        out = dict(out)
        if count is not None:
            out["count"] = count[0] if len(count) == 1 else count
        if seed is not None:
            out["seed"] = seed
    if isinstance(out, dict) and out.get("sample") in ("uniform", "lhs", "grid") \
            and "count" not in out:
        raise UsageError(f"sampled {key} needs {flag} N")
    return out


def spec_from_args(args: argparse.Namespace):  # -> SweepSpec
    """The spec: the TOML file (if any) with the flags applied."""
    from fxst.sweep.spec import SweepSpec, load_spec

    d: dict[str, Any] = load_spec(args.spec).to_dict() if args.spec else {}
    for opt, key in (("duration", "duration"), ("dt", "dt"), ("control_period", "control_period"),
                     ("robot", "robot"), ("controller", "controller"),
                     ("perturbation_scale", "perturbation_scale"),
                     ("disturbance_scale", "disturbance_scale"),
                     ("convergence_tol", "convergence_tol"),
                     ("accuracy_window", "accuracy_window"), ("v_max", "v_max"),
                     ("trajectory_every", "trajectory_every"), ("chunk_size", "chunk_size")):
        val = getattr(args, opt)
        if val is not None:
            d[key] = list(val) if isinstance(val, tuple) else val
    if args.zip:
        d["combine"] = "zip"
    if args.saturate:
        d["saturate"] = True
    if args.package_dir:
        d["package_dirs"] = [str(Path(x).resolve()) for x in args.package_dir]
    if args.gain:
        gains = dict(d.get("gains", {}))
        axes: dict[tuple[str, ...], list] = {}
        for name, value in args.gain:
            axes.setdefault(tuple(name.split(".", 1)), []).append(value)
        for path, values in axes.items():
            if len(path) == 1:
                gains[path[0]] = values
            else:
                table = dict(gains.get(path[0], {}))
                table[path[1]] = values
                gains[path[0]] = table
        d["gains"] = gains
    for key in ("x0", "v0"):
        val = _states(args, key, d.get(key))
        if val is not None:
            d[key] = val
    return SweepSpec.from_dict(d)


#: the estimate's cost of one plant step of one run on one core, s: the 2-link arm's in a
#: batch (docs/sweeps.md "Speed"); larger arms cost more
RUN_STEP_S = 2e-6
#: a sweep estimated longer than this (s) is announced before it starts
LONG_SWEEP_S = 60.0


def size_note(spec: Any, cores: int) -> tuple[int, float, str]:
    """The runs of ``spec`` (a :class:`fxst.sweep.spec.SweepSpec`), a rough estimate of its
    wall time (s) on ``cores`` cores at :data:`RUN_STEP_S` per run-step, and one line saying
    both (and the plant steps, simulated time per run)."""
    from fxst.sweep.spec import count_runs

    n_runs, _ = count_runs(spec)
    steps = sum(spec.duration_s / dt for dt in spec.dt_s) / len(spec.dt_s)  # per run
    wall = n_runs * steps * RUN_STEP_S / max(1, cores)
    when = f"{wall / 3600:.1f} h" if wall >= 5400 else f"{wall / 60:.0f} min" \
        if wall >= 90 else f"{wall:.0f} s"
    line = (f"this sweep is {n_runs} runs x {spec.duration_s:g} s ({n_runs * steps:.3g} plant "
            f"steps): roughly {when} on {cores} core(s) (~{RUN_STEP_S * 1e6:g} us per step of "
            "the 2-link arm; larger arms take longer); Ctrl-C stops it, the same command "
            "resumes it")
    return n_runs, wall, line


def options_from_args(args: argparse.Namespace):  # -> SweepOptions
    """The run options (:class:`fxst.sweep.options.SweepOptions`) of the execution flags."""
    from fxst.sweep.options import SweepOptions

    return SweepOptions(workers=args.workers, threads=args.threads, dask=args.dask,
                        dask_workers=args.dask_workers, dask_timeout_s=args.dask_timeout,
                        progress=not args.no_progress, plot=not args.no_plot,
                        run_timeout_s=args.run_timeout)


def sweep_command(args: argparse.Namespace) -> int:
    """``fxst sweep``: 0 when every run is ok, 1 when some failed (bad input raises)."""
    import sys

    from fxst.sweep.runner import run_sweep
    from fxst.sweep.spec import plan
    from fxst.sweep.store import SweepDir, start_afresh
    from fxst.threads import available_cores

    spec = spec_from_args(args)
    for name in ("workers", "threads", "dask_workers"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} {getattr(args, name)} must be >= 1")

    runs = plan(spec)  # bad input is refused before anything is removed or announced
    if args.force and start_afresh(args.out):
        print(f"--force: removed the sweep of another format in {args.out}", file=sys.stderr)
    SweepDir.check(args.out, runs)  # a folder that cannot be resumed: refused before the note
    del runs  # run_sweep plans it again: one plan in memory at a time
    cores = 1 if args.dask else min(available_cores(), args.workers or available_cores())
    _, wall, line = size_note(spec, cores)
    if wall >= LONG_SWEEP_S:  # on Dask: the time on one core, over the cluster's cores
        print(f"warning: {line}", file=sys.stderr)
    outcome = run_sweep(spec, args.out, options_from_args(args))
    return 0 if outcome.ok else 1
