"""The bench runner's rows contract: the physical regime, draws that vary per plant draw, a quick
mode that is a prefix of the full one, failure kinds as data, provenance, one schema."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas
import pytest

from fxst import load_robot
from fxst.bench import BenchOptions, load_suite, run_bench
from fxst.bench.runs.runner import row_failure_kind, velocity_violation_s
from fxst.bench.runs.store import BenchDir, read_bench_runs
from fxst.bench.tasks.suite import (
    BenchError,
    check_limits,
    plan_tasks,
    plant_draws,
    state_ids,
    task_scenarios,
)
from fxst.cli import main
from fxst.measures.metrics import Metrics

TINY = Path(__file__).parent / "data" / "bench_tiny_suite.toml"
SUITE_ROBOTS = ("two_link", "ur5", "panda", "kinova", "xarm7", "so101")


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runner") / "b"
    run_bench(TINY, out, BenchOptions(controllers=("ctc",), workers=1, progress=False,
                                      leaderboard=False, tasks=("two_link/inertial",)))
    return out


def test_every_suite_robot_has_finite_effort_limits_and_tasks_saturate():
    suite = load_suite()
    assert {r.name for r in suite.robots} == set(SUITE_ROBOTS)
    for name in SUITE_ROBOTS:
        check_limits(load_robot(name))  # raises without a finite limit per joint
    assert tuple(load_robot("two_link").model.effortLimit) == (600.0, 100.0)
    unlimited = [c.name for c in suite.conditions if not c.saturate]
    assert unlimited == ["unlimited"]


def test_saturate_false_only_in_an_unlimited_condition(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.read_text().replace('name = "inertial"\n',
                                            'name = "inertial"\nsaturate = false\n'))
    with pytest.raises(BenchError, match="unlimited"):
        load_suite(bad)


def test_quick_states_are_full_ones_of_two_plant_draws_and_plants_vary_per_draw():
    suite = load_suite()
    robot = load_robot("ur5")
    task = next(t for t in plan_tasks(suite, quick=False)[0] if t.task_id == "ur5/random20")
    full = task_scenarios(suite, task, "ctc", robot, quick=False)
    quick = task_scenarios(suite, task, "ctc", robot, quick=True)
    assert len(quick) < len(full)
    ids = state_ids(suite, task, quick=True)
    assert ids == (0, 1, 4, 5) and state_ids(suite, task, quick=False) == tuple(range(16))
    # each quick run is the full mode's run of the same state id, plant draw included
    assert [s.to_dict() for s in quick] == [full[j].to_dict() for j in ids]
    assert len(set(plant_draws(suite, task, quick=True))) >= 2  # quick intervals see plants
    draws = plant_draws(suite, task, quick=False)
    assert draws == tuple(j // suite.states_per_plant_draw for j in range(len(full)))
    perts = {d: json.dumps(full[draws.index(d)].perturbation.to_dict()) for d in set(draws)}
    assert len(set(perts.values())) == len(perts) > 1  # one plant per draw, each different
    for j, d in enumerate(draws):  # a draw's states share its plant
        assert json.dumps(full[j].perturbation.to_dict()) == perts[d]
    # a deterministic condition has one plant (draw 0)
    nominal = next(t for t in plan_tasks(suite, quick=False)[0] if t.task_id == "ur5/nominal")
    assert set(plant_draws(suite, nominal, quick=False)) == {0}
    # --seed changes every draw, and the hash
    other = load_suite(seed=1)
    moved = task_scenarios(other, task, "ctc", robot, quick=True)
    assert moved[0].x0 != quick[0].x0 and other.hash != suite.hash
    assert moved[0].perturbation.to_dict() != quick[0].perturbation.to_dict()


def test_suite_hash_covers_the_scoring_version(monkeypatch):
    import fxst.bench.tasks.version

    before = load_suite(TINY).hash
    monkeypatch.setattr(fxst.bench.tasks.version, "SCORING_VERSION", "test")
    assert load_suite(TINY).hash != before


def _metrics(acc: tuple[float, ...]) -> Metrics:
    m = Metrics.undefined(len(acc), 5e-3, 0.2)
    import dataclasses

    return dataclasses.replace(m, accuracy_rad=acc)


def test_failure_kind_is_data_and_not_converged_is_named_for_accuracy():
    assert row_failure_kind("diverged", _metrics((0.0, 0.0)), 0.1) == "diverged"
    assert row_failure_kind("infrastructure", _metrics((0.0, 0.0)), 0.1) == "infrastructure"
    assert row_failure_kind("", _metrics((0.05, 0.2)), 0.1) == "not_converged"
    assert row_failure_kind("", _metrics((0.05, 0.09)), 0.1) == ""


def test_velocity_violation_time():
    t = np.arange(0.0, 1.0001, 0.1)  # 11 samples, 0.1 s apart
    v = np.zeros((11, 2, 2))
    v[3:6, 1, 0] = 5.0           # run 0: 3 samples above joint 2's limit
    v[2:9, 0, 1] = -5.0          # run 1: 7 samples above, 4 up to its failure at 0.5 s
    out = velocity_violation_s(t, v, np.array([1.0, 1.0]), np.array([np.inf, 0.5]))
    assert out == pytest.approx([0.3, 0.4])
    assert velocity_violation_s(t, v, np.array([np.inf, 10.0]), np.array([np.inf] * 2)) \
        == pytest.approx([0.0, 0.0])


def test_pandas_reads_a_bench_folder_whose_parts_differ(tmp_path):
    """One chunk failed without simulating (every metric null), the others ok or partly
    failed: the documented line reads them all."""
    mine = tmp_path / "mine.py"
    mine.write_text(
        "from fxst.controllers import ControllerBase\n"
        "from fxst.errors import ControllerError\n"
        "class Picky(ControllerBase):\n"
        "    name = 'picky'\n"
        "    def reset(self, nominal, q, v, e, de):\n"
        "        raise ControllerError('picky drives no arm')\n"
        "    def law(self, t, q, v, e, de, a_ref, x):\n"
        "        raise NotImplementedError\n"
        "    def derivative(self, t, q, v, e, de, u, x, out):\n"
        "        return x\n")
    out = tmp_path / "b"
    assert main(["bench", "--suite", str(TINY), "--controller", f"{mine}:Picky", "--out",
                 str(out), "--workers", "1", "--no-progress", "--task",
                 "two_link/inertial"]) == 0
    df = pandas.read_parquet(f"{out}/runs.parquet")
    assert len(df) == 12 and set(df["controller"]) == {"picky", "ctc", "pd_gravity"}
    assert (df.loc[df["controller"] == "picky", "failure_kind"] == "controller_error").all()
    assert df["seed"].eq(0).all() and df["track"].eq("default").all()
    assert df["kind_of_task"].eq("scored").all() and df["rung"].isna().all()


def test_pandas_reads_a_sweep_folder_whose_parts_differ(tmp_path):
    """A sweep with a chunk whose run failed (every metric NaN) beside a chunk of an ok one."""
    mine = tmp_path / "flaky.py"
    mine.write_text(
        "import numpy as np\n"
        "from fxst.controllers import ControllerBase, ControlOutput\n"
        "class Flaky(ControllerBase):\n"
        "    name = 'flaky'\n"
        "    def reset(self, nominal, q, v, e, de):\n"
        "        self.nominal, self.bad = nominal, np.abs(e).max(axis=0) > 0.4\n"
        "        return np.zeros((0, e.shape[1]))\n"
        "    def law(self, t, q, v, e, de, a_ref, x):\n"
        "        u = self.nominal.rnea(q, v, a_ref - 20 * de - 100 * e)\n"
        "        u[:, self.bad] = np.nan\n"
        "        return ControlOutput(u=u)\n"
        "    def derivative(self, t, q, v, e, de, u, x, out):\n"
        "        return x\n")
    spec = tmp_path / "s.toml"
    spec.write_text(f'robot = "two_link"\ncontroller = "{mine}:Flaky"\nduration = 0.02\n'
                    'dt = 2e-4\nchunk_size = 1\nx0 = [[1.5, 0.2], [0.1, 1.0]]\n')
    out = tmp_path / "sw"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-progress",
                 "--no-plot"]) == 1  # 1: some runs failed
    df = pandas.read_parquet(f"{out}/runs.parquet")
    assert sorted(df["status"]) == ["failed", "ok"]
    assert sorted(df["failure_kind"]) == ["", "controller_error"]


def test_infrastructure_rows_are_rerun_on_resume(tiny_dir, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny_dir, out)
    before = read_bench_runs(out)
    meta = json.loads((out / "bench.json").read_text())
    bdir = BenchDir(out, meta)
    rows = [{k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
            for r in before[before["chunk_id"] == 0].to_dict("records")]
    for r in rows:
        r.update(status="failed", failure_kind="infrastructure", failure="worker died",
                 cost=math.nan)
    bdir.write_chunk(0, rows)
    outcome = run_bench(TINY, out, BenchOptions(controllers=("ctc",), workers=1, progress=False,
                                                leaderboard=False, tasks=("two_link/inertial",)))
    assert outcome.n_computed == len(rows) and outcome.n_resumed == len(before) - len(rows)
    pandas.testing.assert_frame_equal(read_bench_runs(out), before)


def test_resume_refuses_another_seed_and_other_versions(tiny_dir, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny_dir, out)
    args = ["bench", "--suite", str(TINY), "--controller", "ctc", "--out", str(out),
            "--workers", "1", "--no-progress", "--task", "two_link/inertial"]
    assert main(args + ["--seed", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "another seed" in err and "seed 0" in err
    meta = json.loads((out / "bench.json").read_text())
    assert {"git", "python", "platform", "cpu", "versions"} <= set(meta["manifest"])
    assert {"fxst", "pin", "numpy", "scipy", "mujoco", "optuna", "example-robot-data",
            "pandas", "pyarrow"} <= set(meta["manifest"]["versions"])
    meta["manifest"]["versions"]["numpy"] = "0.0.1"
    (out / "bench.json").write_text(json.dumps(meta))
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "numpy 0.0.1 (then)" in err and "--force" in err
    assert main(args + ["--force"]) == 0  # resumes: nothing recomputed
    assert "8 from before, 0 now" in capsys.readouterr().out


def test_compare_warns_on_versions_and_adds_the_source(tiny_dir, tmp_path, capsys):
    import shutil

    from fxst.bench.runs.store import read_bench_folders

    other = tmp_path / "other"
    shutil.copytree(tiny_dir, other)
    meta = json.loads((other / "bench.json").read_text())
    meta["manifest"]["versions"]["scipy"] = "0.0.1"
    (other / "bench.json").write_text(json.dumps(meta))
    import io

    warn = io.StringIO()
    df, metas = read_bench_folders([tiny_dir, other], stream=warn)
    lines = warn.getvalue().strip().splitlines()
    assert len(lines) == 1 and "scipy 0.0.1" in lines[0]
    assert set(df["source"]) == {str(tiny_dir), str(other)} and len(metas) == 2


def test_run_folder_has_a_manifest(tmp_path):
    out = tmp_path / "r"
    assert main(["run", "--duration", "0.01", "--out", str(out)]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["versions"]["pin"] and "cpu" in m and "commit" in m["git"]
    commit = m["git"]["commit"]
    assert commit is None or (len(commit) == 40 and isinstance(m["git"]["dirty"], bool))


def test_saturated_fixtc_column_equals_the_same_run_alone():
    """Under saturation a batch column does not depend on whether another column was clipped:
    FixTC's observer takes its own column's torque (bit for bit, as replay needs)."""
    from fxst import Scenario, simulate
    from fxst.scenario import resolve
    from fxst.sweep.batch import simulate_batch

    robot = load_robot("two_link")
    robot.model.effortLimit[:] = (600.0, 100.0)
    s0 = resolve(Scenario(robot="two_link", controller="fixtc", duration_s=0.1, dt_s=2e-4,
                          saturate=True), robot).scenario
    offsets = ((0.45, -0.4), (0.3, 0.1), (0.05, 0.02), (-0.45, 0.45))
    scen = [s0.replace(x0=(o[0], 1.0 + o[1]), v0=(3.0, 0.0)) for o in offsets]
    batch = simulate_batch(scen, robot, threads=1)
    for j in range(len(scen)):
        alone = simulate(scen[j], robot).metrics
        assert batch.metrics[j].energy_N2m2s == alone.energy_N2m2s, j
        assert batch.metrics[j].iae_norm_rad_s == alone.iae_norm_rad_s, j


def test_quick_rows_are_the_full_rows_first_states(tmp_path):
    """The quick mode's runs are the full mode's first ones, bit for bit (same draws, same step
    and duration; a column does not depend on its batch's size)."""
    suite = tmp_path / "s.toml"
    suite.write_text(TINY.read_text().replace("[modes.full]\nstates = 4",
                                              "[modes.full]\nstates = 8"))
    rows = {}
    for quick in (True, False):
        out = tmp_path / ("q" if quick else "f")
        run_bench(suite, out, BenchOptions(controllers=("fixtc",), quick=quick, workers=1,
                                           progress=False, leaderboard=False,
                                           tasks=("two_link/inertial",)))
        rows[quick] = read_bench_runs(out).set_index(["controller", "state"]).sort_index()
    q, f = rows[True], rows[False]
    assert len(f) == 2 * len(q) and set(q.index) <= set(f.index)
    cols = [c for c in q.columns if c.startswith(("energy_", "iae_", "accuracy_", "cost",
                                                  "score_", "e0_", "scenario"))]
    pandas.testing.assert_frame_equal(q[cols], f.loc[q.index, cols])


def test_a_full_only_condition_is_left_out_of_the_quick_mode():
    """``quick = false`` (the shipped ``mujoco`` condition): the quick tasks are a subset of the
    full ones, without that condition's."""
    from fxst.bench.tasks.suite import load_suite, plan_tasks

    suite = load_suite()
    quick, _ = plan_tasks(suite, quick=True)
    full, _ = plan_tasks(suite, quick=False)
    assert {t.task_id for t in quick} < {t.task_id for t in full}
    assert not suite.condition("mujoco").quick and suite.condition("nominal").quick
    assert not any(t.condition == "mujoco" for t in quick)
    assert any(t.condition == "mujoco" and t.scored for t in full)
