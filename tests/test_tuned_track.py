"""The bench's tuned track (``fxst bench --tuned``): training draws disjoint from the bench's,
tuned gains stored, reused and written into the rows (replayed bit for bit), plug-ins with and
without ranges, the references tuned like every controller, the board's aggregate as the
objective, trials batched as columns (bit-equal to each trial alone), a resume with other
ranges replacing the tuned rows, and Dask giving the rows of a local run."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fxst.bench.runs import tuned as tuned_mod
from fxst.bench.runs.options import BenchOptions
from fxst.bench.runs.replay import replay
from fxst.bench.runs.runner import plan_chunks, run_bench
from fxst.bench.runs.store import read_bench_runs
from fxst.bench.tasks.suite import load_suite, plan_tasks
from fxst.cli import main
from fxst.errors import ControllerError
from fxst.robots.catalog import load_robot

#: a tiny suite: two_link, one random-plant task and one fixed-plant task, 4 states of 0.1 s
SUITE = """
[suite]
name = "tiny-tuned"
version = "t1"
seed = 3
dt_s = 2e-4
duration_s = 0.1
band_rad = 0.3
band_rad_s = 0.1
convergence_tol_rad = 5e-3
not_converged_band_rad = 0.1
effort_weight = 0.1
states_per_plant_draw = 2
primary = "iae_norm_rad_s"
reference_best = "ctc"
reference_worst = "fxst.bench.pd_gravity:PDGravity"
bootstrap_resamples = 200

[modes.full]
states = 4

[modes.quick]
states = 4

[[robots]]
name = "two_link"
band_rad = 0.5

[[conditions]]
name = "random20"
perturbation = "random:20%"

[[conditions]]
name = "inertial"
perturbation = "default"
"""

#: a plug-in PD (on the nominal model) with a declared range, and one without
PLUGIN = '''
from dataclasses import dataclass

import numpy as np

from fxst.controllers import ControllerBase, ControlOutput, tunable


@dataclass(frozen=True)
class RangedGains:
    k: float = tunable(50.0, 5.0, 2000.0)


@dataclass(frozen=True)
class BareGains:
    k: float = 50.0


class Ranged(ControllerBase):
    name = "ranged"
    Params = RangedGains

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        k = self.params.k
        a = a_ref - 2 * np.sqrt(k) * de - k * e
        return ControlOutput(u=self.nominal.rnea(q, v, a), a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


class Bare(Ranged):
    name = "bare"
    Params = BareGains


class Sleepy(Ranged):
    """Ranged, but a law that hangs while its gain k is above 1000 (gains per column)."""
    name = "sleepy"
    column_gains = True

    def reset(self, nominal, q, v, e, de):
        self.k = self.gain("k", nominal.nv)
        return super().reset(nominal, q, v, e, de)

    def law(self, t, q, v, e, de, a_ref, x):
        import time

        if (self.k > 1000).any():
            time.sleep(5)
        a = a_ref - 2 * np.sqrt(self.k) * de - self.k * e
        return ControlOutput(u=self.nominal.rnea(q, v, a), a_cmd=a)
'''


@pytest.fixture(scope="module")
def suite_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("tuned") / "suite.toml"
    p.write_text(SUITE)
    return p


@pytest.fixture(scope="module")
def plugin_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("plug") / "plug.py"
    p.write_text(textwrap.dedent(PLUGIN))
    return p


@pytest.fixture(scope="module")
def tuned_dir(tmp_path_factory, suite_file) -> Path:
    out = tmp_path_factory.mktemp("tuned") / "bench"
    run_bench(suite_file, out, _options(tuned=4))
    return out


def _options(**changes) -> BenchOptions:
    """The tuned-track tests' bench: pid, one worker, no bar, no leaderboard."""
    base = {"controllers": ("pid",), "workers": 1, "progress": False, "leaderboard": False}
    return BenchOptions(**{**base, **changes})


def _tuning(budget: int, **changes) -> BenchOptions:
    """What plan_tuning reads for a full-mode track of ``budget`` trials, no run time limit."""
    return BenchOptions(tuned=budget, run_timeout_s=None, **changes)


def _plan(suite_file: Path, controllers: tuple[str, ...] = ("pid",)):
    st = load_suite(suite_file)
    tasks, _ = plan_tasks(st, quick=False)
    robots = {"two_link": load_robot("two_link")}
    from fxst.bench.runs.runner import controller_label, controller_specs

    specs = controller_specs(controllers, st)
    chunks = plan_chunks(st, specs, tasks, robots, quick=False)
    labels = {s: controller_label(s) for s in specs}
    return st, chunks, robots, labels


def _job(plan, controller: str = "pid"):
    (job,) = [j for j in plan.jobs if j.label == controller]
    return job


def test_training_draws_are_disjoint_from_the_bench(suite_file):
    st, chunks, robots, labels = _plan(suite_file)
    plan = tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(2))
    assert tuned_mod.training_seed(st.seed) != st.seed
    # pid on two_link, and the references too, every one with the same budget
    assert sorted(j.label for j in plan.jobs) == ["ctc", "pd_gravity", "pid"]
    assert {j.budget for j in plan.jobs} == {2}
    job = _job(plan)
    bench = [c for c in chunks if c.controller == "pid"]
    bench_states = {(s.x0, s.v0) for c in bench for s in c.scenarios}
    train_states = {(s.x0, s.v0) for _, ss in job.training for s in ss}
    assert len(train_states) == 8 and not bench_states & train_states
    # the random-plant task: another plant draw; the initial velocity errors are drawn too
    b_rand = next(c for c in bench if c.task.condition == "random20" and c.plant_draw == 0)
    t_rand = dict(job.training)["two_link/random20"]
    assert b_rand.scenarios[0].perturbation != t_rand[0].perturbation
    assert any(s.v0 != (0.0, 0.0) for s in t_rand)
    # the check refuses a training set that repeats the bench's states or plants
    with pytest.raises(RuntimeError, match="initial state"):
        tuned_mod.check_disjoint([(b_rand.task.task_id, b_rand.scenarios)],
                                 [(b_rand.task.task_id, b_rand.scenarios[:1])])
    moved = tuple(s.replace(x0=tuple(x + 1e-3 for x in s.x0)) for s in b_rand.scenarios)
    with pytest.raises(RuntimeError, match="random plant draw"):
        tuned_mod.check_disjoint([(b_rand.task.task_id, b_rand.scenarios)],
                                 [(b_rand.task.task_id, moved)])


def test_tuned_gains_are_no_worse_than_the_shipped_ones_on_training(tuned_dir, suite_file):
    """Trial 0 is the shipped gains, fully evaluated: the kept gains' training objective is at
    most the shipped gains' (recomputed here from the plan, at full fidelity)."""
    st, chunks, robots, labels = _plan(suite_file)
    job = _job(tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(4)))
    stored = json.loads((tuned_dir / "gains" / "pid" / "two_link.json").read_text())
    shipped = tuned_mod.evaluate(job, {r.name: r.default for r in job.search})
    assert stored["value"] <= shipped
    assert stored["value"] == tuned_mod.evaluate(job, stored["gains"])


def test_multi_fidelity_prunes_on_a_share_of_the_tasks_and_never_reruns(suite_file,
                                                                        monkeypatch):
    """Each fidelity level adds training tasks: a pruned trial simulated fewer tasks, none is
    simulated twice in a trial, and the study is the same when run again (seeded). Trials in
    batches of 3 (one batch of 3 gain sets per task)."""
    st, chunks, robots, labels = _plan(suite_file)
    job = _job(tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(8),
                                     trials_per_batch=3))
    job = dataclasses.replace(job, training=(*job.training, ("again", job.training[0][1])))
    assert [tuned_mod.level_tasks(2, lv) for lv in range(3)] == [[0], [1], []]
    assert [tuned_mod.level_tasks(9, lv) for lv in range(3)] == [[0, 3, 6], [1, 4, 7],
                                                                 [2, 5, 8]]
    calls: list[tuple[tuple, int]] = []
    real = tuned_mod.trial_costs

    def counted(job_, gains, index):
        assert 1 <= len(gains) <= 3
        calls.extend((tuple(sorted(g.items())), index) for g in gains)
        return real(job_, gains, index)

    monkeypatch.setattr(tuned_mod, "trial_costs", counted)
    g = tuned_mod.tune_pair(job)
    assert g.complete + g.pruned == 8 and g.pruned >= 1
    per_trial: dict[tuple, list[int]] = {}
    for gains, index in calls:
        per_trial.setdefault(gains, []).append(index)
    assert len(per_trial) == 8
    assert all(sorted(ix) == sorted(set(ix)) for ix in per_trial.values())  # never twice
    sizes = [len(ix) for ix in per_trial.values()]
    assert sizes.count(3) == g.complete and sizes.count(1) + sizes.count(2) == g.pruned
    # trial 0 is the shipped gains, evaluated on every task
    shipped = {r.name: float(r.default) for r in job.search}
    assert per_trial[tuple(sorted(shipped.items()))] == [0, 1, 2]
    monkeypatch.setattr(tuned_mod, "trial_costs", real)
    assert tuned_mod.tune_pair(job).gains == g.gains


def test_tuned_rows_carry_the_stored_gains_and_replay_bit_for_bit(tuned_dir):
    df = read_bench_runs(tuned_dir)
    assert set(df["track"]) == {"default", "tuned"}
    # pid is tuned, and the references ctc and pd_gravity too (their shipped rows stay)
    assert set(df[df["track"] == "tuned"]["controller"]) == {"pid", "ctc", "pd_gravity"}
    counts = df.groupby(["controller", "track"]).size().unstack()
    assert (counts["default"] == counts["tuned"]).all()  # a tuned row for every default one
    # the number of gains searched is on every tuned row (none on the default track)
    want = {"pid": 3, "ctc": 2, "pd_gravity": 2}
    for c, n in want.items():
        got = set(df[(df["track"] == "tuned") & (df["controller"] == c)]["searched_gains"])
        assert got == {n}, (c, got)
    assert df[df["track"] == "default"]["searched_gains"].isna().all()
    tuned = df[(df["track"] == "tuned") & (df["controller"] == "pid")]
    stored = json.loads((tuned_dir / "gains" / "pid" / "two_link.json").read_text())
    assert stored["key"]["budget"] == 4 and stored["complete"] + stored["pruned"] == 4
    assert set(stored["gains"]) == {"kp", "kd", "ki"} and stored["searched"] == 3
    for _, row in tuned.iterrows():
        gains = json.loads(row["scenario"])["gains"]
        assert {k: gains[k] for k in stored["gains"]} == stored["gains"]
    default = df[(df["track"] == "default") & (df["controller"] == "pid")]
    from fxst.controllers import get_controller
    from fxst.controllers.params import default_params

    shipped = default_params(get_controller("pid"))
    kept_shipped = all(getattr(shipped, k) == v for k, v in stored["gains"].items())
    # the tuned track runs the kept gains: other numbers unless the study kept the shipped ones
    assert np.array_equal(default["iae_norm_rad_s"].to_numpy(),
                          tuned["iae_norm_rad_s"].to_numpy(), equal_nan=True) == kept_shipped
    # same (task, state): the same initial state for both tracks
    for (task, state), grp in df[df["controller"] == "pid"].groupby(["task", "state"]):
        x0 = {tuple(json.loads(s)["x0"]) for s in grp["scenario"]}
        assert len(x0) == 1, (task, state)
    for rid in (int(tuned["run_id"].iloc[0]), int(tuned["run_id"].iloc[-1])):
        r = replay(tuned_dir, rid)
        assert r.mismatches == (), r.mismatches


def test_stored_gains_are_reused(tuned_dir, suite_file, tmp_path, monkeypatch):
    def no_study(jobs):
        raise AssertionError(f"tuned {', '.join(j.label for j in jobs)} again")

    monkeypatch.setattr(tuned_mod, "tune_together", no_study)
    out = tmp_path / "again"
    run_bench(suite_file, out, _options(tuned=4, gains_dir=tuned_dir / "gains"))
    a = read_bench_runs(tuned_dir)
    b = read_bench_runs(out)
    cols = ["run_id", "track", "iae_norm_rad_s", "cost", "scenario"]
    assert a[cols].equals(b[cols])
    # another budget is another study
    with pytest.raises(AssertionError, match="tuned .*pid.* again"):
        run_bench(suite_file, tmp_path / "other",
                  _options(tuned=5, gains_dir=tuned_dir / "gains"))


def test_plugins_with_ranges_are_tuned_without_are_refused(suite_file, plugin_file, tmp_path,
                                                            capsys):
    out = tmp_path / "plug"
    assert main(["bench", "--suite", str(suite_file), "--controller", f"{plugin_file}:Ranged",
                 "--task", "two_link/inertial", "--tuned", "3", "--out", str(out),
                 "--workers", "1", "--no-progress"]) == 0
    df = read_bench_runs(out)
    assert set(df[df["track"] == "tuned"]["controller"]) == {"ranged", "ctc", "pd_gravity"}
    tuned = df[(df["track"] == "tuned") & (df["controller"] == "ranged")]
    stored = json.loads((out / "gains" / "ranged" / "two_link.json").read_text())
    k = stored["gains"]["k"]
    assert 5.0 <= k <= 2000.0 and stored["complete"] + stored["pruned"] == 3
    assert all(json.loads(s)["gains"]["k"] == k for s in tuned["scenario"])
    capsys.readouterr()
    bare = tmp_path / "bare"
    assert main(["bench", "--suite", str(suite_file), "--controller", f"{plugin_file}:Bare",
                 "--tuned", "3", "--out", str(bare), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--range bare.GAIN=LOW:HIGH" in err[0], err
    assert not bare.exists()  # refused before anything is written
    # with --range it is tuned
    assert main(["bench", "--suite", str(suite_file), "--controller", f"{plugin_file}:Bare",
                 "--task", "two_link/inertial", "--tuned", "2", "--range", "bare.k=5:500",
                 "--out", str(bare), "--workers", "1", "--no-progress"]) == 0
    k = json.loads((bare / "gains" / "bare" / "two_link.json").read_text())["gains"]["k"]
    assert 5.0 <= k <= 500.0


def test_bad_tuned_options(suite_file, tmp_path, capsys):
    for extra, msg in ((["--range", "pid.kp=1:10"], "add --tuned"),
                       (["--tuned", "2", "--range", "kp=1:10"], "CTRL.GAIN"),
                       (["--tuned", "2", "--range", "pid.zz=1:10"], "no gain 'zz'"),
                       (["--tuned", "2", "--range", "stsmc.k1=1:10"], "not a tuned controller"),
                       (["--tuned", "2", "--range", "pid.kp=10:1"], "range"),
                       (["--tuned", "2", "--compare", "a", "b"], "--tuned, --gains-dir")):
        capsys.readouterr()
        assert main(["bench", "--suite", str(suite_file), "--controller", "pid", "--out",
                     str(tmp_path / "x"), "--no-progress", *extra]) == 2, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], (extra, err)
        assert not (tmp_path / "x").exists()


def test_search_ranges_refuses_a_controller_without_ranges(plugin_file):
    with pytest.raises(ControllerError, match="--range"):
        tuned_mod.search_ranges(f"{plugin_file}:Bare", "bare")
    # the references declare theirs: tuned like every controller
    assert [r.name for r in tuned_mod.search_ranges("fxst.bench.pd_gravity:PDGravity",
                                                    "pd_gravity")] == ["kp", "kd"]
    assert [r.name for r in tuned_mod.search_ranges("ctc", "ctc")] == ["kp", "kd"]


def test_dask_rows_equal_local_rows(tuned_dir, suite_file, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    run_bench(suite_file, out, _options(workers=None, tuned=4, dask="local", dask_workers=1))
    a = read_bench_runs(tuned_dir)
    b = read_bench_runs(out)
    cols = ["run_id", "track", "controller", "iae_norm_rad_s", "cost", "scenario"]
    assert a[cols].equals(b[cols])
    assert json.loads((out / "gains" / "pid" / "two_link.json").read_text())["gains"] == \
        json.loads((tuned_dir / "gains" / "pid" / "two_link.json").read_text())["gains"]


def test_the_objective_is_the_board_score_of_the_training_tasks(suite_file):
    """A trial's value is −board_score of its runs per training task (failed: +inf), as the
    board aggregates an entry; by hand: cost 0.01 scores ln 100, a failed run −2 ln 100."""
    from fxst.bench.verdict.aggregate import board_score
    from fxst.bench.verdict.scores import CLIP_L

    inf = np.inf
    assert tuned_mod.trial_values([np.array([0.01, 0.01]), np.array([inf, inf])]) == \
        pytest.approx(CLIP_L / 2)
    assert tuned_mod.trial_values([np.array([1.0, 1.0])]) == pytest.approx(0.0)
    # a wholly failed task weighs its share: not trimmed, not pooled with the other's runs
    assert tuned_mod.trial_values([np.array([0.01] * 8), np.array([inf])]) == \
        pytest.approx(CLIP_L / 2)
    np.testing.assert_array_equal(tuned_mod.board_costs(np.array([0.5, np.nan]),
                                                        np.array([False, True])), [0.5, inf])
    st, chunks, robots, labels = _plan(suite_file)
    job = _job(tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(2)))
    gains = {r.name: r.default for r in job.search}
    per_task = [tuned_mod.task_costs(job, gains, i) for i in range(len(job.training))]
    want = -board_score([np.where(f, inf, c) for c, f in per_task])
    assert tuned_mod.evaluate(job, gains) == want
    # the first fidelity level: the first task only
    assert tuned_mod.evaluate(job, gains, 0) == -board_score([np.where(per_task[0][1], inf,
                                                                       per_task[0][0])])


@pytest.mark.parametrize("controller", ["pid", "ctc", "fixtc", "finitetc", "stsmc", "ntsmc",
                                        "fixtc_no_observer", "pd_gravity"])
def test_trials_as_columns_equal_each_trial_alone(tmp_path, controller):
    """K gain sets evaluated as one batch of K × states columns per plant draw (gains per
    column) give each set's runs exactly what they give alone, on both tasks (a random
    plant and a fixed one), with a set the controller refuses failing alone. (A wide band,
    so that the 0.1-s runs count as converged and every cost is compared.)"""
    suite_file = tmp_path / "wide.toml"
    suite_file.write_text(SUITE.replace("not_converged_band_rad = 0.1",
                                        "not_converged_band_rad = 10.0"))
    st, chunks, robots, labels = _plan(suite_file, (controller,))
    job = _job(tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(2)),
               controller)
    shipped = {r.name: float(r.default) for r in job.search}
    sets = [shipped, {k: v * 1.5 for k, v in shipped.items()},
            {k: v * 0.6 for k, v in shipped.items()},
            {**shipped, job.search[0].name: -1.0}]  # refused (a gain must be > 0)
    for i in range(len(job.training)):
        together = tuned_mod.trial_costs(job, sets, i)
        alone = [tuned_mod.task_costs(job, g, i) for g in sets]
        assert len(together) == 4
        for (c1, f1), (c2, f2) in zip(together, alone, strict=True):
            np.testing.assert_array_equal(c1, c2)
            np.testing.assert_array_equal(f1, f2)
        assert together[3][1].all()  # the refused set: every run failed
        assert not any(f.any() for _, f in together[:3])  # the others: every run costed
        # the sets' own numbers differ (the columns do not share one set's gains)
        assert not np.array_equal(together[0][0], together[1][0], equal_nan=True)


def test_column_params_only_searched_gains_differ():
    from fxst.controllers import FixTC, FixTCParams
    from fxst.controllers.columns import column_params

    p = column_params(FixTC, [FixTCParams(), FixTCParams(ks1=100.0, ke1=(1.0, 2.0))], [2, 3], 2)
    assert p.ks1.shape == (2, 5) and p.ks1.tolist() == [[500.0] * 2 + [100.0] * 3] * 2
    assert p.ke1.tolist() == [[5.0, 5.0, 1.0, 1.0, 1.0], [5.0, 5.0, 2.0, 2.0, 2.0]]
    assert p.kII == 10.0  # equal in every set: left as it is
    assert FixTC(p).gain("ks1", 2).shape == (2, 5)
    with pytest.raises(ControllerError, match="epsilon differs"):
        column_params(FixTC, [FixTCParams(), FixTCParams(epsilon=1e-2)], [1, 1], 2)


def test_a_resume_with_other_ranges_retunes_and_replaces_the_tuned_rows(tuned_dir, suite_file,
                                                                      tmp_path):
    """The tuned track's identity holds its ranges and sampler settings: rerun with another
    --range, the studies run again, the tuned rows are replaced (none of the old kept beside
    them) and the default rows resumed as they were."""
    import shutil

    out = tmp_path / "resumed"
    shutil.copytree(tuned_dir, out)
    before = read_bench_runs(out)
    meta = json.loads((out / "bench.json").read_text())
    assert meta["tuned"]["budget"] == 4 and meta["tuned"]["sampler"]["constant_liar"]
    assert meta["tuned"]["search"]["pid"][0] == {"name": "kp", "low": 10.0, "high": 1e5,
                                                 "log": True}
    default_ids = set(before[before["track"] == "default"]["chunk_id"])
    parts = out / "runs.parquet"
    stamps = {c: (parts / f"chunk-{c:06d}.parquet").stat().st_mtime_ns for c in default_ids}
    run_bench(suite_file, out, _options(tuned=4, ranges={"pid": {"kp": tuned_mod.GainRange(
        "kp", 20.0, 40.0, False, None)}}))
    after = read_bench_runs(out)
    assert len(after) == len(before)  # replaced, not added
    kp = {json.loads(s)["gains"]["kp"] for s in
          after[(after["track"] == "tuned") & (after["controller"] == "pid")]["scenario"]}
    assert len(kp) == 1 and 20.0 <= kp.pop() <= 40.0
    meta = json.loads((out / "bench.json").read_text())
    assert meta["tuned"]["search"]["pid"][0]["low"] == 20.0
    cols = ["run_id", "iae_norm_rad_s", "cost", "scenario"]
    d0, d1 = (x[x["track"] == "default"][cols].reset_index(drop=True) for x in (before, after))
    assert d0.equals(d1)
    assert all((parts / f"chunk-{c:06d}.parquet").stat().st_mtime_ns == t
               for c, t in stamps.items())  # the default parts resumed, not rewritten
    # the same command again resumes everything; a retune is refused like any resume when
    # the folder was computed with other versions of the libraries that decide the numbers
    from fxst.bench.tasks.suite import BenchError

    meta["manifest"]["versions"]["numpy"] = "0.0.1"
    (out / "bench.json").write_text(json.dumps(meta))
    with pytest.raises(BenchError, match="numpy 0.0.1"):
        run_bench(suite_file, out, _options(tuned=5))
    assert read_bench_runs(out)[cols].equals(after[cols])  # nothing removed
    meta["manifest"]["versions"]["numpy"] = np.__version__
    (out / "bench.json").write_text(json.dumps(meta))
    run_bench(suite_file, out, _options(tuned=4, ranges={"pid": {"kp": tuned_mod.GainRange(
        "kp", 20.0, 40.0, False, None)}}))
    assert read_bench_runs(out)[cols].equals(after[cols])


def test_pd_gravity_is_a_builtin_under_both_names():
    from fxst.bench.pd_gravity import SPEC, PDGravity
    from fxst.bench.runs.runner import controller_specs
    from fxst.controllers import controller_names, get_controller

    assert "pd_gravity" in controller_names()
    assert get_controller("pd_gravity") is get_controller(SPEC) is PDGravity
    st = load_suite()
    specs = controller_specs(["all"], st)
    assert specs.count(SPEC) == 1 and "pd_gravity" not in specs  # one entry, the suite's name
    assert controller_specs(["pd_gravity", "pid"], st) == ("pid", "ctc", SPEC)


def test_the_run_time_limit_reaches_the_trials(suite_file, plugin_file):
    """--run-timeout is enforced where the trials run: a gain set whose law hangs fails its
    runs (timed out) within the limit, batched with others (the batch rerun set by set) or
    alone, and the other sets' runs are what they are alone."""
    import time

    st, chunks, robots, labels = _plan(suite_file, (f"{plugin_file}:Sleepy",))
    job = dataclasses.replace(_job(tuned_mod.plan_tuning(st, chunks, robots, labels,
                                                         _tuning(2)), "sleepy"),
                              run_timeout_s=0.5)
    t0 = time.perf_counter()
    (c_ok, f_ok), (c_hang, f_hang) = tuned_mod.trial_costs(job, [{"k": 50.0}, {"k": 1500.0}], 0)
    assert time.perf_counter() - t0 < 30
    assert f_hang.all() and not f_ok.all()
    alone = tuned_mod.task_costs(job, {"k": 50.0}, 0)
    np.testing.assert_array_equal(c_ok, alone[0])
    assert tuned_mod.task_costs(job, {"k": 1500.0}, 0)[1].all()


def test_a_range_on_an_undeclared_field_is_tuned_trial_by_trial(suite_file):
    """--range may search a field without a declared range (FixTC's exponent p1), which the
    law reads as a scalar: such a study's trials are not batched as columns (a batch would
    refuse the differing field), and each gives what it gives alone."""
    st, chunks, robots, labels = _plan(suite_file, ("fixtc",))
    ranges = {"fixtc": {"p1": tuned_mod.GainRange("p1", 4.0, 6.0, False, None)}}
    job = _job(tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(2, ranges=ranges)),
               "fixtc")
    shipped = {r.name: float(r.default) for r in job.search}
    sets = [shipped, {**shipped, "p1": 5.5, "ks1": 800.0}]
    for (c1, f1), g in zip(tuned_mod.trial_costs(job, sets, 1), sets, strict=True):
        c2, f2 = tuned_mod.task_costs(job, g, 1)
        np.testing.assert_array_equal(c1, c2)
        np.testing.assert_array_equal(f1, f2)


def test_plan_tuning_reads_its_budget_and_ranges_from_the_bench_options(suite_file):
    """plan_tuning takes the bench's options: ``tuned`` is every study's budget, ``quick`` its
    mode, ``run_timeout_s`` each job's limit; options without a tuned track are refused."""
    st, chunks, robots, labels = _plan(suite_file)
    plan = tuned_mod.plan_tuning(st, chunks, robots, labels,
                                 BenchOptions(tuned=3, run_timeout_s=7.0))
    assert {j.budget for j in plan.jobs} == {3} and {j.run_timeout_s for j in plan.jobs} == {7.0}
    assert {k["mode"] for k in plan.keys} == {"full"} and plan.identity["budget"] == 3
    with pytest.raises(ValueError, match="options.tuned"):
        tuned_mod.plan_tuning(st, chunks, robots, labels, BenchOptions())


def test_studies_in_lockstep_find_what_each_finds_alone(tmp_path, monkeypatch):
    """Several controllers' studies of one robot run together (their trials in shared batches,
    each controller on its own columns) give every study the gains, value, best trial and
    pruned count it gives alone; the shared batches do happen (fewer engine calls)."""
    suite_file = tmp_path / "wide.toml"
    suite_file.write_text(SUITE.replace("not_converged_band_rad = 0.1",
                                        "not_converged_band_rad = 10.0"))
    st, chunks, robots, labels = _plan(suite_file, ("pid", "fixtc", "stsmc"))
    plan = tuned_mod.plan_tuning(st, chunks, robots, labels, _tuning(6), trials_per_batch=3)
    jobs = sorted(plan.jobs, key=lambda j: j.label)
    assert [j.label for j in jobs] == ["ctc", "fixtc", "pd_gravity", "pid", "stsmc"]
    calls = []
    real = tuned_mod.run_batch
    monkeypatch.setattr(tuned_mod, "run_batch", lambda *a, **k: calls.append(1) or real(*a, **k))
    together = tuned_mod.tune_together(jobs)
    n_together = len(calls)
    calls.clear()
    alone = [tuned_mod.tune_pair(j) for j in jobs]
    assert n_together < len(calls) / 2  # five studies a batch instead of one
    for a, b in zip(together, alone, strict=True):
        assert (a.label, a.gains, a.value, a.best_trial, a.complete, a.pruned) == \
            (b.label, b.gains, b.value, b.best_trial, b.complete, b.pruned)
    assert sum(a.pruned for a in alone) >= 1  # pruning did happen
    # a batch with a controller error is recomputed study by study: the same costs
    sets = [[{r.name: float(r.default) for r in j.search}] * 2 for j in jobs]
    sets[3] = [{**sets[3][0], "kp": -1.0}, sets[3][0]]  # pid refuses kp < 0: failed alone
    got = tuned_mod.trials_costs_together(list(zip(jobs, sets, strict=True)), 0)
    for job, g, costs in zip(jobs, sets, got, strict=True):
        for (c1, f1), (c2, f2) in zip(costs, tuned_mod.trial_costs(job, g, 0), strict=True):
            np.testing.assert_array_equal(c1, c2)
            np.testing.assert_array_equal(f1, f2)
    assert got[3][0][1].all()


def test_study_groups_split_a_robot_for_the_workers_and_keep_every_job():
    from types import SimpleNamespace

    def job(robot, nv):
        return SimpleNamespace(robot=SimpleNamespace(name=robot, nv=nv))

    jobs = [job("a", 2)] * 5 + [job("b", 7)] * 4
    groups = tuned_mod.study_groups(jobs, 2)
    assert sorted(i for g in groups for i in g) == list(range(9))
    assert all(len({jobs[i].robot.name for i in g}) == 1 for g in groups)
    assert len(groups) == 4 and groups[0] == [5, 6]  # b's halves first: the dearest
    assert tuned_mod.study_groups(jobs, 1) == [[5, 6, 7, 8], [0, 1, 2, 3, 4]]
