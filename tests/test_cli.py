"""``fxst run`` end to end: output files, rerun from config, and bad input (exit 2, one line)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from fxst.cli import main

SHORT = ["--duration", "0.2"]


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_run_writes_a_run_directory(tmp_path, capsys):
    out = tmp_path / "run1"
    code, stdout, _ = run_cli(capsys, "run", *SHORT, "--out", str(out))
    assert code == 0 and "joint1" in stdout
    with np.load(out / "trajectory.npz") as z:
        assert set(z.files) == {"t", "q", "v", "q_ref", "v_ref", "e", "u", "s", "eta_hat",
                                "eta"}
        assert z["t"].shape == (2001,) and z["u"].shape == (2001, 2)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["convergence_tol_rad"] == 1e-3 and len(metrics["accuracy_rad"]) == 2
    assert "definitions" in metrics
    config = json.loads((out / "config.json").read_text())
    assert config["scenario"]["controller"] == "fixtc"
    assert config["scenario"]["x0"] == [1.5, 0.2]
    assert "fxst" in config["versions"] and "pin" in config["versions"]

    # rerun exactly from config.json
    out2 = tmp_path / "run2"
    assert run_cli(capsys, "run", "--config", str(out / "config.json"), "--out", str(out2))[0] == 0
    with np.load(out / "trajectory.npz") as a, np.load(out2 / "trajectory.npz") as b:
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])

    # a folder holding a run is refused, and left as it was
    before = (out / "metrics.json").read_bytes()
    code, _, err = run_cli(capsys, "run", *SHORT, "--controller", "pid", "--out", str(out))
    assert code == 2 and "already holds a run" in err and len(err.strip().splitlines()) == 1
    assert (out / "metrics.json").read_bytes() == before
    code, _, _ = run_cli(capsys, "run", *SHORT, "--controller", "pid", "--out", str(out),
                         "--force")
    assert code == 0
    assert json.loads((out / "config.json").read_text())["scenario"]["controller"] == "pid"


@pytest.mark.parametrize("argv, needle", [
    (["--controller", "nope"], "unknown controller 'nope'"),
    (["--dt", "0"], "must be a positive"),
    (["--dt=-1e-4"], "must be a positive"),
    (["--duration", "0.25", "--control-period", "0.1", "--dt", "1e-2"], "whole multiple"),
    (["--dt", "3e-4", "--control-period", "1e-3"], "not a whole multiple"),
    (["--x0", "nan,0.2"], "not finite"),
    (["--x0", "1.5"], "the robot has 2 joints"),
    (["--v0", "1,2,3"], "the robot has 2 joints"),
    (["--gain", "kz=3"], "unknown gain 'kz'"),
    (["--gain", "ks1=abc"], "not a number"),
    (["--gain", "ks1"], "NAME=VALUE"),
    (["--robot", "no_such_robot"], "unknown robot"),
])
def test_bad_input_one_line_exit_2(capsys, argv, needle):
    code, _, err = run_cli(capsys, "run", *SHORT, *argv)
    assert code == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_argparse_errors_exit_2(capsys):
    assert main(["run", "--x0", "nan,1"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("keep me")
    code, _, err = run_cli(capsys, "run", *SHORT, "--out", str(blocker))
    assert code == 2 and "is a file" in err
    code, _, err = run_cli(capsys, "run", *SHORT, "--out", str(blocker / "sub"))
    assert code == 2 and "not writable" in err
    assert blocker.read_text() == "keep me"


def test_console_script_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "fxst.cli", "run", "--controller", "bogus"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    from fxst.controllers import controller_names

    assert proc.stderr.strip() == ("fxst run: error: unknown controller 'bogus'; accepted: "
                                   f"{', '.join(controller_names())}, or package.module:Class, "
                                   "or path/to/file.py:Class")


def test_sensor_options_limit_accuracy_and_rerun(tmp_path, capsys):
    out = tmp_path / "enc"
    code, _, _ = run_cli(capsys, "run", "--duration", "1", "--encoder-counts", "65536",
                         "--v-noise", "1e-3", "--out", str(out))
    assert code == 0
    config = json.loads((out / "config.json").read_text())["scenario"]
    assert config["sensors"]["encoder_counts_per_rev"] == 65536
    metrics = json.loads((out / "metrics.json").read_text())
    # one count is 2π/65536 ≈ 9.6e-5 rad: far from the 1e-9 of exact measurements
    assert 1e-6 < max(metrics["accuracy_rad"]) < 1e-3
    out2 = tmp_path / "enc2"
    assert run_cli(capsys, "run", "--config", str(out), "--out", str(out2))[0] == 0
    with np.load(out / "trajectory.npz") as a, np.load(out2 / "trajectory.npz") as b:
        np.testing.assert_array_equal(a["u"], b["u"])


# -- one error family; negative numbers; the control period; files; messages ----------------

def test_a_bug_keeps_its_traceback(monkeypatch, capsys):
    """Only FxstError (and OSError of a named file) is bad input: a ValueError from inside fxst
    is a bug: its traceback and exit status 3 (not 1, a failed run; not 2, bad input)."""
    import fxst.cli.run

    def broken(*args, **kwargs):
        raise ValueError("an internal bug")

    monkeypatch.setattr(fxst.cli.run, "simulate", broken)
    assert main(["run", *SHORT]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "ValueError: an internal bug" in err


def test_negative_numbers_are_option_values(tmp_path, capsys):
    out = tmp_path / "neg"
    code, _, err = run_cli(capsys, "run", "--x0", "-0.5,0.2", "--v0", "-0.1,-.2",
                           "--duration", "0.05", "--out", str(out))
    assert code == 0, err
    scenario = json.loads((out / "config.json").read_text())["scenario"]
    assert scenario["x0"] == [-0.5, 0.2] and scenario["v0"] == [-0.1, -0.2]
    code, _, err = run_cli(capsys, "run", "--dt", "-1e-4")
    assert code == 2 and "--dt: '-1e-4' must be a positive" in err


def test_dt_alone_sets_the_control_period(tmp_path, capsys):
    """--dt 1e-3 alone is not refused for a control period the user never set: the period
    follows the step (FixTC may diverge at 1 ms: that is a run result, exit 1, not bad input)."""
    out = tmp_path / "coarse"
    code, stdout, err = run_cli(capsys, "run", "--dt", "1e-3", "--duration", "0.1",
                                "--out", str(out))
    assert code in (0, 1) and "error" not in err, err
    assert code == 0 or "FAILED:" in stdout
    scenario = json.loads((out / "config.json").read_text())["scenario"]
    assert scenario["dt_s"] == 1e-3 and scenario["control_period_s"] == 1e-3
    # from a config whose period was its step, --dt moves both
    out2 = tmp_path / "rerun"
    code, _, err = run_cli(capsys, "run", "--config", str(out), "--dt", "5e-4",
                           "--out", str(out2))
    assert code in (0, 1), err
    scenario = json.loads((out2 / "config.json").read_text())["scenario"]
    assert scenario["dt_s"] == 5e-4 and scenario["control_period_s"] == 5e-4
    assert "default: equal to --dt" in " ".join(
        subprocess.run([sys.executable, "-m", "fxst.cli", "run", "--help"], capture_output=True,
                       text=True).stdout.split())


def test_failed_run_metrics_json_says_failed(tmp_path, capsys):
    """x0 = 1e300 diverges: metrics.json has status 'failed', the reason, null metrics; and the
    CLI path prints no numpy warning."""
    out = tmp_path / "diverged"
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, stdout, err = run_cli(capsys, "run", "--x0", "1e300,0", "--duration", "0.05",
                                    "--out", str(out))
    assert code == 1 and "FAILED:" in stdout
    assert [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)] == []
    assert "Warning" not in err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "failed" and "non-finite" in doc["failure"]
    assert doc["accuracy_rad"] is None and doc["convergence_time_s"] is None
    assert doc["convergence_tol_rad"] == 1e-3  # a setting, not a measurement
    assert "status" in doc["definitions"] and "failure" in doc["definitions"]
    ok = tmp_path / "ok"
    assert run_cli(capsys, "run", *SHORT, "--out", str(ok))[0] == 0
    doc = json.loads((ok / "metrics.json").read_text())
    assert doc["status"] == "ok" and doc["failure"] == "" and len(doc["accuracy_rad"]) == 2


def test_full_disk_names_the_file_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    import errno
    import os

    import fxst.rundir

    real_fdopen = os.fdopen

    class FullDisk:
        def __init__(self, fd):
            self.f = real_fdopen(fd, "wb")

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(fxst.rundir.os, "fdopen", lambda fd, mode: FullDisk(fd))
    out = tmp_path / "new_run"
    code, _, err = run_cli(capsys, "run", *SHORT, "--out", str(out))
    assert code == 2
    assert err.strip() == (f"fxst run: error: {out / 'trajectory.npz'}: "
                           "No space left on device"), err
    assert not out.exists()  # no empty run folder left behind
    # an existing run, overwritten with --force on a full disk, stays as it was
    monkeypatch.undo()
    old = tmp_path / "old_run"
    assert run_cli(capsys, "run", *SHORT, "--out", str(old))[0] == 0
    before = {p.name: p.read_bytes() for p in old.iterdir()}
    monkeypatch.setattr(fxst.rundir.os, "fdopen", lambda fd, mode: FullDisk(fd))
    code, _, err = run_cli(capsys, "run", *SHORT, "--controller", "pid", "--force",
                           "--out", str(old))
    assert code == 2 and "trajectory.npz: No space left on device" in err
    assert {p.name: p.read_bytes() for p in old.iterdir()} == before


def test_urdf_parser_lines_do_not_reach_stderr(tmp_path, capfd):
    """urdfdom prints 'Error: ...' on file descriptor 2; fxst's one line carries the reason."""
    urdf = tmp_path / "bad.urdf"
    urdf.write_text('<robot name="b"><link name="base"/><link name="l1"><inertial><mass '
                    'value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" '
                    'iyz="0"/></inertial></link><joint name="j1" type="revolute"><parent '
                    'link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint></robot>')
    code = main(["run", "--robot", str(urdf)])
    _, err = capfd.readouterr()
    assert code == 2
    assert err.strip().splitlines() == [
        f"fxst run: error: cannot parse URDF {str(urdf)!r}: Joint [j1] is of type REVOLUTE but "
        "it does not specify limits"]


def test_controllers_print_no_rst_markup(capsys):
    assert main(["controllers"]) == 0
    listing = capsys.readouterr().out
    assert "``" not in listing and "fixtc" in listing
    for name in ("fixtc", "pid", "finitetc", "stsmc", "ctc", "ntsmc", "fixtc_st"):
        assert main(["controllers", name]) == 0
        text = capsys.readouterr().out
        assert "``" not in text and ":func:`" not in text and name in text


def test_plain_text_strips_rst():
    from fxst.cli.controllers import plain_text

    assert plain_text("``S = e`` and :func:`fxst.simulate` or :class:`~fxst.Scenario`") == \
        "S = e and fxst.simulate or fxst.Scenario"


def test_run_view_options_need_view(capsys):
    for argv in (["--port", "0"], ["--speed", "2"], ["--open"]):
        code, _, err = run_cli(capsys, "run", *argv)
        assert code == 2 and argv[0] in err and "--view" in err


def test_config_schema_accepts_a_run_and_its_optional_keys(tmp_path, capsys):
    from fxst.config import OPTIONAL_KEYS, scenario_from_config
    from fxst.scenario import Scenario

    out = tmp_path / "run"
    assert run_cli(capsys, "run", *SHORT, "--out", str(out))[0] == 0
    doc = json.loads((out / "config.json").read_text())
    assert scenario_from_config(doc) == Scenario.from_dict(doc["scenario"])
    for key in OPTIONAL_KEYS:  # an older config.json without them still reads
        doc["scenario"].pop(key, None)  # (push: written only when the run has one)
    assert scenario_from_config(doc).x0 == (1.5, 0.2)


def test_run_view_takes_port_and_speed(monkeypatch, capsys):
    """fxst run --view --port P --speed S serves the run with them (the server replaced by a
    stand-in that stops at once, as Ctrl-C would)."""
    from types import SimpleNamespace

    import fxst.viewer

    calls = []

    class Stopped:
        @property
        def running(self):
            raise KeyboardInterrupt

    class FakeLive:
        url = "http://127.0.0.1:7123/static/"
        server = Stopped()

        def __init__(self, speed):
            self.info = SimpleNamespace(frames=3, playback_s=1.0, speed=speed)

        def close(self):
            calls.append("closed")

    def fake_serve(source, port=None, speed=1.0):
        calls.append((port, speed, len(source.t)))
        return FakeLive(speed)

    monkeypatch.setattr(fxst.viewer, "serve", fake_serve)
    code, stdout, err = run_cli(capsys, "run", *SHORT, "--view", "--port", "7123",
                                "--speed", "0.25")
    assert code == 0, err
    assert calls[0][:2] == (7123, 0.25) and calls[0][2] > 1 and calls[-1] == "closed"
    assert "meshcat: http://127.0.0.1:7123/static/" in stdout and "0.25× real time" in stdout


def test_damaged_trajectory_files_are_motion_errors(tmp_path, capsys):
    """Cut at any point, or with bytes flipped, a trajectory.npz is one MotionError naming it."""
    from fxst.errors import MotionError
    from fxst.rundir import read_trajectory

    out = tmp_path / "run"
    assert run_cli(capsys, "run", *SHORT, "--out", str(out))[0] == 0
    data = (out / "trajectory.npz").read_bytes()
    assert set(read_trajectory(out / "trajectory.npz")) >= {"t", "q", "q_ref"}
    bad = tmp_path / "bad.npz"
    flipped = bytearray(data)
    flipped[len(data) // 3: len(data) // 3 + 64] = bytes(64)
    for content in [data[: int(len(data) * f)] for f in (0.05, 0.3, 0.5, 0.8, 0.99)] + [
            bytes(flipped), b"PK\x03\x04" + bytes(100)]:
        bad.write_bytes(content)
        with pytest.raises(MotionError, match="bad.npz is not a readable trajectory file"):
            read_trajectory(bad)


def test_json_output_is_the_metrics_document(capsys):
    code, stdout, _ = run_cli(capsys, "run", "--x0", "1e300,0", "--duration", "0.05", "--json")
    doc = json.loads(stdout)  # standard JSON: no NaN
    assert code == 1 and doc["status"] == "failed" and doc["peak_torque_Nm"] is None


def test_one_run_loads_the_robot_once_and_resolves_once(monkeypatch, capsys):
    """`fxst run` validates once: one robot load, one resolve, whatever options need the
    robot before resolving (--perturbation, --no-disturbance)."""
    import fxst.cli.run
    import fxst.robots.catalog
    import fxst.scenario

    calls = {"load": 0, "resolve": 0}
    load, resolve = fxst.robots.catalog.load, fxst.scenario.resolve

    def counted_load(*a, **k):
        calls["load"] += 1
        return load(*a, **k)

    def counted_resolve(*a, **k):
        calls["resolve"] += 1
        return resolve(*a, **k)

    monkeypatch.setattr(fxst.robots.catalog, "load", counted_load)
    monkeypatch.setattr(fxst.cli.run, "resolve", counted_resolve)
    monkeypatch.setattr("fxst.simulation.resolve", counted_resolve)
    assert main(["run", "--duration", "0.01", "--perturbation", "table1",
                 "--no-disturbance"]) == 0
    assert calls == {"load": 1, "resolve": 1}
    assert "joint1" in capsys.readouterr().out


HEAVY = ("scipy.stats", "optuna", "pandas", "pyarrow", "mujoco", "dask", "matplotlib")


def test_the_parser_imports_no_heavy_module():
    """``import fxst.cli`` and the full parser (every sub-command, ``fxst tune --help`` texts
    deferred) load none of the slow packages: start-up stays near ``import pinocchio``."""
    probe = ("import sys, fxst.cli\n"
             "fxst.cli.build_parser()\n"
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"building the parser imported {out.stdout.strip()}"


#: flags declared once (fxst.cli.common) and the commands that have them, alike in each
SHARED_FLAGS = {"--dask": ("bench", "sweep"), "--dask-workers": ("bench", "sweep"),
                "--no-progress": ("bench", "sweep"), "--run-timeout": ("bench", "sweep"),
                "--speed": ("view", "replay"), "--port": ("view", "replay", "run"),
                "--open": ("view", "replay", "run")}


def test_shared_flags_are_alike_in_every_command_that_has_them():
    """Each shared flag has one default, metavar and dest in all its commands; its help
    differs at most in the words the command passes (--dask: what runs on the cluster); its
    type only where the command checks the value (sweep's --dask-workers 0: a usage error)."""
    import argparse

    from fxst.cli import build_parser
    from fxst.loop.timeout import RUN_TIMEOUT_S

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for flag, commands in SHARED_FLAGS.items():
        found = [next(a for a in sub.choices[c]._actions if flag in a.option_strings)
                 for c in commands]
        assert len({(a.default, a.metavar, a.dest) for a in found}) == 1, flag
        if flag != "--dask-workers":
            assert len({a.type for a in found}) == 1, flag
        if flag != "--dask":
            assert len({a.help for a in found}) == 1, flag
    timeout = next(a for a in sub.choices["sweep"]._actions if "--run-timeout" in a.option_strings)
    assert timeout.default == RUN_TIMEOUT_S
    assert timeout.help.endswith(f"(default {RUN_TIMEOUT_S:g}; not enforced on --dask)")


def test_tune_help_lists_the_objectives(capsys):
    from fxst.tune import OBJECTIVES

    assert main(["tune", "--help"]) == 0
    out = capsys.readouterr().out
    assert "|".join(OBJECTIVES) in out
    assert all(name in out for name in OBJECTIVES)


# --- sweeps: format on resume, shipped specs, the size warning; fxst check by name ------------

TINY_SWEEP = ["--duration", "0.02", "--dt", "2e-4", "--controller", "fixtc", "--x0-uniform",
              "-1:1,-1:1", "--count", "2", "--no-progress", "--no-plot"]


def test_sweep_of_another_format_is_refused_then_forced(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1"]) == 0
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["format"] == 1
    (out / "sweep.json").write_text(json.dumps({**meta, "format": 0}))
    (out / "notes.txt").write_text("mine\n")
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs.parquet").iterdir()}
    capsys.readouterr()
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "format 0, not format 1" in err and "--force" in err, err
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs.parquet").iterdir()} == before
    # --force with bad input: still refused, nothing removed
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--force", "--controller",
                 "nope"]) == 2
    assert json.loads((out / "sweep.json").read_text())["format"] == 0
    capsys.readouterr()
    # a file that is not the sweep's: --force removes nothing and says why
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1", "--force"]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert json.loads((out / "sweep.json").read_text())["format"] == 0
    (out / "notes.txt").unlink()
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1", "--force"]) == 0
    cap = capsys.readouterr()
    assert "removed the sweep of another format" in cap.err
    assert "2 runs (0 from before, 2 now)" in cap.out  # computed afresh
    assert json.loads((out / "sweep.json").read_text())["format"] == 1
    # a sweep.json without a format (before formats): refused the same way
    meta = json.loads((out / "sweep.json").read_text())
    del meta["format"]
    (out / "sweep.json").write_text(json.dumps(meta))
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1"]) == 2
    assert "format ?, not format 1" in capsys.readouterr().err
    # --force leaves a sweep of this format alone: it is resumed (nothing recomputed)
    meta["format"] = 1
    (out / "sweep.json").write_text(json.dumps(meta))
    assert main(["sweep", *TINY_SWEEP, "--out", str(out), "--workers", "1", "--force"]) == 0
    assert "2 runs (2 from before, 0 now)" in capsys.readouterr().out


def test_shipped_sweep_spec_by_name_and_its_size_warning(tmp_path, capsys, monkeypatch):
    """`fxst sweep fixed_time_sweep` from a folder that is not a checkout reads the shipped
    spec (the checkout's benchmarks/ file, or the wheel's copy), and announces its 2000 runs
    with an estimate before starting (the engine replaced: nothing is simulated here)."""
    from pathlib import Path

    import tomllib

    import fxst.sweep.runner
    from fxst.sweep.options import SweepOptions
    from fxst.sweep.spec import SHIPPED_SPECS, load_spec, spec_path

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(tmp_path)
    assert spec_path("fixed_time_sweep").read_text() == \
        (root / "benchmarks" / "fixed_time_sweep.toml").read_text()
    assert load_spec("fixed_time_sweep.toml") == load_spec("fixed_time_sweep")
    # the wheel ships every named spec where specs_dir() looks for it
    include = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["hatch"]["build"][
        "targets"]["wheel"]["force-include"]
    for name in SHIPPED_SPECS:
        assert include[f"benchmarks/{name}.toml"] == f"fxst/_specs/{name}.toml"
    seen = {}

    def fake_run_sweep(spec, out, options):
        seen["spec"], seen["options"] = spec, options

        class Outcome:
            ok = True
        return Outcome()

    monkeypatch.setattr(fxst.sweep.runner, "run_sweep", fake_run_sweep)
    assert main(["sweep", "fixed_time_sweep", "--out", "ft", "--workers", "2"]) == 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("warning: this sweep is 2000 runs x "
                                                          "5 s (1e+08 plant steps)"), err
    # 1e8 steps x 2 us over the cores the sweep gets (2 here; fewer where the machine has
    # fewer free): 200 s / cores
    m = re.search(r"roughly (\d+) min on (\d+) core\(s\)", err)
    assert m is not None, err
    assert int(m[1]) == round(200 / int(m[2]) / 60) and 1 <= int(m[2]) <= 2
    assert seen["spec"] == load_spec(root / "benchmarks" / "fixed_time_sweep.toml")
    # the execution flags as run options: --workers 2, the others their defaults
    assert seen["options"] == SweepOptions(workers=2)
    assert main(["sweep", "fixed_time_sweep", "--out", "ft", "--duration", "0.01"]) == 0
    assert capsys.readouterr().err == ""  # a short sweep: no warning
    assert not (tmp_path / "ft").exists()  # nothing written before the engine


def test_check_takes_a_robot_name(capsys, monkeypatch, tmp_path):
    from fxst.robots.robot import robots_dir

    monkeypatch.chdir(tmp_path)  # not a checkout: robots/ is not here
    assert main(["check", "two_link"]) == 0
    out = capsys.readouterr().out
    assert f"{robots_dir() / 'two_link' / 'two_link.urdf'}: 0 error(s)" in out
    assert "fxst can drive it" in out


# --- fxst run: the plant in the header; the URDF's torque limits by default -------------------

def test_run_clips_at_urdf_limits_by_default_and_says_so(tmp_path, capsys):
    """ur5 (URDF limits 150/28 N·m): clipped by default, its peaks at the limits; --no-saturate
    gives the unlimited run (peaks of 1e4 N·m); a rerun of its config.json keeps the choice."""
    limits = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    code, out, _ = run_cli(capsys, "run", "--robot", "ur5", "--duration", "0.05", "--out",
                           str(tmp_path / "ur5"))
    assert code == 0
    assert "torque: clipped at the URDF effort limits (150, 150, 150, 28, 28, 28 N·m; the " \
        "default" in out, out
    cfg = json.loads((tmp_path / "ur5" / "config.json").read_text())["scenario"]
    assert cfg["saturate"] is True
    peak = json.loads((tmp_path / "ur5" / "metrics.json").read_text())["peak_torque_Nm"]
    assert all(p <= lim for p, lim in zip(peak, limits, strict=True)), peak
    code, out, _ = run_cli(capsys, "run", "--robot", "ur5", "--duration", "0.05", "--json",
                           "--no-saturate")
    assert code == 0 and max(json.loads(out)["peak_torque_Nm"]) > 1e3
    code, out, _ = run_cli(capsys, "run", "--config", str(tmp_path / "ur5"), "--duration",
                           "0.05")
    assert code == 0 and "torque: clipped" in out
    code, out, _ = run_cli(capsys, "run", "--config", str(tmp_path / "ur5"), "--duration",
                           "0.05", "--no-saturate", "--out", str(tmp_path / "free"))
    assert "torque: not limited (--no-saturate" in out
    assert json.loads((tmp_path / "free" / "config.json").read_text())["scenario"][
        "saturate"] is False
    # a config of the unlimited run reruns unlimited (the file decides, not the default)
    code, out, _ = run_cli(capsys, "run", "--config", str(tmp_path / "free"), "--json")
    assert code == 0 and max(json.loads(out)["peak_torque_Nm"]) > 1e3


def test_paper_arm_keeps_the_unlimited_regime_and_python_defaults_do_not_move(capsys):
    from fxst import Scenario
    from fxst.cli.run import saturates_by_default
    from fxst.robots.catalog import load_robot
    from fxst.robots.robot import robots_dir

    code, out, _ = run_cli(capsys, "run", "--duration", "0.01")
    assert code == 0
    assert "torque: not limited (the paper's unlimited regime; --saturate clips at the URDF's " \
        "600, 100 N·m)" in out, out
    code, out, _ = run_cli(capsys, "run", "--duration", "0.01", "--saturate")
    assert "torque: clipped at the URDF effort limits (600, 100 N·m; --saturate)" in out
    path = str(robots_dir() / "two_link" / "two_link.urdf")
    code, out, _ = run_cli(capsys, "run", "--duration", "0.01", "--robot", path)
    assert code == 0 and "the paper's unlimited regime" in out
    assert not saturates_by_default(load_robot("two_link"))
    assert saturates_by_default(load_robot("panda"))
    assert not saturates_by_default(load_robot("double_pendulum"))  # no limits in its URDF
    assert Scenario().saturate is False and Scenario(robot="ur5").saturate is False


def test_run_header_names_the_plant(capsys):
    code, out, _ = run_cli(capsys, "run", "--robot", "ur5", "--duration", "0.01", "--friction",
                           "1,1", "--payload", "2", "--delay", "2", "--actuator-bandwidth",
                           "200", "--q-noise", "1e-4", "--no-disturbance")
    assert code == 0
    plant = next(ln for ln in out.splitlines() if ln.startswith("plant: "))
    for part in ("Pinocchio ABA, RK4", "perturbation sinusoidal", "no disturbance",
                 "friction 1,1", "payload 2 kg at the end-effector", "actuator delay 2 tick(s)",
                 "actuator lag 200 Hz", "sensors: q noise 0.0001 rad (seed 0)"):
        assert part in plant, (part, plant)
    code, out, _ = run_cli(capsys, "run", "--duration", "0.01", "--no-perturbation")
    plant = next(ln for ln in out.splitlines() if ln.startswith("plant: "))
    assert "no perturbation (the nominal model)" in plant and "disturbance table1" in plant
    assert "no friction, armature, payload, actuator delay or lag" in plant
    assert "sensors: the true state" in plant


def test_run_with_a_mujoco_plant_says_so(capsys):
    pytest.importorskip("mujoco")
    code, out, _ = run_cli(capsys, "run", "--duration", "0.01", "--plant", "mujoco-native",
                           "--friction", "1,1")
    assert code == 0 and "plant: MuJoCo's own integrator" in out, out


def test_default_saturation_loads_the_robot_once(monkeypatch, capsys):
    import fxst.robots.catalog

    calls = {"load": 0}
    load = fxst.robots.catalog.load

    def counted_load(*a, **k):
        calls["load"] += 1
        return load(*a, **k)

    monkeypatch.setattr(fxst.robots.catalog, "load", counted_load)
    assert main(["run", "--robot", "ur5", "--duration", "0.01"]) == 0
    assert calls["load"] == 1 and "torque: clipped" in capsys.readouterr().out
