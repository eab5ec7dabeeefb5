"""Every bad input is one line on stderr and exit status 2 — table-driven, in-process.

Each case runs ``fxst.cli.main(argv)`` and asserts: exit status 2, exactly one line on stderr,
that line names the bad value (``needle``), no ``Traceback``, and nothing in the workspace (a
run folder, an output folder holding a run, the config files) changed — hashed before and
after. The engine and the viewer are replaced by functions that fail the test: every case must
be refused before anything is simulated or drawn.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

import fxst.cli.run
import fxst.viewer
from fxst.cli import main

FLOAT_OPTIONS = ["--duration", "--dt", "--control-period", "--convergence-tol", "--q-noise",
                 "--v-noise"]
BAD_FLOATS = ["0", "-1", "-1e-4", "nan", "inf", "-inf", "abc", ""]
LIST_OPTIONS = ["--x0", "--v0", "--ref-amplitude", "--ref-frequency"]
BAD_LISTS = ["a,b", "1,nan", "1,,2", "", "inf,0", "-inf,0"]

URDF_HEAD = '<robot name="bad"><link name="base"/>'
LINK = ('<link name="l1"><inertial><mass value="{mass}"/><inertia ixx="0.1" iyy="0.1" '
        'izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')
LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
URDFS = {
    "missing_child.urdf": URDF_HEAD + LINK.format(mass=1) + '<joint name="j1" type="revolute">'
    '<parent link="base"/><child link="nolink"/><axis xyz="0 0 1"/>' + LIMIT + "</joint></robot>",
    "bad_type.urdf": URDF_HEAD + LINK.format(mass=1) + '<joint name="j1" type="spinny">'
    '<parent link="base"/><child link="l1"/></joint></robot>',
    "no_limits.urdf": URDF_HEAD + LINK.format(mass=1) + '<joint name="j1" type="revolute">'
    '<parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint></robot>',
    "negative_mass.urdf": URDF_HEAD + LINK.format(mass=-2) + '<joint name="j1" '
    'type="revolute"><parent link="base"/><child link="l1"/>' + LIMIT + "</joint></robot>",
    "floating.urdf": URDF_HEAD + LINK.format(mass=1) + '<joint name="free" type="floating">'
    '<parent link="base"/><child link="l1"/></joint></robot>',
    "not_xml.urdf": "<robot name='x'><link",
    "not_robot.urdf": "<sdf version='1.6'><model name='m'/></sdf>",
    "mass_word.urdf": URDF_HEAD + LINK.format(mass="heavy") + "</robot>",
}


def tree_hash(root: Path) -> str:
    """A hash of every file's relative path and content under ``root``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        h.update(str(path.relative_to(root)).encode())
        if path.is_file():
            h.update(path.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """The workspace: a real run folder (one 0.05-s simulation), damaged copies, config files,
    URDFs. Returns the placeholders of the cases."""
    root = tmp_path_factory.mktemp("ws")
    run = root / "run"
    assert main(["run", "--duration", "0.05", "--out", str(run)]) == 0
    good = json.loads((run / "config.json").read_text())
    data = (run / "trajectory.npz").read_bytes()
    for name, content in {"truncated": data[: len(data) // 2],
                          "random": np.random.default_rng(0).bytes(4000),
                          "empty": b""}.items():
        d = root / name
        d.mkdir()
        (d / "trajectory.npz").write_bytes(content)
        (d / "config.json").write_text(json.dumps(good))
    d = root / "npy"
    d.mkdir()
    np.save(d / "arr.npy", np.zeros(3))
    os.replace(d / "arr.npy", d / "trajectory.npz")
    (d / "config.json").write_text(json.dumps(good))
    d = root / "noq"
    d.mkdir()
    np.savez(d / "trajectory.npz", t=np.zeros(3))
    (d / "config.json").write_text(json.dumps(good))
    d = root / "badcfg"
    d.mkdir()
    (d / "trajectory.npz").write_bytes(data)
    bad = copy.deepcopy(good)
    bad["scenario"]["x0"] = 5
    (d / "config.json").write_text(json.dumps(bad))
    (root / "nocfg").mkdir()
    (root / "nocfg" / "trajectory.npz").write_bytes(data)
    (root / "empty_dir").mkdir()
    (root / "a_file.txt").write_text("not a folder\n")
    (root / "page.html").write_text("<html>an earlier export</html>\n")
    (root / "nonempty").mkdir()
    (root / "nonempty" / "notes.txt").write_text("mine\n")
    (root / "not_json.json").write_text("{not json")
    (root / "list.json").write_text("[1, 2]")
    (root / "gains.json").write_text('["ks1", 300]')
    (root / "no_class.py").write_text("X = 1\n")
    cfg = root / "cfg"
    cfg.mkdir()
    for name, doc in config_documents(good).items():
        (cfg / f"{name}.json").write_text(json.dumps(doc))
    for name, text in URDFS.items():
        (root / name).write_text(text)
    return {"root": root, "ws": str(root), "run": str(run), "cfg": str(cfg)}


def _with(good: dict, **changes) -> dict:
    doc = copy.deepcopy(good)
    for k, v in changes.items():
        if v is _DROP:
            del doc["scenario"][k]
        else:
            doc["scenario"][k] = v
    return doc


_DROP = object()

CONFIG_CASES: dict[str, tuple[dict, str]] = {
    # name: (changes to the good scenario, needle)
    "robot_int": ({"robot": 5}, "scenario.robot = 5"),
    "robot_empty": ({"robot": ""}, "scenario.robot = ''"),
    "robot_null": ({"robot": None}, "scenario.robot = None"),
    "robot_list": ({"robot": ["ur5"]}, "scenario.robot = ['ur5']"),
    "controller_int": ({"controller": 3}, "scenario.controller = 3"),
    "controller_empty": ({"controller": " "}, "scenario.controller"),
    "gains_list": ({"gains": [1, 2]}, "scenario.gains = [1, 2]"),
    "gains_str": ({"gains": "table2"}, "scenario.gains = 'table2'"),
    "gains_null": ({"gains": None}, "scenario.gains = None"),
    "gain_empty_list": ({"gains": {"ks1": []}}, "scenario.gains.ks1 = []"),
    "gain_null": ({"gains": {"ks1": None}}, "scenario.gains.ks1 = None"),
    "gain_object": ({"gains": {"ks1": {"a": 1}}}, "scenario.gains.ks1"),
    "gain_list_str": ({"gains": {"ks1": ["a"]}}, "scenario.gains.ks1 = ['a']"),
    "x0_int": ({"x0": 5}, "scenario.x0 = 5"),
    "x0_str": ({"x0": "1.5,0.2"}, "scenario.x0 = '1.5,0.2'"),
    "x0_item": ({"x0": ["a", 0.2]}, "scenario.x0[0] = 'a'"),
    "x0_empty": ({"x0": []}, "scenario.x0 = []"),
    "x0_bool": ({"x0": [True, 0.2]}, "scenario.x0[0] = True"),
    "x0_count": ({"x0": [1.5]}, "x0 has 1 values"),
    "v0_int": ({"v0": 0}, "scenario.v0 = 0"),
    "v0_nested": ({"v0": [[0.1], [0.1]]}, "scenario.v0[0] = [0.1]"),
    "v0_count": ({"v0": [0.1, 0.1, 0.1]}, "v0 has 3 values"),
    "duration_zero": ({"duration_s": 0}, "scenario.duration_s = 0"),
    "duration_negative": ({"duration_s": -1}, "scenario.duration_s = -1"),
    "duration_str": ({"duration_s": "5"}, "scenario.duration_s = '5'"),
    "duration_bool": ({"duration_s": True}, "scenario.duration_s = True"),
    "duration_null": ({"duration_s": None}, "scenario.duration_s = None"),
    "dt_zero": ({"dt_s": 0}, "scenario.dt_s = 0"),
    "dt_str": ({"dt_s": "1e-4"}, "scenario.dt_s = '1e-4'"),
    "dt_null": ({"dt_s": None}, "scenario.dt_s = None"),
    "period_zero": ({"control_period_s": 0}, "scenario.control_period_s = 0"),
    "period_str": ({"control_period_s": "x"}, "scenario.control_period_s = 'x'"),
    "period_multiple": ({"control_period_s": 1.5e-4}, "not a whole multiple"),
    "pert_str": ({"perturbation": "table1"}, "scenario.perturbation = 'table1'"),
    "pert_int": ({"perturbation": 5}, "scenario.perturbation = 5"),
    "pert_links_str": ({"perturbation": {"links": "x"}}, "scenario.perturbation.links = 'x'"),
    "pert_no_links": ({"perturbation": {"name": "p"}}, "has no 'links'"),
    "pert_no_joint": ({"perturbation": {"links": [{"mass": {}}]}}, "has no 'joint'"),
    "pert_mass_str": ({"perturbation": {"links": [{"joint": "joint1",
                                                  "mass": {"amplitude": "x"}}]}},
                      "scenario.perturbation.links[0].mass.amplitude = 'x'"),
    "pert_extra": ({"perturbation": {"links": [], "scale": 2}}, "perturbation.scale"),
    "pert_sinusoid_key": ({"perturbation": {"links": [{"joint": "joint1",
                                                      "mass": {"amp": 1}}]}}, "mass.amp"),
    "pert_joint": ({"perturbation": {"links": [{"joint": "elbow"}]}}, "'elbow'"),
    "dist_str": ({"disturbance": "table1"}, "scenario.disturbance = 'table1'"),
    "dist_term_key": ({"disturbance": {"terms": [{"bogus": 1}]}}, "terms[0].bogus"),
    "dist_term_str": ({"disturbance": {"terms": [{"amplitude": "3"}]}},
                      "terms[0].amplitude = '3'"),
    "dist_terms_int": ({"disturbance": {"terms": 2}}, "scenario.disturbance.terms = 2"),
    "dist_count": ({"disturbance": {"terms": [{}]}}, "disturbance has 1 terms"),
    "ref_str": ({"reference": "section51"}, "scenario.reference = 'section51'"),
    "ref_empty": ({"reference": {"joints": []}}, "scenario.reference.joints = []"),
    "ref_item": ({"reference": {"joints": [{"amplitude": "a"}]}},
                 "joints[0].amplitude = 'a'"),
    "ref_no_joints": ({"reference": {"name": "r"}}, "has no 'joints'"),
    "ref_count": ({"reference": {"joints": [{}, {}, {}]}}, "reference has 3 joints"),
    "package_dirs_str": ({"package_dirs": "meshes"}, "scenario.package_dirs = 'meshes'"),
    "package_dirs_item": ({"package_dirs": [5]}, "scenario.package_dirs[0] = 5"),
    "package_dirs_missing": ({"package_dirs": ["/no/such/folder"]}, "'/no/such/folder'"),
    "tol_zero": ({"convergence_tol_rad": 0}, "scenario.convergence_tol_rad = 0"),
    "tol_negative": ({"convergence_tol_rad": -1e-3}, "scenario.convergence_tol_rad = -0.001"),
    "window_zero": ({"accuracy_window_fraction": 0}, "accuracy_window_fraction = 0"),
    "window_two": ({"accuracy_window_fraction": 2}, "accuracy_window_fraction = 2"),
    "vmax_zero": ({"v_max_rad_s": 0}, "scenario.v_max_rad_s = 0"),
    "record_zero": ({"record_every": 0}, "scenario.record_every = 0"),
    "record_float": ({"record_every": 1.5}, "scenario.record_every = 1.5"),
    "record_bool": ({"record_every": True}, "scenario.record_every = True"),
    "saturate_str": ({"saturate": "yes"}, "scenario.saturate = 'yes'"),
    "saturate_int": ({"saturate": 1}, "scenario.saturate = 1"),
    "sensors_key": ({"sensors": {"bad": 1}}, "scenario.sensors.bad"),
    "sensors_counts": ({"sensors": {"encoder_counts_per_rev": -1}},
                       "encoder_counts_per_rev = -1"),
    "sensors_noise": ({"sensors": {"q_noise_rad": -1}}, "q_noise_rad = -1"),
    "sensors_int": ({"sensors": 5}, "scenario.sensors = 5"),
    "sensors_seed": ({"sensors": {"seed": 1.5}}, "seed = 1.5"),
    "joints_repeat": ({"joints": ["joint1", "joint1"]}, "'joint1' twice"),
    "joints_str": ({"joints": "joint1"}, "scenario.joints = 'joint1'"),
    "joints_empty": ({"joints": []}, "scenario.joints = []"),
    "joints_unknown": ({"joints": ["elbow"]}, "'elbow'"),
    "unknown_key": ({"bogus": 1}, "scenario.bogus"),
    "no_robot": ({"robot": _DROP}, "has no robot"),
    "no_x0": ({"x0": _DROP}, "has no x0"),
    "no_gains": ({"gains": _DROP}, "has no gains"),
    "no_reference": ({"reference": _DROP}, "has no reference"),
    "no_period": ({"control_period_s": _DROP}, "has no control_period_s"),
    "unknown_controller": ({"controller": "nope"}, "'nope'"),
    "unknown_robot": ({"robot": "no_such_robot"}, "'no_such_robot'"),
    "unknown_gain": ({"gains": {"kz": 3}}, "'kz'"),
}

WHOLE_CONFIGS: dict[str, tuple[object, str]] = {
    "empty_scenario": ({"scenario": {}}, "scenario has no robot"),
    "no_scenario": ({"versions": {}}, "no 'scenario'"),
    "scenario_int": ({"scenario": 5}, "scenario = 5"),
    "scenario_list": ({"scenario": []}, "scenario = []"),
    "top_list": ([{"scenario": {}}], "config = ["),
    "top_extra": ({"scenario": {}, "extra": 1}, "'extra'"),
    "robot_only": ({"scenario": {"robot": "two_link"}}, "has no controller"),
}


def config_documents(good: dict) -> dict[str, object]:
    """Every bad config.json of the cases, by name."""
    docs: dict[str, object] = {name: _with(good, **changes)
                               for name, (changes, _) in CONFIG_CASES.items()}
    docs["versions_int"] = {**copy.deepcopy(good), "versions": 5}
    docs.update({name: doc for name, (doc, _) in WHOLE_CONFIGS.items()})
    return docs


def _cases() -> list:
    cases = []

    def add(argv, needle, id_=None):
        cases.append(pytest.param(argv, needle, id=id_ or " ".join(argv)[:80]))

    # fxst run: options' values
    for opt in FLOAT_OPTIONS:
        for bad in BAD_FLOATS:
            add(["run", opt, bad], f"{opt}: {bad!r}")
    for opt in LIST_OPTIONS:
        for bad in BAD_LISTS:
            add(["run", opt, bad], f"{opt}: {bad!r}")
    for opt, bad, needle in [
        ("--x0", "1.5", "x0 has 1 values"), ("--x0", "-0.5,0.2,1", "x0 has 3 values"),
        ("--v0", "1,2,3", "v0 has 3 values"), ("--v0", "-0.1", "v0 has 1 values"),
        ("--ref-amplitude", "-1", "--ref-amplitude [-1.0]"),
        ("--ref-amplitude", "1,2,3", "--ref-amplitude has 3 values"),
        ("--ref-frequency", "0", "--ref-frequency [0.0]"),
        ("--ref-frequency", "-2", "--ref-frequency [-2.0]"),
        ("--ref-frequency", "1,2,3", "--ref-frequency has 3 values"),
        ("--encoder-counts", "0", "--encoder-counts 0"),
        ("--encoder-counts", "-5", "--encoder-counts -5"),
        ("--encoder-counts", "abc", "'abc'"), ("--encoder-counts", "1.5", "'1.5'"),
        ("--sensor-seed", "abc", "'abc'"), ("--sensor-seed", "1e3", "'1e3'"),
        ("--controller", "nope", "'nope'"), ("--controller", "fixtcc", "'fixtcc'"),
        ("--controller", "./missing.py:X", "missing.py"),
        ("--controller", "no_such_module_xyz:Cls", "no_such_module_xyz"),
        ("--controller", "fxst.errors:Nope", "Nope"),
        ("--controller", "fxst.errors:FxstError", "FxstError"),
        ("--controller", "{ws}/no_class.py:Missing", "Missing"),
        ("--gain", "kz=3", "'kz'"), ("--gain", "ks1=abc", "abc"), ("--gain", "ks1", "'ks1'"),
        ("--gain", "=3", "'=3'"), ("--gain", "ks1=", "'ks1='"),
        ("--gain", "ks1=300,400,500", "ks1"), ("--gain", "ks1=-300", "ks1"),
        ("--gains-file", "{ws}/missing.json", "missing.json"),
        ("--gains-file", "{ws}/empty_dir", "empty_dir"),
        ("--gains-file", "{ws}/not_json.json", "not_json.json"),
        ("--gains-file", "{ws}/gains.json", "gains.json"),
        ("--robot", "no_such_robot", "'no_such_robot'"), ("--robot", "ur55", "'ur55'"),
        ("--robot", "anymal", "'anymal'"), ("--robot", "{ws}/missing.urdf", "missing.urdf"),
        ("--robot", "{ws}/missing_child.urdf", "child link [nolink]"),
        ("--robot", "{ws}/bad_type.urdf", "[spinny]"),
        ("--robot", "{ws}/no_limits.urdf", "does not specify limits"),
        ("--robot", "{ws}/negative_mass.urdf", "mass -2"),
        ("--robot", "{ws}/floating.urdf", "'free'"),
        ("--robot", "{ws}/not_xml.urdf", "not_xml.urdf"),
        ("--robot", "{ws}/not_robot.urdf", "<sdf>"),
        ("--robot", "{ws}/mass_word.urdf", "'heavy'"),
        ("--package-dir", "{ws}/no/such/dir", "no/such/dir"),
        ("--package-dir", "{ws}/a_file.txt", "a_file.txt"),
        ("--joints", "joint1,joint1", "'joint1' twice"), ("--joints", "elbow", "'elbow'"),
        ("--joints", ",", "','"),
        ("--perturbation", "bogus", "'bogus'"), ("--perturbation", "random:x", "'x'"),
        ("--perturbation", "sinusoidal:1:2:3", "'sinusoidal:1:2:3'"),
        ("--perturbation", "constant", "'constant'"), ("--perturbation", "constant:2", "2"),
        ("--perturbation", "random:5%:abc", "'abc'"),
        ("--out", "", "--out ''"), ("--out", "{run}", "already holds a run"),
        ("--out", "{ws}/a_file.txt", "a_file.txt"),
        ("--port", "7000", "--port"), ("--speed", "2", "--speed"),
        ("--port", "70000", "'70000'"), ("--port", "abc", "'abc'"), ("--port", "-1", "'-1'"),
        ("--speed", "0", "'0'"), ("--speed", "-1", "'-1'"),
        ("--config", "{ws}/missing.json", "missing.json"), ("--config", "", "--config ''"),
        ("--config", "{ws}/not_json.json", "not_json.json"),
        ("--config", "{ws}/list.json", "config = [1, 2]"),
        ("--config", "{ws}/empty_dir", "empty_dir"),
    ]:
        add(["run", opt, bad], needle)
    add(["run", "--open"], "--open")
    add(["run", "--view", "--speed", "0"], "'0'")
    add(["run", "--no-perturbation", "--perturbation", "table1"], "--no-perturbation")
    add(["run", "--robot", "ur5", "--perturbation", "table1"], "'table1'")
    add(["run", "--robot", "panda", "--joints", "panda_joint1,panda_joint1"],
        "'panda_joint1' twice")
    add(["run", "--robot", "panda", "--joints", "panda_joint9"], "'panda_joint9'")
    add(["run", "--dt", "3e-4", "--control-period", "1e-3"], "not a whole multiple")
    add(["run", "--duration", "0.25", "--control-period", "0.1", "--dt", "1e-2"],
        "whole multiple")
    add(["run", "--bogus"], "--bogus")
    add(["run", "extra"], "extra")
    add(["run", "--x0"], "--x0")
    # fxst run --config: every wrong key
    for name, (_, needle) in CONFIG_CASES.items():
        add(["run", "--config", f"{{cfg}}/{name}.json"], needle, f"config {name}")
    for name, (_, needle) in WHOLE_CONFIGS.items():
        add(["run", "--config", f"{{cfg}}/{name}.json"], needle, f"config {name}")
    add(["run", "--config", "{cfg}/versions_int.json"], "versions = 5", "config versions_int")

    # fxst view
    for argv, needle in [
        (["{ws}/no_such_run"], "no_such_run"), (["{ws}/empty_dir"], "no trajectory.npz"),
        (["{ws}/truncated"], "truncated/trajectory.npz is not a readable trajectory file"),
        (["{ws}/random"], "random/trajectory.npz is not a readable trajectory file"),
        (["{ws}/empty"], "empty/trajectory.npz is not a readable trajectory file"),
        (["{ws}/npy"], "npy/trajectory.npz is not a readable trajectory file"),
        (["{ws}/noq"], "has no q, q_ref"), (["{ws}/badcfg"], "scenario.x0 = 5"),
        (["{ws}/nocfg"], "config.json"),
        (["{run}", "--html", ""], "--html ''"),
        (["{run}", "--html", "{ws}/page.html"], "already exists"),
        (["{run}", "--html", "{ws}/empty_dir"], "is a folder"),
        (["{run}", "--html", "{ws}/a_file.txt/x.html"], "a_file.txt"),
        (["{run}", "--html", "x.html", "--port", "7000"], "--port"),
        (["{run}", "--html", "x.html", "--open"], "--open"),
        (["{run}", "--force"], "--force"),
        (["{run}", "--speed", "0"], "'0'"), (["{run}", "--speed", "-1"], "'-1'"),
        (["{run}", "--speed", "abc"], "'abc'"), (["{run}", "--port", "-1"], "'-1'"),
        (["{run}", "--port", "70000"], "'70000'"), (["{run}", "--port", "abc"], "'abc'"),
        (["{ws}/truncated", "--html", "{ws}/t.html"], "truncated/trajectory.npz"),
        (["{ws}/random", "--html", "{ws}/r.html"], "random/trajectory.npz"),
        ([], "RUN_DIR"), (["{run}", "--bogus"], "--bogus"),
    ]:
        add(["view", *argv], needle)

    # fxst controllers
    for spec, needle in [("nope", "'nope'"), ("./missing.py:X", "missing.py"),
                         ("no_such_module_xyz:Cls", "no_such_module_xyz"),
                         ("fxst.errors:Nope", "Nope"), ("fxst.errors:FxstError", "FxstError"),
                         ("{ws}/no_class.py:Missing", "Missing"), ("pidd", "'pidd'")]:
        add(["controllers", spec], needle)
    add(["controllers", "pid", "extra"], "extra")
    add(["controllers", "--bogus"], "--bogus")

    # fxst robots
    add(["robots", "extra"], "extra")
    add(["robots", "--bogus"], "--bogus")
    add(["robots", "--refused=yes"], "--refused")

    # fxst reproduce
    for argv, needle in [
        ([], "--out"), (["--out", ""], "--out ''"), (["--out", "{run}"], "not empty"),
        (["--out", "{ws}/nonempty"], "not empty"), (["--out", "{ws}/a_file.txt"], "a_file.txt"),
        (["--out", "{ws}/r1", "--workers", "0"], "--workers 0"),
        (["--out", "{ws}/r1", "--workers", "-1"], "--workers -1"),
        (["--out", "{ws}/r1", "--workers", "abc"], "'abc'"),
        (["--out", "{ws}/r1", "--duration", "0"], "'0'"),
        (["--out", "{ws}/r1", "--duration", "-1"], "'-1'"),
        (["--out", "{ws}/r1", "--duration", "abc"], "'abc'"),
    ]:
        add(["reproduce", *argv], needle)

    # fxst sweep (today's checks)
    for argv, needle in [
        ([], "--out"), (["{ws}/no_spec.toml"], "--out"),
        (["{ws}/no_spec.toml", "--out", "{ws}/s1"], "no_spec.toml"),
        (["--out", "{ws}/s1", "--x0-uniform", "1:a"], "'1:a'"),
        (["--out", "{ws}/s1", "--count", "abc"], "'abc'"),
        (["--out", "{ws}/s1", "--seed", "-1"], "'-1'"),
        (["--out", "{ws}/s1", "--gain", "ks1"], "'ks1'"),
        (["--out", "{ws}/s1", "--dt", "abc"], "'abc'"),
        (["--out", "{ws}/s1", "--dt", "-1e-4"], "-0.0001"),
        (["--out", "{ws}/s1", "--duration", "0"], "'0'"),
        (["--out", "{ws}/s1", "--controller", ","], "','"),
        (["--out", "{ws}/s1", "--controller", "nope"], "'nope'"),
        (["--out", "{ws}/s1", "--robot", "nope"], "'nope'"),
        (["--out", "{ws}/s1", "--x0", "a,b"], "'a,b'"),
        (["--out", "{ws}/s1", "--perturbation-scale", "a"], "'a'"),
        (["--out", "{ws}/s1", "--threads", "-1"], "'-1'"),
        (["--out", "{ws}/s1", "--x0-grid", "-1:1", "--count", "0"], "count"),
        (["--out", "{run}"], "{run}"),
        # a shipped spec by its checkout path, outside a checkout: the name is the hint
        (["benchmarks/fixed_time_sweep.toml", "--out", "s1"], "fxst sweep fixed_time_sweep"),
        (["fixed_time", "--out", "s1"], "fixed_time_sweep"),
    ]:
        add(["sweep", *argv], needle)

    # fxst check: a name that is neither a file nor a robot; a checkout path elsewhere
    add(["check", "nonesuch"], "'nonesuch'")
    add(["check", "robots/two_link/two_link.urdf"], "fxst check two_link")

    # fxst bench --gains-dir: refused before bench.json or runs.parquet are written
    for gains, needle in (("{ws}/a_file.txt", "--gains-dir '{ws}/a_file.txt' is a file"),
                          ("{ws}/a_file.txt/sub", "--gains-dir '{ws}/a_file.txt/sub'"),
                          ("", "--gains-dir ''")):
        add(["bench", "--out", "b1", "--tuned", "1", "--gains-dir", gains], needle)
    return cases


CASES = _cases()


def test_there_are_enough_cases():
    assert len(CASES) >= 200


def _boom(*args, **kwargs):
    raise AssertionError("a bad-input case reached the engine or the viewer")


@pytest.mark.parametrize("argv, needle", CASES)
def test_bad_input_is_one_line_and_exit_2(ws, argv, needle, capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(fxst.cli.run, "simulate", _boom)
    monkeypatch.setattr(fxst.viewer, "write_html", _boom)
    monkeypatch.setattr(fxst.viewer, "serve", _boom)
    monkeypatch.chdir(tmp_path)  # a relative path a case names lands here
    argv = [a.format(**ws) for a in argv]
    needle = needle.format(**ws)
    before = tree_hash(ws["root"])
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (code, out, err)
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert needle in lines[0], lines[0]
    assert tree_hash(ws["root"]) == before
    assert not any(tmp_path.iterdir())
