"""Task families (fxst/families): the references, the end-effector figures against cases worked
by hand, the push through the plant, replay, and the suite's family tasks beside the unchanged
tracking tasks."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from fxst.engine import run_batch
from fxst.errors import ScenarioError
from fxst.families import ee_figures as ee
from fxst.families.cartesian_path import CartesianPath, JointSpline, path_reference
from fxst.families.figures import FIGURE_COLUMNS, run_figures
from fxst.families.pick import pick_payload, pick_reference
from fxst.families.point_to_point import (
    LAST_MOVE_TORQUE_FRACTION,
    PointToPoint,
    minimum_jerk,
    point_to_point_reference,
)
from fxst.families.push import Push, PushTorque
from fxst.families.registry import family_changes, family_task, reference_from_dict
from fxst.families.speed import at_speed
from fxst.plants.disturbance import zero
from fxst.plants.payload import Payload, end_effector_frame
from fxst.plants.perturbation import from_spec
from fxst.reference import Reference
from fxst.robots.catalog import load_robot
from fxst.scenario import Scenario, resolve, robot_defaults
from fxst.simulation import simulate


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def _fd_consistent(ref, t0: float, t1: float) -> None:
    """θ̇ and θ̈ are the time derivatives of θ and θ̇ (central differences)."""
    t = np.linspace(t0, t1, 20001)
    h = t[1] - t[0]
    th, dth, ddth = ref.sample(t)
    scale = max(1.0, float(np.abs(dth).max()))
    assert np.allclose((th[2:] - th[:-2]) / (2 * h), dth[1:-1], atol=1e-4 * scale)
    scale2 = max(1.0, float(np.abs(ddth).max()))
    assert np.allclose((dth[2:] - dth[:-2]) / (2 * h), ddth[1:-1], atol=2e-3 * scale2)


# --- point_to_point -------------------------------------------------------------------------

def test_minimum_jerk_rest_to_rest():
    s, ds, dds = minimum_jerk(np.array([0.0, 0.5, 1.0]))
    assert s.tolist() == [0.0, 0.5, 1.0]
    assert ds[0] == ds[2] == 0.0 and dds[0] == dds[2] == 0.0
    assert ds[1] == pytest.approx(1.875)  # the peak speed of the quintic, 15/8


def test_point_to_point_reference(ur5):
    th0 = robot_defaults(ur5)["reference"](0.0)[0]
    ref = point_to_point_reference(ur5.model, th0)
    assert len(ref.poses) == 4 and np.allclose(ref.poses[0], th0)
    _fd_consistent(ref, 0.0, ref.ends_s[-1] + 0.1)
    for i, (t0, t1) in enumerate(zip(ref.starts_s, ref.ends_s, strict=True)):
        for t, pose in ((t0, ref.poses[i]), (t1, ref.poses[i + 1])):
            th, dth, ddth = ref(t)  # rest-to-rest: at the pose, at rest, no acceleration
            assert np.allclose(th, pose, atol=1e-12)
            assert np.abs(dth).max() < 1e-12 and np.abs(ddth).max() < 1e-9
    distances = [np.abs(np.subtract(b, a)).max() for a, b in zip(ref.poses[:-1], ref.poses[1:],
                                                                 strict=True)]
    assert distances == sorted(distances) and distances[0] < distances[-1]  # several distances
    # the last move near the effort limits: its peak nominal torque within 10 % below the target
    t = np.linspace(ref.starts_s[-1], ref.ends_s[-1], 201)
    th, dth, ddth = ref.sample(t)
    data = ur5.model.createData()
    peak = max(float(np.max(np.abs(pin.rnea(ur5.model, data, th[k], dth[k], ddth[k]))
                            / ur5.model.effortLimit)) for k in range(t.size))
    assert 0.7 * LAST_MOVE_TORQUE_FRACTION < peak <= LAST_MOVE_TORQUE_FRACTION + 1e-3


def test_point_to_point_refuses_overlapping_moves():
    with pytest.raises(ScenarioError, match="each ending before the next"):
        PointToPoint(((0.0,), (1.0,), (0.0,)), (0.0, 0.5), (1.0, 1.0))


# --- cartesian_path -------------------------------------------------------------------------

def test_joint_spline_derivatives_and_ends():
    t = np.linspace(0.0, 1.0, 11)
    y = np.stack([np.sin(2 * t), t ** 2], axis=1)
    sp = JointSpline(tuple(t), tuple(map(tuple, y)))
    _fd_consistent(sp, 0.001, 0.999)
    for tk, yk in zip(t, y, strict=True):
        assert np.allclose(sp(tk)[0], yk, atol=1e-12)
    assert np.abs(sp(0.0)[1]).max() < 1e-12 and np.abs(sp(1.0)[1]).max() < 1e-12  # clamped
    th, dth, ddth = sp(2.0)  # after the last knot: the end value, at rest
    assert np.allclose(th, y[-1]) and not dth.any() and not ddth.any()


@pytest.mark.parametrize("shape", ["line", "circle"])
def test_ik_reaches_the_path_on_the_nominal_model(ur5, shape):
    th0 = robot_defaults(ur5)["reference"](0.0)[0]
    q0 = pin.integrate(ur5.model, pin.neutral(ur5.model), th0)
    ref = path_reference(ur5.model, q0, shape, t_offset_s=0.2)
    path = CartesianPath.from_dict({k: v for k, v in ref.path.items()
                                    if k not in ("t0_s", "frame")})
    t = np.linspace(0.0, path.duration_s, 301)
    th, _, _ = ref.sample(t + 0.2)
    p, rot = ee.ee_poses(ur5.model, end_effector_frame(ur5.model),
                         np.array([pin.integrate(ur5.model, pin.neutral(ur5.model), x)
                                   for x in th]))
    want = path.position(t)
    assert np.linalg.norm(p - want, axis=1).max() < 1e-5  # 0.01 mm
    rot0 = np.array(path.rotation).reshape(3, 3)
    assert max(np.linalg.norm(pin.log3(rot0.T @ r)) for r in rot) < 1e-4  # orientation held
    # the commanded path itself: a straight line of the stated length, or a circle of radius r
    if shape == "line":
        d = want - want[0]
        assert np.linalg.norm(np.cross(d, np.array(path.axis_u)), axis=1).max() < 1e-12
        assert np.linalg.norm(want[-1] - want[0]) == pytest.approx(path.size_m)
    else:
        centre = np.array(path.start_m) - path.size_m * np.array(path.axis_u)
        assert np.allclose(np.linalg.norm(want - centre, axis=1), path.size_m)
    # the stated cruise speed in the middle of the path
    mid = t.size // 2
    speed = np.linalg.norm(want[mid + 1] - want[mid - 1]) / (t[mid + 1] - t[mid - 1])
    assert speed == pytest.approx(path.speed_m_s, rel=1e-3)


# --- serialisation and replay ---------------------------------------------------------------

def test_reference_dicts_by_kind(two_link):
    d = two_link_changes(two_link, "point_to_point")["reference"].to_dict()
    assert d["kind"] == "point_to_point"
    assert reference_from_dict(json.loads(json.dumps(d))) == reference_from_dict(d)
    sinus = robot_defaults(two_link)["reference"]
    assert "kind" not in sinus.to_dict()  # the dicts written before the families
    assert isinstance(reference_from_dict(sinus.to_dict()), Reference)
    with pytest.raises(ScenarioError, match="unknown reference kind 'bezier'"):
        reference_from_dict({"kind": "bezier"})
    # a scenario without a push writes the config.json it wrote before
    assert "push" not in Scenario().to_dict()


def two_link_changes(robot, name):
    d = robot_defaults(robot)
    return family_changes(family_task(name), robot, d["reference"], 1.2)


@pytest.mark.parametrize("name", ["point_to_point", "circle", "pick", "push", "speed2x"])
def test_family_run_replays_bit_equal(two_link, name):
    ch = two_link_changes(two_link, name)
    ref = ch.get("reference", robot_defaults(two_link)["reference"])
    th0, dth0, _ = ref(0.0)
    s = Scenario(controller="ctc", dt_s=1e-3, x0=tuple(th0 + 0.01), v0=tuple(dth0),
                 saturate=True, **ch).replace(duration_s=0.6)
    first = simulate(s, two_link)
    again = simulate(Scenario.from_dict(json.loads(json.dumps(first.scenario.to_dict()))),
                     two_link)
    for k in ("q", "v", "u"):
        assert np.array_equal(getattr(first.trajectory, k), getattr(again.trajectory, k))


def test_speed_scales_the_frequencies(ur5):
    ref = robot_defaults(ur5)["reference"]
    fast = at_speed(ref, 2.0)
    t = np.linspace(0.0, 1.0, 11)
    assert np.allclose(fast.sample(t)[0], ref.sample(2 * t)[0])
    assert np.allclose(fast.sample(t)[1], 2 * ref.sample(2 * t)[1])


# --- push -----------------------------------------------------------------------------------

def test_push_impulse_and_torque(ur5):
    push = Push(1.5, (0.0, 3.0, 4.0), 0.2, 0.04)
    assert push.direction == pytest.approx((0.0, 0.6, 0.8))
    t = np.linspace(0.19, 0.25, 60001)
    f = np.array([push.force(x) for x in t])
    assert np.trapezoid(f, t, axis=0) == pytest.approx([0.0, 0.9, 1.2], abs=1e-6)  # J N·s
    q = np.stack([pin.randomConfiguration(ur5.model) for _ in range(3)], axis=1)
    tau = PushTorque(ur5.model, push)(0.22, q)
    data = ur5.model.createData()
    fid = ur5.model.getFrameId(end_effector_frame(ur5.model))
    for j in range(3):  # τ_ext = Jᵀ F, the linear Jacobian in the world's axes
        jac = pin.computeFrameJacobian(ur5.model, data, q[:, j], fid,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.allclose(tau[:, j], jac[:3].T @ push.force(0.22))
    assert not PushTorque(ur5.model, push)(0.3, q).any()


def test_push_single_equals_batch_column(two_link):
    ch = two_link_changes(two_link, "push")
    s = Scenario(controller="pid", dt_s=1e-3, duration_s=0.8, saturate=True, **ch)
    run = resolve(s, two_link)
    th0 = robot_defaults(two_link)["reference"](0.0)[0]
    x0 = th0[:, None] + np.array([[0.01, -0.02, 0.0], [0.0, 0.01, 0.02]])
    batch = run_batch(run, x0=x0, record_every=1)
    for j in range(3):
        alone = run_batch(run, x0=x0[:, j], record_every=1)
        for k in ("q", "v", "u"):
            assert np.array_equal(alone.arrays[k][:, :, 0], batch.arrays[k][:, :, j])
    unpushed = run_batch(resolve(s.replace(push=None), two_link), x0=x0, record_every=1)
    assert not np.array_equal(unpushed.arrays["q"], batch.arrays["q"])  # it acts


def test_push_refused_on_mujoco(two_link):
    s = Scenario(plant="mujoco", push=Push(1.0))
    pytest.importorskip("mujoco")
    with pytest.raises(ScenarioError, match="Pinocchio plant only"):
        resolve(s, two_link)


# --- end-effector figures, hand-worked cases ------------------------------------------------

def _line(n: int = 201):
    t = np.linspace(0.0, 1.0, n)
    p = np.stack([0.2 * t, np.zeros_like(t), np.full_like(t, 0.5)], axis=1)  # 0.2 m/s along x
    return t, p


def test_path_accuracy_straight_line_and_offset():
    t, p = _line()
    assert ee.path_accuracy_mm(p, p) == 0.0  # followed exactly
    offset = p + np.array([0.0, 0.003, -0.004])  # 5 mm off, perpendicular to the line
    assert ee.path_accuracy_mm(offset, p) == pytest.approx(5.0)
    lagging = np.roll(p, 5, axis=0)  # late along the path, but on it: the path is not the time
    lagging[:5] = p[0]
    assert ee.path_accuracy_mm(lagging, p) == pytest.approx(0.0, abs=1e-12)


def test_path_velocity_error():
    t, p = _line()
    assert ee.path_velocity_error_mm_s(t, p, p, (0.2, 0.8)) == pytest.approx(0.0, abs=1e-9)
    slow = p * np.array([0.9, 1.0, 1.0])  # 0.18 m/s instead of 0.2: 20 mm/s
    assert ee.path_velocity_error_mm_s(t, slow, p, (0.2, 0.8)) == pytest.approx(20.0)


def test_overshoot_and_time_outside_band():
    t = np.linspace(0.0, 1.0, 1001)
    start, target = np.zeros(3), np.array([0.1, 0.0, 0.0])
    x = 0.1 + 0.002 * np.sin(np.pi * t / 0.4) * (t < 0.4)  # 2 mm past the target, back at 0.4 s
    p = np.stack([x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    assert ee.overshoot_mm(p, start, target) == pytest.approx(2.0, rel=1e-6)
    assert ee.overshoot_mm(p[t >= 0.4], start, target) == pytest.approx(0.0, abs=1e-9)
    dev = np.abs(x - 0.1)
    # outside 1 mm while sin(πt/0.4) > 1/2, i.e. t ∈ (1/15, 1/3) s: back in at 1/3 s
    assert ee.time_outside_band_s(t, dev, 1e-3, 0.0) == pytest.approx(1 / 3, abs=1e-3)
    assert ee.time_outside_band_s(t, dev, 1e-2, 0.0) == 0.0
    assert math.isnan(ee.time_outside_band_s(t, np.full_like(t, 1.0), 1e-3, 0.0))


def test_pose_accuracy_repeatability_by_hand():
    offsets = np.array([[1e-3, 0, 0], [3e-3, 0, 0]])  # attained 1 mm and 3 mm past the command
    ap, rp = ee.pose_accuracy_repeatability(offsets)
    assert ap == pytest.approx(2.0)  # |mean| = 2 mm
    assert rp == pytest.approx(1.0)  # l = (1, 1) mm: mean 1, std 0
    offsets = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 3e-3]])
    ap, rp = ee.pose_accuracy_repeatability(offsets)
    l_ = np.array([1.0, 1.0, 2.0])  # distances from the mean (0, 0, 1) mm
    assert ap == pytest.approx(1.0) and rp == pytest.approx(l_.mean() + 3 * l_.std(ddof=1))


def test_final_pose_error_by_hand():
    p_cmd = np.zeros((2, 3))
    p = p_cmd + np.array([0.0, 0.0, 0.002])
    rot_cmd = np.repeat(np.eye(3)[None], 2, axis=0)
    rot = np.repeat(pin.exp3(np.array([0.0, 0.0, 0.003]))[None], 2, axis=0)
    pos, ang = ee.final_pose_error(p, rot, p_cmd, rot_cmd)
    assert pos == pytest.approx(2.0) and ang == pytest.approx(3.0)


def test_pick_static_deflection_under_pd(ur5):
    """A pick on the rigid (nominal) model under PD + nominal gravity: the end-effector settles
    at the static deflection J K⁻¹ Jᵀ m g, K = diag M0(q0) Kp (fxst.bench.pd_gravity)."""
    model = ur5.model
    th0 = robot_defaults(ur5)["reference"](0.0)[0]
    hold = PointToPoint((tuple(th0), tuple(th0)), (0.05,), (0.1,), "hold")
    mass, kp, kd = 2.0, 400.0, 40.0
    s = Scenario(robot="ur5", controller="fxst.bench.pd_gravity:PDGravity",
                 gains={"kp": kp, "kd": kd}, reference=hold, x0=tuple(th0),
                 v0=(0.0,) * 6, perturbation=from_spec("none", ur5.joint_names),
                 disturbance=zero(6), dt_s=1e-3, duration_s=1.5,
                 payload=Payload(mass, t0_s=0.2), record_every=10)
    res = simulate(s, ur5)
    q = res.trajectory.q
    fig = run_figures("pick", res.scenario, model, res.trajectory.t, q, res.trajectory.q_ref)
    # by hand: τ_payload = Jᵀ m g (g up, 9.81 m/s²), Δq = −K⁻¹ τ_payload, Δp = J Δq
    data = model.createData()
    q0 = pin.integrate(model, pin.neutral(model), th0)
    mdiag = np.diag(pin.crba(model, data, q0))
    jac = pin.computeFrameJacobian(model, data, q0, model.getFrameId(end_effector_frame(model)),
                                   pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    weight = mass * np.array([0.0, 0.0, -9.81])
    dp = jac @ (jac.T @ weight / (mdiag * kp))  # m
    got = np.array([fig[f"ee_final_d{a}_mm"] for a in "xyz"]) * 1e-3
    assert np.linalg.norm(dp) > 1e-4  # a deflection worth measuring (> 0.1 mm)
    assert np.allclose(got, dp, rtol=0.03, atol=0.03 * np.linalg.norm(dp))
    assert fig["pick_deviation_mm"] >= fig["ee_final_position_error_mm"] * 0.99
    assert math.isnan(fig["pick_recovery_time_s"])  # no integral action: never back in 1 mm


def test_pick_payload_and_move(ur5):
    th0 = robot_defaults(ur5)["reference"](0.0)[0]
    ref = pick_reference(ur5.model, th0)
    payload = pick_payload(ur5.model, ref)
    assert ref.starts_s[0] < payload.t0_s < ref.ends_s[0]  # part-way through the move
    assert payload.mass_kg > 0 and payload.frame is None  # at the end-effector


def test_figure_columns_named_with_units():
    assert all(c.endswith(("_mm", "_mrad", "_s", "_mm_s")) for c in FIGURE_COLUMNS)


# --- the suite's family tasks ---------------------------------------------------------------

def _suite_without_families(tmp_path):
    from importlib import resources

    text = resources.files("fxst.bench.tasks").joinpath("suite.toml").read_text(encoding="utf-8")
    path = tmp_path / "no_families.toml"
    path.write_text(text.split("\n[[families]]")[0].rsplit("\n# Task families", 1)[0] + "\n")
    return path


def test_suite_family_tasks_and_unchanged_tracking(tmp_path, ur5):
    from fxst.bench.tasks.suite import load_suite, plan_tasks, task_scenarios

    suite = load_suite()
    plain = load_suite(_suite_without_families(tmp_path))
    assert not plain.families and suite.families
    for quick in (False, True):
        tasks, _ = plan_tasks(suite, quick=quick)
        before, _ = plan_tasks(plain, quick=quick)
        tracking = [t for t in tasks if t.family == "tracking"]
        assert tracking == list(before)  # the same tracking tasks, in the same order
        fam = {t.task_id: t for t in tasks if t.family != "tracking"}
        robots = {r.name for r in suite.robots}  # both modes: every family on every robot
        assert {i.split("/")[0] for i in fam} == robots
        names = ("point_to_point", "line", "circle", "pick", "push") + (
            () if quick else ("speed0.5x", "speed2x"))  # speed: the full mode only
        assert set(fam) == {f"{r}/{n}" for r in robots for n in names}
    # a tracking task's scenarios are those of the suite without families
    task = next(t for t in plan_tasks(suite, quick=True)[0] if t.task_id == "ur5/nominal")
    a = task_scenarios(suite, task, "ctc", ur5, quick=True)
    b = task_scenarios(plain, task, "ctc", ur5, quick=True)
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]
    # a family task: its reference, states in its own band around the family's start
    task = next(t for t in plan_tasks(suite, quick=False)[0] if t.task_id == "ur5/pick")
    runs = task_scenarios(suite, task, "ctc", ur5, quick=False)
    assert all(isinstance(s.reference, PointToPoint) and s.payload is not None for s in runs)
    th0 = runs[0].reference(0.0)[0]
    e0 = np.array([s.x0 for s in runs]) - th0
    assert 0 < np.abs(e0).max() <= 0.01 + 1e-12


def test_bench_family_filter_and_errors(tmp_path):
    from fxst.bench.tasks.suite import BenchError, load_suite, plan_tasks

    suite = load_suite()
    tasks, _ = plan_tasks(suite, quick=True, families=("push", "cartesian_path"))
    assert {t.task_id for t in tasks} == {f"{r.name}/{n}" for r in suite.robots
                                          for n in ("line", "circle", "push")}
    assert {t.family for t in tasks} == {"push", "cartesian_path"}
    tasks, _ = plan_tasks(suite, quick=False, families=("speed",))
    assert len(tasks) == 2 * len(suite.robots) and {t.family for t in tasks} == {"speed"}
    tasks, _ = plan_tasks(suite, quick=False, only=("*/line",))
    assert {t.task_id for t in tasks} == {f"{r.name}/line" for r in suite.robots}
    with pytest.raises(BenchError, match="unknown family 'jump'; accepted: tracking"):
        plan_tasks(suite, quick=True, families=("jump",))
    bad = tmp_path / "bad.toml"
    bad.write_text(_suite_without_families(tmp_path).read_text()
                   + '\n[[families]]\nname = "juggle"\n')
    with pytest.raises(BenchError, match="unknown family 'juggle'"):
        load_suite(bad)


def test_cli_bad_family_is_one_line_exit_2():
    import subprocess
    import sys

    for argv in (["run", "--family", "juggle", "--duration", "0.01"],
                 ["bench", "--quick", "--family", "juggle", "--out", "/nonexistent/x"]):
        out = subprocess.run([sys.executable, "-m", "fxst", *argv], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2, out.stderr
        assert "unknown family 'juggle'" in out.stderr and "Traceback" not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


# --- the board per family -------------------------------------------------------------------

def test_family_scores_by_hand():
    from fxst.bench.verdict.aggregate import BootstrapScores
    from fxst.bench.verdict.families import family_scores, pose_accuracy_rows, task_families

    # 2 entries x 3 tasks (two tracking, one point_to_point), 4 bootstrap samples
    task = np.array([[1.0, 3.0, -2.0], [0.0, 0.5, 4.0]])
    samples = np.repeat(task[:, :, None], 4, axis=2) + np.arange(4)[None, None, :]
    e = np.zeros((2, 3))
    bs = BootstrapScores(task, samples, task.mean(axis=1), samples.mean(axis=1), e, samples, e,
                         e, e)
    tasks = ["ur5/nominal", "ur5/payload", "ur5/point_to_point"]
    fams = {"ur5/point_to_point": "point_to_point"}
    got = {f.family: f for f in family_scores(bs, tasks, fams)}
    assert list(got) == ["tracking", "point_to_point"]
    assert np.allclose(got["tracking"].score, [2.0, 0.25])
    assert np.allclose(got["point_to_point"].score, [-2.0, 4.0])
    assert got["tracking"].tasks == ("ur5/nominal", "ur5/payload")
    assert np.allclose(got["tracking"].low, [2.0 + 0.075, 0.25 + 0.075])  # samples +0..3
    assert np.allclose(got["tracking"].high, [2.0 + 2.925, 0.25 + 2.925])
    import pandas as pd

    rows = pd.DataFrame({"task": ["a/point_to_point"] * 2 + ["a/nominal"],
                         "family": ["point_to_point"] * 2 + [None],
                         "controller": ["c"] * 3, "track": ["default"] * 3,
                         "status": ["ok"] * 3, "ee_final_dx_mm": [1.0, 3.0, 9.0],
                         "ee_final_dy_mm": [0.0, 0.0, 9.0], "ee_final_dz_mm": [0.0, 0.0, 9.0]})
    assert task_families(rows) == {"a/point_to_point": "point_to_point",
                                   "a/nominal": "tracking"}
    (row,) = pose_accuracy_rows(rows)
    assert row["pose_accuracy_mm"] == pytest.approx(2.0)
    assert row["pose_repeatability_mm"] == pytest.approx(1.0)


def test_family_figure_medians_and_highest_scores_by_hand():
    from types import SimpleNamespace

    import pandas as pd

    from fxst.bench.verdict.data import Entry, Interval
    from fxst.bench.verdict.families import family_figure_medians, highest_family_scores

    a, b = (Entry(k, k, k, "default", "s") for k in "ab")
    nan = math.nan
    rows = pd.DataFrame({"task": ["r/line"] * 4 + ["r/nominal"],
                         "family": ["cartesian_path"] * 4 + ["tracking"],
                         "controller_spec": ["a", "a", "a", "b", "a"], "track": "default",
                         "source": "s", "status": ["ok", "ok", "ok", "failed", "ok"],
                         "kind_of_task": "scored", "path_accuracy_mm": [1.0, 5.0, 2.0, 9.0, nan],
                         "ee_final_dx_mm": 7.0})
    board = SimpleNamespace(ranking=[SimpleNamespace(entry=e) for e in (b, a)],
                            families=(("tracking", ("r/nominal",), {}),
                                      ("cartesian_path", ("r/line",), {})))
    (fig,) = family_figure_medians(board, rows)  # type: ignore[arg-type]
    assert fig.family == "cartesian_path" and (fig.n_runs, fig.n_tasks) == (3, 1)
    assert fig.columns == ("path_accuracy_mm",)  # no final pose offsets, no empty figure
    assert fig.medians == (("a", (2.0,)),)        # median of 1, 5, 2; b's only run failed
    assert family_figure_medians(board, rows.drop(columns="family")) == ()  # type: ignore[arg-type]
    fams = (("f1", (), {"a": Interval(0.5, 0, 1), "b": Interval(0.5, 0, 1),
                        "c": Interval(nan, nan, nan)}),
            ("f2", (), {"a": Interval(nan, nan, nan)}),
            ("f3", (), {"a": Interval(-1.0, -2, 0), "b": Interval(0.25, 0, 1)}))
    assert highest_family_scores(fams) == (("f1", "a", 0.5), ("f3", "b", 0.25))


@pytest.mark.slow
def test_bench_family_rows_and_replay(tmp_path):
    """A bench of two family tasks: its rows carry the family and its figures (the tracking
    figures NaN), a row replays bit for bit, and its figures are those of the run alone."""
    from fxst.bench.runs.options import BenchOptions
    from fxst.bench.runs.replay import replay
    from fxst.bench.runs.runner import record_every, run_bench
    from fxst.bench.runs.store import read_bench_runs

    out = run_bench(None, tmp_path / "b", BenchOptions(
        controllers=("ctc",), quick=True,
        tasks=("two_link/push", "two_link/line", "two_link/nominal"), workers=1,
        progress=False, leaderboard=False))
    df = read_bench_runs(out.out)
    assert set(df["family"]) == {"push", "cartesian_path", "tracking"}
    track = df[df["family"] == "tracking"]
    assert track[list(FIGURE_COLUMNS)].isna().all().all()
    ok = df[(df["controller"] == "ctc") & (df["status"] == "ok")]
    line, push = ok[ok["task"] == "two_link/line"], ok[ok["task"] == "two_link/push"]
    assert len(line) and len(push)
    assert np.isfinite(line["path_accuracy_mm"]).all()
    assert line["push_peak_deviation_mm"].isna().all()
    assert (push["push_peak_deviation_mm"] > 0).all() and push["path_accuracy_mm"].isna().all()
    row = push.iloc[0]
    r = replay(out.out, int(row["run_id"]))
    assert r.mismatches == ()
    s = Scenario.from_dict(json.loads(row["scenario"]))
    robot = load_robot("two_link")
    res = simulate(s.replace(record_every=record_every(s.dt_s)), robot)
    fig = run_figures("push", s, robot.model, res.trajectory.t, res.trajectory.q,
                      res.trajectory.q_ref)
    for k in FIGURE_COLUMNS:
        assert (fig[k] == row[k]) or (math.isnan(fig[k]) and math.isnan(row[k])), k


def test_sweep_spec_family():
    from fxst.errors import SweepError
    from fxst.sweep.spec import SweepSpec, plan

    spec = SweepSpec.from_dict({"robot": "two_link", "controller": ["ctc", "pid"],
                                "family": "circle", "dt": 1e-3})
    runs = plan(spec).runs
    assert len(runs) == 2 and all(isinstance(r.scenario.reference, JointSpline) for r in runs)
    th0 = runs[0].scenario.reference(0.0)[0]
    assert np.allclose(runs[0].scenario.x0, th0)  # at rest on the family's start
    assert SweepSpec.from_dict(spec.to_dict()).family == "circle"
    assert "family" not in SweepSpec.from_dict({}).to_dict()  # older sweep.json unchanged
    with pytest.raises(SweepError, match="unknown family 'juggle'"):
        SweepSpec.from_dict({"family": "juggle"})


def test_fxst_run_family_prints_its_figures(capsys, tmp_path):
    from fxst.cli import main

    out = tmp_path / "run"
    assert main(["run", "--family", "line", "--controller", "ctc", "--dt", "1e-3",
                 "--saturate", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "end-effector: " in text and "path_accuracy_mm" in text
    config = json.loads((out / "config.json").read_text())
    scen = config.get("scenario", config)
    assert scen["reference"]["kind"] == "joint_spline"
    # rerun from its config.json: the same trajectory, bit for bit
    again = tmp_path / "again"
    assert main(["run", "--config", str(out / "config.json"), "--out", str(again)]) == 0
    a, b = np.load(out / "trajectory.npz"), np.load(again / "trajectory.npz")
    assert np.array_equal(a["q"], b["q"]) and np.array_equal(a["u"], b["u"])


def test_config_with_a_bad_reference_kind_is_one_line(tmp_path, capsys):
    from fxst.cli import main

    out = tmp_path / "run"
    assert main(["run", "--family", "push", "--duration", "0.05", "--dt", "1e-3",
                 "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["scenario"]["push"]["impulse_Ns"] > 0  # the push is in the run's config
    config["scenario"]["reference"] = {"kind": "bezier"}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(config))
    capsys.readouterr()
    assert main(["run", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "unknown reference kind 'bezier'" in err and len(err.strip().splitlines()) == 1


def _brute_point_to_polyline(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    """The distance of each point to every segment of ``line``, the least kept (the
    definition, O(K·M))."""
    a, b = line[:-1], line[1:]
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    ap = p[:, None, :] - a[None]
    s = np.where(len2 > 0, np.einsum("kij,ij->ki", ap, ab) / np.where(len2 > 0, len2, 1.0), 0.0)
    closest = a[None] + np.clip(s, 0.0, 1.0)[:, :, None] * ab[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_path_accuracy_prunes_no_nearer_segment(seed):
    """The distance to a polyline (holds at both ends, a corner, uneven segments, points near
    and far) is the least over all its segments, bit for bit."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 300))
    t = np.sort(rng.uniform(0.0, 1.0, n))
    line = np.stack([np.minimum(t, 0.6), np.maximum(t - 0.6, 0.0), 0.1 * np.sin(7 * t)], 1)
    line = np.concatenate([np.repeat(line[:1], 30, 0), line, np.repeat(line[-1:], 40, 0)])
    p = line[rng.integers(0, len(line), 500)] + rng.normal(0.0, [1e-4, 1e-2, 0.3][seed % 3],
                                                           (500, 3))
    got = ee._point_to_polyline(p, line)
    assert np.array_equal(got, _brute_point_to_polyline(p, line))
