"""``fxst replay``: rerun one run of a sweep or bench folder, compare it with its row (exact,
within tolerance, different: :mod:`fxst.measures.tolerance`), write it as a run folder, show it in
meshcat."""

from __future__ import annotations

import argparse
import sys

from fxst.cli.common import (
    add_force_argument,
    add_html_argument,
    add_view_argument,
    add_view_arguments,
    nonnegative_int,
)

__all__ = ["add_parser", "replay_command"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst replay``."""
    p = sub.add_parser(
        "replay", help="rerun one run of a sweep or bench folder exactly",
        description="Rerun the run --run ID of a sweep or bench folder from the full scenario "
        "its row carries and compare its metrics with the row's: exact (bit for bit, as on "
        "the machine that wrote the folder), within tolerance (a folder from another machine: "
        "one rule per kind of quantity, see docs/cli.md), or different (exit status 1); "
        "optionally write it as a run folder (--out), show it live in meshcat (--view) or as "
        "one HTML file (--html).")
    p.add_argument("dir", metavar="DIR", help="a folder written by fxst sweep or fxst bench")
    p.add_argument("--run", type=nonnegative_int, required=True, metavar="ID",
                   help="the run's run_id")
    p.add_argument("--out", metavar="RUNDIR", help="write trajectory.npz, metrics.json, "
                   "config.json here (as fxst run --out)")
    add_view_argument(p, "play the run live in meshcat")
    add_html_argument(p, "write the run as a self-contained HTML animation")
    add_force_argument(p, "overwrite --out / --html if they exist")
    add_view_arguments(p)
    p.set_defaults(func=replay_command)


def _shown(x: object) -> str:
    """A value as Python writes it (a numpy scalar as a plain float, all its digits)."""
    return repr(x.item() if hasattr(x, "item") else x)


def replay_command(args: argparse.Namespace) -> int:
    """``fxst replay``."""
    from fxst.bench.runs.replay import replay
    from fxst.rundir import prepare_out_dir, write_run
    from fxst.viewer import check_html_target, write_html

    if args.html is not None:
        check_html_target(args.html, args.force)
    if args.out is not None:
        prepare_out_dir(args.out, args.force)
    r = replay(args.dir, args.run)
    how = "its chunk rerun (sensor noise is drawn per batch)" if r.method == "batch" else \
        "fxst.simulate"
    print(f"run {r.run_id} of {args.dir} ({r.kind}): {r.result.scenario.controller} on "
          f"{r.result.scenario.robot}, replayed with {how}")
    if r.result.trajectory.failure:
        print(f"FAILED: {r.result.trajectory.failure}")
    n = len(r.compared)
    what = f"metrics per joint, failure{', scores, cost' if r.kind == 'bench' else ''}"
    if r.verdict == "exact":
        print(f"exact: all {n} compared values ({what}) equal the row's, bit for bit")
    else:
        worst_rel = f"largest relative difference {r.max_relative_difference:.3g}"
        if r.verdict == "close":
            print(f"within tolerance: {len(r.mismatches)} of {n} values are not bit for bit "
                  f"equal to the row's, all within their tolerance ({worst_rel}); expected for "
                  "a folder written on another machine, a bug on the one that wrote it")
        else:
            print(f"different: {len(r.different)} of {n} values are beyond their tolerance "
                  f"({worst_rel}):")
        for k, a, b in r.compared:
            if k in r.mismatches:
                mark = "  (beyond tolerance)" if k in r.different else ""
                print(f"  {k}: row {_shown(a)}, replay {_shown(b)}{mark}")
    if args.out is not None:
        write_run(r.result, args.out)
        print(f"wrote {args.out}")
    if args.html is not None:
        info = write_html(r.result, args.html, speed=args.speed, force=args.force)
        print(f"wrote {args.html} ({info.frames} frames)")
    if args.view:
        from fxst.cli.view import play_live

        play_live(r.result, args.port, args.speed, args.open, file=sys.stdout)
    return 1 if r.verdict == "different" else 0
