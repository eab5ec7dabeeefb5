"""MuJoCo as an independent plant: the same URDF compiled by MuJoCo has Pinocchio's dynamics."""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
import pytest

from fxst import load_robot
from fxst.errors import MissingExtraError, RobotError
from fxst.plants.joint_friction import with_armature
from fxst.plants.payload import Payload
from fxst.plants.perturbation import PerturbedModel, seeded_random
from fxst.robots.dynamics import Dynamics

pytest.importorskip("mujoco")
from fxst.plants.mujoco_plant import MujocoModel  # noqa: E402

SPINNER = """<?xml version="1.0"?>
<robot name="spinner">
  <link name="base"/>
  <joint name="spin" type="revolute">
    <parent link="base"/><child link="rotor"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="rotor">
    <inertial><mass value="2.0"/>
      <inertia ixx="0.25" ixy="0" ixz="0" iyy="0.25" iyz="0" izz="0.4"/></inertial>
  </link>
</robot>
"""


def _states(model, n, seed):
    rng = np.random.default_rng(seed)
    q = np.stack([pin.randomConfiguration(model, -np.pi * np.ones(model.nq),
                                          np.pi * np.ones(model.nq)) for _ in range(n)], axis=1)
    return q, rng.normal(size=(model.nv, n)), 10 * rng.normal(size=(model.nv, n))


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("name", ["two_link", "ur5", "kinova"])
def test_mujoco_forward_dynamics_equals_pinocchio_aba(name):
    """kinova: continuous joints ((cos, sin) in Pinocchio, an angle in MuJoCo) and locked
    fingers (fixed in MuJoCo's model at the locked configuration)."""
    robot = load_robot(name)
    mj = MujocoModel(robot)
    q, v, tau = _states(robot.model, 8, 0)
    assert _rel(mj.aba(q, v, tau), Dynamics(robot.model).aba(q, v, tau)) <= 1e-9


def test_mujoco_takes_the_plants_inertials_armature_and_payload():
    robot = load_robot("ur5")
    perturbed = PerturbedModel(robot.model, seeded_random(robot.joint_names, 0.2, 3)).at(0.0)
    plant = with_armature(Payload(1.5, None, (0.0, 0.02, 0.05)).applied(perturbed),
                          np.linspace(0.1, 0.6, 6))
    mj = MujocoModel(robot, inertials=plant, armature_kgm2=np.asarray(plant.armature))
    q, v, tau = _states(robot.model, 6, 1)
    want = Dynamics(plant).aba(q, v, tau)
    assert _rel(mj.aba(q, v, tau), want) <= 1e-9
    assert _rel(Dynamics(robot.model).aba(q, v, tau), want) > 1e-2  # the plant differs
    mj.set_inertials(robot.model)  # back to the nominal inertials (armature kept)
    assert _rel(mj.aba(q, v, tau), Dynamics(with_armature(robot.model, plant.armature)).aba(
        q, v, tau)) <= 1e-9


def test_native_mode_has_set_valued_coulomb_friction(tmp_path):
    """A torque below the friction loss leaves a joint at rest (it sticks); above it, the joint
    accelerates at (τ − f_c) / I."""
    path = tmp_path / "spinner.urdf"
    path.write_text(SPINNER)
    robot = load_robot(str(path))
    mj = MujocoModel(robot, frictionloss_Nm=np.array([1.0]), timestep_s=1e-3)
    q0, v0 = np.zeros((1, 2)), np.zeros((1, 2))
    q, v = mj.step(q0, v0, np.array([[0.5, 1.8]]), n_steps=200)
    assert abs(v[0, 0]) < 1e-6  # stuck (free, it would be at 0.25 rad/s)
    assert v[0, 1] == pytest.approx((1.8 - 1.0) / 0.4 * 0.2, rel=1e-9)
    assert np.all(mj.aba(q0, v0, np.array([[0.5, 1.8]])) == pytest.approx(
        np.array([[0.5, 1.8]]) / 0.4))  # the forward-dynamics mode has no friction loss


def test_a_urdf_mujoco_cannot_compile_is_one_line_with_its_reason():
    robot = load_robot("finger_edu")  # Pinocchio takes its inertias; MuJoCo refuses one
    with pytest.raises(RobotError, match="MuJoCo cannot compile .*inertia") as err:
        MujocoModel(robot)
    assert "\n" not in str(err.value)


def test_missing_mujoco_names_the_extra(monkeypatch, two_link):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(MissingExtraError, match=r"fxst\[mujoco\]"):
        MujocoModel(two_link)


def test_frictionless_mujoco_plant_equals_the_pinocchio_plant_over_the_paper_run():
    """The paper's run (FixTC, Table 1 perturbation and disturbance, dt = 1e-4 s), first 0.1 s:
    MuJoCo's forward dynamics under the loop's RK4 gives Pinocchio's trajectory to 1e-10."""
    from fxst import Scenario, simulate

    base = Scenario(duration_s=0.1)
    pin_run = simulate(base)
    mj_run = simulate(base.replace(plant="mujoco"))
    assert pin_run.ok and mj_run.ok
    for name in ("q", "v", "u"):
        a, b = getattr(mj_run.trajectory, name), getattr(pin_run.trajectory, name)
        assert np.abs(a - b).max() <= 1e-10 * max(1.0, np.abs(b).max()), name
    assert np.abs(pin_run.trajectory.v).max() > 0.1  # the arm moved


def test_native_mujoco_plant_runs_the_paper_scenario_with_exact_coulomb_friction():
    from fxst import Scenario, simulate

    base = Scenario(duration_s=0.2, friction="5,2")
    smooth = simulate(base.replace(plant="mujoco"))
    native = simulate(base.replace(plant="mujoco-native"))
    assert smooth.ok and native.ok
    e_s, e_n = smooth.trajectory.e[-1], native.trajectory.e[-1]
    assert np.all(np.isfinite(e_n))
    # a different integrator and friction model: close (both track), not equal
    assert 0 < np.abs(e_s - e_n).max() < 0.05


@pytest.mark.parametrize("name", ["ur5", "two_link"])
def test_native_step_in_fxst_coordinates_equals_the_mapped_step(name, monkeypatch, tmp_path):
    """Where MuJoCo's coordinates are fxst's (ur5, two_link), :meth:`MujocoModel.step` copies the
    columns in and out as they are; the same step through the joint maps (the path of a robot
    whose coordinates differ, such as kinova's) gives the same bits, a NaN column included."""
    monkeypatch.chdir(tmp_path)  # MuJoCo's warning goes to ./MUJOCO_LOG.TXT
    robot = load_robot(name)
    fast, mapped = (MujocoModel(robot, damping_Nms_rad=np.full(robot.nv, 0.5),
                                frictionloss_Nm=np.full(robot.nv, 0.2), timestep_s=4e-4)
                    for _ in range(2))
    assert fast._identity and fast._euclidean
    mapped._identity = False
    q, v, tau = _states(robot.model, 5, 1)
    tau[:, 3] = np.nan  # a column MuJoCo finds bad comes back as NaN
    for _ in range(3):
        (qa, va), (qb, vb) = fast.step(q, v, tau, 2), mapped.step(q, v, tau, 2)
        assert np.array_equal(qa, qb, equal_nan=True) and np.array_equal(va, vb, equal_nan=True)
        assert np.isnan(qa[:, 3]).all() and np.isfinite(np.delete(qa, 3, axis=1)).all()
        q, v = np.where(np.isnan(qa), q, qa), np.where(np.isnan(va), v, va)


def test_kinova_joint_map_gives_each_column_its_own_bits(monkeypatch, tmp_path):
    """kinova's joint map (Pinocchio's ``(cos, sin)`` of a continuous joint to MuJoCo's angle and
    back) is computed for every column at once: a batch's step and forward dynamics give each
    column what it gets stepped alone, a NaN column included."""
    monkeypatch.chdir(tmp_path)  # MuJoCo's warning goes to ./MUJOCO_LOG.TXT
    robot = load_robot("kinova")
    assert robot.model.nq != robot.model.nv
    batch, alone = (MujocoModel(robot, damping_Nms_rad=np.full(robot.nv, 0.5),
                                frictionloss_Nm=np.full(robot.nv, 0.2), timestep_s=4e-4)
                    for _ in range(2))
    assert not batch._euclidean  # the joint map's path
    q, v, tau = _states(robot.model, 4, 3)
    tau[:, 2] = np.nan
    qb, vb = batch.step(q, v, tau, 2)
    assert np.isnan(qb[:, 2]).all() and np.isfinite(np.delete(qb, 2, axis=1)).all()
    ab = batch.aba(q, v, np.nan_to_num(tau))
    for j in range(4):
        one = MujocoModel(robot, damping_Nms_rad=np.full(robot.nv, 0.5),
                          frictionloss_Nm=np.full(robot.nv, 0.2), timestep_s=4e-4)
        qa, va = one.step(q[:, j:j + 1], v[:, j:j + 1], tau[:, j:j + 1], 2)
        assert np.array_equal(qa[:, 0], qb[:, j], equal_nan=True)
        assert np.array_equal(va[:, 0], vb[:, j], equal_nan=True)
        aa = alone.aba(q[:, j:j + 1], v[:, j:j + 1], np.nan_to_num(tau[:, j:j + 1]))
        assert np.array_equal(aa[:, 0], ab[:, j])
    # the angles MuJoCo is given are the configuration's: back through the map, q itself
    assert np.allclose(np.cos(batch.qpos(q)[batch.angle]), q[batch._idx_cos[batch.angle]],
                       atol=1e-12)


def test_the_native_plant_reuses_no_first_acceleration_and_its_run_is_the_same_without_it():
    """The loop computes the plant's acceleration for the record of η, else only what the
    plant's ``advance`` reuses: nothing for MuJoCo's integrator (its record of ``q`` and ``v``
    is the same with and without η), the first RK4 stage for the RK4 on ``mj_forward``."""
    from fxst import Scenario
    from fxst.clock import Clock
    from fxst.engine import run_batch
    from fxst.plants.mujoco_plant import MujocoPlant
    from fxst.plants.plant import PlantParts
    from fxst.scenario import resolve

    robot = load_robot("two_link")
    native = resolve(Scenario(duration_s=0.05, friction="5,2", plant="mujoco-native"), robot)
    x0 = np.array([[1.0, 0.8, 1.2], [0.2, 0.0, -0.2]])
    full = run_batch(native, x0=x0, record_every=5)
    qv = run_batch(native, x0=x0, record_every=5, record_signals=("q", "v"))
    assert full.metrics == qv.metrics
    for k in ("q", "v"):
        assert np.array_equal(full.arrays[k], qv.arrays[k])
    s = native.scenario
    clock = Clock(s.dt_s, native.steps_per_period, native.n_ticks)
    q, v, tau = _states(robot.model, 3, 2)
    for is_native in (True, False):
        plant = MujocoPlant(robot, PlantParts(s.perturbation, s.disturbance), clock, n_runs=3,
                            native=is_native)
        a = plant.first_accel(0, q, v, tau)
        assert (a is None) == is_native
        if a is not None:
            assert np.array_equal(a, plant.accel(0, q, v, tau))
