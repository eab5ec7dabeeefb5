"""The C++ loop of ``benchmarks/bench_loop.py --cpp`` (``benchmarks/cpp_loop.py``,
``benchmarks/cpp/fixtc_loop.cpp``): the scenario file it reads holds fxst's own values, runs it
does not compute are refused, a missing toolchain is one line, and (slow: it compiles
Pinocchio code once, ~1 min) it computes fxst's run."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from fxst import Scenario, load_robot, simulate
from fxst.measures.tolerance import DIFFERENT, compare
from fxst.scenario import resolve

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("cpp_loop", ROOT / "benchmarks" / "cpp_loop.py")
assert _spec is not None and _spec.loader is not None
cpp_loop = importlib.util.module_from_spec(_spec)
sys.modules["cpp_loop"] = cpp_loop  # its dataclasses look their module up there
_spec.loader.exec_module(cpp_loop)


@pytest.fixture(scope="module")
def robot():
    return load_robot("two_link")


def _lines(path: Path) -> dict[str, list[list[str]]]:
    out: dict[str, list[list[str]]] = {}
    for line in path.read_text().splitlines():
        key, *words = line.split()
        out.setdefault(key, []).append(words)
    return out


def test_scenario_file_holds_the_paper_run(robot, tmp_path):
    """Table 1's ΔI2 = 0.03 cos t is a relative 0.03/0.83 with phase π/2, xd2 = cos 3t a phase
    π/2, d2 = 1 − exp(−0.1 t) a rise of 1 at 0.1 /s: each read back bit for bit."""
    path = tmp_path / "s.txt"
    cpp_loop.write_scenario(resolve(Scenario(duration_s=0.5), robot), path)
    got = _lines(path)
    assert got["urdf"] == [[str(robot.urdf_path)]]
    assert got["n_ticks"] == [["5000"]] and got["steps_per_period"] == [["1"]]
    assert float(got["dt_s"][0][0]) == 1e-4
    joint2 = got["perturbation"][1]
    assert joint2[0] == "joint2"
    assert float(joint2[1]) == 0.25 / 5.0  # mass amplitude
    assert float(joint2[5]) == 0.03 / 0.83 and float(joint2[7]) == math.pi / 2  # inertia
    assert [float(x) for x in got["reference"][1]] == [0.0, 1.0, 3.0, math.pi / 2]
    assert [float(x) for x in got["disturbance"][1]] == [0.0, 0.0, 0.0, 0.0, 1.0, 0.1]
    assert [float(x) for x in got["x0"][0]] == [1.5, 0.2]


def test_per_joint_gains_in_joint_order(robot, tmp_path):
    path = tmp_path / "s.txt"
    cpp_loop.write_scenario(resolve(Scenario(duration_s=0.1, gains={"ks1": (400.0, 600.0)}),
                                    robot), path)
    got = _lines(path)
    assert got["ks1"] == [["400.0", "600.0"]] and got["ks2"] == [["500.0", "500.0"]]


@pytest.mark.parametrize("changes, word", [
    ({"controller": "pid"}, "pid"),
    ({"gains": {"reaching": "sign"}}, "reaching"),
    ({"saturate": True}, "ideal actuator"),
    ({"friction": "5,2"}, "plain Pinocchio plant"),
])
def test_refuses_a_run_it_does_not_compute(robot, tmp_path, changes, word):
    run = resolve(Scenario(duration_s=0.1).replace(**changes), robot)
    with pytest.raises(ValueError, match=word):
        cpp_loop.write_scenario(run, tmp_path / "s.txt")
    assert not (tmp_path / "s.txt").exists()


def test_no_compiler_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CXX", raising=False)
    with pytest.raises(cpp_loop.CppLoopUnavailable, match="no C.. compiler") as info:
        cpp_loop.find_toolchain()
    assert "\n" not in str(info.value)


def test_no_pinocchio_headers_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setenv("PINOCCHIO_PREFIX", str(tmp_path))
    if cpp_loop.shutil.which("g++") is None and cpp_loop.shutil.which("c++") is None:
        pytest.skip("no compiler: the compiler is looked for first")
    with pytest.raises(cpp_loop.CppLoopUnavailable, match=f"under {tmp_path}"):
        cpp_loop.find_toolchain()


@pytest.mark.slow
@pytest.mark.parametrize("changes", [{}, {"x0": (0.5, 2.5), "gains": {"ks1": (400.0, 600.0)}}])
def test_cpp_loop_computes_fxst_run(robot, tmp_path, changes):
    """q, v and u at every control tick as fxst's ``simulate`` computes them. On this project's
    machine they are equal bit for bit (``-O2`` without ``-march``: no fused multiply-add, and
    numpy's pow, sin, exp are glibc's there); a CPU on which numpy takes other SIMD kernels
    moves the last bits, so the test holds them to the rounding-size bounds of
    :mod:`fxst.measures.tolerance` (0.05 s: the transient, before any chattering)."""
    try:
        tc = cpp_loop.find_toolchain()
    except cpp_loop.CppLoopUnavailable as exc:
        pytest.skip(str(exc))
    exe = cpp_loop.build(tc, log=lambda _msg: None)
    sc = Scenario(duration_s=0.05).replace(**changes)
    path = tmp_path / "s.txt"
    cpp_loop.write_scenario(resolve(sc, robot), path)
    got = cpp_loop.run_cpp(exe, path, 2, robot.nv, trajectory=True)
    want = simulate(sc, robot).trajectory
    assert got.repeats_identical and not got.diverged
    assert got.trajectory is not None and got.trajectory.shape == (501, 3, 2)
    assert compare("q_final", got.q, want.q[-1]) != DIFFERENT
    assert compare("v_final", got.v, want.v[-1]) != DIFFERENT
    np.testing.assert_allclose(got.trajectory[:, 0], want.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.trajectory[:, 1], want.v, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got.trajectory[:, 2], want.u, rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(got.q, got.trajectory[-1, 0])
    assert got.us_per_step > 0
