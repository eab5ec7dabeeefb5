"""What the controller measures: quantisation, noise on q and on v, continuous joints, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxst import Scenario, load_robot, simulate
from fxst.controllers.base import ControlOutput
from fxst.engine import run_batch
from fxst.errors import ScenarioError
from fxst.plants.sensors import SensorModel
from fxst.scenario import resolve


class Probe:
    """Computed torque that keeps what it was shown: (q, v, e, ė) as measured."""

    name = "probe"

    def __init__(self):
        self.seen = []

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        self.seen.append((q.copy(), v.copy(), e.copy(), de.copy()))
        return ControlOutput(self.nominal.rnea(q, v, a_ref - 400.0 * e - 40.0 * de))

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


def probe_run(robot, sensors, duration=0.2):
    run = resolve(Scenario(duration_s=duration, sensors=sensors), robot)
    probe = Probe()
    res = run_batch(run, controller=probe, record_every=1)
    seen_q = np.array([s[0][:, 0] for s in probe.seen])
    seen_v = np.array([s[1][:, 0] for s in probe.seen])
    return res, seen_q, seen_v, probe


def test_velocity_noise_reaches_the_controller(two_link):
    res, _, seen_v, probe = probe_run(two_link, SensorModel(v_noise_rad_s=1e-2, seed=3))
    noise = seen_v - res.arrays["v"][:, :, 0]
    assert noise.std() == pytest.approx(1e-2, rel=0.1)
    assert abs(noise.mean()) < 2e-3
    # the controller's ė is the measured one
    de = np.array([s[3][:, 0] for s in probe.seen])
    np.testing.assert_allclose(de, seen_v - res.arrays["v_ref"][:, :, 0], atol=1e-15)


def test_position_noise_and_quantisation(two_link):
    res, seen_q, seen_v, _ = probe_run(two_link, SensorModel(q_noise_rad=1e-4, seed=1))
    noise = seen_q - res.arrays["q"][:, :, 0]
    assert noise.std() == pytest.approx(1e-4, rel=0.1)
    np.testing.assert_array_equal(seen_v, res.arrays["v"][:, :, 0])  # no noise asked on v
    counts = 2**12
    res, seen_q, _, _ = probe_run(two_link, SensorModel(encoder_counts_per_rev=counts))
    step = 2 * math.pi / counts
    np.testing.assert_allclose(seen_q / step, np.round(seen_q / step), atol=1e-9)
    assert np.abs(seen_q - res.arrays["q"][:, :, 0]).max() <= step / 2 + 1e-12


def test_noise_changes_the_run_and_the_seed_fixes_it(two_link):
    base = Scenario(duration_s=0.3)
    clean = simulate(base, two_link).metrics
    noisy = [simulate(base.replace(sensors=SensorModel(v_noise_rad_s=1e-3, seed=s)),
                      two_link).metrics for s in (0, 0, 1)]
    assert noisy[0] == noisy[1] and noisy[0] != noisy[2]
    assert noisy[0].chattering_index_Nm != clean.chattering_index_Nm


def test_sensors_on_continuous_joints_act_on_the_angle():
    kinova = load_robot("kinova")
    assert kinova.model.nq != kinova.model.nv
    res, seen_q, _, _ = probe_run(kinova, SensorModel(q_noise_rad=1e-3, seed=2), duration=0.05)
    assert res.failure == ("",)
    r = simulate(Scenario(robot="kinova", duration_s=0.05,
                          sensors=SensorModel(q_noise_rad=1e-5, encoder_counts_per_rev=2**16)),
                 kinova)
    assert r.ok


def test_a_batch_with_sensors_equals_its_runs_alone(two_link):
    sensors = SensorModel(encoder_counts_per_rev=2**14, q_noise_rad=1e-5, v_noise_rad_s=1e-3,
                          seed=5)
    from fxst.sweep.batch import simulate_batch

    scen = [resolve(Scenario(duration_s=0.2, sensors=sensors, x0=x0), two_link).scenario
            for x0 in ((1.5, 0.2), (0.3, -1.0))]
    batch = simulate_batch(scen, two_link, threads=1)
    for j, s in enumerate(scen):
        assert batch.metrics[j] == simulate(s, two_link).metrics


@pytest.mark.parametrize("kw", [{"seed": -1}, {"encoder_counts_per_rev": -5},
                                {"q_noise_rad": -1e-3}, {"v_noise_rad_s": float("nan")},
                                {"seed": 1.5}])
def test_bad_sensor_settings_are_refused(kw):
    with pytest.raises(ScenarioError, match=next(iter(kw))):
        SensorModel(**kw)
