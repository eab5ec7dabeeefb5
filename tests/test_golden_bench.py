"""A small bench's rows against ``tests/golden/bench_tiny.json``, frozen before fxst's modules
became packages (``tests/golden/make_bench_golden.py``): the same runs, failures and kinds, and
each frozen number within the rule of its kind (:mod:`fxst.measures.tolerance`; per-joint numbers as
one sequence, scaled by the run's total over joints), so the test holds on any machine."""

from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from fxst.measures.tolerance import DIFFERENT, compare

GOLDEN = Path(__file__).parent / "golden"
sys.path.insert(0, str(GOLDEN))
import make_bench_golden  # noqa: E402

#: the tiny suite's step (its control period: one control tick a step), s
CONTROL_PERIOD_S = 2e-4
JOINT = re.compile(r"^(.*)_j(\d+)$")


def grouped(row: dict) -> dict[str, object]:
    """A frozen row's quantities, the per-joint ones as one list per metric."""
    joints: dict[str, dict[int, object]] = defaultdict(dict)
    out: dict[str, object] = {}
    for k, v in row.items():
        m = JOINT.match(k)
        if m:
            joints[m.group(1)][int(m.group(2))] = v
        else:
            out[k] = v
    for base, by_joint in joints.items():
        out[base] = [by_joint[j] for j in sorted(by_joint)]
    return out


@pytest.mark.slow
def test_tiny_bench_rows_match_the_frozen_ones(tmp_path: Path) -> None:
    want = json.loads((GOLDEN / "bench_tiny.json").read_text())
    got = make_bench_golden.frozen(make_bench_golden.bench_rows(tmp_path / "bench"))
    assert [(r["run_id"], r["task"], r["controller"], r["state"]) for r in got] == \
        [(r["run_id"], r["task"], r["controller"], r["state"]) for r in want]
    assert {k for r in got for k in r} == {k for r in want for k in r}
    bad = []
    for g_row, w_row in zip(got, want, strict=True):
        g, w = grouped(g_row), grouped(w_row)
        for name, value in w.items():
            if name in make_bench_golden.KEYS:
                continue
            if compare(name, g[name], value, CONTROL_PERIOD_S) == DIFFERENT:
                bad.append(f"run {w_row['run_id']} {name}: {g[name]} vs {value}")
    assert not bad, "\n".join(bad[:20])


def test_the_comparison_sees_a_moved_number() -> None:
    """The rule this test applies fails a cost 5 % off and a changed failure kind."""
    assert compare("cost", 1.05, 1.0) == DIFFERENT
    assert compare("failure_kind", "diverged", None) == DIFFERENT
    assert compare("iae_rad_s", [1.0, 2.0 + 1e-3], [1.0, 2.0]) == DIFFERENT
