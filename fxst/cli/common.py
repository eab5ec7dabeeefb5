"""Argument helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import math

__all__ = ["float_list", "positive_float", "positive_int", "nonnegative_int", "gain_pair",
           "name_list", "run_timeout", "RUN_TIMEOUT_HELP"]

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
