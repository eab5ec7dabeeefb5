"""``fxst reproduce``: the paper's figures, Table 3 and a report, with the studies."""

from __future__ import annotations

import argparse

from fxst.cli.common import positive_float
from fxst.errors import UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst reproduce``."""
    p = sub.add_parser("reproduce", help="regenerate the paper's figures, Table 3 and a report",
                       description="Write fig02..fig13 PNGs, table3.csv/md, REPORT.md and "
                       "summary.json into --out, beside the paper's numbers.")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (new or empty)")
    p.add_argument("--force", action="store_true", help="write into a folder holding files")
    p.add_argument("--duration", type=positive_float, default=5.0,
                   help="horizon of the paper runs, s (default 5, as the paper)")
    p.add_argument("--no-studies", action="store_true",
                   help="only the paper's figures and table (≤ 60 s)")
    p.add_argument("--quick", action="store_true", help="small versions of the studies")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.set_defaults(func=reproduce_command)


def reproduce_command(args: argparse.Namespace) -> int:
    """Run :func:`fxst.reproduce.reproduce`."""
    from fxst.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers} must be >= 1 (processes)")
    reproduce(args.out, duration_s=args.duration, studies_on=not args.no_studies,
              quick=args.quick, force=args.force, workers=args.workers)
    return 0
