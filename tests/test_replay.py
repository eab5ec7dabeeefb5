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


def test_replay_detects_a_changed_row(tmp_path, sweep_dir, capsys):
    """The comparison can fail: a row whose energy was altered is reported (exit status 1)."""
    import shutil

    d = tmp_path / "tampered"
    shutil.copytree(sweep_dir, d)
    part = sorted((d / "runs.parquet").glob("chunk-*.parquet"))[0]
    table = pq.read_table(part)
    col = table.column("energy_N2m2s_j1").to_numpy().copy()
    col[0] = np.nextafter(col[0], np.inf)  # one ulp
    i = table.schema.get_field_index("energy_N2m2s_j1")
    pq.write_table(table.set_column(i, table.schema.field(i), pa.array(col)), part)
    rid = int(table.column("run_id")[0].as_py())
    assert main(["replay", str(d), "--run", str(rid)]) == 1
    out = capsys.readouterr().out
    assert "1 of" in out and "energy_N2m2s_j1" in out


def test_replay_cli_writes_run_and_html(tmp_path, bench_dir, capsys):
    run_dir, html = tmp_path / "run", tmp_path / "run.html"
    assert main(["replay", str(bench_dir), "--run", "5", "--out", str(run_dir),
                 "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "bit for bit" in out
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
