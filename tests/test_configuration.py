"""The configuration space over columns (:mod:`fxst.robots.configuration`) against Pinocchio's
per-column ``integrate`` and ``difference``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from fxst import load_robot
from fxst.robots import configuration
from fxst.robots.configuration import ConfigurationSpace, space_like_pinocchio
from fxst.robots.dynamics import (
    SPACE_MIN_COLUMNS_DIFFERENCE,
    SPACE_MIN_COLUMNS_INTEGRATE,
    Dynamics,
    PoolDynamics,
)

#: a few ulp of a unit complex / an angle of at most π: the elementary functions (sin, cos,
#: asin, acos) numpy and Pinocchio call may come from different libraries on some CPUs
TOL = 8 * np.finfo(float).eps * np.pi


def _chain(joints: list[pin.JointModel]) -> pin.Model:
    """A serial chain of ``joints``, each link 1 kg (Pinocchio's model, no URDF)."""
    model = pin.Model()
    parent = 0
    for k, joint in enumerate(joints):
        parent = model.addJoint(parent, joint, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])),
                                f"j{k}")
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.zeros(3), np.eye(3)),
                                pin.SE3.Identity())
    return model


MIXED = [pin.JointModelRUBX(), pin.JointModelRY(), pin.JointModelPZ(), pin.JointModelRUBY(),
         pin.JointModelRevoluteUnaligned(0.0, 0.6, 0.8), pin.JointModelRUBZ(),
         pin.JointModelTranslation()]


def _configurations(model: pin.Model, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    neutral = pin.neutral(model)
    return np.stack([pin.integrate(model, neutral, rng.uniform(-4, 4, model.nv))
                     for _ in range(n)], axis=1)


def _per_column(f, model, a, b, rows):
    return np.stack([f(model, a[:, j], b[:, j]) for j in range(a.shape[1])], axis=1)


@pytest.mark.parametrize("which", ["kinova", "mixed"])
def test_integrate_and_difference_are_pinocchios_per_column(which):
    """Every column of a batch: ``q ⊕ dv`` and ``q1 ⊖ q0`` as Pinocchio's own calls give them
    (within a few ulp), over steps from 1e-7 to 3 rad and every branch of SO(2)'s log."""
    model = load_robot("kinova").model if which == "kinova" else _chain(MIXED)
    space = ConfigurationSpace.of(model)
    assert space is not None and space.cos_q.size >= 2  # continuous joints present
    n = 400
    q0, q1 = _configurations(model, n, 1), _configurations(model, n, 2)
    for rows in (space.cos_q, space.sin_q):  # off the unit circle by 1e-9, as after many
        q0[rows, ::3] *= 1.0 + 1e-9          # steps: the renormalisation shows
    rng = np.random.default_rng(3)
    dv = rng.normal(size=(model.nv, n)) * 10.0 ** rng.integers(-7, 1, size=(1, n))
    got = space.integrate(q0, dv)
    assert np.abs(got - _per_column(pin.integrate, model, q0, dv, model.nq)).max() <= TOL
    near = space.integrate(q0, 1e-3 * dv)  # within the asin band of log (trace > 2 − 1e-2)
    for a, b in ((q0, q1), (q0, near), (q0, q0)):
        want = _per_column(pin.difference, model, a, b, model.nv)
        assert np.abs(space.difference(a, b) - want).max() <= TOL
    assert np.array_equal(space.difference(q0, q0), np.zeros((model.nv, n)))
    # antipodal: the angle is ±π (up to acos's conditioning at −1, the configurations being
    # normalised to rounding), the sign Pinocchio gives
    flipped = q0.copy()
    for c in space.cos_q:
        flipped[c:c + 2] = -q0[c:c + 2]
    d = space.difference(q0, flipped)
    want = _per_column(pin.difference, model, q0, flipped, model.nv)
    assert np.abs(np.abs(d[space.so2_v]) - np.pi).max() < 1e-6
    assert np.abs(d - want).max() <= TOL


def test_one_column_broadcasts_against_many():
    """The reference (one column) against N configurations, either side."""
    model = load_robot("kinova").model
    space = ConfigurationSpace.of(model)
    assert space is not None
    q, ref = _configurations(model, 5, 4), _configurations(model, 1, 5)
    assert np.array_equal(space.difference(ref, q),
                          space.difference(np.repeat(ref, 5, axis=1), q))
    assert np.array_equal(space.difference(q, ref),
                          space.difference(q, np.repeat(ref, 5, axis=1)))


def test_a_joint_it_does_not_cover_keeps_pinocchios_per_column_calls():
    """A spherical joint: no :class:`ConfigurationSpace`, and :class:`Dynamics` gives exactly
    Pinocchio's per-column results."""
    model = _chain([pin.JointModelRUBX(), pin.JointModelSpherical()])
    assert ConfigurationSpace.of(model) is None
    dyn = Dynamics(model)
    assert dyn.space is None
    q0, q1 = _configurations(model, 6, 6), _configurations(model, 6, 7)
    dv = np.random.default_rng(8).normal(size=(model.nv, 6))
    assert np.array_equal(dyn.integrate(q0, dv), _per_column(pin.integrate, model, q0, dv, 0))
    assert np.array_equal(dyn.difference(q0, q1),
                          _per_column(pin.difference, model, q0, q1, 0))


@pytest.mark.parametrize("which", ["kinova", "mixed"])
def test_a_column_alone_gets_the_bits_it_gets_among_others(which):
    """Alone (Pinocchio's call) or in a batch (the space, where it reproduces Pinocchio; else
    Pinocchio's calls too), a column gets the same bits, over every branch of SO(2)'s log and
    NaN / inf columns, with either backend of :class:`fxst.robots.dynamics.Dynamics`."""
    model = load_robot("kinova").model if which == "kinova" else _chain(MIXED)
    single, pool = Dynamics(model), PoolDynamics(model, threads=1)
    assert (single.space is None) == (pool.space is None)
    space = ConfigurationSpace.of(model)
    assert space is not None
    n = max(SPACE_MIN_COLUMNS_INTEGRATE, SPACE_MIN_COLUMNS_DIFFERENCE) + 8  # the space's path
    q = _configurations(model, n, 9)
    q[:, 1] *= 1.0 + 1e-9
    dv = np.random.default_rng(10).normal(size=(model.nv, n))
    dv[0, 2], dv[-1, 3], dv[:, 4] = np.inf, np.nan, 1e-6 * dv[:, 4]
    with np.errstate(invalid="ignore"):
        both = pool.integrate(q, dv)
        assert np.isnan(both[:, 2]).any() and np.isfinite(both[:, 5:]).all()
        for j in range(n):
            for dyn in (single, pool):
                alone = dyn.integrate(q[:, j:j + 1], dv[:, j:j + 1])
                assert np.array_equal(alone[:, 0], both[:, j], equal_nan=True)
        flipped = q.copy()
        flipped[space.cos_q], flipped[space.sin_q] = -q[space.cos_q], -q[space.sin_q]
        for q1 in (_configurations(model, n, 11), q, flipped, pool.integrate(q, 1e-4 * dv),
                   both):
            diff = pool.difference(q, q1)
            for j in range(n):
                alone = single.difference(q[:, j:j + 1], q1[:, j:j + 1])
                assert np.array_equal(alone[:, 0], diff[:, j], equal_nan=True)


def test_few_columns_keep_pinocchios_calls(monkeypatch):
    """Below :data:`SPACE_MIN_COLUMNS_INTEGRATE` / ``…_DIFFERENCE`` columns the dynamics call
    Pinocchio per column (cheaper there); from it on, the space (where it is used at all)."""
    model = load_robot("kinova").model
    dyn = Dynamics(model)

    def refuse(*_args):
        raise AssertionError("the space was called")

    monkeypatch.setattr(ConfigurationSpace, "integrate", refuse)
    monkeypatch.setattr(ConfigurationSpace, "difference", refuse)
    for op, n in ((dyn.integrate, SPACE_MIN_COLUMNS_INTEGRATE),
                  (dyn.difference, SPACE_MIN_COLUMNS_DIFFERENCE)):
        q = _configurations(model, n, 12)
        b = _configurations(model, n, 13) if op == dyn.difference else np.zeros((model.nv, n))
        assert op(q[:, :-1], b[:, :-1]).shape[1] == n - 1
        if dyn.space is not None:
            with pytest.raises(AssertionError, match="space was called"):
                op(q, b)


def test_a_space_off_pinocchio_by_one_ulp_is_not_used(monkeypatch):
    """The probe of :func:`space_like_pinocchio` refuses a space whose integrate is one ulp off
    Pinocchio's on some column: the dynamics then keep Pinocchio's per-column calls."""
    model = load_robot("kinova").model
    exact = ConfigurationSpace.integrate

    def off(self, q, dv):
        out = exact(self, q, dv)
        out[0, -1] = np.nextafter(out[0, -1], np.inf)
        return out

    monkeypatch.setattr(configuration, "_CHECKED", {})
    monkeypatch.setattr(ConfigurationSpace, "integrate", off)
    assert space_like_pinocchio(model) is None
    assert Dynamics(model).space is None
    # a vector space has nothing to probe: its space is plain addition
    assert space_like_pinocchio(load_robot("ur5").model) is not None
