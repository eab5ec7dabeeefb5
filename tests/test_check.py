"""``fxst check URDF``: yourdfpy, fxst's checks and Pinocchio on real and on broken files."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fxst.cli import main
from fxst.errors import RobotError
from fxst.robots.catalog import load_robot
from fxst.robots.robot import robots_dir
from fxst.robots.urdf_check import check_urdf

TWO_LINK = robots_dir() / "two_link" / "two_link.urdf"


def _broken(tmp_path, old: str, new: str, name: str = "broken.urdf"):
    """The paper's arm with one piece of its text replaced."""
    text = TWO_LINK.read_text()
    assert old in text, old
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def _messages(report, severity):
    return [f.message for f in report.findings if f.severity == severity]


def test_the_paper_arm_is_clean(capsys):
    report = check_urdf(TWO_LINK)
    assert report.loadable and report.robot is not None and report.robot.nv == 2
    assert report.count("error") == 0 and report.count("warning") == 0
    assert any("fxst drives 2 joint(s): joint1, joint2" in m for m in _messages(report, "info"))
    code = main(["check", str(TWO_LINK)])
    out = capsys.readouterr().out
    assert code == 0 and "0 error(s), 0 warning(s); fxst can drive it" in out


def test_a_catalogue_arm_needs_its_package_dir(capsys):
    ur5 = load_robot("ur5")
    bare = check_urdf(ur5.urdf_path)  # meshes are package:// URIs: not found without the share
    assert bare.loadable and bare.count("error") == 0
    missing = _messages(bare, "warning")
    assert len(missing) == 14 and all("mesh" in m and "not found" in m for m in missing)
    dirs = tuple(d for d in ur5.package_dirs if d != str(ur5.urdf_path.parent))
    full = check_urdf(ur5.urdf_path, package_dirs=dirs)
    assert full.loadable and full.count("warning") == 0 and full.robot.nv == 6
    argv = ["check", str(ur5.urdf_path)] + [a for d in dirs for a in ("--package-dir", d)]
    assert main(argv) == 0
    assert "fxst can drive it" in capsys.readouterr().out


def test_negative_mass_is_an_error_exit_1(tmp_path, capsys):
    path = _broken(tmp_path, '<mass value="5"/>', '<mass value="-5"/>')
    report = check_urdf(path)
    assert not report.loadable and report.robot is None
    errors = _messages(report, "error")
    assert len(errors) == 1 and "link 'link2' has mass -5 kg" in errors[0]
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("error: ") and "link 'link2' has mass -5 kg" in out[0]
    assert out[-1].endswith("1 error(s), 0 warning(s); fxst cannot drive it")


def test_non_physical_inertia_is_an_error(tmp_path):
    path = _broken(tmp_path, 'ixx="0.83" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.83"/>\n'
                   '    </inertial>\n    <visual>\n      <origin xyz="0 0.25 0"',
                   'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.83"/>\n'
                   '    </inertial>\n    <visual>\n      <origin xyz="0 0.25 0"')
    report = check_urdf(path)
    assert not report.loadable
    assert any("triangle inequality" in m for m in _messages(report, "error"))


def test_missing_mesh_is_a_warning_and_still_loads(tmp_path, capsys):
    path = _broken(tmp_path, '<geometry><box size="0.06 1.0 0.06"/></geometry>',
                   '<geometry><mesh filename="meshes/link1.stl"/></geometry>')
    report = check_urdf(path)
    assert report.loadable
    assert _messages(report, "warning") == [
        "link 'link1': visual mesh 'meshes/link1.stl' not found (runs without it; the view "
        "leaves it out; give its folder with --package-dir)"]
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "link1.stl").write_text("solid x\nendsolid x\n")
    assert check_urdf(path).count("warning") == 0  # found in the URDF's own folder now
    assert main(["check", str(path)]) == 0
    capsys.readouterr()


def test_floating_joint_is_an_error(tmp_path):
    path = _broken(tmp_path, '<joint name="joint1" type="revolute">',
                   '<joint name="joint1" type="floating">')
    report = check_urdf(path)
    assert not report.loadable
    errors = _messages(report, "error")
    assert errors == ["joint 'joint1' is floating: a floating-base or mobile robot; fxst drives "
                      "fixed-base arms only"]


def test_mimic_and_unlimited_joints_are_reported(tmp_path):
    path = _broken(tmp_path, '<limit lower="-6.283185307" upper="6.283185307" effort="100" '
                   'velocity="100"/>\n  </joint>\n\n  <link name="link2">',
                   '<limit effort="100" velocity="100"/>\n'
                   '    <mimic joint="joint1" multiplier="-1" offset="0.5"/>\n  </joint>\n\n'
                   '  <link name="link2">')
    report = check_urdf(path)
    assert report.loadable and report.robot.locked_joints == ("joint2",)
    warnings = _messages(report, "warning")
    assert "joint 'joint2' (revolute) has no position limits (lower >= upper): fxst reads it " \
        "as unlimited" in warnings
    assert "yourdfpy: URDFIncompleteError: Tag <limit> of joint is missing attribute 'upper'." \
        in warnings  # yourdfpy's own validation, passed on
    assert any("joint 'joint2' mimics 'joint1' (q = -1 q_m + 0.5)" in m
               for m in _messages(report, "info"))


def test_revolute_joint_without_limit_element_is_refused(tmp_path):
    path = _broken(tmp_path, '<limit lower="-6.283185307" upper="6.283185307" effort="100" '
                   'velocity="100"/>\n  </joint>\n\n  <link name="link2">',
                   '</joint>\n\n  <link name="link2">')
    report = check_urdf(path)
    assert not report.loadable
    errors = _messages(report, "error")
    assert errors[0] == "joint 'joint2' (revolute) has no <limit>: urdfdom, Pinocchio's parser, " \
        "requires one"
    assert any(m.startswith("Pinocchio cannot build it") for m in errors)


@pytest.mark.parametrize("content, needle", [
    (None, "URDF file not found"),
    ("this is not <xml", "is not XML"),
    ('<sdf version="1.6"/>', "its root element is <sdf>, expected <robot>"),
])
def test_not_a_urdf_is_exit_2_one_line(tmp_path, capsys, content, needle):
    path = tmp_path / "arm.urdf"
    if content is not None:
        path.write_text(content)
    with pytest.raises(RobotError, match="not"):
        check_urdf(path)
    assert main(["check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and needle in err and len(err.strip().splitlines()) == 1


def test_import_fxst_does_not_import_yourdfpy():
    code = "import sys, fxst, fxst.robots.urdf_check, fxst.cli; print('yourdfpy' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert proc.stdout.strip() == "False"
