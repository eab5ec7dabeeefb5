"""The plant room (issue 19, items 6, 7, 10, 11): the shared schedule and friction law, no
hidden MuJoCo blow-up, MuJoCo's constants after an inertial change, a payload on a massless
link, and the RK4 stiffness check at the run's initial states with the lightest inertials."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from fxst import Scenario, load_robot
from fxst.clock import Clock
from fxst.errors import ScenarioError
from fxst.plants.disturbance import zero
from fxst.plants.joint_friction import JointFriction, check_rk4_step, friction_rate_s_inv
from fxst.plants.payload import Payload, ScheduledInertials
from fxst.plants.perturbation import NO_PERTURBATION, PerturbedModel, constant, sinusoidal, table1


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def same_metrics(a, b) -> bool:
    """Every field of two Metrics equal bit for bit (NaN equal to NaN)."""
    for fa, fb in zip(dataclasses.astuple(a), dataclasses.astuple(b), strict=True):
        if fa is None or fb is None:
            if fa is not fb:
                return False
        elif not np.array_equal(np.asarray(fa, dtype=float), np.asarray(fb, dtype=float),
                                equal_nan=True):
            return False
    return True


class Torque:
    """A plug-in whose torque is a PD term, replaced by ``bad`` (NaN, or huge) from tick
    ``k_bad`` on in the columns ``cols``."""

    name = "bad_torque"

    def __init__(self, bad: float, k_bad: int, cols: tuple[int, ...]) -> None:
        self.bad, self.k_bad, self.cols = bad, k_bad, list(cols)

    def reset(self, nominal, q, v, e, de):
        self.k = 0
        return np.zeros((0, v.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        from fxst.controllers import ControlOutput

        u = -50.0 * e - 10.0 * de
        if self.k >= self.k_bad:
            u = u.copy()
            u[:, self.cols] = self.bad
        self.k += 1
        return ControlOutput(u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


# -- 19.6: mujoco-native hides no blow-up ----------------------------------------------------

@pytest.mark.parametrize("bad", [float("nan"), 1e12])
def test_a_nan_or_huge_torque_fails_its_column_under_mujoco_native(bad, tmp_path, monkeypatch):
    """With the ideal actuator, a NaN (or huge) torque under ``mujoco-native`` fails the run
    (MuJoCo would reset its data to qpos0 and go on: the run scored "ok"); the other column of
    the batch is untouched."""
    pytest.importorskip("mujoco")
    from fxst.engine import run_batch
    from fxst.scenario import resolve

    monkeypatch.chdir(tmp_path)  # MuJoCo's warning goes to ./MUJOCO_LOG.TXT
    run = resolve(Scenario(duration_s=0.02, plant="mujoco-native"))
    x0 = np.array([[1.5, 1.5], [0.2, 0.2]])
    res = run_batch(run, x0=x0, controller=Torque(bad, 5, (1,)))
    assert res.failure[0] == "" and res.metrics[0].ok
    assert res.failure[1] != "" and not res.metrics[1].ok
    assert res.failure_kind[1] in ("diverged", "controller_error")
    good = run_batch(run, x0=x0[:, :1], controller=Torque(bad, 5, ()))
    assert same_metrics(good.metrics[0], res.metrics[0])


def test_mujoco_step_returns_nan_for_a_bad_column_and_resets_it(two_link, tmp_path,
                                                                monkeypatch):
    pytest.importorskip("mujoco")
    monkeypatch.chdir(tmp_path)
    from fxst.plants.mujoco_plant import MujocoModel

    mm = MujocoModel(two_link, timestep_s=1e-4)
    q = np.array([[0.3, 0.3], [0.2, 0.2]])
    v = np.zeros((2, 2))
    tau = np.array([[1.0, np.nan], [0.5, 0.5]])
    q1, v1 = mm.step(q, v, tau)
    assert np.all(np.isfinite(q1[:, 0])) and np.all(np.isnan(q1[:, 1]))
    assert np.all(np.isnan(v1[:, 1]))
    # the column's MjData was reset: a good torque next time steps it normally, a bad one
    # fails it again
    q2, v2 = mm.step(q, v, np.array([[1.0, 1.0], [0.5, 0.5]]))
    assert np.array_equal(q2[:, 0], q2[:, 1]) and np.array_equal(v2[:, 0], v2[:, 1])
    q3, _ = mm.step(q, v, np.array([[1.0, 1e12], [0.5, 0.5]]))
    assert np.all(np.isfinite(q3[:, 0])) and np.all(np.isnan(q3[:, 1]))


# -- 19.7: one friction expression alone or in a batch ---------------------------------------

def test_a_friction_run_alone_equals_its_column_in_a_batch_bit_for_bit(two_link):
    from fxst import simulate
    from fxst.sweep.batch import simulate_batch

    base = Scenario(duration_s=0.2, friction="5,2")  # fails on the math.tanh closure
    scs = [base.replace(x0=(1.5 + 0.1 * i, 0.2 - 0.05 * i)) for i in range(3)]
    batch = simulate_batch(scs, two_link)
    for i, sc in enumerate(scs):
        single = simulate(sc, two_link)
        assert single.ok
        assert same_metrics(single.metrics, batch.metrics[i]), i


def test_the_plants_apply_one_friction_law(two_link):
    """The single-run closure, the serial and the pool backend give the same bits for the
    same columns (the applied torque ``τ + d + τ_f`` computed by one expression)."""
    from fxst.plants.disturbance import Disturbance
    from fxst.plants.plant import PinocchioPlant, PlantParts

    clock = Clock(1e-4, 10, 10)
    fr = JointFriction.of(5.0, 2.0, 2, v_smooth_rad_s=0.05)
    from fxst.plants.disturbance import table1 as table1_disturbance

    dist = table1_disturbance()
    rng = np.random.default_rng(3)
    n = 200  # v / v_s ~ N(0, 1): the math.tanh closure differed in 27 of these 400 values
    q = rng.normal(size=(2, n))
    v = rng.normal(scale=0.05, size=(2, n))
    tau = rng.normal(size=(2, n))
    assert isinstance(dist, Disturbance)
    parts = PlantParts(table1(), dist, friction=fr)
    batch = {pool: PinocchioPlant(two_link.model, parts, clock, n_runs=n, pool=pool
                                  ).accel(3, q, v, tau) for pool in (False, True)}
    one = PinocchioPlant(two_link.model, parts, clock, n_runs=1, pool=False)
    cols = np.hstack([one.accel(3, q[:, j:j + 1], v[:, j:j + 1], tau[:, j:j + 1])
                      for j in range(n)])
    assert np.array_equal(batch[False], cols) and np.array_equal(batch[True], cols)


# -- 19.10: MuJoCo's constants, the massless link, the stiffness check ------------------------

def test_changed_mujoco_inertials_equal_a_model_compiled_with_them(two_link):
    """``set_inertials`` after compile (a perturbation, a payload) is followed by
    ``mj_setConst``: the derived constants (``dof_invweight0``, which scales the friction-loss
    constraint) and a native step with friction loss are those of a model MuJoCo compiled with
    the inertials."""
    mujoco = pytest.importorskip("mujoco")
    from fxst.plants.mujoco_plant import MujocoModel, urdf_for_mujoco

    heavy = constant(["joint1", "joint2"], 0.8)
    model = PerturbedModel(two_link.model, heavy).at(0.0)
    # friction loss above gravity's torque: the joints stick, and how fast they creep depends
    # on the constraint's regularisation, i.e. on dof_invweight0 (80 % off when stale)
    kw = {"frictionloss_Nm": np.array([400.0, 100.0]), "timestep_s": 1e-3}
    changed = MujocoModel(two_link, **kw)
    changed.set_inertials(model)
    # the same inertials compiled by MuJoCo: the spec's bodies edited before compile
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(two_link))
    m = changed.model
    find = getattr(spec, "body", None) or spec.find_body  # mujoco >= 3.3 / the oldest, 3.2.4
    for b in range(1, m.nbody):
        body = find(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b))
        body.explicitinertial = True
        body.fullinertia = np.full(6, np.nan)  # unset: the diagonal below
        body.mass = float(m.body_mass[b])
        body.ipos = m.body_ipos[b].copy()
        body.iquat = m.body_iquat[b].copy()
        body.inertia = m.body_inertia[b].copy()
    compiled = spec.compile()
    np.testing.assert_allclose(m.dof_invweight0, compiled.dof_invweight0, rtol=1e-9)
    np.testing.assert_allclose(m.body_subtreemass, compiled.body_subtreemass, rtol=1e-12)
    # a native run with friction loss: as with the compiled model's constants
    reference = MujocoModel(two_link, inertials=model, **kw)
    r = reference.model
    for name in ("dof_invweight0", "body_invweight0", "body_subtreemass"):
        getattr(r, name)[:] = getattr(compiled, name)
    r.stat.meaninertia = compiled.stat.meaninertia
    q, v, tau = np.array([[0.3], [0.2]]), np.zeros((2, 1)), np.array([[1.0], [0.5]])
    got, want = changed.step(q, v, tau, 20), reference.step(q, v, tau, 20)
    assert 1e-7 < np.abs(want[1]).max() < 1e-4  # stuck, creeping
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-9, atol=1e-15)


def test_a_payload_on_a_massless_link_is_finite_before_it_is_picked_up(two_link):
    model = pin.Model(two_link.model)
    jid = model.getJointId("joint2")
    model.inertias[jid] = pin.Inertia.Zero()
    payload = Payload(1.0, "tool", (0.0, 0.1, 0.0), t0_s=0.5)
    sched = ScheduledInertials(model, NO_PERTURBATION, payload)
    sched.precompute(np.array([0.0, 0.25, 0.5, 1.0]))
    for i, s in enumerate((0.0, 0.0, 1.0, 1.0)):
        y = sched.at_index(i).inertias[jid]
        assert np.all(np.isfinite(y.toDynamicParameters())), i
        assert y.mass == s * 1.0
    ramp = ScheduledInertials(model, table1(), Payload(1.0, "tool", t0_s=0.2, t1_s=0.4))
    ramp.precompute(np.linspace(0.0, 1.0, 11))
    for i in range(11):
        assert np.all(np.isfinite(ramp.at_index(i).inertias[jid].toDynamicParameters()))


def stiff_friction(robot, dt: float, share: float) -> tuple[JointFriction, str]:
    """A Coulomb friction whose rate at home is ``share`` of RK4's limit at ``dt``, and its
    ``--friction`` spec."""
    fr = JointFriction.of(0.0, 1.0, robot.nv, v_smooth_rad_s=1.0)
    rate = friction_rate_s_inv(robot.model, robot.home, fr)
    fr = fr.scaled(share * 2.785 / (dt * rate))
    return fr, f"0,{'/'.join(map(repr, fr.coulomb_Nm))}"


def test_the_rk4_stiffness_check_runs_at_the_initial_states():
    """Friction that passes the check at panda's home is too stiff for RK4 at a run's real
    initial state (where ``M(q)`` is lighter: rate x1.46): refused before it diverges, alone
    or as one column of a batch."""
    from fxst.engine import run_batch
    from fxst.scenario import resolve

    panda = load_robot("panda")
    dt = 1e-4
    fr, spec = stiff_friction(panda, dt, 0.8)
    check_rk4_step(panda.model, panda.home, fr, dt)  # today's check passes
    x_light = (-2.25, 1.02, 0.88, 0.69, -0.7, 2.98, 2.89)
    base = Scenario(robot="panda", duration_s=0.005, friction=spec,
                    friction_v_smooth_rad_s=1.0)
    at_home = resolve(base.replace(x0=tuple(map(float, panda.home))), panda)
    assert run_batch(at_home).metrics[0].ok
    with pytest.raises(ScenarioError, match="too stiff for RK4.*initial state"):
        run_batch(resolve(base.replace(x0=x_light), panda))
    with pytest.raises(ScenarioError, match="too stiff for RK4"):
        run_batch(at_home, x0=np.column_stack([panda.home, x_light]))


def test_the_rk4_stiffness_check_takes_the_lightest_perturbed_plant(two_link):
    """At home, friction that passes on the nominal model is too stiff on the plant whose
    links a perturbation makes 60 % lighter (a sinusoid at its minimum counts)."""
    from fxst.engine import run_batch
    from fxst.scenario import resolve

    fr, spec = stiff_friction(two_link, 1e-4, 0.7)
    base = Scenario(duration_s=0.01, friction=spec, friction_v_smooth_rad_s=1.0,
                    disturbance=zero(2), x0=(0.0, 0.0))
    assert run_batch(resolve(base.replace(perturbation=NO_PERTURBATION), two_link)
                     ).metrics[0].ok
    joints = ["joint1", "joint2"]
    for pert in (constant(joints, -0.6), sinusoidal(joints, 0.6, 1.0)):
        with pytest.raises(ScenarioError, match="too stiff for RK4"):
            run_batch(resolve(base.replace(perturbation=pert), two_link))
