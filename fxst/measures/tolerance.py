"""How far a number computed on another machine may be from the one frozen here: one rule per
kind of quantity, used by ``fxst replay`` and the golden tests.

Same machine, same command: the same numbers bit for bit (fxst's determinism). Another CPU or
another build of numpy / Pinocchio / BLAS takes other SIMD paths, fuses other multiply-adds and
sums in another order, so the last bits move — and a sliding-mode controller at its noise floor
turns them into another chattering sequence of the same size (measured on the golden cases,
``tests/test_golden.py``: energies up to 1.2e-3 of the run's total apart, an accuracy at the
1e-9 rad floor 3 % apart, convergence times equal). So each quantity (picked by its name, a
``_j<i>`` joint suffix and a ``score_`` prefix read through) is compared by what it is:

======================  ====================================================================
rule                    ``|got − want| ≤`` (``s`` the scale: ``|want|``, or for a per-joint
                        quantity the run's ``Σ_i |want_i|`` when the caller gives it)
======================  ====================================================================
``time``                2 control periods (a tick at which an error crosses a tolerance moves
                        by one when the error sits at the tolerance)
``error``               ``1e-8 rad + 1e-4 |want|`` (errors, accuracies: FixTC's floor is
                        ~1e-9 rad, where nothing physical differs)
``position``            ``1e-6`` rad (a final position)
``velocity``            ``1e-3`` rad/s (a final velocity: it chatters at the floor)
``peak``                ``1e-6 s`` (a peak torque is set in the transient)
``error_integral``      ``1e-5 s`` (∫|e|, ∫e², ∫t|e|, the tracking cost)
``torque_integral``     ``2e-2 s`` (∫u², chattering, total variation, the effort and total cost:
                        the chattering at the floor is another sequence)
``relative``            ``1e-6 s`` (any other number)
======================  ====================================================================

Strings and booleans (``failure``, ``failure_kind``) must be equal. ``"exact"`` means equal bit
for bit (NaN equals NaN, None equals NaN: a missing per-joint value), ``"close"`` within the
rule, ``"different"`` beyond it. Each bound is at least twice what a rounding-size perturbation
(numpy on its baseline SIMD kernels, or ``x0`` moved by one ulp) does to the golden cases.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

__all__ = ["Verdict", "EXACT", "CLOSE", "DIFFERENT", "RULES", "TIME_PERIODS", "rule",
           "bound", "compare", "relative_difference", "worst"]

Verdict = Literal["exact", "close", "different"]
EXACT: Verdict = "exact"
CLOSE: Verdict = "close"
DIFFERENT: Verdict = "different"

#: ``rule → (atol, rtol)``: ``|got − want| ≤ atol + rtol · scale`` (``time``: see
#: :data:`TIME_PERIODS`)
RULES: dict[str, tuple[float, float]] = {
    "error": (1e-8, 1e-4),
    "position": (1e-6, 0.0),
    "velocity": (1e-3, 0.0),
    "peak": (0.0, 1e-6),
    "error_integral": (0.0, 1e-5),
    "torque_integral": (0.0, 2e-2),
    "relative": (0.0, 1e-6),
}
#: times (a tick where an error crosses a tolerance) may move by this many control periods
TIME_PERIODS = 2

#: name prefix → rule, first match wins (after ``score_`` and ``_j<i>`` are stripped)
_PREFIXES = (
    ("velocity_limit_violation", "time"), ("t_fail", "time"),
    ("accuracy", "error"), ("max_abs_error", "error"), ("max_error", "error"),
    ("rmse", "error"),
    ("q_final", "position"), ("v_final", "velocity"),
    ("peak_torque", "peak"),
    ("iae", "error_integral"), ("ise", "error_integral"), ("itae", "error_integral"),
    ("e_sum", "error_integral"), ("cost_tracking", "error_integral"),
    ("energy", "torque_integral"), ("chattering", "torque_integral"),
    ("total_variation", "torque_integral"), ("u_sum", "torque_integral"),
    ("cost", "torque_integral"),
)
_ORDER = {EXACT: 0, CLOSE: 1, DIFFERENT: 2}


def rule(name: str) -> str:
    """The rule of a numeric quantity (see the module docstring): ``"time"`` for names ending
    in ``_time_s``, else by prefix, ``"relative"`` for the rest."""
    base = re.sub(r"_j\d+$", "", name.removeprefix("score_"))
    if base.endswith("_time_s"):
        return "time"
    for prefix, kind in _PREFIXES:
        if base.startswith(prefix):
            return kind
    return "relative"


def bound(name: str, want: float, *, scale: float | None = None,
          control_period_s: float | None = None) -> float:
    """The largest ``|got − want|`` that is ``"close"`` for ``name`` (``scale``: the per-joint
    total ``Σ|want_i|``, default ``|want|``; ``control_period_s`` needed for times)."""
    kind = rule(name)
    if kind == "time":
        if control_period_s is None:
            raise ValueError(f"compare({name!r}): a time needs the run's control period")
        return TIME_PERIODS * control_period_s * (1 + 1e-9)
    atol, rtol = RULES[kind]
    return atol + rtol * (abs(want) if scale is None else scale)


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


def compare(name: str, got: Any, want: Any, control_period_s: float | None = None, *,
            scale: float | None = None) -> Verdict:
    """How ``got`` (recomputed) compares with ``want`` (frozen) under the rule of ``name``.

    Args:
        name: the quantity (a metric, ``<metric>_j<i>``, ``score_<metric>``, ``cost``,
            ``failure``, ``q_final``, …), which picks the rule (:func:`rule`).
        got, want: numbers (None counts as NaN), strings or booleans, or equal-length sequences
            of them (per joint: the worst element counts, each scaled by ``Σ_i |want_i|``).
        control_period_s: the run's control period, s; needed for times only.
        scale: the scale of a relative bound (default ``|want|``; a sequence's own total).

    Raises:
        ValueError: a time compared without ``control_period_s`` (a bug of the caller).
    """
    if isinstance(got, Sequence | np.ndarray) and not isinstance(got, str):
        if not isinstance(want, Sequence | np.ndarray) or isinstance(want, str) \
                or len(got) != len(want):
            return DIFFERENT
        nums = [_number(w) for w in want]
        total = sum(abs(w) for w in nums if w is not None and math.isfinite(w))
        return worst([compare(name, g, w, control_period_s, scale=total if scale is None
                              else scale) for g, w in zip(got, want, strict=True)])
    g, w = _number(got), _number(want)
    if g is None or w is None:  # a string or a boolean: equal or not
        return EXACT if bool(got == want) else DIFFERENT
    if (math.isnan(g) and math.isnan(w)) or g == w:
        return EXACT
    if not (math.isfinite(g) and math.isfinite(w)):
        return DIFFERENT  # NaN against a number, inf against another value
    ok = abs(g - w) <= bound(name, w, scale=scale, control_period_s=control_period_s)
    return CLOSE if ok else DIFFERENT
