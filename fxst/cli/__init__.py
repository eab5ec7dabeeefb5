"""The ``fxst`` command line. Each sub-command lives in its own module of this package with
``add_parser(subparsers)`` (which sets ``func``) — add a module name to ``COMMANDS`` to add one.

Bad input is one line on stderr (``fxst <command>: error: …``) and exit status 2, never a
traceback: exactly :class:`fxst.errors.FxstError` and the ``OSError`` of a file the user named
(``"<file>: <reason>"``). Any other exception is a bug: its traceback, exit status 3.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import traceback
from collections.abc import Callable, Sequence

from fxst.errors import FxstError, UsageError

__all__ = ["main", "ArgumentParser", "UsageError", "COMMANDS", "NEGATIVE_NUMBER"]

COMMANDS = ["run", "controllers", "reproduce", "view", "robots", "sweep", "check", "tune",
            "bench", "replay"]

NEGATIVE_NUMBER = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)
"""An argument that starts like a negative number (``-0.5,0.2``, ``-1e-4``, ``-.5``, ``-inf``):
an option's value, never an option (no fxst option name starts with a digit)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is in ``--help``) and negative numbers as
    values: ``--x0 -0.5,0.2`` and ``--dt -1e-4`` give the option its value (which its type may
    then refuse), as ``--x0=-0.5,0.2`` does."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER
        self._deferred: list[tuple[argparse.Action, Callable[[], tuple[str, str]]]] = []

    def defer_help(self, action: argparse.Action,
                   describe: Callable[[], tuple[str, str]]) -> None:
        """Set ``action``'s ``(metavar, help)`` from ``describe()`` only when this parser's help
        is printed: a text that needs a heavy module (``fxst tune --objective`` lists
        :data:`fxst.tune.OBJECTIVES`, whose package imports the sweep store and pyarrow) costs
        nothing when the parser is built, for ``fxst --help`` or any other command."""
        self._deferred.append((action, describe))

    def format_help(self) -> str:
        while self._deferred:
            action, describe = self._deferred.pop()
            action.metavar, action.help = describe()
        return super().format_help()

    def error(self, message: str) -> None:  # type: ignore[override]
        message = " ".join(message.split())  # one line, whatever argparse composed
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


def one_line(exc: BaseException) -> str:
    """The first non-empty line of an error's message (its class name if it has none)."""
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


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
    prog = f"fxst {args.command}"
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # the reader of stdout went away (fxst ... | head): not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes at exit
        os.close(devnull)
        return 141
    except FxstError as exc:
        sys.stderr.write(f"{prog}: error: {one_line(exc)}\n")
        return 2
    except OSError as exc:
        if exc.filename is None:  # not a file the user named: a bug, keep its traceback
            traceback.print_exc()
            return 3
        sys.stderr.write(f"{prog}: error: {one_line(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except Exception:  # a bug in fxst, not bad input: its traceback, exit status 3
        traceback.print_exc()
        return 3


if __name__ == "__main__":
    sys.exit(main())
