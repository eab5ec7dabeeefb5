"""How close two machines' numbers of the same run must be: one rule per kind of quantity.

On one machine fxst is deterministic bit for bit. Across machines floating point is not: SIMD
width, FMA contraction and library builds change the last bits of a sum or of ``sin``, and a
sliding-mode controller at its noise floor turns those bits into a different (equally valid)
chattering sequence. So a number made elsewhere is compared with a tolerance set by what the
quantity is, never by one global ``rtol``:

======================  ====================================================================
kind                    rule (``w`` the reference value, ``g`` the other one)
======================  ====================================================================
``exact``               equal (failure status, counts)
``time``                ``|g − w| ≤ 2`` control periods (a threshold crossing moves by a tick
                        when the error sits at the tolerance)
``error``               ``|g − w| ≤ 1e-8 rad + 1e-4 |w|`` (errors and accuracies: FixTC's
                        floor is ~1e-9 rad, where nothing physical differs)
``peak``                ``|g − w| ≤ 1e-6 |w|`` (the peak torque is set in the transient)
``error_integral``      ``|g − w| ≤ 1e-5 Σ|w|`` over the run's joints (∫|e|, ∫e², ...)
``torque_integral``     ``|g − w| ≤ 2e-2 Σ|w|`` over the run's joints (∫u², chattering, total
                        variation: the chattering at the floor is a different sequence)
``position``            ``|g − w| ≤ 1e-6`` rad (a final position)
``velocity``            ``|g − w| ≤ 1e-3`` rad/s (a final velocity: it chatters at the floor)
======================  ====================================================================

The bounds are set with a margin over what a perturbation of rounding size does to the numbers
of the golden cases (``tests/test_golden.py`` gives the measured figures).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

__all__ = ["KINDS", "Verdict", "Comparison", "kind_of", "compare", "worst"]

#: ``(atol, rtol, scale)`` per kind: ``|g − w| ≤ atol + rtol · s`` with ``s = |w|`` ("self") or
#: ``Σ|w|`` over the joints ("total"); ``time``'s atol is in control periods.
KINDS: dict[str, tuple[float, float, str]] = {
    "exact": (0.0, 0.0, "self"),
    "time": (2.0, 0.0, "self"),
    "error": (1e-8, 1e-4, "self"),
    "peak": (0.0, 1e-6, "self"),
    "error_integral": (0.0, 1e-5, "total"),
    "torque_integral": (0.0, 2e-2, "total"),
    "position": (1e-6, 0.0, "self"),
    "velocity": (1e-3, 0.0, "self"),
}

Verdict = Literal["exact", "close", "different"]

_PREFIXES = (
    ("convergence_time", "time"), ("settling_time", "time"), ("saturated_time", "time"),
    ("t_fail", "time"),
    ("accuracy", "error"), ("max_abs_error", "error"), ("rmse", "error"), ("e0", "exact"),
    ("peak_torque", "peak"),
    ("iae", "error_integral"), ("ise", "error_integral"), ("itae", "error_integral"),
    ("e_sum", "error_integral"),
    ("energy", "torque_integral"), ("chattering", "torque_integral"),
    ("total_variation", "torque_integral"), ("u_sum", "torque_integral"),
    ("q_final", "position"), ("v_final", "velocity"),
)


def kind_of(name: str) -> str:
    """The kind of the quantity ``name`` (a Metrics field, a score or a golden key; ``score_``
    and ``cost`` prefixes are read through), ``"exact"`` when it is none of the known ones."""
    base = name.removeprefix("score_")
    for prefix, kind in _PREFIXES:
        if base.startswith(prefix):
            return kind
    if base.startswith("cost"):
        return "error_integral"  # the run cost is dominated by the tracking integral
    return "exact"


@dataclass(frozen=True)
class Comparison:
    """One quantity compared: its verdict and the largest difference relative to the bound's
    scale (``|g − w| / s``; 0 when equal)."""

    name: str
    verdict: Verdict
    max_rel_diff: float


def compare(name: str, got: Sequence[float], want: Sequence[float], *,
            control_period_s: float = 1e-4, kind: str | None = None) -> Comparison:
    """Compare the per-joint values ``got`` with the reference ``want`` (same length; NaN equals
    NaN, inf equals inf) by the rule of ``kind`` (default :func:`kind_of` ``(name)``)."""
    kind = kind or kind_of(name)
    atol, rtol, scale = KINDS[kind]
    if kind == "time":
        atol *= control_period_s
    g = [float(x) for x in got]
    w = [float(x) for x in want]
    if len(g) != len(w):
        return Comparison(name, "different", math.inf)
    total = sum(abs(x) for x in w if math.isfinite(x))
    verdict: Verdict = "exact"
    worst_rel = 0.0
    for a, b in zip(g, w, strict=True):
        if a == b or (math.isnan(a) and math.isnan(b)):
            continue
        if not (math.isfinite(a) and math.isfinite(b)):
            return Comparison(name, "different", math.inf)
        s = total if scale == "total" else abs(b)
        diff = abs(a - b)
        worst_rel = max(worst_rel, diff / s if s > 0 else math.inf)
        verdict = "close" if diff <= atol + rtol * s else "different"
        if verdict == "different":
            return Comparison(name, verdict, worst_rel)
    return Comparison(name, verdict, worst_rel)


def worst(comparisons: Sequence[Comparison]) -> Verdict:
    """The overall verdict of several comparisons (``different`` > ``close`` > ``exact``)."""
    verdicts = {c.verdict for c in comparisons}
    return "different" if "different" in verdicts else "close" if "close" in verdicts \
        else "exact"
