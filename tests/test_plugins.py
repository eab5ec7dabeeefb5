"""Controllers from outside fxst: ``module:Class``, ``path/to/file.py:Class``, entry points, the
README's example — and what happens when they are wrong or fail."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fxst import Scenario, load_robot, simulate
from fxst.cli import main
from fxst.controllers import ControllerError, controller_names, get_controller
from fxst.plants.disturbance import zero as zero_disturbance
from fxst.plants.perturbation import NO_PERTURBATION

ROOT = Path(__file__).resolve().parents[1]

#: a user's controller: PD on the nominal model (ë + 2√k ė + k e = 0 on the exact plant), with a
#: ``mode`` that makes it fail in each of the ways the loop must survive
TRACKER = '''
from dataclasses import dataclass

import numpy as np

from fxst.controllers import ControllerBase, ControlOutput


@dataclass(frozen=True)
class TrackerGains:
    k: float = 10.0
    mode: str = "ok"


class Tracker(ControllerBase):
    """Critically damped PD on the nominal model (a test plug-in)."""

    name = "tracker"
    Params = TrackerGains

    def reset(self, nominal, q, v, e, de):
        if self.params.mode == "reset":
            raise KeyError("no calibration")
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        mode, k = self.params.mode, self.params.k
        if mode == "raise" and t >= 0.05:
            raise RuntimeError("boom at t >= 0.05")
        a = a_ref - 2 * np.sqrt(k) * de - k * e
        u = self.nominal.rnea(q, v, a)
        if mode == "shape":
            return ControlOutput(u=u[:1])
        if mode == "array":
            return u
        if mode in ("nan", "inf") and t >= 0.05:
            u = u.copy()
            j = min(1, u.shape[1] - 1)
            u[:, j] = np.nan if mode == "nan" else np.inf  # the second run of a batch only
        return ControlOutput(u=u, a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        if self.params.mode == "derivative":
            raise ZeroDivisionError("in derivative")
        return x


def helper():
    return 1


class Half:
    def reset(self):
        pass

    def law(self):
        pass
'''

SHORT = ["--duration", "0.3"]


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    """A folder on sys.path (and the working folder) holding the plug-in as a module, a package
    and a file, plus broken ones."""
    (tmp_path / "my_ctl.py").write_text(TRACKER)
    pkg = tmp_path / "userpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "ctl.py").write_text(TRACKER)
    (tmp_path / "ctl.txt").write_text(TRACKER)
    (tmp_path / "bad_import.py").write_text("x = 1 / 0\n")
    (tmp_path / "bad_dep.py").write_text("import not_installed_dependency_xyz\n")
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(3)\n")
    (pkg / "exits.py").write_text("raise SystemExit('bye')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_module_spec_runs_with_its_gain(plugin_dir, capsys):
    """``package.module:Class --gain k=25`` on the exact plant follows the closed form of
    ë + 2√k ė + k e = 0: the plug-in's law, with the gain given, drove the loop."""
    arm = load_robot("two_link")
    s = Scenario(controller="userpkg.ctl:Tracker", gains={"k": "25"}, duration_s=1.0,
                 perturbation=NO_PERTURBATION, disturbance=zero_disturbance(2))
    r = simulate(s, arm)
    assert r.ok and r.scenario.controller == "userpkg.ctl:Tracker"
    tr, w = r.trajectory, 5.0
    e0, de0 = tr.e[0], tr.v[0] - tr.v_ref[0]
    closed = (e0 + (de0 + w * e0) * tr.t[:, None]) * np.exp(-w * tr.t[:, None])
    assert np.abs(tr.e - closed).max() < 1e-3 * np.abs(e0).max()
    # and from the command line, into a run directory that reruns exactly
    out = plugin_dir / "run1"
    code, stdout, _ = run_cli(capsys, "run", *SHORT, "--controller", "userpkg.ctl:Tracker",
                              "--gain", "k=25", "--out", out)
    assert code == 0 and "joint1" in stdout
    config = json.loads((out / "config.json").read_text())["scenario"]
    assert config["controller"] == "userpkg.ctl:Tracker" and config["gains"] == {"k": "25"}


def test_file_spec_is_recorded_absolute_and_reruns(plugin_dir, tmp_path_factory, capsys,
                                                   monkeypatch):
    out = plugin_dir / "run_file"
    code, stdout, _ = run_cli(capsys, "run", *SHORT, "--controller", "./my_ctl.py:Tracker",
                              "--gain", "k=30", "--out", out)
    assert code == 0, stdout
    config = json.loads((out / "config.json").read_text())["scenario"]
    assert config["controller"] == f"{plugin_dir / 'my_ctl.py'}:Tracker"
    # rerun from another working folder: the same file, the same numbers
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    monkeypatch.chdir(elsewhere)
    out2 = elsewhere / "rerun"
    assert run_cli(capsys, "run", "--config", out / "config.json", "--out", out2)[0] == 0
    with np.load(out / "trajectory.npz") as a, np.load(out2 / "trajectory.npz") as b:
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key])
    # the file's gains differ from the module's defaults: k=30 was applied
    with np.load(out / "trajectory.npz") as a:
        r10 = simulate(Scenario(controller=config["controller"], duration_s=0.3))
        assert not np.allclose(a["u"], r10.trajectory.u)


def test_changed_file_is_loaded_again(plugin_dir):
    cls1 = get_controller(f"{plugin_dir}/my_ctl.py:Tracker")
    assert get_controller("./my_ctl.py:Tracker") is cls1  # same file version: cached
    (plugin_dir / "my_ctl.py").write_text(TRACKER.replace("k: float = 10.0", "k: float = 7.0"))
    os.utime(plugin_dir / "my_ctl.py", ns=(1, 1))  # a different mtime, whatever the clock
    cls2 = get_controller("./my_ctl.py:Tracker")
    assert cls2 is not cls1 and cls2.Params().k == 7.0 and cls1.Params().k == 10.0


def _fake_distribution(site: Path) -> None:
    """An installed distribution ``fxst-demo`` declaring two ``fxst.controllers`` entry points
    (one broken), the way pip leaves it in site-packages."""
    dist = site / "fxst_demo-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fxst-demo\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[fxst.controllers]\ndemo_pd = fxst_demo_ctl:Tracker\n"
        "demo_broken = fxst_demo_missing_module:Tracker\n")
    (site / "fxst_demo_ctl.py").write_text(TRACKER)


def test_entry_point_plugins_are_listed_and_run(tmp_path, monkeypatch, capsys):
    site = tmp_path / "site"
    _fake_distribution(site)
    assert "demo_pd" not in controller_names()
    monkeypatch.syspath_prepend(str(site))
    assert {"demo_pd", "demo_broken", "fixtc", "stsmc"} <= set(controller_names())
    assert get_controller("demo_pd").name == "tracker"
    code, out, _ = run_cli(capsys, "controllers")
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("demo_pd"))
    assert "plug-in (fxst-demo)" in row and "k=10.0" in row
    broken = next(line for line in out.splitlines() if line.startswith("demo_broken"))
    assert "cannot load" in broken
    assert re.search(r"^stsmc .* built-in", out, re.M)
    code, out, _ = run_cli(capsys, "run", *SHORT, "--controller", "demo_pd", "--gain", "k=20")
    assert code == 0 and "demo_pd" in out
    code, _, err = run_cli(capsys, "run", *SHORT, "--controller", "demo_broken")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "fxst_demo_missing_module" in err and "Traceback" not in err


def test_entry_points_found_by_a_fresh_process(tmp_path):
    site = tmp_path / "site"
    _fake_distribution(site)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH",
                                                                                     "")]))
    proc = subprocess.run([sys.executable, "-m", "fxst.cli", "controllers"], capture_output=True,
                          text=True, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^demo_pd .*plug-in \(fxst-demo\)", proc.stdout, re.M)


@pytest.mark.parametrize("spec, needle", [
    ("./nope.py:Tracker", "controller file './nope.py' in './nope.py:Tracker' not found"),
    ("./ctl.txt:Tracker", "is not a .py file"),
    ("./my_ctl.py:Nope", "my_ctl.py' has no 'Nope'; it defines Tracker"),
    ("userpkg.ctl:Nope", "module 'userpkg.ctl' has no 'Nope'; it defines Tracker"),
    ("./exits.py:X", "exits.py called sys.exit(3); a controller module must not exit"),
    ("userpkg.exits:X", "importing userpkg.exits called sys.exit('bye')"),
    ("no_such_module_xyz:Tracker", "no module named 'no_such_module_xyz'"),
    ("userpkg.nothing_here:Tracker", "no module named 'userpkg.nothing_here'"),
    ("./my_ctl.py:helper", "is a function, not a class"),
    ("./my_ctl.py:Half", "has no derivative method"),
    ("./bad_import.py:X", "failed: ZeroDivisionError: division by zero"),
    ("./bad_dep.py:X", "failed: ModuleNotFoundError: No module named "
                       "'not_installed_dependency_xyz'"),
    (":Tracker", "is not NAME, package.module:Class or path/to/file.py:Class"),
    ("userpkg.ctl:", "is not NAME, package.module:Class or path/to/file.py:Class"),
    ("no_such_controller", "unknown controller 'no_such_controller'; accepted: ctc,"),
])
def test_bad_spec_one_line_exit_2_nothing_written(plugin_dir, capsys, spec, needle):
    out = plugin_dir / "never"
    code, _, err = run_cli(capsys, "run", *SHORT, "--controller", spec, "--out", out)
    assert code == 2
    assert needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "fxst_plugin_" not in err  # the file is named, not its internal module
    assert not out.exists()
    code, _, err = run_cli(capsys, "controllers", spec)
    assert code == 2 and needle in err


def test_missing_class_in_a_file_names_the_file(plugin_dir, capsys):
    code, _, err = run_cli(capsys, "controllers", "./my_ctl.py:Nope")
    assert code == 2
    assert f"file {str(plugin_dir / 'my_ctl.py')!r} has no 'Nope'" in err, err


def test_module_spec_in_the_working_folder_needs_no_pythonpath(tmp_path, monkeypatch, capsys):
    """``package.module:Class`` with the package in the working folder imports as under
    ``python -m`` (the folder is on ``sys.path`` while importing, and only then)."""
    pkg = tmp_path / "cwd_only_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "ctl.py").write_text(TRACKER)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "cwd_only_pkg", raising=False)
    monkeypatch.delitem(sys.modules, "cwd_only_pkg.ctl", raising=False)
    assert str(tmp_path) not in sys.path and "" not in sys.path
    code, out, err = run_cli(capsys, "run", "--duration", "0.05", "--controller",
                             "cwd_only_pkg.ctl:Tracker", "--json")
    assert code == 0, err
    assert json.loads(out)["accuracy_rad"]
    assert str(tmp_path) not in sys.path  # restored
    assert sys.modules["cwd_only_pkg.ctl"].__file__ == str(pkg / "ctl.py")
    sys.modules.pop("cwd_only_pkg.ctl")
    sys.modules.pop("cwd_only_pkg")


def test_plugin_gain_refused_by_name(plugin_dir, capsys):
    code, _, err = run_cli(capsys, "run", *SHORT, "--controller", "./my_ctl.py:Tracker",
                           "--gain", "kk=3")
    assert code == 2 and "unknown gain 'kk'" in err and "accepted: k, mode" in err


@pytest.mark.parametrize("mode, reason, t_fail", [
    ("raise", "controller 'tracker' raised RuntimeError: boom at t >= 0.05", 0.05),
    ("reset", "controller 'tracker' raised KeyError in reset: 'no calibration'", 0.0),
    ("shape", "controller 'tracker' raised ValueError: torque has shape (1, 1), expected (2, 1)",
     0.0),
    ("array", "controller 'tracker' raised AttributeError", 0.0),
    ("derivative", "controller 'tracker' raised ZeroDivisionError: in derivative", 0.0),
    ("nan", "controller 'tracker' returned a non-finite torque", 0.05),
])
def test_failing_controller_marks_the_run_failed(plugin_dir, capsys, mode, reason, t_fail):
    out = plugin_dir / f"run_{mode}"
    code, stdout, err = run_cli(capsys, "run", *SHORT, "--controller", "./my_ctl.py:Tracker",
                                "--gain", f"mode={mode}", "--out", out)
    assert code == 1, err  # a failed run, not bad input (2) nor a crash
    assert f"FAILED: {reason}" in stdout and "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["failure"].startswith(reason)
    with np.load(out / "trajectory.npz") as z:
        assert len(z["t"]) == 0 or z["t"][-1] <= t_fail + 1e-3


def test_infinite_torque_fails_even_when_saturation_would_clip_it(plugin_dir, capsys):
    code, stdout, _ = run_cli(capsys, "run", *SHORT, "--controller", "./my_ctl.py:Tracker",
                              "--gain", "mode=inf", "--saturate")
    assert code == 1
    assert "FAILED: controller 'tracker' returned a non-finite torque" in stdout


def test_in_a_batch_only_the_bad_column_fails(plugin_dir):
    """The sweep's batched engine: a torque non-finite in one column fails that run alone."""
    from fxst.scenario import resolve
    from fxst.sweep import simulate_batch

    arm = load_robot("two_link")
    spec = "./my_ctl.py:Tracker"
    runs = [resolve(Scenario(controller=spec, gains={"mode": "nan", "k": 30}, x0=x0,
                             duration_s=0.3), arm).scenario
            for x0 in ((1.5, 0.2), (0.5, 0.5), (-0.5, 1.0))]
    batch = simulate_batch(runs, arm)
    assert batch.failure[0] == batch.failure[2] == ""
    assert batch.failure[1] == "controller 'tracker' returned a non-finite torque"
    assert np.isnan(batch.metrics[1].accuracy_rad).all()
    # a good run of the batch is that run alone, without the bad column beside it
    alone = simulate(runs[2].replace(gains={"k": 30}), arm).metrics
    np.testing.assert_allclose(batch.metrics[2].accuracy_rad, alone.accuracy_rad, rtol=1e-6)


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    marker = "<!-- example: my_controller.py -->"
    assert marker in text, "the README lost its example controller"
    block = re.search(r"```python\n(.*?)```", text[text.index(marker):], re.S)
    return textwrap.dedent(block.group(1))


def test_readme_example_controller_runs(tmp_path, monkeypatch, capsys):
    code_text = _readme_example()
    assert 15 <= len([ln for ln in code_text.splitlines() if ln.strip()]) <= 30
    (tmp_path / "my_controller.py").write_text(code_text)
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, "run", "--controller", "./my_controller.py:MyController",
                             "--duration", "2.5", "--json")
    assert code == 0, err
    metrics = json.loads(out)
    print("README example on the paper scenario:", metrics["accuracy_rad"],
          metrics["convergence_time_s"])
    assert max(metrics["accuracy_rad"]) < 1e-3
    assert max(metrics["convergence_time_s"]) < 1.5
    code, out, _ = run_cli(capsys, "controllers", "./my_controller.py:MyController")
    assert code == 0 and "Computed torque with integral action" in out


def test_register_a_class_from_python(monkeypatch):
    from fxst import register
    from fxst.controllers import ControllerBase, ControlOutput, registry

    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # forget it afterwards

    class Zero(ControllerBase):
        """No torque at all."""

        name = "test_zero_torque"

        def reset(self, nominal, q, v, e, de):
            return np.zeros((0, q.shape[1]))

        def law(self, t, q, v, e, de, a_ref, x):
            return ControlOutput(u=np.zeros_like(q))

        def derivative(self, t, q, v, e, de, u, x, out):
            return x

    register(Zero)
    assert "test_zero_torque" in controller_names()
    r = simulate(Scenario(controller="test_zero_torque", duration_s=0.05))
    assert r.ok and np.all(r.trajectory.u == 0)
    with pytest.raises(ControllerError, match="unknown gain 'k'"):
        simulate(Scenario(controller="test_zero_torque", gains={"k": 1}, duration_s=0.05))
