"""``fxst sweep`` when things go wrong: a worker that dies (a plug-in's ``os._exit``, ``kill -9``),
a parent killed under its workers, two sweeps into one folder, a sweep too large, a folder that
cannot be written, a full disk, an unreachable or missing Dask, failed runs and exit status.

Sweeps that could hang run in a subprocess with a timeout; slow sweeps use a plug-in law that
sleeps (wall time without CPU, so they last as long on a loaded machine as on a quiet one).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fxst.cli import main
from fxst.errors import MissingExtraError, OutDirError, SweepError
from fxst.measures.metrics import Metrics
from fxst.sweep import SweepSpec, plan, read_runs
from fxst.sweep.execute import (
    ChunkTask,
    WorkerError,
    connect_dask,
    lost_chunk_result,
    run_local,
    undefined_metrics,
)
from fxst.sweep.spec import MAX_RUNS, count_runs
from fxst.sweep.store import LOCK_NAME, SweepLock

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 180  # a sweep that hangs fails the test after this; a healthy one ends in seconds

#: test plug-ins: a PD law on the nominal model that sleeps ``sleep_s`` per control tick, and
#: ``block_s`` more at its first (a long computation that sends no progress), and marks the
#: process as computing (file ``running-PID`` in the working folder); a law that ends its process
PLUGINS = '''
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fxst.controllers import ControllerBase, ControlOutput


@dataclass(frozen=True)
class SlowGains:
    k: float = 100.0
    sleep_s: float = 0.002
    block_s: float = 0.0


class SlowPD(ControllerBase):
    """PD on the nominal model, sleeping sleep_s s at each control tick."""

    name = "slow_pd"
    Params = SlowGains

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        if t == 0.0:
            Path(f"running-{os.getpid()}").touch()
            time.sleep(self.params.block_s)
        time.sleep(self.params.sleep_s)
        k = self.params.k
        a = a_ref - 2 * np.sqrt(k) * de - k * e
        return ControlOutput(u=self.nominal.rnea(q, v, a), a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


class ExitLaw(SlowPD):
    """A law that ends its process (as a plug-in calling os._exit or sys.exit would)."""

    name = "exit_law"

    def law(self, t, q, v, e, de, a_ref, x):
        os._exit(3)
'''


@pytest.fixture
def plugins(tmp_path: Path) -> Path:
    """The folder holding ``laws.py`` (the plug-ins), the working folder of the sweeps."""
    (tmp_path / "laws.py").write_text(PLUGINS)
    return tmp_path


def fxst_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "fxst.cli", "sweep", *args]


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


# -- processes, from /proc (no psutil needed) -------------------------------------------------

def _stat(pid: int) -> list[str] | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text.rsplit(")", 1)[1].split()  # [state, ppid, ...]


def children(pid: int) -> list[int]:
    """The live child processes of ``pid``."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit() and (st := _stat(int(d))) and int(st[1]) == pid and st[0] != "Z":
            out.append(int(d))
    return out


def alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie (killed, not yet reaped by its new parent)."""
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def workers_of(pid: int) -> list[int]:
    """The sweep's worker processes (multiprocessing spawn children, not its resource
    tracker)."""
    out = []
    for c in children(pid):
        try:
            cmd = Path(f"/proc/{c}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(c)
    return out


def wait_for(condition, proc: subprocess.Popen, what: str, timeout_s: float = TIMEOUT_S):
    """Poll ``condition()`` until it is truthy (returned), failing if ``proc`` ends first."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if (value := condition()):
            return value
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the sweep ended (status {proc.returncode}) before {what}:\n{err}")
        time.sleep(0.01)
    pytest.fail(f"timed out waiting for {what}")


def computing(folder: Path, pid: int) -> list[int]:
    """The workers of sweep ``pid`` that are running a SlowPD chunk (past their start-up)."""
    return [w for w in workers_of(pid) if (folder / f"running-{w}").exists()]


def parts(out: Path) -> list[Path]:
    return sorted((out / "runs.parquet").glob("chunk-*.parquet"))


def slow_flags(n_runs: int, chunk: int, duration: float = 0.5) -> list[str]:
    """A SlowPD sweep: ``n_runs`` initial states, ``chunk`` per chunk, ~``duration / 1e-3 ×
    2 ms`` of wall time per chunk."""
    return ["--controller", "./laws.py:SlowPD", "--duration", str(duration), "--dt", "1e-3",
            "--x0-uniform", "-0.5:0.5,-0.5:0.5", "--count", str(n_runs), "--chunk-size",
            str(chunk), "--no-progress", "--no-plot"]


# -- a worker that dies --------------------------------------------------------------------------

@pytest.mark.parametrize("workers", ["1", "2"])
def test_plugin_that_kills_its_worker_fails_its_rows_as_crashed_and_the_sweep_ends(plugins,
                                                                                   workers):
    out = plugins / "out"
    cmd = fxst_cmd("--out", str(out), "--controller", "fixtc,./laws.py:ExitLaw",
                   "--duration", "0.05", "--x0", "0.2,0.1", "--x0", "-0.3,0.4", "--workers",
                   workers, "--no-progress", "--no-plot")
    res = subprocess.run(cmd, cwd=plugins, env=env(), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert res.returncode == 1, res.stderr  # some runs failed (with 1 worker: fxst survived)
    df = read_runs(out)
    assert len(df) == 4
    fix = df[df["controller"] == "fixtc"]
    assert len(fix) == 2 and (fix["status"] == "ok").all()
    assert np.isfinite(fix["accuracy_rad_j1"]).all()
    lost = df[df["controller"] != "fixtc"]
    assert len(lost) == 2 and (lost["status"] == "failed").all()
    assert (lost["failure_kind"] == "crashed").all()
    assert (lost["failure"] == "crashed: its process died (exit code 3) each of the 2 times "
            "this run was computed alone").all()
    metric_cols = [c for c in df.columns if c.startswith(("accuracy_rad_j", "iae", "energy"))]
    assert lost[metric_cols].isna().all().all()
    # the chunk run again once, then each run alone, twice; the summary says runs failed
    assert res.stderr.count("running it again") == 3, res.stderr
    assert res.stderr.count("in halves") == 1 and res.stderr.count("2 times") == 2, res.stderr
    assert "2 of 4 runs failed; see the status/failure columns" in res.stdout
    assert json.loads((out / "sweep.json").read_text())["status"] == "complete"


def test_a_plugin_that_kills_its_process_on_dask_is_crashed_rows(plugins, monkeypatch, capsys):
    """On ``--dask local`` a plug-in's chunk runs in a child process of its Dask worker: its
    death is bisected to ``crashed`` runs there, the worker lives on, the other chunk is ok."""
    pytest.importorskip("distributed", reason="Dask is the optional extra fxst[dask]")
    import dask

    from fxst.sweep import SweepOptions, run_sweep

    monkeypatch.chdir(plugins)
    spec = SweepSpec.from_dict({"duration": 0.02, "controller": ["fixtc", "./laws.py:ExitLaw"],
                                "x0": [[0.2, 0.1]]})
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        outcome = run_sweep(spec, plugins / "out", SweepOptions(
            dask="local", dask_workers=1, progress=False, plot=False))
    capsys.readouterr()
    df = read_runs(plugins / "out").sort_values("run_id")
    assert list(df["status"]) == ["ok", "failed"] and outcome.n_failed == 1
    assert df["failure_kind"].iloc[1] == "crashed"
    assert df["failure"].iloc[1].startswith("crashed: its process died (exit code 3)")


def test_a_worker_killed_mid_chunk_is_replaced_and_its_chunk_run_again(plugins):
    out = plugins / "out"
    proc = subprocess.Popen(fxst_cmd("--out", str(out), "--workers", "2", *slow_flags(8, 2)),
                            cwd=plugins, env=env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        victim = wait_for(lambda: computing(plugins, proc.pid), proc, "a worker computes")[0]
        os.kill(victim, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert "exit code -9, SIGKILL" in stderr and "running it again (attempt 2 of 2)" in stderr
    df = read_runs(out)
    assert list(df["run_id"]) == list(range(8)) and (df["status"] == "ok").all()


def test_workers_die_with_their_parent(plugins):
    out = plugins / "out"
    # each worker's first law call takes 60 s, with no word to the parent: one that outlived
    # its parent would still be computing 3 s later
    flags = [*slow_flags(4, 2), "--gain", "block_s=60"]
    proc = subprocess.Popen(fxst_cmd("--out", str(out), "--workers", "2", *flags),
                            cwd=plugins, env=env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        workers = wait_for(lambda: computing(plugins, proc.pid), proc, "a worker computes")
        others = children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only
        proc.wait(timeout=30)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and any(alive(p) for p in others):
            time.sleep(0.02)
        assert workers and not [p for p in others if alive(p)], "a child outlived its parent"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever survived (the test has failed then)
        except ProcessLookupError:
            pass
    assert not parts(out)  # it was killed before any chunk ended


# -- one sweep per folder -------------------------------------------------------------------

def test_two_sweeps_into_one_folder_one_runs_one_is_refused_naming_the_holder(plugins):
    out = plugins / "out"
    # the sweep that gets the lock lasts ~4 s: the other is refused even if it starts late
    cmd = fxst_cmd("--out", str(out), "--workers", "1", *slow_flags(4, 4, duration=0.5),
                   "--gain", "block_s=3")
    procs = [subprocess.Popen(cmd, cwd=plugins, env=env(), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    try:
        results = [p.communicate(timeout=TIMEOUT_S) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.communicate()
    codes = [p.returncode for p in procs]
    assert sorted(codes) == [0, 2], results
    winner, loser = (0, 1) if codes[0] == 0 else (1, 0)
    err = results[loser][1]
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"is in use by another sweep (pid {procs[winner].pid} on " in err and " since " in err
    df = read_runs(out)
    assert len(df) == 4 and (df["status"] == "ok").all()


def test_lock_names_its_holder_and_goes_with_it(tmp_path):
    lock = SweepLock.acquire(tmp_path)
    lock.write_holder()
    with pytest.raises(OutDirError, match=rf"in use by another sweep \(pid {os.getpid()} on "
                                          r".+ since \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC\)"):
        SweepLock.acquire(tmp_path)  # another open file: flock refuses it, even in-process
    lock.release()
    again = SweepLock.acquire(tmp_path)  # the old text stays until the new holder writes
    again.write_holder()
    assert (tmp_path / LOCK_NAME).read_text().startswith(f"pid {os.getpid()} on ")
    again.release()


# -- refused before anything is written ---------------------------------------------------------

def test_a_sweep_too_large_is_refused_before_it_is_expanded(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--x0-grid", "-1:1,-1:1", "--count", "100000",
                 "--controller", "fixtc,pid", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "20000000000 runs, more than the 1000000 accepted" in err, err
    assert "controller 2, x0 10000000000 (100000 × 100000 grid)" in err
    assert err.count("\n") == 1 and not out.exists()
    spec = SweepSpec.from_dict({"controller": ["fixtc", "finitetc"], "gains": {
        "ks1": [1.0, 2.0], "fixtc": {"kII": [5.0, 10.0, 20.0]}}, "x0": [[0.1, 0.1]] * 7,
        "perturbation_scale": [0, 1]})
    n, sizes = count_runs(spec)
    assert n == 2 * 2 * 7 * (3 + 1) and sizes["gains.fixtc.kII"] == "3"
    assert n == len(plan(spec).runs)
    with pytest.raises(SweepError, match="more than the 111 accepted"):
        plan(spec, max_runs=111)
    assert MAX_RUNS == 10 ** 6


@pytest.fixture
def read_only():
    """Make a folder read-only for this process (root too: ``chattr +i``); undone after."""
    made: list[Path] = []

    def make(folder: Path) -> None:
        folder.chmod(0o555)
        made.append(folder)
        if os.geteuid() == 0:
            if not shutil.which("chattr") or subprocess.run(
                    ["chattr", "+i", str(folder)], capture_output=True).returncode:
                pytest.skip("root, and no chattr +i here: cannot make a folder read-only")

    yield make
    for folder in made:
        if os.geteuid() == 0 and shutil.which("chattr"):
            subprocess.run(["chattr", "-i", str(folder)], capture_output=True)
        folder.chmod(0o755)


def test_a_folder_that_became_read_only_is_refused_before_any_chunk(tmp_path, capsys,
                                                                   monkeypatch, read_only):
    out = tmp_path / "out"
    flags = ["--out", str(out), "--duration", "0.02", "--x0-uniform", "-1:1,-1:1", "--count",
             "4", "--chunk-size", "2", "--workers", "1", "--no-progress", "--no-plot"]
    assert main(["sweep", *flags]) == 0
    parts(out)[-1].unlink()  # as if it had been interrupted
    read_only(out)
    import fxst.sweep.execute as execute

    ran = []
    monkeypatch.setattr(execute, "run_task", lambda *a, **k: ran.append(a) or pytest.fail())
    assert main(["sweep", *flags]) == 2
    err = capsys.readouterr().err
    assert f"--out '{out}' cannot be written: {out} is not writable" in err, err
    assert err.count("\n") == 1 and ran == []


def test_an_unreachable_scheduler_leaves_nothing_behind(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--duration", "0.01", "--dask", "tcp://127.0.0.1:1",
                 "--dask-timeout", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in err and \
        err.count("\n") == 1, err
    assert not out.exists()


def test_dask_without_distributed_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed → ImportError
    with pytest.raises(MissingExtraError, match=r"pip install 'fxst\[dask\]'"):
        connect_dask("local")
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--duration", "0.01", "--dask", "local",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "needs the 'distributed' package" in err and "fxst[dask]" in err, err
    assert err.count("\n") == 1 and not out.exists()


# -- a write that fails ---------------------------------------------------------------------------

def fail_writes(monkeypatch, name_part: str) -> None:
    """Writes to a hidden temporary file whose name holds ``name_part`` write half their data,
    then fail with ENOSPC (a full disk)."""
    real = os.fdopen

    class HalfThenFull:
        def __init__(self, f):
            self.f = f

        def write(self, data):
            self.f.write(data[: len(data) // 2])
            self.f.flush()
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

    def fdopen(fd, *args, **kwargs):
        f = real(fd, *args, **kwargs)
        return HalfThenFull(f) if name_part in os.readlink(f"/proc/self/fd/{fd}") else f

    monkeypatch.setattr(os, "fdopen", fdopen)


def test_a_full_disk_is_one_line_naming_the_file_and_leaves_no_half_part(tmp_path, capsys,
                                                                        monkeypatch):
    out = tmp_path / "out"
    flags = ["--out", str(out), "--duration", "0.02", "--x0-uniform", "-1:1,-1:1", "--count",
             "6", "--chunk-size", "2", "--workers", "1", "--no-progress", "--no-plot"]
    with monkeypatch.context() as m:
        fail_writes(m, ".chunk-000001.parquet.")
        assert main(["sweep", *flags]) == 2
    err = capsys.readouterr().err
    target = out / "runs.parquet" / "chunk-000001.parquet"
    assert f"cannot write {target}: No space left on device" in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert [p.name for p in (out / "runs.parquet").iterdir()] == ["chunk-000000.parquet"]
    assert len(read_runs(out)) == 2  # the chunk committed before is whole
    assert main(["sweep", *flags]) == 0  # room again: it goes on
    assert len(read_runs(out)) == 6
    # a full disk at the very first file leaves no empty folder behind
    fresh = tmp_path / "fresh"
    with monkeypatch.context() as m:
        fail_writes(m, ".sweep.json.")
        assert main(["sweep", *flags[:1], str(fresh), *flags[2:]]) == 2
    assert f"cannot write {fresh / 'sweep.json'}: No space left" in capsys.readouterr().err
    assert not fresh.exists()


# -- exit status, summary, rows --------------------------------------------------------------------

def test_failed_runs_exit_1_and_the_summary_groups_by_every_varying_axis(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["sweep", "--out", str(out), "--duration", "0.05", "--controller", "fixtc,pid",
                 "--gain", "fixtc.ks1=300", "--gain", "fixtc.ks1=500",
                 "--perturbation-scale", "0,1", "--x0", "0.2,0.1", "--v0", "0,0", "--v0",
                 "2e4,0", "--no-progress", "--no-plot", "--workers", "1"])
    text = capsys.readouterr().out
    assert code == 1
    df = read_runs(out)
    n_failed = int((df["status"] == "failed").sum())
    assert len(df) == 2 * 2 * 2 * 2 - 4 and n_failed == len(df) // 2  # pid has no ks1
    assert f"{n_failed} of {len(df)} runs failed; see the status/failure columns" in text
    header = next(line for line in text.splitlines() if line.startswith("controller"))
    assert header.split()[:4] == ["controller", "perturbation", "×", "ks1"]
    rows = [line.split() for line in text.splitlines() if line.startswith(("fixtc", "pid"))]
    # one row per (controller, perturbation, ks1): fixtc 2 × 2, pid 2 (no ks1: "–")
    assert sorted((r[0], r[1], r[2]) for r in rows) == [
        ("fixtc", "0", "300"), ("fixtc", "0", "500"), ("fixtc", "1", "300"),
        ("fixtc", "1", "500"), ("pid", "0", "–"), ("pid", "1", "–")]
    assert all(r[3] == "2" and r[4] == "1" for r in rows)  # runs, failed
    # every field of Metrics is a column (per joint, or one for a number)
    for f in dataclasses.fields(Metrics):
        value = getattr(undefined_metrics(2, 1e-3, 0.2), f.name)
        cols = [f.name] if isinstance(value, float) else [f"{f.name}_j1", f"{f.name}_j2"]
        assert set(cols) <= set(df.columns), f.name
    ok = df[df["status"] == "ok"]
    assert np.isfinite(ok["accuracy_rad_j1"]).all() and (ok["energy_N2m2s_j1"] > 0).all()


def test_a_lost_chunk_is_nan_runs_with_the_reason(two_link):
    spec = SweepSpec.from_dict({"duration": 0.1, "x0": [[0.1, 0.0], [0.0, 0.1]],
                                "saturate": True})
    p = plan(spec, {"two_link": two_link})
    task = ChunkTask(0, two_link, tuple(r.scenario for r in p.runs))
    res = lost_chunk_result(task, "worker process died (exit code 3) while running this chunk")
    assert res.failure == ("worker process died (exit code 3) while running this chunk",) * 2
    assert res.e0.shape == (2, 2) and np.isnan(res.e0).all() and np.isnan(res.t_fail_s).all()
    for m in res.metrics:
        for f in dataclasses.fields(m):
            v = getattr(m, f.name)
            if f.name == "convergence_tol_rad":
                assert v == 1e-3
            elif f.name == "accuracy_window_fraction":
                assert v == 0.2
            else:  # saturated_time_s too: saturation is on
                assert all(math.isnan(x) for x in (v if isinstance(v, tuple) else (v,))), f.name


def test_an_exception_in_a_worker_is_raised_with_its_traceback_and_stops_the_workers(two_link):
    p = plan(SweepSpec.from_dict({"duration": 0.01, "x0": [[0.1, 0.0], [0.0, 0.1]],
                                  "perturbation_scale": [1.0, 2.0]}), {"two_link": two_link})
    good = ChunkTask(0, two_link, (p.runs[0].scenario,))
    bad = ChunkTask(1, two_link, (p.runs[0].scenario, 42))  # type: ignore[arg-type]  # a bug
    with pytest.raises(WorkerError, match=r"(?s)chunk 1 raised AttributeError: .*Traceback.*"
                                          r"simulate_batch"):
        list(run_local([good, bad], 2))
    assert workers_of(os.getpid()) == []  # none left running


def test_bad_input_found_in_a_worker_is_its_one_line_error_not_a_worker_error():
    """The RK4 stiffness check at a run's initial state (panda, where ``M(q)`` is lighter than
    at home: the planner's check at home passes) raises its ScenarioError in the worker; the
    parent raises that error (one line: exit status 2 in the CLI), not a WorkerError."""
    from fxst.errors import ScenarioError
    from fxst.plants.joint_friction import JointFriction, friction_rate_s_inv
    from fxst.robots.catalog import load_robot
    from fxst.scenario import Scenario, resolve

    panda = load_robot("panda")
    fr = JointFriction.of(0.0, 1.0, panda.nv, v_smooth_rad_s=1.0)  # 80 % of RK4's limit at home
    fr = fr.scaled(0.8 * 2.785 / (1e-4 * friction_rate_s_inv(panda.model, panda.home, fr)))
    spec = f"0,{'/'.join(map(repr, fr.coulomb_Nm))}"
    base = Scenario(robot="panda", duration_s=0.005, friction=spec,
                    friction_v_smooth_rad_s=1.0)
    light = resolve(base.replace(x0=(-2.25, 1.02, 0.88, 0.69, -0.7, 2.98, 2.89)), panda)
    home = resolve(base.replace(x0=tuple(map(float, panda.home))), panda)
    tasks = [ChunkTask(0, panda, (home.scenario,)), ChunkTask(1, panda, (light.scenario,))]
    with pytest.raises(ScenarioError, match="too stiff for RK4") as info:
        list(run_local(tasks, 2))
    assert "\n" not in str(info.value) and "Traceback" not in str(info.value)
    assert workers_of(os.getpid()) == []
