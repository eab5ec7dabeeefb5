"""The URDF's Pinocchio dynamics equal the closed form of EQUATIONS.md (Table 1 arm)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fxst.robots.dynamics import Dynamics
from fxst.robots.robot import robots_dir

M1, M2, L1, LC1, LC2, I1, I2, G = 10.0, 5.0, 1.0, 0.5, 0.25, 0.83, 0.83, 9.81


def closed_form(q, v):
    """M, N, G of EQUATIONS.md for the Table 1 arm."""
    c2 = np.cos(q[1])
    m11 = M1 * LC1**2 + I1 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    h = M2 * L1 * LC2 * np.sin(q[1])
    n = np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])
    g = np.array([(M1 * LC1 + M2 * L1) * G * np.cos(q[0]) + M2 * LC2 * G * np.cos(q[0] + q[1]),
                  M2 * LC2 * G * np.cos(q[0] + q[1])])
    return np.array([[m11, m12], [m12, m22]]), n, g


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(12345)
    return rng.uniform(-np.pi, np.pi, (100, 2)), rng.uniform(-5, 5, (100, 2)), \
        rng.uniform(-20, 20, (100, 2))


def test_urdf_is_shipped():
    assert (robots_dir() / "two_link" / "two_link.urdf").is_file()


def test_mass_coriolis_gravity_match_closed_form(two_link, states):
    dyn = Dynamics(two_link.model)
    for q, v, _ in zip(*states, strict=True):
        m_cf, n_cf, g_cf = closed_form(q, v)
        np.testing.assert_allclose(dyn.mass_matrix(q), m_cf, atol=1e-10, rtol=0)
        np.testing.assert_allclose(dyn.coriolis_matrix(q, v) @ v, n_cf @ v, atol=1e-10, rtol=0)
        np.testing.assert_allclose(dyn.gravity(q), g_cf, atol=1e-10, rtol=0)


def test_rnea_and_aba_are_the_closed_form_and_inverse(two_link, states):
    dyn = Dynamics(two_link.model)
    for q, v, a in zip(*states, strict=True):
        m_cf, n_cf, g_cf = closed_form(q, v)
        tau = dyn.rnea(q[:, None], v[:, None], a[:, None])[:, 0]
        np.testing.assert_allclose(tau, m_cf @ a + n_cf @ v + g_cf, atol=1e-9, rtol=0)
        np.testing.assert_allclose(dyn.aba(q[:, None], v[:, None], tau[:, None])[:, 0], a,
                                   atol=1e-9, rtol=0)


def test_gravity_lifts_with_positive_q(two_link):
    """q is measured from the horizontal: G1 is largest at q = 0 and vanishes straight up."""
    dyn = Dynamics(two_link.model)
    assert dyn.gravity(np.zeros(2))[0] == pytest.approx((M1 * LC1 + M2 * L1 + M2 * LC2) * G)
    assert abs(dyn.gravity(np.array([np.pi / 2, 0.0]))[0]) < 1e-9
    assert np.allclose(two_link.model.gravity.linear, [0, 0, -9.81])


def test_batched_columns_equal_single_calls(two_link, states):
    dyn = Dynamics(two_link.model)
    q, v, a = (x[:5].T.copy() for x in states)
    batch = dyn.rnea(q, v, a)
    for j in range(5):
        single = pin.rnea(two_link.model, two_link.model.createData(), q[:, j], v[:, j], a[:, j])
        np.testing.assert_array_equal(batch[:, j], single)


def test_continuous_joint_integrate_and_difference():
    """nq != nv is not assumed away: a continuous joint goes through pin.integrate/difference."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRUBX(), pin.SE3.Identity(), "j")
    model.appendBodyToJoint(jid, pin.Inertia.FromBox(1.0, 0.1, 0.1, 1.0), pin.SE3.Identity())
    dyn = Dynamics(model)
    assert (dyn.nq, dyn.nv, dyn.euclidean) == (2, 1, False)
    q0 = pin.neutral(model)[:, None]
    q1 = dyn.integrate(q0, np.array([[3.0]]))
    np.testing.assert_allclose(q1[:, 0], [np.cos(3.0), np.sin(3.0)], atol=1e-12)
    np.testing.assert_allclose(dyn.difference(q0, q1), [[3.0]], atol=1e-12)
