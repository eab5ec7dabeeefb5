"""Argument helpers shared by the sub-commands: the types of values, and the flags several
commands have (each declared here once; what differs between commands, a help text's words or
a default, is a parameter)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from fxst.loop.timeout import RUN_TIMEOUT_S

__all__ = ["float_list", "positive_float", "positive_int", "nonnegative_int", "gain_pair",
           "name_list", "run_timeout", "port_number", "RUN_TIMEOUT_HELP", "add_workers_argument",
           "add_dask_arguments", "add_force_argument", "add_no_progress_argument",
           "add_run_timeout_argument", "add_view_argument", "add_html_argument",
           "add_view_arguments"]

#: The help of ``--run-timeout`` (run, sweep, bench, tune); ``{default}`` is the command's.
RUN_TIMEOUT_HELP = ("wall-time limit of one run, s, or 'none': a run past it (a controller "
                    "that does not return) is failed as timed_out, the others go on "
                    "(default {default})")


def float_list(text: str) -> tuple[float, ...]:
    """``"1.5,0.2"`` → ``(1.5, 0.2)``; every value finite."""
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers (e.g. 1.5,0.2)") from None
    if not all(math.isfinite(x) for x in vals):
        raise argparse.ArgumentTypeError(f"{text!r} has a value that is not finite")
    return vals


def positive_float(text: str) -> float:
    """A finite number > 0."""
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(val) and val > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite number")
    return val


def _whole_number(text: str, low: int) -> int:
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if val < low:
        raise argparse.ArgumentTypeError(f"{text!r} must be a whole number >= {low}")
    return val


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    return _whole_number(text, 1)


def nonnegative_int(text: str) -> int:
    """A whole number >= 0."""
    return _whole_number(text, 0)


def gain_pair(text: str) -> tuple[str, str]:
    """``"ks1=300"`` → ``("ks1", "300")``."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE (e.g. ks1=300 or "
                                         "ks1=300,400)")
    return name.strip(), value.strip()


def name_list(text: str) -> tuple[str, ...]:
    """``"j1, j2"`` → ``("j1", "j2")``; every name non-empty (``"j1,,j2"`` is refused)."""
    names = tuple(x.strip() for x in text.split(","))
    if not all(names):
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of names "
                                         "(e.g. joint1,joint2)")
    return names


def run_timeout(text: str) -> float | None:
    """``--run-timeout``: a finite number of seconds > 0, or ``"none"`` (no limit: None)."""
    if text.strip().lower() == "none":
        return None
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds or 'none'"
                                         ) from None
    if not (math.isfinite(val) and val > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number of seconds or "
                                         "'none'")
    return val


def port_number(text: str) -> int:
    """A TCP port, 0 to 65535 (0: any free port)."""
    try:
        val = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0 to 65535; 0 picks "
                                         "a free one)") from None
    if not 0 <= val <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0 to 65535; 0 picks "
                                         "a free one)")
    return val


# -- the execution flags (fxst bench, fxst sweep) --------------------------------------------

def add_workers_argument(p: argparse._ActionsContainer, default_note: str,
                         kind: Callable[[str], int] = positive_int) -> None:
    """``--workers N``: local worker processes; ``default_note`` completes "(default: one per
    core...", ``kind`` checks the value."""
    p.add_argument("--workers", type=kind, help="local worker processes (default: one per "
                   f"core{default_note}; 1: this process)")


def add_dask_arguments(p: argparse._ActionsContainer, what: str = "run",
                       kind: Callable[[str], int] = positive_int) -> None:
    """``--dask ADDRESS`` (``what`` runs on the cluster: "run", "run the chunks") and
    ``--dask-workers N`` (processes of ``--dask local``, default 2; ``kind`` checks it)."""
    p.add_argument("--dask", metavar="ADDRESS", help=f"{what} on a Dask cluster: "
                   "tcp://host:8786, or 'local' for a LocalCluster")
    p.add_argument("--dask-workers", type=kind, default=2,
                   help="worker processes of --dask local (default 2)")


def add_run_timeout_argument(p: argparse._ActionsContainer,
                             default: float | None = RUN_TIMEOUT_S,
                             shown: str = f"{RUN_TIMEOUT_S:g}; not enforced on --dask") -> None:
    """``--run-timeout S``: the wall-time limit of one run, s (:func:`run_timeout`);
    ``shown`` is its default as the help text says it."""
    p.add_argument("--run-timeout", type=run_timeout, default=default, metavar="S",
                   help=RUN_TIMEOUT_HELP.format(default=shown))


def add_no_progress_argument(p: argparse._ActionsContainer) -> None:
    """``--no-progress``: no progress bar."""
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_force_argument(p: argparse._ActionsContainer, what: str) -> None:
    """``--force``; ``what`` (the help) says what it overwrites or starts afresh."""
    p.add_argument("--force", action="store_true", help=what)


# -- the viewer's flags (fxst view, fxst replay, fxst run) -----------------------------------

def add_view_argument(p: argparse._ActionsContainer, what: str) -> None:
    """``--view``: play the run in meshcat; ``what`` is the help."""
    p.add_argument("--view", action="store_true", help=what)


def add_html_argument(p: argparse._ActionsContainer, what: str) -> None:
    """``--html FILE``: write one self-contained HTML file; ``what`` is the help."""
    p.add_argument("--html", metavar="FILE", help=what)


def add_view_arguments(p: argparse._ActionsContainer,
                       speed_default: float | None = 1.0) -> None:
    """The playback options ``--speed`` (× real time), ``--port``, ``--open`` (shared with
    ``fxst run --view``, which leaves ``speed`` ``None`` when not given, to refuse it without
    ``--view``)."""
    p.add_argument("--speed", type=positive_float, default=speed_default,
                   help="playback speed, × real time (default 1)")
    p.add_argument("--port", type=port_number, default=None,
                   help="web port of the live viewer on 127.0.0.1 (default: first free from "
                   "7000; 0: any free port)")
    p.add_argument("--open", action="store_true", help="open the live viewer in the default "
                   "web browser")
