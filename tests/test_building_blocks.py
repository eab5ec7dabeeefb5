"""Surface (13) and Lemma 3, f1/f2, the I&I observer, the perturbed plant, d(t), the reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxst import Scenario, simulate
from fxst.blocks.sliding import lemma3_bound, psi, simulate_surface, sliding_surface
from fxst.blocks.super_twisting import GeneralizedSuperTwisting
from fxst.measures.metrics import convergence_time
from fxst.plants.disturbance import Disturbance, DisturbanceTerm
from fxst.plants.disturbance import table1 as table1_disturbance
from fxst.plants.perturbation import NO_PERTURBATION, PerturbedModel, table1
from fxst.reference import Reference, section51
from fxst.schedule import Sinusoid


def test_surface_fixed_time_below_lemma3_bound():
    """Figure 2: from e(0) in {±2, ±20, ±2000}, |e| < 1e-3 before the Lemma 3 bound."""
    bound = lemma3_bound(5, 5, 5, 3, 5, 3)
    assert bound == pytest.approx(0.8125, abs=1e-3)
    e0 = np.array([20.0, 2.0, -2.0, -20.0, 2000.0, -2000.0])
    t, e = simulate_surface(e0, 5.0, 5.0, 5 / 3, 3 / 5, duration=1.0, dt=1e-5)
    times = convergence_time(t, e, 1e-3)
    print("convergence times on S = 0 (s):", dict(zip(e0.tolist(), times.tolist(),
                                                      strict=True)))
    assert np.all(times < bound)
    # fixed time is a bound, not equal times: they grow (slowly) with |e(0)|
    assert times[1] < times[0] < times[4]
    assert times[0] == pytest.approx(times[3]) and times[4] == pytest.approx(times[5])


def test_surface_and_psi_formulas():
    e = np.array([[0.5], [-2e-4]])
    de = np.array([[0.1], [0.3]])
    s = sliding_surface(e, de, 5.0, 5.0, 5 / 3, 3 / 5)
    expect = de + 5 * np.sign(e) * np.abs(e) ** (5 / 3) + 5 * np.sign(e) * np.abs(e) ** 0.6
    np.testing.assert_allclose(s, expect, rtol=1e-14)
    p = psi(e, 5.0, 5.0, 5 / 3, 3 / 5, epsilon=1e-3)
    # joint 1 above epsilon: both terms; joint 2 below: the singular term is dropped
    assert p[0, 0] == pytest.approx(5 * 5 / 3 * 0.5 ** (2 / 3) + 5 * 0.6 * 0.5 ** -0.4)
    assert p[1, 0] == pytest.approx(5 * 5 / 3 * 2e-4 ** (2 / 3))
    both = psi(e, 5.0, 5.0, 5 / 3, 3 / 5, epsilon=1e-3, switch="all_joints")
    assert both[0, 0] == pytest.approx(5 * 5 / 3 * 0.5 ** (2 / 3))  # min |e| < eps: dropped
    # Ψ is the derivative factor: d/de of the surface's nonlinear part, numerically
    h = 1e-7
    x = np.array([0.3])
    num = (sliding_surface(x + h, 0 * x, 5, 5, 5 / 3, .6) - sliding_surface(x - h, 0 * x, 5, 5,
                                                                              5 / 3, .6)) / 2 / h
    assert num[0] == pytest.approx(psi(x, 5, 5, 5 / 3, .6, 1e-3)[0], rel=1e-6)


def test_f2_is_f1_prime_times_f1():
    g = GeneralizedSuperTwisting()
    s = np.linspace(-3, 3, 601)
    s = s[np.abs(s) > 1e-3]
    h = 1e-7
    f1p = (g.f1(s + h) - g.f1(s - h)) / (2 * h)
    np.testing.assert_allclose(g.f2(s), f1p * g.f1(s), rtol=1e-5)
    f1, f2 = g.f1_f2(s)
    np.testing.assert_allclose(f1, g.f1(s), rtol=1e-13)
    np.testing.assert_allclose(f2, g.f2(s), rtol=1e-13)
    assert g.f1(np.array(0.0)) == 0 and g.f2(np.array(0.0)) == 0
    with pytest.raises(ValueError, match="alpha1"):
        GeneralizedSuperTwisting(alpha1=0.4)


def test_observer_error_decays_at_kII():
    """Constant lumped disturbance, no other error: η̃ decays as exp(−kII t) (20)."""
    hold = Reference((Sinusoid(0, 1, 0, 0.3), Sinusoid(0, 1, 0, 0.5)), "hold")
    d = Disturbance((DisturbanceTerm(offset=2.0), DisturbanceTerm(offset=-1.0)), "constant")
    for kII in (10.0, 25.0):
        r = simulate(Scenario(gains={"kII": kII}, x0=(0.3, 0.5), v0=(0.0, 0.0), reference=hold,
                              perturbation=NO_PERTURBATION, disturbance=d, duration_s=0.5))
        tr = r.trajectory
        err = np.linalg.norm(tr.eta - tr.eta_hat, axis=1)
        window = (tr.t > 0.02) & (tr.t < 0.3)
        rate = -np.polyfit(tr.t[window], np.log(err[window]), 1)[0]
        print(f"kII = {kII}: fitted decay rate {rate:.3f} 1/s")
        assert rate == pytest.approx(kII, rel=0.05)
        assert np.ptp(tr.eta[:, 0]) < 1e-3 * np.abs(tr.eta[:, 0]).max()  # η is ~constant


def test_perturbed_model_follows_table1(two_link):
    pm = PerturbedModel(two_link.model, table1())
    t = 1.1
    got = pm.inertials(t)
    assert got["joint1"][0] == pytest.approx(10 + 0.5 * math.sin(t))
    assert got["joint2"][0] == pytest.approx(5 + 0.25 * math.sin(t))
    assert got["joint1"][1][0, 0] == pytest.approx(0.83 + 0.083 * math.sin(t))
    assert got["joint2"][1][0, 0] == pytest.approx(0.83 + 0.03 * math.cos(t))
    # the nominal model is untouched, and the centre of mass does not move
    assert two_link.model.inertias[1].mass == 10.0
    np.testing.assert_array_equal(pm.model.inertias[2].lever, two_link.model.inertias[2].lever)
    pm.precompute(np.array([0.0, t]))
    pm.at_index(1)
    assert pm.model.inertias[2].mass == pytest.approx(5 + 0.25 * math.sin(t))
    with pytest.raises(ValueError, match="does not have"):
        PerturbedModel(two_link.model, table1(("joint1", "elbow")))


def test_disturbance_and_reference_presets():
    d = table1_disturbance()
    np.testing.assert_allclose(d(2.0), [3 * math.sin(0.2), 1 - math.exp(-0.2)])
    th, dth, ddth = section51()(0.7)
    np.testing.assert_allclose(th, [math.sin(2.1), math.cos(2.1)])
    np.testing.assert_allclose(dth, [3 * math.cos(2.1), -3 * math.sin(2.1)])
    np.testing.assert_allclose(ddth, [-9 * math.sin(2.1), -9 * math.cos(2.1)])
    assert Disturbance.from_dict(d.to_dict()) == d
    assert Reference.from_dict(section51().to_dict()) == section51()
