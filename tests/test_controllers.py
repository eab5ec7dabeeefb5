"""The baselines ``stsmc``, ``ctc``, ``ntsmc`` and the FixTC presets: each converges on the
paper's scenario and on a UR5 (or, for CTC, settles where the theory says), deterministically.
PID does not: no model, no gravity compensation — a band on the paper's arm, and on the UR5 at
the default step its held derivative feedback is unstable on the last wrist joint.

Horizons are shortened to keep the file fast: 2.5 s on the paper's arm, 2 s on the UR5; the
accuracy is over the final 20 % of the run.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from fxst import Scenario, load_robot, simulate
from fxst.blocks.sliding import sig
from fxst.controllers import (
    CTC,
    NTSMC,
    PRESETS,
    STSMC,
    ControllerError,
    FixTC,
    controller_names,
    gain_ranges,
    get_controller,
)
from fxst.plants.disturbance import zero as zero_disturbance
from fxst.plants.perturbation import NO_PERTURBATION

PAPER_S, UR5_S = 2.5, 2.0


@pytest.fixture(scope="module")
def ur5():
    """The UR5 of example-robot-data (loaded by name from the catalogue)."""
    return load_robot("ur5")


@pytest.fixture(scope="module")
def arm():
    return load_robot("two_link")


def worst(values) -> float:
    return float(np.max(values))


# name, gains: accuracy (rad) and convergence time (s, tol 1e-3 rad) bounds, paper arm / UR5
CONVERGING = [
    # e ~ exp(−λ t) on S = 0 with λ = 5 1/s: from 1.5 rad, 1e-3 rad after ~1.5 s
    ("stsmc", {}, 2e-4, 1.8, 2e-4, 1.3),
    # finite time on S = 0: 0.74 s from |e| = 1.5 rad (docstring), sign(S) reaching
    ("ntsmc", {}, 1e-5, 0.9, 1e-5, 0.5),
    # |S| ≤ Φ = 0.01 rad afterwards: a band, not zero
    ("ntsmc", {"boundary_layer": 0.01}, 1e-3, 0.9, 1e-3, 0.5),
    ("fixtc_no_observer", {}, 1e-7, 0.5, 1e-7, 0.3),
    ("fixtc_st", {}, 1e-6, 0.5, 1e-6, 0.3),
    # linear surface S = ė + 5 e: exponential, like stsmc
    ("fixtc_linear_st", {}, 1e-3, 1.8, 1e-3, 1.3),
    # first-order sign reaching: the error chatters in a band ~1e-4 rad
    ("fixtc_sign", {}, 1e-3, 0.5, 1e-3, 0.3),
]


@pytest.mark.parametrize("name, gains, acc_paper, conv_paper, acc_ur5, conv_ur5", CONVERGING,
                         ids=[f"{c[0]}{'-' + '-'.join(c[1]) if c[1] else ''}" for c in CONVERGING])
def test_converges_on_paper_scenario_and_ur5(name, gains, acc_paper, conv_paper, acc_ur5,
                                             conv_ur5, arm, ur5):
    for robot, duration, acc, conv in ((arm, PAPER_S, acc_paper, conv_paper),
                                       (ur5, UR5_S, acc_ur5, conv_ur5)):
        r = simulate(Scenario(robot=robot.name, controller=name, gains=gains,
                              duration_s=duration), robot)
        m = r.metrics
        print(f"{name} {gains} on {robot.name}: accuracy {worst(m.accuracy_rad):.3g} rad, "
              f"convergence {worst(m.convergence_time_s):.3g} s, peak {worst(m.peak_torque_Nm):.3g}"
              f" N·m, chattering {worst(m.chattering_index_Nm):.3g} N·m")
        assert r.ok, r.trajectory.failure
        assert worst(m.accuracy_rad) < acc
        assert worst(m.convergence_time_s) < conv
        # started well off the reference: the bound is not met trivially
        assert np.abs(r.trajectory.e[0]).max() > 0.1


def test_ctc_converges_on_the_nominal_plant(arm, ur5):
    """On the exact model, ë + Kd ė + Kp e = 0 but for the zero-order hold: over a control
    period T the held torque lags the reference and the state (by T/2 on average), so the
    error settles at a level proportional to T (≈ (T/2) max|x⃛d| / Kp = 1.35e-5 rad on the
    paper's arm, plus the change of N0 q̇ + G0 over the period) — zero as T → 0."""
    for robot, duration in ((arm, PAPER_S), (ur5, UR5_S)):
        late = {}
        for period in (1e-4, 5e-4):
            s = Scenario(robot=robot.name, controller="ctc", duration_s=duration,
                         control_period_s=period, perturbation=NO_PERTURBATION,
                         disturbance=zero_disturbance(robot.nv))
            r = simulate(s, robot)
            assert r.ok
            assert np.abs(r.trajectory.eta).max() < 1e-6  # the plant is the model: η = 0
            late[period] = worst(r.metrics.accuracy_rad)
        print(f"CTC, nominal plant, {robot.name}: accuracy by control period {late}")
        assert late[1e-4] < 5e-5
        assert 3 < late[5e-4] / late[1e-4] < 7


def test_ctc_settles_in_the_band_eta_over_kp(arm, ur5):
    """With the uncertainty η of (2), ë + Kd ė + Kp e = η per joint. Critically damped, the
    impulse response t e^(−10 t) is positive with integral 1/Kp, so after the transient
    |e_i| ≤ max |η_i| / Kp — and for the slowly varying η here it is close to that bound:
    CTC does not converge to zero, and does not need to be worse than this."""
    kp = CTC.Params().kp
    for robot, duration in ((arm, 5.0), (ur5, 3.0)):
        r = simulate(Scenario(robot=robot.name, controller="ctc", duration_s=duration), robot)
        tr = r.trajectory
        assert r.ok
        late = tr.t >= duration - 1.0  # 1 s after t_end - 2 s the transient is < 1e-3 of it
        recent = tr.t >= duration - 2.0
        bound = np.abs(tr.eta[recent]).max(axis=0) / kp
        err = np.abs(tr.e[late]).max(axis=0)
        print(f"CTC on {robot.name}: max |e| {err} rad, max |η|/Kp {bound} rad")
        assert np.all(err <= 1.05 * bound + 1e-6)
        assert worst(err) > 0.2 * worst(bound) and worst(err) > 1e-4  # not zero


def test_pid_on_the_paper_arm_stays_in_a_band(arm):
    """PID (section 5.3, no gravity compensation) stays bounded on the paper's scenario, but
    joint 1 never reaches the 1e-3 rad tolerance: its error over the final 20 % of 2.5 s is
    ≈ 2.6e-2 rad (the same over 5 s)."""
    r = simulate(Scenario(controller="pid", duration_s=PAPER_S), arm)
    m = r.metrics
    print(f"PID on the paper's arm: accuracy {m.accuracy_rad} rad, convergence "
          f"{m.convergence_time_s} s")
    assert r.ok
    assert 1e-2 < m.accuracy_rad[0] < 5e-2
    assert m.convergence_time_s[0] == np.inf
    assert np.abs(r.trajectory.e).max() < 2.0  # bounded


def test_pid_diverges_on_ur5_at_the_default_step(ur5):
    """With the default gains, ``kd T / M_66 ≈ 2.9 > 2`` on the UR5's last wrist joint at
    ``T = dt = 1e-4 s``: the zero-order-held derivative feedback on that small inertia is
    unstable in discrete time (the loop fails within milliseconds). At ``dt = 2e-5 s``
    (ratio ≈ 0.58) it stays bounded; with ``kd = 50`` at the default step it stays bounded
    but, without gravity compensation, the shoulder lift is left ~1e-2 rad off."""
    import pinocchio as pin

    kd = get_controller("pid").Params().kd
    m66 = pin.crba(ur5.model, ur5.model.createData(), ur5.home)[5, 5]
    assert kd * 1e-4 / m66 > 2 > kd * 2e-5 / m66
    r = simulate(Scenario(robot=ur5.name, controller="pid", duration_s=0.05), ur5)
    print(f"PID on ur5, dt 1e-4: {r.trajectory.failure!r} at {r.trajectory.t[-1]} s")
    assert not r.ok and "diverged" in r.trajectory.failure and r.trajectory.t[-1] < 0.01
    r = simulate(Scenario(robot=ur5.name, controller="pid", duration_s=0.05, dt_s=2e-5), ur5)
    assert r.ok and np.abs(r.trajectory.e).max() < 0.5
    r = simulate(Scenario(robot=ur5.name, controller="pid", gains={"kd": 50.0},
                          duration_s=UR5_S), ur5)
    m = r.metrics
    print(f"PID kd=50 on ur5: accuracy {m.accuracy_rad} rad")
    assert r.ok
    assert 2e-3 < worst(m.accuracy_rad) < 5e-2 and m.convergence_time_s[1] == np.inf


@pytest.mark.parametrize("name", ["stsmc", "ctc", "ntsmc", "fixtc_sign"])
def test_deterministic(name, arm):
    a = simulate(Scenario(controller=name, duration_s=0.2), arm).trajectory
    b = simulate(Scenario(controller=name, duration_s=0.2), arm).trajectory
    for key in a.ARRAYS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_laws_match_their_equations(arm):
    """One control tick of each baseline against its docstring's equation (rnea by Pinocchio
    on the nominal model; the rest written out here)."""
    from fxst.robots.dynamics import Dynamics

    nominal = Dynamics(arm.model)
    rng = np.random.default_rng(0)
    q, v, e, de, a_ref = (rng.normal(size=(2, 3)) for _ in range(5))
    # STSMC: u = rnea(q, v, ẍd − λė − k1 sig^½(S) + w), ẇ = −k2 sign(S)
    c = STSMC(lam=2.0, k1=3.0, k2=4.0)
    w = c.reset(nominal, q, v, e, de) + rng.normal(size=(2, 3))
    out = c.law(0.0, q, v, e, de, a_ref, w)
    s = de + 2.0 * e
    np.testing.assert_allclose(out.s, s)
    np.testing.assert_allclose(out.u, nominal.rnea(q, v, a_ref - 2 * de - 3 * sig(s, 0.5) + w))
    np.testing.assert_array_equal(c.derivative(0.0, q, v, e, de, out.u, w, out), -4 * np.sign(s))
    # CTC: u = rnea(q, v, ẍd − Kd ė − Kp e)
    c = CTC(kp=(9.0, 16.0), kd=6.0)
    x = c.reset(nominal, q, v, e, de)
    assert x.shape == (0, 3)
    out = c.law(0.0, q, v, e, de, a_ref, x)
    np.testing.assert_allclose(out.u, nominal.rnea(q, v, a_ref - 6 * de
                                                   - np.array([[9.0], [16.0]]) * e))
    # NTSMC: S = e + β sig^(p/q)(ė), u = rnea(q, v, ẍd − q/(pβ) sig^(2−p/q)(ė) − k sign(S))
    c = NTSMC(beta=0.5, p=7, q=5, k=2.0)
    out = c.law(0.0, q, v, e, de, a_ref, c.reset(nominal, q, v, e, de))
    s = e + 0.5 * sig(de, 1.4)
    np.testing.assert_allclose(out.s, s)
    np.testing.assert_allclose(out.u, nominal.rnea(q, v, a_ref - sig(de, 0.6) / (1.4 * 0.5)
                                                   - 2 * np.sign(s)))
    c = NTSMC(beta=0.5, p=7, q=5, k=2.0, boundary_layer=0.3)
    out = c.law(0.0, q, v, e, de, a_ref, c.reset(nominal, q, v, e, de))
    np.testing.assert_allclose(out.u, nominal.rnea(q, v, a_ref - sig(de, 0.6) / (1.4 * 0.5)
                                                   - 2 * np.clip(s / 0.3, -1, 1)))


def test_boundary_layer_removes_the_chattering(arm):
    runs = {phi: simulate(Scenario(controller="ntsmc", gains={"boundary_layer": phi},
                                   duration_s=1.5), arm) for phi in (0.0, 0.01)}
    chat = {phi: worst(r.metrics.chattering_index_Nm) for phi, r in runs.items()}
    print("NTSMC chattering index (N·m) by boundary layer:", chat)
    assert chat[0.01] < 0.01 * chat[0.0]


@pytest.mark.parametrize("gains, needle", [
    ({"p": 7, "q": 3}, "1 < p/q < 2"),
    ({"p": 3, "q": 5}, "1 < p/q < 2"),
    ({"boundary_layer": -1}, "boundary_layer=-1.0 must be >= 0"),
    ({"beta": 0}, "must be > 0"),
])
def test_ntsmc_bad_gains(gains, needle):
    with pytest.raises(ControllerError, match=needle.replace("(", r"\(")):
        simulate(Scenario(controller="ntsmc", gains=gains, duration_s=0.01))


@pytest.mark.parametrize("name", ["stsmc", "ctc", "fixtc", "finitetc"])
def test_bad_gains_refused(name):
    first = dataclasses.fields(get_controller(name).Params)[0].name
    with pytest.raises(ControllerError, match="must be > 0"):
        simulate(Scenario(controller=name, gains={first: -1.0}, duration_s=0.01))
    with pytest.raises(ControllerError, match="robot has 2 joints"):
        simulate(Scenario(controller=name, gains={first: (1.0, 2.0, 3.0)}, duration_s=0.01))


def test_presets_are_fixtc_with_options_not_copies(arm):
    assert {"fixtc_no_observer", "fixtc_st", "fixtc_linear_st", "fixtc_sign"} <= set(PRESETS)
    assert set(PRESETS) <= set(controller_names())
    for name, cls in PRESETS.items():
        assert issubclass(cls, FixTC) and cls.name == name and cls.preset_of == "fixtc"
        for method in ("reset", "law", "derivative"):
            assert getattr(cls, method) is getattr(FixTC, method), (name, method)
        assert dataclasses.asdict(cls().params) == dataclasses.asdict(
            FixTC(**cls.preset_options).params)
    # same trajectory as fixtc with the same options, to the bit
    for name in ("fixtc_no_observer", "fixtc_linear_st"):
        a = simulate(Scenario(controller=name, duration_s=0.1), arm).trajectory
        b = simulate(Scenario(controller="fixtc", gains=PRESETS[name].preset_options,
                              duration_s=0.1), arm).trajectory
        np.testing.assert_array_equal(a.u, b.u)
    # a preset's option is a default: --gain still overrides it
    back = simulate(Scenario(controller="fixtc_no_observer", gains={"observer": "true"},
                             duration_s=0.1), arm).trajectory
    plain = simulate(Scenario(controller="fixtc", duration_s=0.1), arm).trajectory
    np.testing.assert_array_equal(back.u, plain.u)
    assert np.all(simulate(Scenario(controller="fixtc_no_observer", duration_s=0.1),
                           arm).trajectory.eta_hat == 0)


@pytest.mark.parametrize("name, gains, needle", [
    ("pid", {"kd": -1.0}, "gain kd=-1.0 must be >= 0"),
    ("fixtc", {"p1": 2.0}, "p1 > q1 > 0"),
    ("finitetc", {"q2": 9.0}, "need p2 > q2 > 0"),
])
def test_bad_gain_values_are_controller_errors(name, gains, needle):
    with pytest.raises(ControllerError, match=re.escape(needle)):
        get_controller(name)(**gains)


def test_every_builtin_declares_ranges_containing_its_defaults():
    """The search ranges of ``fxst tune``: every numeric gain that must be > 0 has one, and the
    default gains lie inside it (presets inherit FixTC's)."""
    for name in controller_names():
        cls = get_controller(name)
        ranges = gain_ranges(cls)
        assert ranges, name
        for r in ranges.values():
            assert r.low < r.high and (not r.log or r.low > 0)
            assert r.low <= float(np.min(r.default)) <= float(np.max(r.default)) <= r.high, r
    assert set(gain_ranges(get_controller("fixtc"))) == {"kII", "ke1", "ke2", "ks1", "ks2"}
    assert set(gain_ranges(get_controller("pid"))) == {"kp", "kd", "ki"}
    assert gain_ranges(get_controller("fixtc_sign")) == gain_ranges(FixTC)


def test_preset_pickles():
    import pickle

    c = get_controller("fixtc_sign")(ks1=200)
    back = pickle.loads(pickle.dumps(c))
    assert type(back) is type(c) and back.params == c.params and back.params.reaching == "sign"
