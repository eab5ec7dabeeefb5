"""Plant parts the nominal model does not know: joint friction, armature, payload, actuator
delay and lag (each against a closed form or a hand-built model)."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from fxst import load_robot
from fxst.errors import ScenarioError
from fxst.plants.actuator import FirstOrderLag, TransportDelay
from fxst.plants.joint_friction import (
    JointFriction,
    armature_from_spec,
    check_rk4_step,
    friction_from_spec,
    friction_rate_s_inv,
    with_armature,
)
from fxst.plants.payload import Payload, PayloadModel, end_effector_frame, payload_from_spec

ONE_JOINT_URDF = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="rotor">
    <inertial>
      <origin xyz="0 0 0.1"/><mass value="2.0"/>
      <inertia ixx="0.25" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="{izz}"/>
    </inertial>
  </link>
</robot>
"""


def _rk4(f, x, dt, n):
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_viscous_friction_decays_as_the_closed_form(tmp_path):
    """A free vertical-axis joint (gravity along the axis: no torque) with viscous friction only:
    v(t) = v0 exp(−b t / I), I the rotor's izz (its COM is on the axis)."""
    izz, b, v0 = 0.4, 0.8, 3.0
    path = tmp_path / "spinner.urdf"
    path.write_text(ONE_JOINT_URDF.format(izz=izz))
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    fr = JointFriction.of(b, 0.0, model.nv)
    q = pin.neutral(model)  # continuous joint: (cos, sin); v is the angle rate

    def f(x):
        return pin.aba(model, data, q, x, fr.torque(x[:, None])[:, 0])

    dt, n = 1e-3, 1000
    v1 = _rk4(f, np.array([v0]), dt, n)
    assert v1[0] == pytest.approx(v0 * np.exp(-b * dt * n / izz), rel=1e-10)
    assert v1[0] < 0.2 * v0  # it did decay (b t / I = 2)


def test_coulomb_friction_is_smooth_and_bounded():
    fr = JointFriction.of(0.0, (1.0, 2.0), 2, v_smooth_rad_s=0.1)
    v = np.array([[10.0, -0.1, 0.0], [-10.0, 0.1, 0.0]])
    tau = fr.torque(v)
    assert tau[:, 0] == pytest.approx([-1.0, 2.0], abs=1e-12)
    assert tau[:, 1] == pytest.approx([np.tanh(1.0), -2 * np.tanh(1.0)])
    assert np.all(tau[:, 2] == 0.0)


def test_friction_specs(two_link):
    xarm = load_robot("xarm7").model
    fr = friction_from_spec("urdf", xarm)
    assert fr.viscous_Nms_rad == (10.0, 10.0, 5.0, 5.0, 5.0, 2.0, 2.0)
    assert fr.coulomb_Nm == (1.0,) * 7
    assert friction_from_spec("urdf*2", xarm).viscous_Nms_rad[0] == 20.0
    assert friction_from_spec("urdf×5", xarm).coulomb_Nm[6] == 5.0
    assert friction_from_spec("none", xarm) is None
    two = friction_from_spec("0.5/1.5,0.1*2", two_link.model)
    assert two.viscous_Nms_rad == (1.0, 3.0) and two.coulomb_Nm == (0.2, 0.2)
    for bad in ("-1,0", "1,-0.5", "urdf*-2", "1/2/3,0", "abc", "1,x", "urdf*k"):
        with pytest.raises(ScenarioError):
            friction_from_spec(bad, two_link.model)


def test_armature_adds_to_the_mass_matrix_diagonal(two_link):
    """ABA of the model with armature solves (M + diag(a)) a = τ − nle; CRBA includes it; the
    nominal model is unchanged."""
    arm = np.array([0.3, 0.7])
    plant = with_armature(two_link.model, arm)
    assert np.all(two_link.model.armature == 0.0)
    rng = np.random.default_rng(1)
    d0, d1 = two_link.model.createData(), plant.createData()
    for _ in range(5):
        q, v, tau = rng.normal(size=(3, 2))
        m0 = pin.crba(two_link.model, d0, q)
        m0 = np.triu(m0) + np.triu(m0, 1).T
        nle = pin.nonLinearEffects(two_link.model, d0, q, v)
        expected = np.linalg.solve(m0 + np.diag(arm), tau - nle)
        assert pin.aba(plant, d1, q, v, tau) == pytest.approx(expected, rel=1e-12, abs=1e-12)
        m1 = pin.crba(plant, d1, q)
        assert np.triu(m1) == pytest.approx(np.triu(m0 + np.diag(arm)), abs=1e-12)
    assert armature_from_spec("0.1/0.2", 2).tolist() == [0.1, 0.2]
    assert armature_from_spec("none", 2) is None
    for bad in ("-0.1", "1/2/3", "a"):
        with pytest.raises(ScenarioError):
            armature_from_spec(bad, 2)


def _urdf_with_payload(src, dst, frame, mass, offset, inertia):
    tree = ET.parse(src)
    root = tree.getroot()
    link = ET.SubElement(root, "link", name="payload_by_hand")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(map(str, offset)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=str(mass))
    i = np.asarray(inertia).reshape(3, 3)
    ET.SubElement(inertial, "inertia", ixx=str(i[0, 0]), ixy=str(i[0, 1]), ixz=str(i[0, 2]),
                  iyy=str(i[1, 1]), iyz=str(i[1, 2]), izz=str(i[2, 2]))
    joint = ET.SubElement(root, "joint", name="payload_by_hand_joint", type="fixed")
    ET.SubElement(joint, "parent", link=frame)
    ET.SubElement(joint, "child", link="payload_by_hand")
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
    tree.write(dst)


@pytest.mark.parametrize("robot_name", ["two_link", "ur5"])
def test_payload_equals_the_mass_added_to_the_urdf_by_hand(tmp_path, robot_name):
    robot = load_robot(robot_name)
    nominal = pin.buildModelFromUrdf(str(robot.urdf_path))
    frame = end_effector_frame(nominal)
    assert frame == {"two_link": "tool", "ur5": "tool0"}[robot_name]
    offset = (0.03, -0.02, 0.05)
    inertia = np.array([[0.02, 0.001, 0.0], [0.001, 0.03, -0.002], [0.0, -0.002, 0.01]])
    payload = Payload(1.5, None, offset, tuple(inertia.ravel()))
    plant = payload.applied(nominal)
    by_hand_path = tmp_path / f"{robot_name}_payload.urdf"
    _urdf_with_payload(robot.urdf_path, by_hand_path, frame, 1.5, offset, inertia)
    by_hand = pin.buildModelFromUrdf(str(by_hand_path))
    assert by_hand.nv == plant.nv
    dp, dh, dn = plant.createData(), by_hand.createData(), nominal.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = pin.randomConfiguration(nominal, -np.pi * np.ones(nominal.nq),
                                    np.pi * np.ones(nominal.nq))
        v, tau = rng.normal(size=(2, nominal.nv))
        pairs = [(pin.crba(plant, dp, q), pin.crba(by_hand, dh, q)),
                 (pin.computeGeneralizedGravity(plant, dp, q),
                  pin.computeGeneralizedGravity(by_hand, dh, q)),
                 (pin.aba(plant, dp, q, v, tau), pin.aba(by_hand, dh, q, v, tau))]
        for got, want in pairs:
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        # and the payload does change the dynamics
        assert not np.allclose(pin.computeGeneralizedGravity(nominal, dn, q),
                               pin.computeGeneralizedGravity(plant, dp, q), rtol=1e-3)


def test_payload_schedule_and_errors(two_link, tmp_path):
    step = Payload(2.0, t0_s=0.5)
    assert step.fraction(np.array([0.0, 0.49, 0.5, 3.0])).tolist() == [0, 0, 1, 1]
    ramp = Payload(2.0, t0_s=1.0, t1_s=3.0)
    assert ramp.fraction(np.array([0.5, 2.0, 4.0])).tolist() == [0.0, 0.5, 1.0]
    model = pin.Model(two_link.model)
    pm = PayloadModel(model, ramp)
    jid = pm.joint_id
    m0 = two_link.model.inertias[jid].mass
    assert pm.at(2.0).inertias[jid].mass == pytest.approx(m0 + 1.0)
    assert pm.at(0.0).inertias[jid].mass == pytest.approx(m0)
    assert payload_from_spec("1.5@tool") == Payload(1.5, "tool")
    assert payload_from_spec("0") is None
    for bad in ("-1", "abc", "1@"):
        with pytest.raises(ScenarioError):
            payload_from_spec(bad)
    with pytest.raises(ScenarioError, match="not a frame"):
        Payload(1.0, "no_such_frame").applied(two_link.model)
    with pytest.raises(ScenarioError, match="ramp"):
        Payload(1.0, t0_s=2.0, t1_s=1.0)
    branching = tmp_path / "branching.urdf"
    branching.write_text(
        '<robot name="y"><link name="base"/>'
        + "".join(f'<joint name="j{i}" type="revolute"><parent link="base"/><child link="l{i}"/>'
                  f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                  f'</joint><link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" '
                  f'ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
                  for i in (1, 2))
        + "</robot>")
    with pytest.raises(ScenarioError, match="no single end-effector"):
        Payload(1.0).applied(pin.buildModelFromUrdf(str(branching)))


def test_delay_shifts_the_applied_torque_by_exactly_k_ticks():
    rng = np.random.default_rng(3)
    u = rng.normal(size=(40, 2, 3))  # 40 ticks of a (nv=2, N=3) command
    for k in (0, 1, 3):
        delay = TransportDelay(k)
        delay.reset(2, 3, 1e-3)
        applied = np.array([delay(i, u[i]) for i in range(len(u))])
        assert np.array_equal(applied[k:], u[:len(u) - k])
        assert np.array_equal(applied[:k], np.repeat(u[:1], k, axis=0))  # held first command
    for bad in (-1, 1.5, True):
        with pytest.raises(ScenarioError):
            TransportDelay(bad)


def test_lag_step_response_matches_the_closed_form():
    """A unit step from rest: τ(t_k) = 1 − exp(−2π f t_k) at the ticks; the torque held over a
    period is the closed form's mean over it."""
    f, tc = 20.0, 1e-3
    w = 2 * np.pi * f
    lag = FirstOrderLag(f)
    lag.reset(2, 1, tc, y0=np.zeros((2, 1)))
    for k in range(100):
        tk = k * tc
        assert lag.state[:, 0] == pytest.approx([1 - np.exp(-w * tk)] * 2, abs=1e-14)
        held = lag(k, np.ones((2, 1)))
        mean = 1 - (np.exp(-w * tk) - np.exp(-w * (tk + tc))) / (w * tc)
        assert held[:, 0] == pytest.approx([mean] * 2, abs=1e-14)
    assert 0.99 < lag.state[0, 0] < 1.0
    fast = FirstOrderLag(1e9)
    fast.reset(1, 1, tc, y0=np.zeros((1, 1)))
    assert fast(0, np.full((1, 1), 2.0))[0, 0] == pytest.approx(2.0, rel=1e-5)  # f → ∞
    for bad in (0.0, -5.0, float("nan")):
        with pytest.raises(ScenarioError):
            FirstOrderLag(bad)


def test_stiff_friction_is_refused_for_rk4():
    """xarm7's URDF friction (1 N·m Coulomb on a 1.4e-4 kg·m² wrist) at v_s = 0.05 rad/s is a
    1.5e5 1/s damper near v = 0: RK4 at dt = 1e-4 s would diverge, 1e-6 s is fine."""
    robot = load_robot("xarm7")
    fr = friction_from_spec("urdf", robot.model)
    with pytest.raises(ScenarioError, match="too stiff for RK4"):
        check_rk4_step(robot.model, robot.home, fr, 1e-4, "xarm7")
    rate = check_rk4_step(robot.model, robot.home, fr, 1e-6, "xarm7")
    assert 1e5 < rate < 1e6
    # the same model with armature (rotor inertia) is far less stiff
    heavy = with_armature(robot.model, 0.05)
    assert friction_rate_s_inv(heavy, robot.home, fr) < rate / 100


def test_payload_composes_with_a_perturbation(two_link):
    """The payload joint's body is the perturbed link plus σ(t) · payload, at every time."""
    from fxst.plants.payload import ScheduledInertials
    from fxst.plants.perturbation import PerturbedModel, table1

    pert = table1()
    payload = Payload(2.0, "tool", (0.0, 0.1, 0.0), t0_s=0.0, t1_s=1.0)
    sched = ScheduledInertials(two_link.model, pert, payload)
    links = PerturbedModel(two_link.model, pert)
    t = np.array([0.0, 0.5, 2.0])
    sched.precompute(t)
    jid, full = payload.joint_inertia(two_link.model)
    for i, ti in enumerate(t):
        got = sched.at_index(i).inertias[jid]
        s = min(ti, 1.0)
        want = links.at(ti).inertias[jid] + pin.Inertia(s * full.mass, full.lever,
                                                        s * full.inertia)
        assert np.allclose(got.toDynamicParameters(), want.toDynamicParameters(), atol=1e-14)
        other = 1 if jid == 2 else 2
        assert np.allclose(sched.model.inertias[other].toDynamicParameters(),
                           links.model.inertias[other].toDynamicParameters(), atol=1e-14)
    assert sched.at(0.5).inertias[jid].mass == pytest.approx(
        links.at(0.5).inertias[jid].mass + 1.0)


def test_a_nominal_model_that_knows_the_friction(two_link):
    from fxst.plants.joint_friction import NominalWithFriction
    from fxst.robots.dynamics import Dynamics

    fr = JointFriction.of((0.5, 0.2), (1.0, 0.3), 2)
    plain = Dynamics(two_link.model)
    nominal = NominalWithFriction(plain, fr)
    rng = np.random.default_rng(5)
    q, v, a = rng.normal(size=(3, 2, 4))
    u = nominal.rnea(q, v, a)
    assert np.allclose(u - plain.rnea(q, v, a), -fr.torque(v), atol=1e-12)
    assert np.allclose(nominal.aba(q, v, u), a, atol=1e-10)  # its own inverse
    assert np.array_equal(nominal.gravity(q[:, 0]), plain.gravity(q[:, 0]))
    assert nominal.nv == 2


class OpenLoop:
    """A torque that depends on the tick alone: u_k = sin(k / 3) · (1, 2) N·m."""

    name = "open_loop"

    def reset(self, nominal, q, v, e, de):
        self.k = 0
        return np.zeros((0, v.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        from fxst.controllers import ControlOutput

        u = np.sin(self.k / 3.0) * np.array([[1.0], [2.0]]) * np.ones((1, v.shape[1]))
        self.k += 1
        return ControlOutput(u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


def test_delay_in_the_loop_shifts_the_applied_torque_by_k_ticks():
    from fxst import Scenario
    from fxst.engine import run_batch
    from fxst.scenario import resolve

    base = Scenario(duration_s=0.01, control_period_s=1e-3)
    u = {k: run_batch(resolve(base.replace(actuator_delay_ticks=k)), controller=OpenLoop(),
                      record_every=1).arrays["u"][:, :, 0] for k in (0, 3)}
    assert np.array_equal(u[3][3:], u[0][:-3])
    assert np.array_equal(u[3][:3], np.repeat(u[0][:1], 3, axis=0))
    lag = run_batch(resolve(base.replace(actuator_bandwidth_hz=50.0)), controller=OpenLoop(),
                    record_every=1).arrays["u"][:, :, 0]
    assert not np.allclose(lag, u[0]) and np.abs(lag).max() < np.abs(u[0]).max()


def test_plant_parts_in_a_batch_equal_single_runs(two_link):
    """Friction, armature and a ramped payload (with Table 1's perturbation): a 3-column batch
    (pool backend) and each column alone (the single-run path) agree."""
    from fxst import Scenario, simulate
    from fxst.sweep.batch import simulate_batch

    base = Scenario(duration_s=0.05, friction="0.5,0.3", armature="0.05/0.02",
                    payload=Payload(1.0, "tool", t0_s=0.0, t1_s=0.03))
    scs = [base.replace(x0=(1.5 + 0.1 * i, 0.2)) for i in range(3)]
    batch = simulate_batch(scs, two_link)
    for i, sc in enumerate(scs):
        single = simulate(sc, two_link)
        np.testing.assert_allclose(single.metrics.iae_rad_s, batch.metrics[i].iae_rad_s,
                                   rtol=1e-10)
    plain = simulate(scs[0].replace(friction="none", armature="none", payload=None), two_link)
    assert not np.allclose(plain.metrics.iae_rad_s, batch.metrics[0].iae_rad_s, rtol=1e-6)


def test_scenario_plant_fields_round_trip_and_bad_values(two_link, monkeypatch):
    from fxst import Scenario
    from fxst.errors import MissingExtraError
    from fxst.scenario import resolve

    s = Scenario(friction="urdf*2", armature="0.1", payload=Payload(0.5, "tool", (0, 0.1, 0)),
                 actuator_delay_ticks=2, actuator_bandwidth_hz=40.0, plant="mujoco",
                 nominal_friction=False)
    assert Scenario.from_dict(s.to_dict()) == s
    assert Scenario.from_dict({k: v for k, v in Scenario().to_dict().items()
                               if k not in ("friction", "payload", "plant")}) == Scenario()
    bad = {"friction": "-1,0", "armature": "-0.1", "payload": Payload(1.0, "nowhere"),
           "actuator_delay_ticks": -1, "actuator_bandwidth_hz": 0.0, "plant": "bullet",
           "nominal_friction": True}
    for key, value in bad.items():
        with pytest.raises(ScenarioError):
            resolve(Scenario(duration_s=0.01, **{key: value}), two_link)
    with pytest.raises(ScenarioError):
        Payload(-1.0)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(MissingExtraError, match=r"fxst\[mujoco\]"):
        resolve(Scenario(duration_s=0.01, plant="mujoco"), two_link)


@pytest.mark.parametrize("argv, needle", [
    (["--payload", "-1"], "payload mass"),
    (["--payload", "1@nowhere"], "not a frame"),
    (["--friction=-1,0"], "viscous friction"),
    (["--delay", "-2"], "actuator delay"),
    (["--actuator-bandwidth", "0"], "actuator bandwidth"),
    (["--robot", "finger_edu", "--plant", "mujoco"], "MuJoCo cannot compile"),
])
def test_cli_bad_plant_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, argv, needle):
    from fxst.cli import main

    out = tmp_path / "run"
    assert main(["run", "--duration", "0.01", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()


def test_cli_plant_options_are_saved_and_rerun(tmp_path, capsys):
    import json

    from fxst.cli import main

    out = tmp_path / "run"
    assert main(["run", "--duration", "0.02", "--friction", "0.5,0.2", "--payload", "1@tool",
                 "--delay", "1", "--actuator-bandwidth", "100", "--armature", "0.01",
                 "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    cfg = cfg.get("scenario", cfg)
    assert (cfg["friction"], cfg["payload"]["mass_kg"], cfg["payload"]["frame"],
            cfg["actuator_delay_ticks"], cfg["actuator_bandwidth_hz"], cfg["armature"]) == (
        "0.5,0.2", 1.0, "tool", 1, 100.0, "0.01")
    first = json.loads((out / "metrics.json").read_text())
    assert main(["run", "--config", str(out / "config.json"), "--out", str(tmp_path / "again")]
                ) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())
    for d in (first, again):
        d.pop("wall_time_s", None)
    assert again == first


def test_sweep_plant_axes_expand_into_scenarios():
    import math

    from fxst.errors import SweepError
    from fxst.sweep.spec import SweepSpec, plan

    assert "payload" not in SweepSpec().to_dict()  # older sweeps keep their canonical form
    spec = SweepSpec.from_dict({"duration": 0.01, "payload": [0, 0.5, 2],
                                "actuator_delay": [0, 3], "actuator_bandwidth": [math.inf, 40],
                                "friction": ["none", "0.5,0.1"]})
    assert SweepSpec.from_dict(spec.to_dict()) == spec
    p = plan(spec)
    assert len(p.runs) == 3 * 2 * 2 * 2
    got = {(r.scenario.payload.mass_kg if r.scenario.payload else 0.0,
            r.scenario.actuator_delay_ticks, r.scenario.actuator_bandwidth_hz,
            r.scenario.friction) for r in p.runs}
    assert (2.0, 3, 40.0, "0.5,0.1") in got and (0.0, 0, None, "none") in got
    assert len(p.chunks) == len(p.runs)  # each combination is its own batch
    for bad in ({"payload": [-1]}, {"actuator_delay": [1.5]}, {"actuator_bandwidth": [-3]},
                {"plant": ["bullet"]}, {"friction": ["-1,0"]}):
        with pytest.raises(SweepError):
            plan(SweepSpec.from_dict({"duration": 0.01, **bad}))


def test_plants_study_quick(tmp_path):
    """A small plants study: a row per case, the MuJoCo (RK4) plant reproducing the nominal
    plant's numbers, a payload changing them, a table and a figure."""
    from fxst.reproduce.plants_study import plants_figure, plants_section, plants_study

    nums = plants_study(robots=("two_link",), controllers=("fixtc", "pid"), duration_s=0.1,
                        quick=True, workers=1)
    rows = nums["robots"]["two_link"]
    assert list(rows) == ["nominal plant", "friction 1,1", "payload 1 kg", "delay 2 ticks",
                          "lag 50 Hz", "MuJoCo (RK4)"]
    for c in ("fixtc", "pid"):
        base, mj = rows["nominal plant"][c], rows["MuJoCo (RK4)"][c]
        assert base["ok"] and mj["ok"]
        assert mj["accuracy_rad"] == pytest.approx(base["accuracy_rad"], rel=1e-6)
        assert rows["payload 1 kg"][c]["accuracy_rad"] != pytest.approx(base["accuracy_rad"],
                                                                         rel=1e-6)
    text = "\n".join(plants_section(nums))
    assert "| two_link | payload 1 kg |" in text and text.count("\n| two_link |") == 6
    png = plants_figure(nums, tmp_path / "plants.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_nominal_friction_lets_computed_torque_cancel_it():
    """CTC has nothing that rejects an unmodelled friction: its error grows; told of the
    friction (--nominal-friction), it is back at its nominal-plant error."""
    from fxst import Scenario, simulate

    base = Scenario(controller="ctc", duration_s=1.0)
    acc = {k: max(simulate(base.replace(**ch)).metrics.accuracy_rad) for k, ch in {
        "none": {}, "friction": {"friction": "5,5"},
        "known": {"friction": "5,5", "nominal_friction": True}}.items()}
    assert acc["friction"] > 10 * acc["none"]
    assert acc["known"] == pytest.approx(acc["none"], rel=0.05)


def test_torque_noise_statistics_match_the_setting():
    """The applied − command of a constant command: multiplicative noise has std σ_m |τ|,
    additive std σ_a, both zero-mean, independent per joint and tick, shared by the columns."""
    from fxst.plants.actuator import TorqueNoise, TorqueNoiseStage

    n_ticks, tau = 20000, np.array([[10.0, 10.0], [-4.0, -4.0]])
    for sm, sa in ((0.05, 0.0), (0.0, 0.3), (0.1, 0.2)):
        stage = TorqueNoiseStage(TorqueNoise(sm, sa, seed=3))
        stage.reset(2, 2, 1e-3)
        d = np.stack([stage(k, tau) - tau for k in range(n_ticks)])  # (K, nv, N)
        assert np.array_equal(d[:, :, 0], d[:, :, 1])  # one draw per tick, shared by columns
        want = np.sqrt((sm * np.abs(tau[:, 0])) ** 2 + sa ** 2)
        np.testing.assert_allclose(d[:, :, 0].std(axis=0), want, rtol=0.03)
        assert np.all(np.abs(d[:, :, 0].mean(axis=0)) < 4 * want / np.sqrt(n_ticks))
        assert abs(np.corrcoef(d[1:, 0, 0], d[:-1, 0, 0])[0, 1]) < 0.03  # white in time
        assert abs(np.corrcoef(d[:, 0, 0], d[:, 1, 0])[0, 1]) < 0.03  # independent joints
    assert TorqueNoise().is_zero and not TorqueNoise(additive_Nm=1.0).is_zero


def test_torque_noise_is_deterministic_and_equal_alone_or_in_a_batch(two_link):
    from fxst import Scenario, simulate
    from fxst.engine import run_batch
    from fxst.plants.actuator import TorqueNoise
    from fxst.scenario import resolve
    from fxst.sweep.batch import simulate_batch

    noise = TorqueNoise(0.05, 5.0, seed=7)
    base = Scenario(duration_s=0.05, torque_noise=noise)
    scs = [base.replace(x0=(1.5 + 0.1 * i, 0.2)) for i in range(3)]
    batch = simulate_batch(scs, two_link)
    for i, sc in enumerate(scs):
        single = simulate(sc, two_link)
        assert np.array_equal(single.metrics.iae_rad_s, batch.metrics[i].iae_rad_s)
    again = simulate(scs[0], two_link)
    assert np.array_equal(again.metrics.iae_rad_s, batch.metrics[0].iae_rad_s)
    quiet = simulate(scs[0].replace(torque_noise=None), two_link)
    other = simulate(scs[0].replace(torque_noise=TorqueNoise(0.05, 5.0, seed=8)), two_link)
    for s in (quiet, other):
        assert not np.allclose(s.metrics.iae_rad_s, batch.metrics[0].iae_rad_s, rtol=1e-9)
    # in the loop: what the plant gets is the command with the noise, before saturation
    ol = Scenario(duration_s=0.01, control_period_s=1e-3)
    u0 = run_batch(resolve(ol), controller=OpenLoop(), record_every=1).arrays["u"][:, :, 0]
    un = run_batch(resolve(ol.replace(torque_noise=TorqueNoise(0.0, 0.5, seed=1))),
                   controller=OpenLoop(), record_every=1).arrays["u"][:, :, 0]
    assert 0.05 < np.std(un - u0) < 2.0


def test_torque_noise_in_config_and_bad_values(two_link):
    from fxst import Scenario
    from fxst.config import scenario_from_config
    from fxst.plants.actuator import TorqueNoise
    from fxst.scenario import resolve

    s = resolve(Scenario(duration_s=0.01, torque_noise=TorqueNoise(0.1, 2.0, 5)),
                two_link).scenario
    d = s.to_dict()
    assert d["torque_noise"] == {"multiplicative": 0.1, "additive_Nm": 2.0, "seed": 5}
    assert scenario_from_config({"scenario": d}) == s
    assert Scenario.from_dict(s.to_dict()) == s
    for bad in ({"multiplicative": -0.1}, {"additive_Nm": float("nan")}, {"seed": -1},
                {"multiplicative": "x"}, {"sigma": 1.0}):
        with pytest.raises(ScenarioError, match="torque_noise") as exc:
            scenario_from_config({"scenario": {**d, "torque_noise": bad}})
        assert "\n" not in str(exc.value)
        with pytest.raises(ScenarioError, match="torque_noise"):
            TorqueNoise.from_dict(bad)
