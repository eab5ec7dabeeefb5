"""Any URDF arm: the catalogue by name, URDFs by path, locking, n-DOF defaults, bad input.

The tracking runs are 2 s (FixTC converges in about 0.2 s on the n-DOF defaults, 0.42 s on the
paper's scenario); accuracy is ``max |e|`` over the final 20 % of the run.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pinocchio as pin
import pytest

from fxst import Scenario, load_robot, simulate
from fxst.cli import main
from fxst.plants import perturbation as pert
from fxst.plants.perturbation import PerturbedModel
from fxst.robots.catalog import (
    ERD_ARMS,
    NOT_ARMS,
    catalogue,
    erd_share,
    load,
    load_path,
)
from fxst.robots.dynamics import Dynamics
from fxst.robots.joint_limits import (
    default_reference,
    reference_violations,
    tangent_limits,
    with_sinusoids,
)
from fxst.robots.robot import RobotError, RobotWarning, inspect_urdf
from fxst.scenario import resolve, robot_defaults

TRACKED = ("two_link", "ur5", "panda", "double_pendulum_continuous")
G = 9.81


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# -- URDFs written on the fly ------------------------------------------------------------------

LINKS3 = [  # mass kg, length m, COM along the link m, inertia about the COM (x axis) kg m²
    (4.0, 0.8, 0.35, 0.20),
    (2.5, 0.6, 0.30, 0.08),
    (1.2, 0.4, 0.15, 0.02),
]


def planar_urdf(links=LINKS3, mass_override=None, inertia_override=None, extra="",
                first_joint="revolute", mesh=None) -> str:
    """A planar serial arm like robots/two_link: links along +y, joints about +x, q = 0
    horizontal, gravity -z."""
    parts = ['<?xml version="1.0"?>', '<robot name="planar">', '<link name="base"/>']
    prev, y = "base", 0.0
    for k, (m, length, lc, inertia) in enumerate(links, start=1):
        m = mass_override.get(k, m) if mass_override else m
        ixx = inertia_override.get(k, inertia) if inertia_override else inertia
        jtype = first_joint if k == 1 else "revolute"
        limit = ('<limit lower="-3.14" upper="3.14" effort="1000" velocity="10"/>'
                 if jtype == "revolute" else "")
        parts.append(f'<joint name="j{k}" type="{jtype}"><parent link="{prev}"/>'
                     f'<child link="l{k}"/><origin xyz="0 {y} 0"/><axis xyz="1 0 0"/>'
                     f'{limit}</joint>')
        visual = (f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
                  if mesh and k == 1 else "")
        iyy, izz = (0.0, 0.0) if ixx == 0 else (0.001, inertia)
        parts.append(f'<link name="l{k}"><inertial><origin xyz="0 {lc} 0"/>'
                     f'<mass value="{m}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" '
                     f'iyz="0" izz="{izz}"/></inertial>{visual}</link>')
        prev, y = f"l{k}", length
    parts.append(extra)
    parts.append("</robot>")
    return "\n".join(parts)


def planar_closed_form(q: np.ndarray, links=LINKS3) -> tuple[np.ndarray, np.ndarray]:
    """M and G of a planar serial arm from its kinematics written out by hand.

    COM of link k in the (y, z) plane: ``p_k = Σ_{l<k} L_l u(φ_l) + lc_k u(φ_k)`` with
    ``φ_l = q_1 + … + q_l`` and ``u(φ) = (cos φ, sin φ)``; its Jacobian column ``i ≤ k`` is
    ``Σ_{i≤l<k} L_l u'(φ_l) + lc_k u'(φ_k)``. ``M = Σ_k m_k J_kᵀ J_k + I_k a_k a_kᵀ`` with
    ``a_k = [1 … 1 (k ones), 0 …]``; ``G = Σ_k m_k g J_k[z]ᵀ``.
    """
    n = len(links)
    phi = np.cumsum(q)
    du = np.stack([-np.sin(phi), np.cos(phi)])            # u'(φ_l), (2, n)
    m_mat, g_vec = np.zeros((n, n)), np.zeros(n)
    for k, (m, _, lc, inertia) in enumerate(links):
        jac = np.zeros((2, n))
        for i in range(k + 1):
            jac[:, i] = sum(links[l_][1] * du[:, l_] for l_ in range(i, k)) + lc * du[:, k]
        a = (np.arange(n) <= k).astype(float)
        m_mat += m * jac.T @ jac + inertia * np.outer(a, a)
        g_vec += m * G * jac[1]
    return m_mat, g_vec


@pytest.fixture(scope="module")
def planar3(tmp_path_factory):
    p = tmp_path_factory.mktemp("planar3") / "planar3.urdf"
    p.write_text(planar_urdf())
    return p


# -- the catalogue -----------------------------------------------------------------------------

def test_listing_builds_no_model(monkeypatch, capsys):
    """`fxst robots` and catalogue() read no URDF: they work with Pinocchio's parser broken."""
    def broken(*a, **k):
        raise AssertionError("a model was built")
    monkeypatch.setattr(pin, "buildModelFromUrdf", broken)
    names = [e.name for e in catalogue()]
    for expected in ("two_link", "ur3", "ur5", "ur10", "panda", "kinova", "xarm7", "z1",
                     "so100", "so101", "double_pendulum", "double_pendulum_continuous",
                     "asr_twodof"):
        assert expected in names
    code, out, _ = run_cli(capsys, "robots")
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("panda "))
    assert " 7 " in row and "panda_description/urdf/panda.urdf" in row


@pytest.mark.parametrize("entry", catalogue(), ids=lambda e: e.name)
def test_every_entry_loads_as_listed(entry):
    """The DOF written in the catalogue is the built model's; M(home) is SPD; the default
    reference and x0 sit inside the position and velocity limits."""
    robot = load(entry.name)
    assert robot.nv == entry.dof
    assert not [f for f in robot.model.joints[1:] if "FreeFlyer" in f.shortname()]
    dyn = Dynamics(robot.model)
    assert np.linalg.eigvalsh(dyn.mass_matrix(robot.home)).min() > 0
    d = robot_defaults(robot)
    assert reference_violations(d["reference"], robot.model, 20.0) == []
    lim = tangent_limits(robot.model)
    x0 = np.array(d["x0"])
    assert np.all(x0 >= lim.lower) and np.all(x0 <= lim.upper)
    assert robot.missing_meshes == ()  # example-robot-data's meshes resolve from its share
    if entry.posture:  # the SRDF posture is the reference's centre
        np.testing.assert_allclose([s.offset for s in d["reference"].joints],
                                   pin.difference(robot.model, pin.neutral(robot.model),
                                                  robot.home), atol=1e-12)


def test_erd_share_from_metadata():
    share = erd_share()
    assert share is not None and (share / "example-robot-data" / "robots").is_dir()


def test_panda_fingers_locked_by_name_and_by_path():
    by_name = load("panda")
    assert by_name.nv == 7
    assert set(by_name.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    urdf = erd_share() / "example-robot-data/robots/panda_description/urdf/panda.urdf"
    by_path = load_path(urdf, package_dirs=(str(erd_share()),))
    assert by_path.joint_names == by_name.joint_names
    # the SRDF's 'default' posture is home; the mimic finger follows finger 1 (0.001 m)
    np.testing.assert_allclose(by_name.home, [0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398])
    full = pin.buildModelFromUrdf(str(urdf))
    q_locked = np.array(by_name.q_locked)
    for j in ("panda_finger_joint1", "panda_finger_joint2"):
        assert q_locked[full.joints[full.getJointId(j)].idx_q] == pytest.approx(0.001)


def test_locked_model_is_the_full_model_with_locked_joints_held():
    """buildReducedModel: M of the driven joints equals the full model's block at q_locked."""
    robot = load("panda", joints=("panda_joint2", "panda_joint4", "panda_joint6"))
    assert robot.joint_names == ("panda_joint2", "panda_joint4", "panda_joint6")
    full = pin.buildModelFromUrdf(str(robot.urdf_path))
    q_full = np.array(robot.q_locked)
    rng = np.random.default_rng(3)
    q_red = robot.home + rng.uniform(-0.3, 0.3, 3)
    idx = [full.joints[full.getJointId(j)].idx_q for j in robot.joint_names]
    q_full[idx] = q_red
    m_full = Dynamics(full).mass_matrix(q_full)
    np.testing.assert_allclose(Dynamics(robot.model).mass_matrix(q_red),
                               m_full[np.ix_(idx, idx)], atol=1e-12)
    g_full = Dynamics(full).gravity(q_full)
    np.testing.assert_allclose(Dynamics(robot.model).gravity(q_red), g_full[idx], atol=1e-10)


def test_kinova_srdf_angle_wrapped_into_limits():
    robot = load("kinova")
    assert robot.nq == 9 and robot.nv == 6  # 3 continuous joints
    lim = tangent_limits(robot.model)
    home = pin.difference(robot.model, pin.neutral(robot.model), robot.home)
    # SRDF arm_up gives joint_3 = -1.5707, outside [0.332, 5.952]: wrapped by 2π
    assert home[2] == pytest.approx(-1.5707 + 2 * np.pi)
    assert lim.lower[2] <= home[2] <= lim.upper[2]


def test_gripper_joint_named_like_a_link_is_locked_and_viewable():
    """so100's joint 'gripper' shares its name with a link: reduction and geometry work."""
    robot = load("so100")
    assert robot.locked_joints == ("gripper",) and robot.nv == 5
    coll, vis = robot.geometry_models()
    assert vis.ngeoms > 0 and coll.ngeoms > 0


def test_ur5_geometry_resolves_for_the_viewer():
    robot = load_robot("ur5")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        coll, vis = robot.geometry_models()
    assert vis.ngeoms >= 6 and all(g.meshPath for g in vis.geometryObjects)


# -- tracking on real models -------------------------------------------------------------------

@pytest.fixture(scope="module")
def tracked_runs():
    """FixTC with default gains and the robot's default scenario, 2 s at dt = 1e-4 s."""
    out = {}
    for name in TRACKED:
        robot = load_robot(name)
        out[name] = (robot, simulate(Scenario(robot=name, duration_s=2.0), robot))
    return out


@pytest.mark.parametrize("name", TRACKED)
def test_fixtc_tracks_below_1e6_rad(tracked_runs, name):
    """Reached (pin 4.1, dt = 1e-4 s, 2-s runs): 2.2e-9 rad two_link, 1.7e-9 ur5 and panda,
    2.8e-9 double_pendulum_continuous; converged to 1e-3 rad by 0.42 s (two_link) / 0.22 s."""
    robot, res = tracked_runs[name]
    assert res.ok, res.trajectory.failure
    acc = np.array(res.metrics.accuracy_rad)
    assert acc.shape == (robot.nv,)
    assert acc.max() < 1e-6, acc
    assert max(res.metrics.convergence_time_s) < 1.0


@pytest.mark.parametrize("name", TRACKED)
def test_mass_matrix_spd_and_rnea_inverts_aba_along_the_run(tracked_runs, name):
    """M from unit accelerations of RNEA (not symmetrised) is symmetric, equals CRBA's, and is
    positive definite; rnea(q, v, aba(q, v, τ)) = τ to 1e-9 with the run's torques."""
    robot, res = tracked_runs[name]
    model, data = robot.model, robot.model.createData()
    tr = res.trajectory
    ks = np.linspace(0, len(tr.t) - 1, 25).astype(int)
    nv = robot.nv
    for k in ks:
        q, v, u = tr.q[k], tr.v[k], tr.u[k]
        bias = pin.rnea(model, data, q, np.zeros(nv), np.zeros(nv))
        m_rnea = np.column_stack([pin.rnea(model, data, q, np.zeros(nv), e) - bias
                                  for e in np.eye(nv)])
        np.testing.assert_allclose(m_rnea, m_rnea.T, atol=1e-9)
        np.testing.assert_allclose(Dynamics(model).mass_matrix(q), m_rnea, atol=1e-9)
        assert np.linalg.eigvalsh(m_rnea).min() > 0
        a = pin.aba(model, data, q, v, u)
        np.testing.assert_allclose(pin.rnea(model, data, q, v, a), u,
                                   atol=1e-9 * max(1.0, np.abs(u).max()))


@pytest.mark.parametrize("name", TRACKED)
def test_reference_inside_position_and_velocity_limits(tracked_runs, name):
    robot, res = tracked_runs[name]
    model = robot.model
    tr = res.trajectory
    tol = 1e-12
    assert np.all(tr.q_ref >= model.lowerPositionLimit - tol)
    assert np.all(tr.q_ref <= model.upperPositionLimit + tol)
    assert np.all(np.abs(tr.v_ref) <= model.velocityLimit + tol)
    if name != "two_link":  # the paper's xd = [sin 3t, cos 3t] is not ours to bound
        lim = tangent_limits(model)
        theta = np.array([pin.difference(model, pin.neutral(model), q) for q in tr.q_ref])
        room = np.minimum(theta - lim.lower, lim.upper - theta)
        assert room.min() > 0
        assert np.all(np.abs(tr.v_ref) <= 0.5 * lim.velocity + tol)


def test_continuous_joints_stay_on_the_circle(tracked_runs):
    """nq != nv: q = (cos θ, sin θ) per joint, advanced by pin.integrate, e by pin.difference."""
    robot, res = tracked_runs["double_pendulum_continuous"]
    q = res.trajectory.q.reshape(len(res.trajectory.t), 2, 2)
    np.testing.assert_allclose((q ** 2).sum(axis=2), 1.0, atol=1e-9)
    k = len(res.trajectory.t) // 3
    e = pin.difference(robot.model, res.trajectory.q_ref[k], res.trajectory.q[k])
    np.testing.assert_allclose(res.trajectory.e[k], e, atol=1e-12)


def test_ur5_saturated_run_reports_time_saturated():
    """With --saturate the torque stays inside the URDF's effort limits, and the initial
    transient is spent saturated (FixTC's first torques are far above 150 N·m)."""
    robot = load_robot("ur5")
    res = simulate(Scenario(robot="ur5", duration_s=0.3, saturate=True), robot)
    assert res.ok
    assert np.all(np.abs(res.trajectory.u) <= robot.model.effortLimit + 1e-9)
    sat = np.array(res.metrics.saturated_time_s)
    assert sat.shape == (6,) and sat.max() > 0


# -- the planar 3-link arm: no 2-link assumption left ------------------------------------------

def test_planar3_mass_and_gravity_match_closed_form(planar3):
    robot = load_robot(planar3)
    assert robot.nv == 3 and robot.locked_joints == ()
    dyn = Dynamics(robot.model)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-np.pi, np.pi, (30, 3)):
        m_cf, g_cf = planar_closed_form(q)
        np.testing.assert_allclose(dyn.mass_matrix(q), m_cf, atol=1e-10)
        np.testing.assert_allclose(dyn.gravity(q), g_cf, atol=1e-10)


def test_planar3_fixtc_tracks(planar3):
    robot = load_robot(planar3)
    res = simulate(Scenario(robot=str(planar3), duration_s=1.0), robot)
    assert res.ok and res.trajectory.e.shape[1] == 3
    assert max(res.metrics.accuracy_rad) < 1e-6


# -- n-DOF defaults ---------------------------------------------------------------------------

def test_default_reference_respects_tight_limits():
    """so100: velocity limit 1 rad/s, asymmetric ranges; the reference adapts to both."""
    robot = load("so100")
    ref = default_reference(robot.model, robot.home)
    lim = tangent_limits(robot.model)
    for i, s in enumerate(ref.joints):
        room = min(s.offset - lim.lower[i], lim.upper[i] - s.offset)
        assert 0 < s.amplitude <= 0.5 * room + 1e-12
        assert s.amplitude * s.frequency_rad_s <= 0.5 * lim.velocity[i] + 1e-12
    wide = with_sinusoids(ref, amplitude=(3.0,))
    assert reference_violations(wide, robot.model, 5.0)  # the override is reported


def test_perturbation_presets():
    joints = ("a", "b", "c")
    s = pert.sinusoidal(joints, 0.05)
    assert all(lp.mass.amplitude == 0.05 and lp.inertia.amplitude == 0.05 for lp in s.links)
    c = pert.constant(joints, -0.1)
    assert all(lp.mass(3.0) == pytest.approx(-0.1) for lp in c.links)
    r1, r2, r3 = (pert.seeded_random(joints, 0.05, seed) for seed in (1, 1, 2))
    assert r1 == r2 and r1 != r3
    offsets = np.array([[lp.mass.offset, lp.inertia.offset] for lp in r1.links])
    assert np.all(np.abs(offsets) <= 0.05) and len(np.unique(offsets)) == 6
    assert pert.from_spec("random:5%:1", joints) == r1
    assert pert.from_spec("sinusoidal", joints) == s
    assert pert.from_spec("none", joints).is_zero
    for bad in ("wobbly", "constant", "constant:2", "random:0.1:x", "sinusoidal:1:2:3"):
        with pytest.raises(ValueError):
            pert.from_spec(bad, joints)


def test_random_perturbation_scales_the_plant():
    robot = load("ur5")
    p = pert.seeded_random(robot.joint_names, 0.1, seed=4)
    plant = PerturbedModel(robot.model, p)
    inertials = plant.inertials(0.0)
    for lp in p.links:
        jid = robot.model.getJointId(lp.joint)
        m0 = robot.model.inertias[jid].mass
        assert inertials[lp.joint][0] == pytest.approx(m0 * (1 + lp.mass.offset))


# -- command line: by name, by path, options, config round trip ---------------------------------

def test_run_by_name_with_joints_and_perturbation_reruns_from_config(tmp_path, capsys):
    out = tmp_path / "run"
    code, stdout, err = run_cli(capsys, "run", "--robot", "panda", "--joints",
                              "panda_joint1,panda_joint2,panda_joint4", "--perturbation",
                              "random:10%:3", "--duration", "0.05", "--out", str(out))
    assert code == 0 and "locked at home" in stdout, err
    cfg = json.loads((out / "config.json").read_text())["scenario"]
    assert cfg["joints"] == ["panda_joint1", "panda_joint2", "panda_joint4"]
    assert cfg["perturbation"]["name"] == "random:0.1:3"
    out2 = tmp_path / "rerun"
    assert run_cli(capsys, "run", "--config", str(out), "--out", str(out2))[0] == 0
    with np.load(out / "trajectory.npz") as a, np.load(out2 / "trajectory.npz") as b:
        assert a["q"].shape[1] == 3
        np.testing.assert_array_equal(a["q"], b["q"])


def test_run_by_path_with_package_dir(tmp_path, capsys):
    """A user's URDF whose meshes are package:// URIs resolved by --package-dir."""
    share = erd_share()
    src = share / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    urdf = tmp_path / "my_arm.urdf"
    urdf.write_text(src.read_text())
    robot = load_robot(urdf)
    assert len(robot.missing_meshes) > 0  # no package folder given
    robot = load_robot(urdf, package_dirs=(str(share),))
    assert robot.missing_meshes == ()
    code, stdout, _ = run_cli(capsys, "run", "--robot", str(urdf), "--package-dir", str(share),
                              "--duration", "0.02")
    assert code == 0 and "wrist_3_joint" in stdout


def test_missing_mesh_dynamics_work_viewing_warns(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(planar_urdf(mesh="package://nowhere/meshes/link1.stl"))
    robot = load_robot(urdf)
    assert robot.missing_meshes == ("package://nowhere/meshes/link1.stl",)
    code, _, err = run_cli(capsys, "run", "--robot", str(urdf), "--duration", "0.02")
    assert code == 0
    with pytest.warns(RobotWarning, match="1 mesh file"):
        coll, vis = robot.geometry_models()
    assert vis.ngeoms == 0


def _bad_files(tmp):
    (tmp / "notxml.urdf").write_text("this is not <xml")
    (tmp / "notrobot.urdf").write_text("<html><body/></html>")
    (tmp / "zero_mass.urdf").write_text(planar_urdf(mass_override={3: 0.0},
                                                    inertia_override={3: 0.0}))
    (tmp / "neg_mass.urdf").write_text(planar_urdf(mass_override={2: -1.0}))
    (tmp / "bad_inertia.urdf").write_text(planar_urdf(inertia_override={2: -0.05}))
    (tmp / "triangle.urdf").write_text(planar_urdf(inertia_override={1: 1.0}))
    (tmp / "floating.urdf").write_text(planar_urdf(first_joint="floating"))
    (tmp / "wheels.urdf").write_text(planar_urdf(extra=(
        '<joint name="wheel_left_joint" type="continuous"><parent link="base"/>'
        '<child link="wheel_left"/><axis xyz="0 1 0"/></joint><link name="wheel_left">'
        '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial></link>')))


@pytest.mark.parametrize("argv, needle", [
    (["--robot", "{tmp}/missing.urdf"], "URDF file not found"),
    (["--robot", "{tmp}/notxml.urdf"], "is not XML"),
    (["--robot", "{tmp}/notrobot.urdf"], "expected <robot>"),
    (["--robot", "{tmp}/zero_mass.urdf"], "of mass 0 kg"),
    (["--robot", "{tmp}/neg_mass.urdf"], "has mass -1 kg"),
    (["--robot", "{tmp}/bad_inertia.urdf"], "not positive definite"),
    (["--robot", "{tmp}/triangle.urdf"], "triangle inequality"),
    (["--robot", "{tmp}/floating.urdf"], "floating joint 'j1'"),
    (["--robot", "{tmp}/wheels.urdf"], "wheel joint(s) wheel_left_joint"),
    (["--robot", "anymal"], "floating base"),
    (["--robot", "pandaa"], "did you mean panda"),
    (["--robot", "ur5", "--joints", "elbow"], "joint 'elbow' does not exist"),
    (["--robot", "ur5", "--perturbation", "wobbly"], "unknown perturbation 'wobbly'"),
    (["--robot", "ur5", "--ref-amplitude", "0.1,0.2"], "give 1 or 6"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, argv, needle):
    _bad_files(tmp_path)
    out = tmp_path / "out"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, stdout, err = run_cli(capsys, "run", "--duration", "0.01", "--out", str(out), *argv)
    assert code == 2, (stdout, err)
    assert needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()  # nothing written


def test_refusals_list_the_arms_that_work(tmp_path):
    _bad_files(tmp_path)
    for target in ("anymal", str(tmp_path / "floating.urdf")):
        with pytest.raises(RobotError, match="arms that work: two_link, ur3, ur5"):
            load_robot(target)
    assert set(NOT_ARMS).isdisjoint(e.name for e in ERD_ARMS)


def test_wheels_allowed_when_joints_leave_them_out(tmp_path):
    _bad_files(tmp_path)
    robot = load_robot(tmp_path / "wheels.urdf", joints=("j1", "j2", "j3"))
    assert robot.locked_joints == ("wheel_left_joint",) and robot.nv == 3


def test_inspect_urdf_reads_mimic_joints():
    urdf = erd_share() / "example-robot-data/robots/panda_description/urdf/panda.urdf"
    info = inspect_urdf(urdf, (str(erd_share()),))
    assert info.joint("panda_finger_joint2").mimic == "panda_finger_joint1"
    assert info.missing_meshes == ()


def test_resolve_fills_n_dof_defaults(planar3):
    s = resolve(Scenario(robot=str(planar3))).scenario
    assert len(s.x0) == 3 and s.perturbation.name == "sinusoidal:0.05:1"
    assert s.disturbance.is_zero and s.reference.nv == 3
    np.testing.assert_allclose(np.array(s.x0) - [j.offset for j in s.reference.joints], 0.2)


def test_view_missing_mesh_warning_is_one_line(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(planar_urdf(mesh="package://nowhere/meshes/link1.stl"))
    run = tmp_path / "run"
    assert run_cli(capsys, "run", "--robot", str(urdf), "--duration", "0.05", "--out",
                   str(run))[0] == 0
    code, stdout, err = run_cli(capsys, "view", str(run), "--html", str(tmp_path / "v.html"))
    assert code == 0 and "wrote" in stdout
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fxst view: warning: ")
    assert "1 mesh file(s) not found" in lines[0] and "RobotWarning" not in err


def test_effort_limits_one_reader_three_readings():
    """fxst.robots.robot.effort_limits is the model's limits as they are (a copy); fxst run's
    effort_limits_Nm keeps inf where there is none, the tuner's effort_scales fills it with the
    largest other limit (1 N·m when no joint has one)."""
    import dataclasses

    from fxst.bench.tasks.suite import effort_limits as suite_effort_limits
    from fxst.cli.run import effort_limits_Nm
    from fxst.robots.robot import effort_limits
    from fxst.tune.objective import effort_scales

    base = load_robot("two_link")
    robot = dataclasses.replace(base, model=pin.Model(base.model))
    robot.model.effortLimit = np.array([50.0, np.inf])
    lim = effort_limits(robot)
    assert lim.tolist() == [50.0, np.inf] and suite_effort_limits is effort_limits
    lim[0] = 1.0  # a copy: the model keeps its limits
    assert robot.model.effortLimit.tolist() == [50.0, np.inf]
    assert effort_limits_Nm(robot).tolist() == [50.0, np.inf]
    assert effort_scales(robot).tolist() == [50.0, 50.0]
    robot.model.effortLimit = np.array([np.inf, np.inf])
    assert effort_scales(robot).tolist() == [1.0, 1.0]
    assert base.model.effortLimit.tolist() != [np.inf, np.inf]  # the catalogue's is untouched
