"""The engine's numbers against ``tests/golden/golden.json``, frozen before the engine was
reshaped (``tests/golden/make_golden.py`` wrote it with the code of commit "golden numbers").
Its energies and chattering indices were written again when the torque metrics came to count
the applied torques only (ticks ``0 … K−1``, energy the exact ``Σ u_k² T_c`` of the held
torque); every other number of it is the first freeze's, unchanged.

The frozen numbers were made on one machine; this test must pass on any. So each quantity is
compared by the rule of its kind in :mod:`fxst.measures.tolerance` (failures exactly, convergence
times to 2 ticks, errors to 1e-8 rad + 1e-4 relative, peak torques to 1e-6, error integrals to 1e-5
and torque integrals to 2e-2 of the run's total over joints, final positions to 1e-6 rad and
velocities to 1e-3 rad/s). Why these bounds: a perturbation of rounding size moves the numbers
of these very cases by (measured on the project's x86-64 machine, pin 4.1.0, numpy 2.4.6), as
the largest difference over the cases,

===================  ==============================  ==============================
quantity             numpy on its baseline SIMD      x0 moved by one ulp
                     (``NPY_DISABLE_CPU_FEATURES``)
===================  ==============================  ==============================
convergence time     0                               0
accuracy             3.8e-11 rad                     1.3e-13 rad
peak torque          3.0e-15 relative                1.6e-16 of the total
error integral       2.9e-7 of the total             2.9e-7 of the total
energy               1.1e-3 of the total (ur5)       1.2e-3 of the total (ur5)
Σ|u| over the run    6.5e-3 of the total (ur5)       9.5e-3 of the total (ur5)
final q / v          1.5e-9 rad / 6.1e-5 rad/s       1.5e-9 rad / 6.1e-5 rad/s
===================  ==============================  ==============================

— the two agree: FixTC at its 1e-9-rad floor chatters, and any change in the last bits gives
another chattering sequence of the same size. Each bound is ≥ 2× the figure above (the torque
sums: Σ|u|'s 9.5e-3 is the tightest, 2e-2 bounds it). The same machine stays bit for bit: that
is tested elsewhere (single = batch column, rerun, resume, Dask, replay).

``test_golden_on_another_simd_path`` reruns the cases in a subprocess with numpy held to its
baseline SIMD kernels — another machine's arithmetic where this CPU has wider kernels — and
checks they hold too. It reads no CPU feature and passes whether or not that changes any bit
(on a CPU with no wider kernel it is the same run again).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fxst.measures.tolerance import compare

GOLDEN = Path(__file__).parent / "golden"
sys.path.insert(0, str(GOLDEN))
import make_golden  # noqa: E402

#: the golden cases' control period (s): the scenarios' default dt, control period = dt
CONTROL_PERIOD_S = 1e-4


def baseline_simd() -> dict[str, str]:
    """The environment that holds numpy to its baseline SIMD kernels: every target this numpy
    build dispatches to (``__cpu_dispatch__``, a property of the build, not of the CPU) named
    in ``NPY_DISABLE_CPU_FEATURES``. Never a baseline feature (numpy refuses to import then);
    empty where the build dispatches nothing. On a CPU without those targets it changes no
    bit — the test using it must pass either way."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__
    return {"NPY_DISABLE_CPU_FEATURES": " ".join(__cpu_dispatch__)} if __cpu_dispatch__ else {}


def as_list(x):
    return x if isinstance(x, list) else [x]


def check_case(name: str, got: dict, want: dict) -> None:
    """Every quantity of one case within its rule (failure exactly)."""
    assert got["failure"] == want["failure"], name
    bad = []
    for key, w in want.items():
        if key == "failure":
            continue
        if compare(key, as_list(got[key]), as_list(w), CONTROL_PERIOD_S) == "different":
            bad.append(f"{name}.{key}: {got[key]!r} vs {w!r}")
    assert not bad, "\n".join(bad)


def check_all(got: dict, want: dict) -> None:
    for case in sorted(make_golden.CASES):
        check_case(case, got[case], want[case])
    assert len(got["batch64"]) == len(want["batch64"]) == 64
    for j, (g, w) in enumerate(zip(got["batch64"], want["batch64"], strict=True)):
        check_case(f"batch64 run {j}", g, w)


@pytest.fixture(scope="module")
def golden():
    return json.loads((GOLDEN / "golden.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(make_golden.CASES))
def test_single_runs_match_golden(golden, case):
    check_case(case, make_golden.run_case(make_golden.CASES[case]), golden[case])


@pytest.mark.slow
def test_batch_matches_golden(golden):
    got = make_golden.batch_case()
    assert len(got) == 64
    for j, (g, w) in enumerate(zip(got, golden["batch64"], strict=True)):
        check_case(f"batch64 run {j}", g, w)


@pytest.mark.slow
def test_golden_on_another_simd_path(golden):
    proc = subprocess.run([sys.executable, str(GOLDEN / "make_golden.py"), "--print"],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, **baseline_simd()})
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    check_all(got, golden)


def test_tolerance_rules_can_fail(golden):
    """The rules are not vacuous: the golden numbers moved by a little more than each bound
    are refused, and by a little less accepted."""
    case = golden["ur5_fixtc"]
    energy = [float(x) for x in case["energy_N2m2s"]]
    total = sum(energy)
    over = [energy[0] + 2.1e-2 * total] + energy[1:]
    under = [energy[0] + 1.9e-2 * total] + energy[1:]
    assert compare("energy_N2m2s", over, energy) == "different"
    assert compare("energy_N2m2s", under, energy) == "close"
    acc = [float(x) for x in case["accuracy_rad"]]
    assert compare("accuracy_rad", [acc[0] + 2e-8] + acc[1:], acc) == "different"
    assert compare("accuracy_rad", [acc[0] + 5e-9] + acc[1:], acc) == "close"
    t = [float(x) for x in case["convergence_time_s"]]
    assert compare("convergence_time_s", [t[0] + 3e-4] + t[1:], t, CONTROL_PERIOD_S) \
        == "different"
    assert compare("convergence_time_s", t, t, CONTROL_PERIOD_S) == "exact"
    assert compare("peak_torque_Nm", [float("nan")], [1.0]) == "different"
