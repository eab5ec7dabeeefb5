"""fxst replay: any row of a sweep or bench folder rerun from its scenario JSON gives the same
metrics (and bench scores), bit for bit; run folder, HTML view; bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from fxst.bench.runs.replay import replay
from fxst.bench.runs.store import read_bench_runs
from fxst.cli import main
from fxst.sweep import SweepOptions, SweepSpec, read_runs, run_sweep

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
    run_sweep(spec, out, SweepOptions(workers=1, progress=False, plot=False))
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


def _moved(tmp_path, sweep_dir, rid, changes):
    """A copy of ``sweep_dir`` whose row ``rid`` has ``changes[column](value, row)`` in place
    of each named column (``row``: that row's stored values, a dict) — the numbers another
    machine would have written, moved by a known amount."""
    import shutil

    d = tmp_path / "moved"
    shutil.copytree(sweep_dir, d)
    for part in sorted((d / "runs.parquet").glob("chunk-*.parquet")):
        table = pq.read_table(part)
        ids = table.column("run_id").to_pylist()
        if rid not in ids:
            continue
        i = ids.index(rid)
        row = {name: table.column(name)[i].as_py() for name in table.column_names}
        for col, change in changes.items():
            values = table.column(col).to_numpy().copy()
            values[i] = change(values[i], row)
            k = table.schema.get_field_index(col)
            table = table.set_column(k, table.schema.field(k), pa.array(values))
        pq.write_table(table, part)
    return d


def _total(row, base):
    return sum(abs(v) for k, v in row.items() if k.startswith(f"{base}_j") and v is not None)


def test_replay_of_a_folder_from_another_machine_is_within_tolerance(tmp_path, sweep_dir,
                                                                     capsys):
    """"Another machine" faked by moving the stored numbers of a FixTC row by known amounts:
    each within its rule (fxst.measures.tolerance: a torque integral by 1 % of the run's total, half
    the 2 % bound; an accuracy by 5e-9 rad, half the 1e-8 floor; a peak torque by 5e-7
    relative, half the 1e-6 bound) is "within tolerance" (exit 0); one torque integral moved
    by 3x its bound is "different" (exit 1). Whatever this CPU computes, the replay of the
    untouched row is exact: the verdicts come from the moves alone."""
    df = read_runs(sweep_dir)
    rid = int(df[df["controller"] == "fixtc"]["run_id"].iloc[1])
    assert replay(sweep_dir, rid).verdict == "exact"
    within = {
        "energy_N2m2s_j1": lambda x, row: x + 0.01 * _total(row, "energy_N2m2s"),
        "accuracy_rad_j2": lambda x, row: x + 5e-9,
        "peak_torque_Nm_j1": lambda x, row: x + 5e-7 * _total(row, "peak_torque_Nm"),
    }
    d = _moved(tmp_path / "a", sweep_dir, rid, within)
    assert main(["replay", str(d), "--run", str(rid)]) == 0
    out = capsys.readouterr().out
    assert "within tolerance: 3 of" in out, out
    assert all(col in out for col in within), out
    r = replay(d, rid)
    assert r.verdict == "close" and set(r.mismatches) == set(within) and r.different == ()
    past = {**within,
            "energy_N2m2s_j2": lambda x, row: x + 3 * 2e-2 * _total(row, "energy_N2m2s")}
    d = _moved(tmp_path / "b", sweep_dir, rid, past)
    assert main(["replay", str(d), "--run", str(rid)]) == 1
    out = capsys.readouterr().out
    assert "different: 1 of" in out and "energy_N2m2s_j2" in out, out
    r = replay(d, rid)
    assert r.verdict == "different" and r.different == ("energy_N2m2s_j2",)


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
