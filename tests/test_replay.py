"""fxst replay: any row of a sweep or bench folder rerun from its scenario JSON gives the same
metrics (and bench scores), bit for bit; run folder, HTML view; bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from fxst.bench.replay import replay
from fxst.bench.store import read_bench_runs
from fxst.cli import main
from fxst.sweep import SweepSpec, read_runs, run_sweep

TINY = Path(__file__).parent / "data" / "bench_tiny_suite.toml"


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "bench"
    assert main(["bench", "--suite", str(TINY), "--controller", "fixtc", "--out", str(out),
                 "--workers", "1", "--no-progress", "--task", "two_link/*"]) == 0
    return out


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "sweep"
    spec = SweepSpec.from_dict({"duration": 0.1, "dt": 2e-4, "controller": ["fixtc", "stsmc"],
                                "x0": {"sample": "uniform", "count": 3, "low": [-1, -1],
                                       "high": [1, 1], "seed": 0}})
    run_sweep(spec, out, workers=1, progress=False, plot=False)
    return out


def test_bench_rows_replay_bit_for_bit(bench_dir):
    df = read_bench_runs(bench_dir)
    for task in ("two_link/inertial", "two_link/sensors"):
        for ctrl in ("fixtc", "pd_gravity"):
            rid = int(df[(df["task"] == task) & (df["controller"] == ctrl)]["run_id"].iloc[2])
            r = replay(bench_dir, rid)
            names = {k for k, _, _ in r.compared}
            assert r.method == "simulate"
            assert {"energy_N2m2s_j1", "convergence_time_s_j2", "total_variation_Nm_j2",
                    "iae_norm_rad_s", "score_iae_norm_rad_s", "cost", "failure"} <= names
            assert r.mismatches == (), (task, ctrl, r.mismatches)


def test_sweep_rows_replay_bit_for_bit(sweep_dir):
    df = read_runs(sweep_dir)
    assert len(df) == 6
    for rid in (1, 4):
        r = replay(sweep_dir, rid)
        assert r.kind == "sweep" and r.method == "simulate"
        assert "accuracy_rad_j2" in {k for k, _, _ in r.compared}
        assert r.mismatches == ()
        assert r.result.scenario.controller == df.loc[df["run_id"] == rid, "controller"].iloc[0]


def _tampered(tmp_path, sweep_dir, change):
    """A copy of ``sweep_dir`` whose first row's ``energy_N2m2s_j1`` is ``change(value)``;
    returns the folder and that row's run id."""
    import shutil

    d = tmp_path / "tampered"
    shutil.copytree(sweep_dir, d)
    part = sorted((d / "runs.parquet").glob("chunk-*.parquet"))[0]
    table = pq.read_table(part)
    col = table.column("energy_N2m2s_j1").to_numpy().copy()
    col[0] = change(col[0])
    i = table.schema.get_field_index("energy_N2m2s_j1")
    pq.write_table(table.set_column(i, table.schema.field(i), pa.array(col)), part)
    return d, int(table.column("run_id")[0].as_py())


def test_replay_detects_a_changed_row(tmp_path, sweep_dir, capsys):
    """The comparison can fail: a row whose energy was altered by 5 % (beyond a torque
    integral's 2 % of the run's total) is reported as different (exit status 1)."""
    d, rid = _tampered(tmp_path, sweep_dir, lambda x: x * 1.05)
    assert main(["replay", str(d), "--run", str(rid)]) == 1
    out = capsys.readouterr().out
    assert "different: 1 of" in out and "energy_N2m2s_j1" in out and "beyond tolerance" in out
    assert "largest relative difference 0.0476" in out  # |x - 1.05 x| / 1.05 x
    r = replay(d, rid)
    assert r.verdict == "different" and r.different == ("energy_N2m2s_j1",)


def test_replay_reports_one_ulp_as_within_tolerance(tmp_path, sweep_dir, capsys):
    """Not bit for bit but within the tolerance of a sum: reported, exit status 0."""
    d, rid = _tampered(tmp_path, sweep_dir, lambda x: np.nextafter(x, np.inf))
    assert main(["replay", str(d), "--run", str(rid)]) == 0
    out = capsys.readouterr().out
    assert "within tolerance: 1 of" in out and "energy_N2m2s_j1" in out
    r = replay(d, rid)
    assert r.verdict == "close" and r.mismatches == ("energy_N2m2s_j1",) and r.different == ()
    assert 0 < r.max_relative_difference < 1e-15


#: numpy's SIMD paths beyond SSE4 (group names of numpy >= 2.4, single names of older ones)
WIDE_SIMD = ("X86_V3", "X86_V4", "AVX512F", "AVX512CD", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL",
             "AVX512_ICL", "AVX2", "FMA3")


def _wide_simd() -> str:
    """The features of :data:`WIDE_SIMD` this numpy has found on this CPU (space-separated)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__
    return " ".join(f for f in WIDE_SIMD if __cpu_features__.get(f))


@pytest.mark.skipif(not _wide_simd(), reason="needs an x86-64 CPU with AVX2 to fake another one")
def test_replay_of_a_folder_from_another_machine_is_within_tolerance(sweep_dir):
    """"Another machine" faked here: numpy without its AVX2/AVX-512 paths sums and multiplies
    otherwise, the FixTC run's energies move by ~4e-11 relative. The replay says so and passes
    (exit 0), where a bit-for-bit check would fail for no physical reason."""
    import os
    import subprocess
    import sys

    df = read_runs(sweep_dir)
    rid = int(df[df["controller"] == "fixtc"]["run_id"].iloc[1])
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": _wide_simd()}
    out = subprocess.run([sys.executable, "-m", "fxst", "replay", str(sweep_dir), "--run",
                          str(rid)], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "within tolerance:" in out.stdout, out.stdout
    assert "largest relative difference" in out.stdout


def test_replay_cli_writes_run_and_html(tmp_path, bench_dir, capsys):
    run_dir, html = tmp_path / "run", tmp_path / "run.html"
    assert main(["replay", str(bench_dir), "--run", "5", "--out", str(run_dir),
                 "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "exact: all" in out and "bit for bit" in out
    assert sorted(p.name for p in run_dir.iterdir()) == ["config.json", "manifest.json",
                                                         "metrics.json", "trajectory.npz"]
    assert html.stat().st_size > 10_000 and b"<html" in html.read_bytes()[:2000].lower()
    # nothing is overwritten without --force
    before = (run_dir / "config.json").read_bytes()
    assert main(["replay", str(bench_dir), "--run", "5", "--out", str(run_dir)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (run_dir / "config.json").read_bytes() == before


def test_replay_bad_input(tmp_path, bench_dir, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    for args, needle in ((["replay", str(bench_dir), "--run", "999"], "is not a run of"),
                         (["replay", str(empty), "--run", "0"], "holds neither a bench"),
                         (["replay", str(bench_dir), "--run", "x"], "is not a whole number")):
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err
