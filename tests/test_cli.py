"""``fxst run`` end to end: output files, rerun from config, and bad input (exit 2, one line)."""

from __future__ import annotations

import json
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
