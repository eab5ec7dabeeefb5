"""The cheaper tick's parts compute what the longer forms did: the saturation's clip, a constant
perturbation set once on the plant's copy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from fxst import load_robot
from fxst.clock import Clock
from fxst.plants.disturbance import zero as zero_disturbance
from fxst.plants.perturbation import PerturbedModel, from_spec
from fxst.plants.plant import PinocchioPlant, PlantParts
from fxst.robots.dynamics import ABA_CONVENTION


def test_saturation_clips_as_np_clip_and_counts_the_clipped_time():
    from fxst.plants.actuator import Saturation

    sat = Saturation([2.0, 0.0], n_ticks=3)  # joint 2: no limit
    sat.reset(2, 3, 0.5)
    u = np.array([[3.0, -2.5, np.nan], [1e9, -0.0, 1.0]])
    out = sat(0, u)
    assert np.array_equal(out, np.clip(u, -sat.limit, sat.limit), equal_nan=True)
    assert np.signbit(out[1, 1])
    assert sat.saturated_s.tolist() == [[0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]
    sat(1, u)
    sat(3, u)  # the final tick is held over no period
    assert sat.saturated_s.tolist() == [[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
    inside = np.array([[1.0, 2.0, -2.0], [5.0, 5.0, 5.0]])
    assert sat(2, inside) is inside  # nothing clipped: the command itself


def test_a_constant_perturbation_is_set_once_with_the_bits_of_its_schedule():
    robot = load_robot("ur5")
    pert = from_spec("random:0.2:7", robot.joint_names)  # constant factors per link
    varying = from_spec("sinusoidal:0.05:1", robot.joint_names)
    clock = Clock(4e-4, 1, 10)
    rng = np.random.default_rng(0)
    q, v = rng.uniform(-1, 1, (6, 3)), rng.uniform(-1, 1, (6, 3))
    tau = rng.uniform(-20, 20, (6, 3))
    for p, constant in ((pert, True), (varying, False)):
        for pool in (False, True):
            plant = PinocchioPlant(robot.model, PlantParts(p, zero_disturbance(6)), clock,
                                   n_runs=3, pool=pool)
            assert (plant.schedule.inertials is None) == constant
            ref = PerturbedModel(robot.model, p)
            for h in (0, 1, 5):
                model = ref.at(clock.stage_time(h))
                data = model.createData()
                want = np.stack([pin.aba(model, data, q[:, j], v[:, j], tau[:, j],
                                         ABA_CONVENTION) for j in range(3)], axis=1)
                assert np.array_equal(plant.accel(h, q, v, tau), want), (p.name, pool, h)
    nominal = pin.aba(robot.model, robot.model.createData(), q[:, 0], v[:, 0], tau[:, 0],
                      ABA_CONVENTION)
    assert not np.array_equal(want[:, 0], nominal)  # the perturbation does change the plant
