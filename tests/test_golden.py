"""The engine's numbers against ``tests/golden/golden.json``, frozen before the engine was
reshaped (``tests/golden/make_golden.py`` wrote it with the code of commit "golden numbers").

Convergence times, accuracies, peak torques, final states and failures must be equal bit for
bit; see ``SUM_METRICS`` for the two sums whose order of accumulation is allowed to differ.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

GOLDEN = Path(__file__).parent / "golden"
sys.path.insert(0, str(GOLDEN))
import make_golden  # noqa: E402

#: metrics that are sums over ticks: equal to 1e-12 relative (the order of summation may change)
SUM_METRICS = ("energy_N2m2s", "chattering_index_Nm")
EXACT = ("convergence_time_s", "accuracy_rad", "peak_torque_Nm")


def dec(x):
    return float(x) if isinstance(x, str) else x


def same(name, got, want, rel=0.0):
    got, want = [dec(x) for x in got], [dec(x) for x in want]
    for g, w in zip(got, want, strict=True):
        if math.isnan(w):
            assert math.isnan(g), name
        elif rel == 0.0 or not math.isfinite(w):
            assert g == w, f"{name}: {g!r} != {w!r}"
        else:
            assert abs(g - w) <= rel * abs(w), f"{name}: {g!r} vs {w!r}"


@pytest.fixture(scope="module")
def golden():
    return json.loads((GOLDEN / "golden.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(make_golden.CASES))
def test_single_runs_match_golden(golden, case):
    got = make_golden.run_case(make_golden.CASES[case])
    want = golden[case]
    assert got["failure"] == want["failure"]
    for k in EXACT + ("q_final", "v_final"):
        same(f"{case}.{k}", got[k], want[k])
    for k in SUM_METRICS:
        same(f"{case}.{k}", got[k], want[k], rel=1e-12)


@pytest.mark.slow
def test_batch_matches_golden(golden):
    got = make_golden.batch_case()
    want = golden["batch64"]
    assert len(got) == len(want) == 64
    for j, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g["failure"] == w["failure"]
        for k in EXACT:
            same(f"run {j}.{k}", g[k], w[k])
        for k in SUM_METRICS:
            same(f"run {j}.{k}", g[k], w[k], rel=1e-12)
