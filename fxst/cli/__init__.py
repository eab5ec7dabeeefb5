"""The ``fxst`` command line. Each sub-command lives in its own module of this package with
``add_parser(subparsers)`` (which sets ``func``) — add a module name to ``COMMANDS`` to add one.

Bad input is one line on stderr (``fxst <command>: error: …``) and exit status 2, never a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from fxst.errors import UsageError

__all__ = ["main", "ArgumentParser", "UsageError", "COMMANDS"]

COMMANDS = ["run", "controllers", "reproduce", "view", "robots", "sweep", "check"]



class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is in ``--help``)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)


def build_parser() -> ArgumentParser:
    """The parser with every sub-command of ``COMMANDS``."""
    from fxst import __version__

    parser = ArgumentParser(prog="fxst", description="Fixed-time super-twisting control "
                            "benchmark (Xu et al., Sensors 2025) on Pinocchio models.")
    parser.add_argument("--version", action="version", version=f"fxst {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    for name in COMMANDS:
        importlib.import_module(f"fxst.cli.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fxst`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a one-line usage error (status 2)
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (UsageError, ValueError, OSError) as exc:
        prog = f"fxst {args.command}"
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f"{prog}: error: {msg}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
