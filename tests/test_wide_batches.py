"""Wide batches: the bench's chunks that share a loop (plant draws of a task, tasks of one robot
that differ only in the plant) simulated as one batch give every run the numbers of its chunk
alone, bit for bit; runs of another loop (sensors, controller) are never batched together."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas
import pytest

from fxst import load_robot
from fxst.bench import BenchOptions, load_suite, run_bench
from fxst.bench.runs.runner import (
    chunk_rows,
    controller_specs,
    order_batches,
    plan_batches,
    plan_chunks,
    record_every,
)
from fxst.bench.runs.store import read_bench_runs
from fxst.bench.tasks.suite import plan_tasks
from fxst.errors import ScenarioError
from fxst.sweep.batch import simulate_batch, split_result

TINY = Path(__file__).parent / "data" / "bench_tiny_suite.toml"
#: the tiny suite, 0.1 s, with a nominal, a random (2 plant draws x 2 states) and a payload task
WIDE = (TINY.read_text().replace("duration_s = 0.5", "duration_s = 0.1")
        + '\n[[conditions]]\nname = "nominal"\nperturbation = "none"\ndisturbance = "none"\n'
        + '\n[[conditions]]\nname = "random20"\nperturbation = "random:20%"\n'
        + '\n[[conditions]]\nname = "payload"\nrequires = "payload"\nperturbation = "default"\n'
        + 'scenario = { payload = { mass_kg = 1.0 } }\n'
        + '\n[[conditions]]\nname = "actuator"\nperturbation = "default"\n'
        + 'scenario = { actuator_delay_ticks = 2, actuator_bandwidth_hz = 50.0 }\n'
        + '\n[[conditions]]\nname = "push"\nperturbation = "default"\n'
        + 'scenario = { push = { impulse_Ns = 0.5, t0_s = 0.05 } }\n'
        + '\n[[conditions]]\nname = "friction"\nperturbation = "default"\n'
        + 'scenario = { friction = "1.0,0.5", plant = "mujoco-native" }\n'
        + '\n[[conditions]]\nname = "unlimited"\nabout = "unlimited torque"\n'
        + 'perturbation = "default"\nsaturate = false\n')


@pytest.fixture(scope="module")
def wide_suite(tmp_path_factory):
    path = tmp_path_factory.mktemp("wide") / "wide.toml"
    path.write_text(WIDE)
    return path


def _plan(path: Path, controllers: list[str]):
    st = load_suite(path)
    tasks, _ = plan_tasks(st, quick=False)
    robots = {"two_link": load_robot("two_link")}
    specs = controller_specs(controllers, st)  # the references added, as run_bench does
    return st, plan_chunks(st, specs, tasks, robots, quick=False), robots


def test_plan_batches_groups_plants_and_controllers_of_one_loop_and_nothing_else(wide_suite):
    from fxst.sweep.batch import plant_key

    st, chunks, _ = _plan(wide_suite, ["fixtc", "pid"])
    batches = plan_batches(chunks)
    assert sorted(i for b in batches for i in b) == [c.chunk_id for c in chunks]
    for b in batches:
        assert len({chunks[i].scenarios[0].saturate for i in b}) == 1
        plants = [plant_key(chunks[i].scenarios[0]) for i in b]
        # the chunks of one plant next to each other (one block of the plant stack), the
        # Pinocchio plants first (one RK4 for them)
        assert len([p for j, p in enumerate(plants) if j == 0 or p != plants[j - 1]]) == \
            len(set(plants))
        kinds = [chunks[i].scenarios[0].plant != "pinocchio" for i in b]
        assert kinds == sorted(kinds)
    by_task = {(chunks[i].controller, chunks[i].task.task_id): b for b in batches for i in b}
    # inertial, nominal, both draws of random20, payload, the delayed, lagged actuator, the
    # push, the noisy sensors and MuJoCo's friction share one batch, with every controller
    # (fixtc, pid and the two references)
    shared = by_task["fixtc", "two_link/inertial"]
    assert {chunks[i].task.task_id for i in shared} == {
        "two_link/inertial", "two_link/nominal", "two_link/random20", "two_link/payload",
        "two_link/actuator", "two_link/push", "two_link/sensors", "two_link/friction"}
    assert chunks[shared[-1]].task.task_id == "two_link/friction"  # MuJoCo's block last
    assert {chunks[i].controller for i in shared} == {"fixtc", "pid", "ctc",
                                                      "fxst.bench.pd_gravity:PDGravity"}
    assert sorted(chunks[i].plant_draw for i in shared
                  if chunks[i].task.task_id == "two_link/random20"
                  and chunks[i].controller == "pid") == [0, 1]
    assert by_task["fixtc", "two_link/unlimited"] != shared  # not clipped: another loop
    assert by_task["pid", "two_link/unlimited"] == by_task["fixtc", "two_link/unlimited"]
    # the column cap: never more runs than asked, no chunk split
    for cap in (4, 6):
        for b in plan_batches(chunks, cap):
            assert sum(len(chunks[i].run_ids) for i in b) <= cap
    assert max(len(b) for b in plan_batches(chunks, 4)) == 2  # 2-run chunks, 2 at most


def test_batches_run_a_robot_at_a_time_the_dearest_first(wide_suite):
    """The bench hands its batches to the workers a robot at a time (in the order of their first
    batches), each robot's by plant run-steps, the dearest first, ties in plan order."""
    import dataclasses

    st, chunks, _ = _plan(wide_suite, ["fixtc", "pid"])
    # the second half of the chunks on another robot, so that two robots interleave
    other = dataclasses.replace(chunks[0].task, robot="ur5")
    chunks = [c if c.chunk_id % 2 else dataclasses.replace(c, task=other) for c in chunks]
    batches = [(c.chunk_id,) for c in chunks] + [(0, 2), (1, 3, 5)]
    ordered = order_batches(batches, chunks)
    assert sorted(ordered) == sorted(batches)
    robots = [chunks[b[0]].task.robot for b in ordered]
    assert robots == sorted(robots, key=[chunks[b[0]].task.robot for b in batches].index)

    def steps(b):
        s = chunks[b[0]].scenarios[0]
        return round(s.duration_s / s.dt_s) * sum(len(chunks[i].run_ids) for i in b)

    for robot in set(robots):
        mine = [b for b in ordered if chunks[b[0]].task.robot == robot]
        assert [steps(b) for b in mine] == sorted((steps(b) for b in mine), reverse=True)
        ties = [b for b in mine if steps(b) == steps(mine[-1])]
        assert ties == [b for b in batches if b in ties]  # ties in plan order
    assert ordered[0] == (0, 2)  # ur5's first (chunk 0), its two-chunk batch the dearest
    assert next(b for b in ordered if robots[ordered.index(b)] == "two_link") == (1, 3, 5)


PD_PLUGIN = """
import numpy as np
from fxst.controllers import ControllerBase, ControlOutput


class GoodPD(ControllerBase):
    name = "good_pd"

    def reset(self, nominal, q, v, e, de):
        return np.zeros((0, e.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        return ControlOutput(u=-100.0 * e - 20.0 * de)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x
"""


def test_a_plugin_shares_a_batch_with_itself_only(wide_suite, tmp_path):
    """A plug-in's chunks run in a child process of their own: never in a batch with another
    controller's; fxst's own (the ``fxst.…:Class`` reference among them) share batches."""
    (tmp_path / "good.py").write_text(PD_PLUGIN)
    st, chunks, _ = _plan(wide_suite, ["fixtc", f"{tmp_path / 'good.py'}:GoodPD"])
    spec = next(c.controller for c in chunks if c.controller.endswith(":GoodPD"))
    for b in plan_batches(chunks):
        owners = {chunks[i].controller == spec for i in b}
        assert len(owners) == 1
    assert any({"fixtc", "fxst.bench.pd_gravity:PDGravity"} <= {chunks[i].controller for i in b}
               for b in plan_batches(chunks))


def test_bench_rows_equal_each_chunk_alone(wide_suite, tmp_path):
    """The rows of a bench run in wide batches are those of its chunks simulated one by one
    (the planning of today's bench), every number bit for bit."""
    st, chunks, robots = _plan(wide_suite, ["fixtc"])
    assert any(len(b) >= 4 for b in plan_batches(chunks))  # the bench below does batch wide
    out = tmp_path / "b"
    run_bench(wide_suite, out, BenchOptions(controllers=("fixtc",), workers=1, progress=False,
                                            leaderboard=False))
    wide = read_bench_runs(out).sort_values("run_id").reset_index(drop=True)
    rows = []
    for c in chunks:
        res = simulate_batch(c.scenarios, robots["two_link"], 1,
                             record_every(c.scenarios[0].control_period_s or st.dt_s))
        rows += chunk_rows(st, c, res, False, robots["two_link"])
    alone = pandas.DataFrame(rows).sort_values("run_id").reset_index(drop=True)
    assert len(wide) == len(alone) == sum(len(c.run_ids) for c in chunks)
    assert (wide["velocity_limit_violation_s"] >= 0).all()
    cols = [c for c in alone.columns if c in wide.columns]
    assert {"cost", "iae_norm_rad_s", "energy_N2m2s_j1", "t_fail_s",
            "velocity_limit_violation_s", "scenario"} <= set(cols)
    pandas.testing.assert_frame_equal(wide[cols], alone[cols], check_exact=True,
                                      check_dtype=False)


def test_a_batch_of_plants_equals_each_plant_alone():
    """Eight blocks of one batch (nominal, Table 1 perturbed, a payload, friction and armature;
    a delayed and lagged actuator; a push at the end-effector; MuJoCo's own integrator with
    Coulomb friction between Pinocchio plants; noisy encoders), one of one column: metrics,
    failures and every recorded signal bit-equal alone."""
    from fxst import Scenario
    from fxst.families.push import Push
    from fxst.plants.payload import Payload
    from fxst.plants.perturbation import Perturbation
    from fxst.plants.sensors import SensorModel

    robot = load_robot("two_link")
    base = Scenario(robot="two_link", controller="fixtc", duration_s=0.05, dt_s=2e-4,
                    saturate=True)
    plants = [base.replace(perturbation=Perturbation()), base, base.replace(payload=Payload(1.0)),
              base.replace(friction="5,2", armature="0.05"),
              base.replace(actuator_delay_ticks=2, actuator_bandwidth_hz=50.0),
              base.replace(push=Push(0.5, (0.0, 1.0, 0.0), t0_s=0.01, duration_s=0.02)),
              base.replace(plant="mujoco-native", friction="5,2"),
              base.replace(sensors=SensorModel(65536, 1e-5, 1e-3, seed=3))]
    plants.insert(3, plants.pop(6))  # MuJoCo between Pinocchio plants
    groups = [[p.replace(x0=(1.0 + 0.3 * j, 0.2 - 0.1 * j)) for j in range(n)]
              for p, n in zip(plants, (2, 1, 3, 2, 2, 2, 2, 3), strict=True)]
    batch = simulate_batch([s for g in groups for s in g], robot, threads=1, record_every=5)
    parts = split_result(batch, [len(g) for g in groups])
    for g, part in zip(groups, parts, strict=True):
        alone = simulate_batch(g, robot, threads=1, record_every=5, backend="pool")
        assert part.metrics == alone.metrics and part.failure == alone.failure
        assert np.array_equal(part.e0, alone.e0)
        assert part.trajectory.keys() == alone.trajectory.keys()
        for k, arr in alone.trajectory.items():
            assert np.array_equal(part.trajectory[k], arr), k
    sat = [simulate_batch(g, robot, threads=1, backend="pool") for g in groups]
    assert np.array_equal(np.concatenate([m.metrics[0].saturated_time_s for m in sat]),
                          np.concatenate([p.metrics[0].saturated_time_s for p in parts]))
    # the plants do differ: the same state under each gives other numbers
    assert len({p.metrics[0] for p in parts}) == len(parts)


def test_a_batch_refuses_runs_of_another_loop_and_a_bad_split():
    from fxst import Scenario

    robot = load_robot("two_link")
    s = Scenario(robot="two_link", duration_s=0.01)
    with pytest.raises(ScenarioError, match="differ only in x0, v0, their plant"):
        simulate_batch([s, s.replace(duration_s=0.02)], robot, threads=1)
    res = simulate_batch([s, s], robot, threads=1)
    with pytest.raises(ValueError, match=r"blocks of \[1, 2\] runs do not split a batch of 2"):
        split_result(res, [1, 2])
