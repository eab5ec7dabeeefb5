"""The plant identified on a real Panda (Gaz et al. 2019) and the plant from a second URDF.

The reference values (tests/data/gaz2019_reference.json) are the authors' own model — their C++
``MassMatrix``, ``CoriolisMatrix``, ``GravityVector``, ``Friction`` — evaluated outside fxst (the
file says how).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from fxst import load_robot
from fxst.bench.tasks.suite import BenchError, load_suite, plan_tasks
from fxst.cli import main
from fxst.errors import ScenarioError
from fxst.plants.identified import (
    GAZ2019_COM_M,
    GAZ2019_INERTIA_KGM2,
    GAZ2019_MASS_KG,
    PANDA_FLANGE_D_M,
    PANDA_MDH,
    gaz2019_friction_Nm,
    identified_panda_urdf,
)
from fxst.plants.joint_friction import JointFriction, friction_from_spec
from fxst.plants.plant_urdf import check_same_tree, load_plant_model, plant_urdf_path
from fxst.scenario import Scenario, resolve
from fxst.simulation import simulate

REFERENCE = json.loads((Path(__file__).parent / "data" / "gaz2019_reference.json").read_text())
HAND_LINKS = ("panda_hand", "panda_leftfinger", "panda_rightfinger")

#: the identified plant (the feasible parameters p̂ in Pinocchio) against the authors' model
#: (their identified dynamic coefficients, from which p̂ was retrieved): the largest differences
#: over 300 random states within the joint limits, |q̇| ≤ 2 rad/s, |q̈| ≤ 5 rad/s², were
#: M 0.048 kg·m², g 0.18 N·m, c 0.35 N·m, M q̈ + c + g 0.44 N·m (docs/plants.md)
TOL_M_KGM2, TOL_G_NM, TOL_C_NM, TOL_TAU_NM = 0.05, 0.2, 0.4, 0.5


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def _craig_fk(q: np.ndarray) -> list[np.ndarray]:
    """The modified-DH (Craig) frames 1..7 and the flange, 4×4, from the paper's table."""
    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x, z):
        t = np.eye(4)
        t[0, 3], t[2, 3] = x, z
        return t

    out, t = [], np.eye(4)
    for (a, alpha, d), qi in zip(PANDA_MDH, q, strict=True):
        t = t @ rot_x(alpha) @ trans(a, 0.0) @ rot_z(qi) @ trans(0.0, d)
        out.append(t)
    out.append(t @ trans(0.0, PANDA_FLANGE_D_M))
    return out


def test_the_papers_link_frames_are_the_urdf_link_frames(panda):
    """Frame i of their modified-DH table is panda_link{i}'s (joint i's) frame of the URDF, and
    their flange is panda_link8: the same forward kinematics at random q, to 1e-12."""
    model = panda.model
    data = model.createData()
    flange = model.getFrameId("panda_link8")
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        craig = _craig_fk(q)
        for i in range(7):
            assert np.abs(data.oMi[i + 1].homogeneous - craig[i]).max() < 1e-12
        assert np.abs(data.oMf[flange].homogeneous - craig[7]).max() < 1e-12
    # a frame off by one joint is told apart
    assert np.abs(data.oMi[3].homogeneous - craig[1]).max() > 1e-2


def test_the_shipped_urdf_carries_the_papers_inertials(panda):
    """robots/panda_identified: links 1..7 have the paper's mass, centre of mass (c1z, not
    identifiable, the URDF's) and inertia, at rpy 0; it is generated from the robot's URDF."""
    path = plant_urdf_path("panda_identified")
    root = ET.parse(path).getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    for i in range(7):
        inertial = links[f"panda_link{i + 1}"].find("inertial")
        assert float(inertial.find("mass").get("value")) == GAZ2019_MASS_KG[i]
        com = [float(x) for x in inertial.find("origin").get("xyz").split()]
        assert com[:2] == list(GAZ2019_COM_M[i][:2])
        if GAZ2019_COM_M[i][2] is not None:
            assert com[2] == GAZ2019_COM_M[i][2]
        assert inertial.find("origin").get("rpy") == "0 0 0"
        el = inertial.find("inertia")
        assert tuple(float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")) \
            == GAZ2019_INERTIA_KGM2[i]
    assert path.read_text() == identified_panda_urdf(panda.urdf_path)
    check_same_tree(panda.urdf_path, path)  # the same tree


def _without_hand(tmp_path: Path) -> Path:
    """The identified URDF with the hand's and fingers' inertials zeroed: the paper's model is
    the arm to the flange."""
    root = ET.parse(plant_urdf_path("panda_identified")).getroot()
    for link in root.findall("link"):
        if link.get("name") in HAND_LINKS:
            inertial = link.find("inertial")
            inertial.find("mass").set("value", "0")
            for key in inertial.find("inertia").attrib:
                inertial.find("inertia").set(key, "0")
    out = tmp_path / "panda_identified_no_hand.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return out


def _terms(model: pin.Model, q, v, a):
    data = model.createData()
    upper = pin.crba(model, data, q)
    mass = np.triu(upper) + np.triu(upper, 1).T
    g = pin.computeGeneralizedGravity(model, data, q)
    c = pin.rnea(model, data, q, v, np.zeros(model.nv)) - g
    return mass, c, g, mass @ a + c + g


def test_the_identified_plant_predicts_the_papers_torques(panda, tmp_path):
    """At each reference state (the first: q = the SRDF's ready pose, q̇ = (0.3, −0.2, 0.4,
    −0.3, 0.5, −0.4, 0.6) rad/s, q̈ = (1, −2, 1.5, −1, 2, −1.5, 3) rad/s²), the plant model
    built from robots/panda_identified (hand removed, their g0 = 9.80665 m/s²) gives their M, c,
    g and M q̈ + c + g within TOL_*; their friction τ_f(q̇) to 1e-12 N·m. The nominal URDF with
    its 0.73-kg hand is outside the tolerance (the check can fail)."""
    model = load_plant_model(panda, str(_without_hand(tmp_path)))
    model.gravity.linear[:] = [0.0, 0.0, -REFERENCE["gravity_m_s2"]]
    friction = friction_from_spec("gaz2019", model)
    assert friction is not None
    with_hand = pin.Model(panda.model)
    with_hand.gravity.linear[:] = model.gravity.linear
    worst_with_hand = 0.0
    for st in REFERENCE["states"]:
        q, v, a = (np.array(st[k]) for k in ("q_rad", "v_rad_s", "a_rad_s2"))
        mass, c, g, tau = _terms(model, q, v, a)
        assert np.abs(mass - np.array(st["M_kgm2"])).max() < TOL_M_KGM2
        assert np.abs(g - np.array(st["g_Nm"])).max() < TOL_G_NM
        assert np.abs(c - np.array(st["c_Nm"])).max() < TOL_C_NM
        tau_f = -friction.torque(v[:, None])[:, 0]  # fxst's: the torque friction applies
        assert np.abs(tau_f - np.array(st["tau_f_Nm"])).max() < 1e-12
        their = np.array(st["tau_Nm"])
        assert np.abs(tau + tau_f - their).max() < TOL_TAU_NM
        worst_with_hand = max(worst_with_hand,
                              float(np.abs(_terms(with_hand, q, v, a)[3] + tau_f - their).max()))
    assert worst_with_hand > 3 * TOL_TAU_NM


def test_gaz2019_friction_is_their_law_with_fxsts_sign(panda):
    """τ_f = −(φ1/(1+e^(−φ2(q̇+φ3))) − φ1/(1+e^(−φ2 φ3))) per joint; zero at rest; ×K scales
    it; it survives to_dict; refused on an arm of another joint count and by MuJoCo's native
    integrator."""
    fr = friction_from_spec("gaz2019", panda.model)
    assert fr is not None and fr.has_sigmoid and not fr.is_zero
    v = np.array([[-1.0, -0.02, 0.0, 0.01, 0.3, 2.0, -3.0]]).T
    want = [-gaz2019_friction_Nm(float(v[j, 0]), j) for j in range(7)]
    np.testing.assert_allclose(fr.torque(v)[:, 0], want, rtol=1e-13, atol=1e-15)
    assert np.all(fr.torque(np.zeros((7, 1))) == 0.0)
    np.testing.assert_allclose(friction_from_spec("gaz2019*2", panda.model).torque(v),
                               2 * fr.torque(v), rtol=1e-15)
    assert JointFriction.from_dict(fr.to_dict()) == fr
    fast = fr.torque(np.full((7, 1), -1e4))  # exp(−φ2 q̇) would overflow: the tanh form does not
    assert np.all(np.isfinite(fast)) and np.all(fast > 0.0)
    with pytest.raises(ScenarioError, match="7 joints; this robot has 2"):
        friction_from_spec("gaz2019", load_robot("two_link").model)
    with pytest.raises(ScenarioError, match="sigmoid"):
        resolve(Scenario(robot="panda", friction="gaz2019", plant="mujoco-native"), panda)


def _edited(panda, tmp_path: Path, edit) -> Path:
    root = ET.parse(panda.urdf_path).getroot()
    edit({j.get("name"): j for j in root.findall("joint")}, root)
    out = tmp_path / "edited.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return out


def test_a_urdf_with_another_joint_is_refused(panda, tmp_path, capsys):
    """The first mismatch is named: an origin 1 mm off, another axis, a renamed joint, another
    parent; `fxst run --plant-urdf` says it in one line, exit 2."""
    def shift(js, _):
        js["panda_joint4"].find("origin").set("xyz", "0.0835 0 0")

    def axis(js, _):
        js["panda_joint6"].find("axis").set("xyz", "0 0 -1")

    def rename(js, _):
        js["panda_joint2"].set("name", "panda_joint2b")

    def reparent(js, _):
        js["panda_joint3"].find("parent").set("link", "panda_link1")

    for edit, words in ((shift, "'panda_joint4': origin xyz differs"),
                        (axis, "'panda_joint6' has axis"),
                        (rename, "no joint 'panda_joint2'"),
                        (reparent, "'panda_joint3' has parent link 'panda_link1'")):
        path = _edited(panda, tmp_path, edit)
        with pytest.raises(ScenarioError, match=words):
            load_plant_model(panda, str(path))
    # within the tolerance (1e-6 m) passes
    ok = _edited(panda, tmp_path, lambda js, _: js["panda_joint4"].find("origin").set(
        "xyz", "0.0825000001 0 0"))
    assert load_plant_model(panda, str(ok)).nv == 7
    bad = _edited(panda, tmp_path, shift)
    code = main(["run", "--robot", "panda", "--duration", "0.01", "--dt", "1e-3",
                 "--plant-urdf", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and "panda_joint4" in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not (tmp_path / "run").exists()
    code = main(["run", "--robot", "panda", "--plant-urdf", "no_such_plant"])
    err = capsys.readouterr().err
    assert code == 2 and "panda_identified" in err


def test_plant_urdf_equal_to_the_robots_is_the_nominal_run_bit_for_bit(panda, tmp_path,
                                                                         capsys):
    """`fxst run --plant-urdf <the robot's own URDF>` writes the same trajectory, bit for bit,
    as the run without it; the config records the path."""
    argv = ["run", "--robot", "panda", "--duration", "0.04", "--dt", "4e-4", "--saturate"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert main([*argv, "--plant-urdf", str(panda.urdf_path), "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    with np.load(tmp_path / "a" / "trajectory.npz") as za, \
            np.load(tmp_path / "b" / "trajectory.npz") as zb:
        assert za.files == zb.files
        for k in za.files:
            assert np.array_equal(za[k], zb[k]), k
    config = json.loads((tmp_path / "b" / "config.json").read_text())
    assert config["scenario"]["plant_urdf"] == str(panda.urdf_path)


def test_the_identified_plant_is_another_plant(panda, monkeypatch):
    """With the identified friction the run differs from the nominal one; the plant's model
    comes from the second file."""
    base = Scenario(robot="panda", duration_s=0.02, dt_s=4e-4, saturate=True,
                    perturbation=None)
    nominal = simulate(base, panda)
    ident = simulate(base.replace(plant_urdf="panda_identified", friction="gaz2019"), panda)
    assert nominal.ok and ident.ok
    assert np.abs(nominal.trajectory.q - ident.trajectory.q).max() > 1e-9
    run = resolve(base.replace(plant_urdf="panda_identified"), panda)
    assert run.plant_model is not None and run.plant_base_model is run.plant_model
    assert run.scenario.plant_urdf == "panda_identified"  # a shipped name stays a name
    shipped = plant_urdf_path("panda_identified")
    monkeypatch.chdir(shipped.parent)
    run = resolve(base.replace(plant_urdf=f"./{shipped.name}"), panda)
    assert run.scenario.plant_urdf == str(shipped)  # a path made absolute: config.json reruns


def test_the_identified_condition_is_panda_only_and_full_mode_only(tmp_path):
    suite = load_suite()
    full, _ = plan_tasks(suite, quick=False)
    quick, _ = plan_tasks(suite, quick=True)
    ids = [t.task_id for t in full if t.condition == "identified"]
    assert ids == ["panda/identified"]
    assert not [t for t in quick if t.condition == "identified"]
    cond = suite.condition("identified")
    assert cond.robots == ("panda",) and not cond.quick
    text = (Path(__file__).parents[1] / "fxst" / "bench" / "tasks" / "suite.toml").read_text()
    bad = tmp_path / "suite.toml"
    bad.write_text(text.replace('robots = ["panda"]', 'robots = ["pand"]'))
    with pytest.raises(BenchError, match="'pand', not a suite robot"):
        load_suite(bad)
    other = tmp_path / "other.toml"
    other.write_text(text.replace('robots = ["panda"]', 'robots = ["panda", "ur5"]'))
    assert load_suite(other).hash != suite.hash


def test_the_suite_hash_covers_the_plant_urdf_file(tmp_path):
    """The same suite file naming the same plant path hashes differently once the plant file
    is edited (link 7 heavier), and the same again once it is restored."""
    text = (Path(__file__).parents[1] / "fxst" / "bench" / "tasks" / "suite.toml").read_text()
    shipped = plant_urdf_path("panda_identified").read_text()
    plant = tmp_path / "plant.urdf"
    suite = tmp_path / "suite.toml"
    suite.write_text(text.replace('plant_urdf = "panda_identified"', f'plant_urdf = "{plant}"'))
    plant.write_text(shipped)
    before = load_suite(suite).hash
    edited = shipped.replace('<mass value="0.735522" />', '<mass value="0.8" />')
    assert edited != shipped
    plant.write_text(edited)
    assert load_suite(suite).hash != before
    plant.write_text(shipped)
    assert load_suite(suite).hash == before


def test_mujoco_takes_the_second_urdfs_inertials(panda):
    """--plant mujoco with --plant-urdf the robot's own file is the plain MuJoCo run bit for
    bit; with panda_identified and its friction it is another run."""
    pytest.importorskip("mujoco")
    base = Scenario(robot="panda", duration_s=0.02, dt_s=4e-4, saturate=True, plant="mujoco")
    plain = simulate(base, panda).trajectory
    own = simulate(base.replace(plant_urdf=str(panda.urdf_path)), panda).trajectory
    for k in plain.ARRAYS:
        assert np.array_equal(getattr(plain, k), getattr(own, k)), k
    ident = simulate(base.replace(plant_urdf="panda_identified", friction="gaz2019"),
                     panda).trajectory
    assert np.abs(ident.q - plain.q).max() > 1e-6
