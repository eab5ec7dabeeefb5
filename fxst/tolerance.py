"""How far a number computed on another machine may be from the one frozen here.

Same machine, same command: the same numbers bit for bit (fxst's determinism). Another CPU or
another build of numpy / Pinocchio / BLAS takes other SIMD paths, fuses other multiply-adds and
sums in another order, so the last bits move and the error grows along a run (measured: the paper
FixTC run's energy 3e-10 relative apart, an accuracy sitting at the 1e-9 rad noise floor 3 % apart;
see docs/bench.md "Replay"). :func:`compare` is the one rule for such a comparison, used by
``fxst replay`` and the golden tests; per quantity (by name, a ``_j<i>`` joint suffix and a
``score_`` prefix ignored):

- **times** (``convergence_time_s``, ``settling_time_s``, ``saturated_time_s``, …, names ending in
  ``_time_s``): within :data:`TIME_PERIODS` control periods. A time is a tick at which an error
  crosses a tolerance: an error that sits near the tolerance crosses it a tick or two earlier or
  later for a difference in the last bits. NaN (never converged) equals only NaN.
- **errors and states in rad** (``accuracy_rad``, ``rmse_rad``, ``max_abs_error_rad``,
  ``rmse_norm_rad``, ``max_error_norm_rad``, ``q_final``, ``v_final``): within
  ``max(RELATIVE · |want|, ERROR_FLOOR_RAD)``. A converged error is rounding noise at ~1e-9 rad,
  whose value is any number of that size; :data:`ERROR_FLOOR_RAD` (1e-7 rad) is two orders above
  that floor and four below the 1e-3 rad convergence tolerance, so a real change still shows.
- **strings and booleans** (``failure``, ``failure_kind``): equal. A run fails, or not, alike.
- **every other number** (sums and integrals: energy, IAE/ISE/ITAE, total variation, chattering,
  peak torque, scores, costs): within :data:`RELATIVE` (1e-6) of ``|want|``: three orders above
  the 3e-10 measured across machines, far below any difference between two controllers.

``"exact"`` means equal bit for bit (NaN equals NaN, None equals NaN: a missing per-joint value),
``"close"`` within the rule, ``"different"`` beyond it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

__all__ = ["Verdict", "RELATIVE", "ERROR_FLOOR_RAD", "TIME_PERIODS", "EXACT", "CLOSE",
           "DIFFERENT", "rule", "compare", "relative_difference", "worst"]

Verdict = Literal["exact", "close", "different"]
EXACT: Verdict = "exact"
CLOSE: Verdict = "close"
DIFFERENT: Verdict = "different"

#: relative tolerance on sums, integrals, peaks, scores and costs (and on errors above the floor)
RELATIVE = 1e-6
#: absolute floor on errors, accuracies and final states, rad (or rad/s for ``v_final``)
ERROR_FLOOR_RAD = 1e-7
#: times (a tick where an error crosses a tolerance) may move by this many control periods
TIME_PERIODS = 2

_ERRORS = ("accuracy_rad", "rmse_rad", "max_abs_error_rad", "rmse_norm_rad",
           "max_error_norm_rad", "q_final", "v_final")
_ORDER = {EXACT: 0, CLOSE: 1, DIFFERENT: 2}


def rule(name: str) -> str:
    """The rule of a numeric quantity: ``"time"``, ``"error"`` or ``"relative"`` (see the module
    docstring; strings and booleans are compared for equality whatever their name)."""
    base = re.sub(r"_j\d+$", "", name.removeprefix("score_"))
    if base.endswith("_time_s"):
        return "time"
    if base in _ERRORS:
        return "error"
    return "relative"


def _number(x: Any) -> float | None:
    """``x`` as a float (None → NaN), or None if it is not a number (a string, a bool)."""
    if x is None:
        return math.nan
    if isinstance(x, bool | np.bool_ | str):
        return None
    if isinstance(x, int | float | np.integer | np.floating):
        return float(x)
    return None


def relative_difference(got: Any, want: Any) -> float:
    """``|got − want| / |want|`` of two numbers (0 if both are equal or both NaN; ``inf`` if
    ``want`` is 0 or not finite and ``got`` differs, or one is NaN and not the other); for
    anything else 0 if equal, else ``inf``."""
    g, w = _number(got), _number(want)
    if g is None or w is None:
        return 0.0 if got == want else math.inf
    if (math.isnan(g) and math.isnan(w)) or g == w:
        return 0.0
    if not (math.isfinite(g) and math.isfinite(w)) or w == 0.0:
        return math.inf
    return abs(g - w) / abs(w)


def worst(verdicts: Sequence[Verdict]) -> Verdict:
    """The worst of some verdicts (``"exact"`` for none)."""
    return max(verdicts, key=_ORDER.__getitem__, default=EXACT)


def compare(name: str, got: Any, want: Any, control_period_s: float | None = None) -> Verdict:
    """How ``got`` (recomputed) compares with ``want`` (frozen) under the rule of ``name``.

    Args:
        name: the quantity (a metric, ``<metric>_j<i>``, ``score_<metric>``, ``cost``,
            ``failure``, ``q_final``, …), which picks the rule (:func:`rule`).
        got, want: numbers (None counts as NaN), strings or booleans, or equal-length sequences
            of them (per joint; the worst element counts).
        control_period_s: the run's control period, s; needed for times only.

    Returns:
        ``"exact"``, ``"close"`` or ``"different"``.

    Raises:
        ValueError: a time compared without ``control_period_s`` (a bug of the caller).
    """
    if isinstance(got, Sequence | np.ndarray) and not isinstance(got, str):
        if not isinstance(want, Sequence | np.ndarray) or isinstance(want, str) \
                or len(got) != len(want):
            return DIFFERENT
        return worst([compare(name, g, w, control_period_s)
                      for g, w in zip(got, want, strict=True)])
    g, w = _number(got), _number(want)
    if g is None or w is None:  # a string or a boolean: equal or not
        return EXACT if bool(got == want) else DIFFERENT
    if (math.isnan(g) and math.isnan(w)) or g == w:
        return EXACT
    if not (math.isfinite(g) and math.isfinite(w)):
        return DIFFERENT  # NaN against a number, inf against another value
    kind = rule(name)
    if kind == "time":
        if control_period_s is None:
            raise ValueError(f"compare({name!r}): a time needs the run's control period")
        ok = abs(g - w) <= TIME_PERIODS * control_period_s * (1 + 1e-9)
    elif kind == "error":
        ok = abs(g - w) <= max(RELATIVE * abs(w), ERROR_FLOOR_RAD)
    else:
        ok = abs(g - w) <= RELATIVE * abs(w)
    return CLOSE if ok else DIFFERENT
