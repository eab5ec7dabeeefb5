"""``fxst sweep``: spec and axes, Parquet rows, bad input, kill -9 and resume, Dask."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fxst import Scenario, simulate
from fxst.cli import build_parser, main
from fxst.cli.sweep import spec_from_args
from fxst.sweep import (
    SweepError,
    SweepOptions,
    SweepSpec,
    load_spec,
    plan,
    read_runs,
    run_sweep,
)
from fxst.sweep.sampling import StateSet
from fxst.sweep.store import METRIC_COLUMNS, METRIC_SCALARS

SMALL = """
duration = 0.2
controller = ["fixtc", "pid"]
chunk_size = 4
[x0]
sample = "lhs"
count = 6
low = [-1.0, -1.5]
high = [1.0, 1.5]
seed = 3
"""


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative path → bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


# -- spec, sampling, expansion ----------------------------------------------------------------

def test_toml_and_flags_give_the_same_spec(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SMALL + '\n[gains]\nks1 = [300, 500]\n[gains.fixtc]\nkII = 20\n')
    from_file = load_spec(f)
    args = build_parser().parse_args([
        "sweep", "--out", str(tmp_path / "o"), "--duration", "0.2", "--controller", "fixtc,pid",
        "--chunk-size", "4", "--x0-lhs", "-1:1,-1.5:1.5", "--count", "6", "--seed", "3",
        "--gain", "ks1=300", "--gain", "ks1=500", "--gain", "fixtc.kII=20"])
    assert spec_from_args(args).canonical_json() == from_file.canonical_json()
    # flags override the file's keys; the round trip through sweep.json is exact
    args = build_parser().parse_args(["sweep", str(f), "--out", "o", "--controller", "fixtc"])
    spec = spec_from_args(args)
    assert spec.controller == ("fixtc",) and spec.x0 == from_file.x0
    assert SweepSpec.from_dict(json.loads(spec.canonical_json())) == spec


def test_sampling_grid_uniform_lhs():
    grid = StateSet("x0", "grid", (-1.0, 0.0), (1.0, 2.0), (3, 2)).points()
    assert grid.shape == (6, 2)
    np.testing.assert_array_equal(grid[:, 0], [-1, -1, 0, 0, 1, 1])
    np.testing.assert_array_equal(grid[:, 1], [0, 2, 0, 2, 0, 2])
    low, high = np.array([-2.0, -2.5]), np.array([2.0, 2.5])
    uni = StateSet("x0", "uniform", tuple(low), tuple(high), (500,), seed=1).points()
    assert uni.shape == (500, 2) and np.all((uni >= low) & (uni <= high))
    np.testing.assert_array_equal(
        uni, StateSet("x0", "uniform", tuple(low), tuple(high), (500,), seed=1).points())
    assert not np.array_equal(
        uni, StateSet("x0", "uniform", tuple(low), tuple(high), (500,), seed=2).points())
    n = 50
    lhs = StateSet("x0", "lhs", tuple(low), tuple(high), (n,), seed=4).points()
    strata = np.floor((lhs - low) / (high - low) * n).astype(int)
    for d in range(2):  # a Latin hypercube: one point in each of the n strata of each axis
        assert sorted(strata[:, d]) == list(range(n))


def test_product_zip_and_chunks(two_link):
    spec = SweepSpec.from_dict({
        "controller": ["fixtc", "finitetc"], "gains": {"ks1": [300, 400], "fixtc": {
            "kII": [5, 10]}}, "x0": [[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]], "chunk_size": 2,
        "duration": 0.1})
    p = plan(spec, {"two_link": two_link})
    assert len(p.runs) == 2 * 2 * 3 + 2 * 3
    fix = [r for r in p.runs if r.scenario.controller == "fixtc"]
    assert {(r.scenario.gains["ks1"], r.scenario.gains["kII"]) for r in fix} == \
        {(300.0, 5.0), (300.0, 10.0), (400.0, 5.0), (400.0, 10.0)}
    assert all("kII" not in r.scenario.gains for r in p.runs if r.scenario.controller ==
               "finitetc")
    assert [r.scenario.x0 for r in p.runs[:3]] == [(1.0, 0.0), (0.5, 0.5), (0.0, 1.0)]
    # runs that differ only in x0 share a chunk (2 at a time): 6 groups of 3 → 12 chunks
    assert len(p.chunks) == 12
    assert sorted(i for c in p.chunks for i in c.run_ids) == list(range(len(p.runs)))
    for c in p.chunks:
        assert len({p.runs[i].key for i in c.run_ids}) == 1 and len(c.run_ids) <= 2
    z = plan(SweepSpec.from_dict({"combine": "zip", "controller": ["fixtc", "pid"],
                                  "x0": [[1.0, 0.0], [0.0, 1.0]], "duration": 0.1}),
             {"two_link": two_link})
    assert [(r.scenario.controller, r.scenario.x0) for r in z.runs] == \
        [("fixtc", (1.0, 0.0)), ("pid", (0.0, 1.0))]
    with pytest.raises(SweepError, match="zip"):
        plan(SweepSpec.from_dict({"combine": "zip", "controller": ["fixtc", "pid"],
                                  "x0": [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]}),
             {"two_link": two_link})


# -- rows --------------------------------------------------------------------------------------

def test_rows_hold_parameters_metrics_failures_and_trajectories(tmp_path, two_link):
    spec = SweepSpec.from_dict({
        "duration": 0.2, "controller": ["fixtc", "pid"], "chunk_size": 4,
        "perturbation_scale": [1.0, 2.0], "x0": [[1.5, 0.2], [-1.0, 1.0]],
        "v0": [[0.1, 0.1], [2.0e4, 0.0]], "trajectory_every": 100})
    out = tmp_path / "rows"
    text = []

    class Lines:
        def write(self, s):
            text.append(s)

    outcome = run_sweep(spec, out, SweepOptions(workers=1, progress=False), stream=Lines())
    df = read_runs(out)
    assert len(df) == outcome.n_runs == 16 and list(df["run_id"]) == list(range(16))
    for m in METRIC_COLUMNS:
        assert {f"{m}_j1", f"{m}_j2"} <= set(df.columns)
    for c in ("controller", "perturbation_scale", "dt_s", "x0_j1", "v0_j2", "e0_norm_rad",
              "status", "failure", "t_fail_s", "scenario"):
        assert c in df.columns
    failed = df[df["v0_j1"] == 2.0e4]
    assert (failed["status"] == "failed").all() and len(failed) == 8
    assert failed["failure"].str.startswith("state diverged").all()
    # diverged over the first period: stamped with the time of the state it is frozen at, 0
    assert (failed["t_fail_s"] == 0.0).all() and failed["accuracy_rad_j1"].isna().all()
    ok = df[df["status"] == "ok"]
    assert len(ok) == 8 and outcome.n_failed == 8
    for _, row in ok.iloc[[0, 5]].iterrows():  # a row is what fxst.simulate gives that run
        s = Scenario.from_dict(json.loads(row["scenario"]))
        assert s.perturbation.name.startswith("table1") and s.x0 == (row["x0_j1"], row["x0_j2"])
        single = simulate(s, two_link)
        for m in METRIC_COLUMNS:  # every per-joint field of Metrics (None: not applied)
            values = getattr(single.metrics, m)
            for i in (1, 2):
                want = np.nan if values is None else values[i - 1]
                assert row[f"{m}_j{i}"] == pytest.approx(want, rel=1e-12, abs=1e-300,
                                                         nan_ok=True)
        for m in METRIC_SCALARS:  # every scalar field (norm metrics, settings)
            assert row[m] == pytest.approx(getattr(single.metrics, m), rel=1e-12, abs=1e-300)
        np.testing.assert_allclose(row[["e0_j1", "e0_j2"]].to_numpy(float),
                                   single.trajectory.e[0], rtol=0, atol=1e-15)
        chunk = np.load(out / "trajectories" / f"chunk-{row['chunk_id']:06d}.npz")
        j = list(chunk["run_id"]).index(row["run_id"])
        np.testing.assert_array_equal(chunk["t"], single.trajectory.t[::100])
        np.testing.assert_allclose(chunk["e"][:, :, j], single.trajectory.e[::100],
                                   rtol=0, atol=1e-12)
    printed = "".join(text)
    assert "fixtc" in printed and "pid" in printed and "8 failed" in printed
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["spec"] == json.loads(spec.canonical_json()) and meta["n_runs"] == 16
    assert "pin" in meta["versions"] and meta["status"] == "complete"


# -- bad input ----------------------------------------------------------------------------------

BAD = [
    ("speed = 3\n", [], "unknown sweep key 'speed'"),
    ("", ["--gain", "kz=3"], "unknown gain 'kz'"),
    ("controller = []\n", [], "axis 'controller' is empty"),
    ("", ["--x0-uniform", "2:-2,0:1", "--count", "3"], "low 2 > high -2"),
    ("this is not = toml = at all\n", [], "is not TOML"),
    ("", ["--controller", "fixtc,nope"], "unknown controller 'nope'"),
    ("", ["--x0-uniform", "-1:1", "--count", "3"], "robot 'two_link' has 2 joints"),
    ("", ["--x0-grid", "-1:1,0:1"], "needs --count"),
    ("", ["--gain", "ks1=-5"], "ks1"),
    ("", ["--dt", "1e-4,3e-4", "--control-period", "1e-4"], "whole multiple"),
]


@pytest.mark.parametrize("toml,flags,message", BAD, ids=[b[2] for b in BAD])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, toml, flags, message):
    spec = tmp_path / "spec.toml"
    spec.write_text(toml)
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--no-progress", *flags])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists()


def test_other_spec_or_foreign_folder_refused_untouched(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["sweep", "--out", str(out), "--duration", "0.01", "--no-progress", "--no-plot"]
    assert main(args) == 0
    before = snapshot(out)
    assert main([*args[:4], "0.02", *args[5:]]) == 2
    err = capsys.readouterr().err
    assert "different spec (differs in: duration)" in err and err.count("\n") == 1, err
    assert snapshot(out) == before
    assert main(args) == 0 and "1 runs (1 from before, 0 now)" in capsys.readouterr().out
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["sweep", "--out", str(foreign), "--duration", "0.01"]) == 2
    assert "holds no sweep.json" in capsys.readouterr().err
    assert snapshot(foreign) == {"notes.txt": b"mine"}


# -- kill -9 and resume --------------------------------------------------------------------

def test_killed_sweep_resumes_to_the_rows_of_an_uninterrupted_one(tmp_path):
    flags = ["--duration", "0.6", "--x0-uniform", "-2:2,-2.5:2.5", "--count", "24",
             "--seed", "5", "--chunk-size", "3", "--workers", "1", "--no-progress", "--no-plot"]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    cmd = [sys.executable, "-m", "fxst.cli", "sweep", "--out", str(killed), *flags]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    parts = killed / "runs.parquet"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if parts.is_dir() and len(list(parts.glob("chunk-*.parquet"))) >= 2:
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"the sweep ended before it was killed: " \
                                    f"{proc.stderr.read().decode()}"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    n_parts = len(list(parts.glob("chunk-*.parquet")))
    assert 2 <= n_parts < 8, n_parts
    assert len(read_runs(killed)) == 3 * n_parts  # whole chunks only
    assert main(["sweep", "--out", str(killed), *flags]) == 0       # the same command again
    assert main(["sweep", "--out", str(whole), *flags]) == 0        # never interrupted
    resumed, reference = read_runs(killed), read_runs(whole)
    assert list(resumed["run_id"]) == list(range(24))
    pd.testing.assert_frame_equal(resumed, reference, check_exact=True)


# -- parallel: local processes and Dask -------------------------------------------------------

def test_processes_and_dask_local_cluster_give_the_local_rows(tmp_path, capsys):
    pytest.importorskip("distributed", reason="Dask is the optional extra fxst[dask]")
    from distributed import Client, LocalCluster

    flags = ["--duration", "0.2", "--controller", "fixtc,finitetc", "--x0-uniform",
             "-2:2,-2.5:2.5", "--count", "4", "--seed", "1", "--chunk-size", "2",
             "--no-progress", "--no-plot"]
    here, procs, dask_local, dask_tcp = (tmp_path / n for n in ("here", "procs", "dl", "dt"))
    assert main(["sweep", "--out", str(here), "--workers", "1", *flags]) == 0
    assert main(["sweep", "--out", str(procs), "--workers", "2", *flags]) == 0
    assert main(["sweep", "--out", str(dask_local), "--dask", "local", "--dask-workers", "2",
                 *flags]) == 0
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    try:
        with Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
            assert len(pids) == 2 and os.getpid() not in pids  # two worker processes
            assert main(["sweep", "--out", str(dask_tcp), "--dask", cluster.scheduler_address,
                         *flags]) == 0
    finally:
        cluster.close()
    capsys.readouterr()
    reference = read_runs(here)
    assert len(reference) == 8 and (reference["status"] == "ok").all()
    for other in (procs, dask_local, dask_tcp):
        pd.testing.assert_frame_equal(read_runs(other), reference, check_exact=True)
