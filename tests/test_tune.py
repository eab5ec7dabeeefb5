"""``fxst tune``: a real Optuna study on tiny sets (0.2-s runs, 8 initial states): resume after
``kill -9``, worker processes sharing a study, ``tuned.json`` into ``fxst run``, the held-out set,
and bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fxst import Scenario, simulate
from fxst.cli import main
from fxst.controllers import gain_ranges, get_controller
from fxst.errors import UsageError
from fxst.measures.cost import run_cost
from fxst.tune import Condition, EvalSet, Objective, TuneConfig, tune
from fxst.tune.objective import effort_scales, run_costs
from fxst.tune.sets import initial_errors
from fxst.tune.study import base_run, evaluate, open_study

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--duration", "0.2", "--train-count", "8", "--heldout-count", "8",
        "--train-conditions", "1:1", "--heldout-conditions", "2:2,random:0.2"]


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def tiny_config(controller="stsmc", trials=3, **kw) -> TuneConfig:
    return TuneConfig(controller=controller, robot="two_link",
                      search=tuple(gain_ranges(get_controller(controller)).values()),
                      train=EvalSet("train", 0.3, 8, 0, (Condition(1.0, 1.0),)),
                      heldout=EvalSet("held-out", 0.6, 8, 1000, (Condition(2.0, 2.0),
                                                                Condition(1.0, 1.0, 0.2)),
                                      0.0, 0.3),
                      duration_s=0.2, trials=trials, **kw)


def trials_of_copy(out: Path, tmp: Path):
    """The trials of the study in ``out`` read from a copy of its database (SQLite's backup:
    a reader only), never opening the live one the way a worker does: opening it creates its
    tables and study when they are missing, which races with the worker creating them."""
    import sqlite3

    import optuna

    from fxst.tune.study import STUDY_NAME

    copy = tmp / "copy.db"
    copy.unlink(missing_ok=True)
    src = sqlite3.connect(f"file:{out / 'study.db'}?mode=ro", uri=True, timeout=60)
    dst = sqlite3.connect(copy)
    try:
        src.backup(dst)
    finally:
        src.close()
        dst.close()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=STUDY_NAME, storage=f"sqlite:///{copy}")
    return sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)


def trials_of(out: Path):
    return sorted(open_study(out, TuneConfig.from_dict(json.loads(
        (out / "tune.json").read_text()))).get_trials(deepcopy=False), key=lambda t: t.number)


@pytest.mark.slow
def test_study_writes_gains_that_run(tmp_path, capsys):
    """A 3-trial study: tuned.json is a plain object of the searched gains, accepted by
    ``fxst run --gains-file`` and by ``simulate``; the report holds both sets side by side."""
    out = tmp_path / "study"
    code, stdout, err = run_cli(capsys, "tune", "--controller", "stsmc", "--trials", "3",
                                "--out", out, *TINY)
    assert code == 0, err
    assert "held-out" in stdout and err.count("trial ") == 3
    tuned = json.loads((out / "tuned.json").read_text())
    assert set(tuned) == {"lam", "k1", "k2"} and all(isinstance(v, float) for v in tuned.values())
    for name, r in gain_ranges(get_controller("stsmc")).items():
        assert r.low <= tuned[name] <= r.high
    assert tuned != {"lam": 5.0, "k1": 15.0, "k2": 100.0}
    code, stdout, err = run_cli(capsys, "run", "--controller", "stsmc", "--duration", "0.2",
                                "--gains-file", out / "tuned.json", "--out", tmp_path / "run")
    assert code == 0, err
    config = json.loads((tmp_path / "run" / "config.json").read_text())["scenario"]
    assert config["gains"] == tuned
    r = simulate(Scenario(controller="stsmc", gains=tuned, duration_s=0.2))
    assert r.ok
    report = (out / "report.md").read_text()
    assert "| tuned | held-out |" in report and "| default | train |" in report
    assert (out / "objective.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_gains"] == tuned and len(summary["history"]) == 3


def test_heldout_states_are_not_the_training_states():
    """Other seed, wider band, and a condition not trained on: no held-out initial state is
    a training one, and every held-out state lies outside the training box."""
    cfg = tiny_config()
    train = initial_errors(cfg.train, 2)
    held = initial_errors(cfg.heldout, 2)
    assert train.shape == (8, 2) and held.shape == (8, 2)
    assert np.abs(train).max() <= 0.3 and np.abs(held).max(axis=1).min() > 0.3
    assert np.abs(held).max() <= 0.6
    dist = np.linalg.norm(train[:, None, :] - held[None, :, :], axis=2)
    assert dist.min() > 1e-6
    base = base_run(cfg)
    gains = cfg.default_gains(base)
    s_train = evaluate(cfg, base, gains, cfg.train)
    s_held = evaluate(cfg, base, gains, cfg.heldout)
    assert s_held.e0.shape == (16, 2) and s_train.e0.shape == (8, 2)
    # the e0 the engine saw are the sets' errors: none of the held-out ones is a training one
    np.testing.assert_allclose(s_train.e0, train, atol=1e-12)
    assert np.linalg.norm(s_train.e0[:, None] - s_held.e0[None], axis=2).min() > 1e-6
    assert set(s_held.by_condition) == {"2:2", "random:0.2"}
    assert set(s_train.by_condition) == {"1:1"}


def test_heldout_set_repeats_no_training_state_or_plant():
    """The CLI's default sets: no (x0, v0) and no plant of the held-out set is a training one
    (the held-out plants: 2:2 and two random draws of the held-out seed); the initial velocity
    errors are drawn as the bench's (±0.1 rad/s); a held-out set that would repeat is refused."""
    from fxst.cli import ArgumentParser
    from fxst.cli.tune import add_parser, config_from_args
    from fxst.tune.sets import batches

    parser = ArgumentParser()
    add_parser(parser.add_subparsers(parser_class=ArgumentParser))
    args = parser.parse_args(["tune", "--controller", "pid", "--out", "x", "--train-count", "6",
                              "--heldout-count", "6", "--duration", "0.05"])
    cfg = config_from_args(args)
    base = base_run(cfg)
    train = [s for _, ss in batches(base, cfg.train, {}) for s in ss]
    held = [s for _, ss in batches(base, cfg.heldout, {}) for s in ss]
    assert len(train) == 12 and len(held) == 18
    assert not {(s.x0, s.v0) for s in train} & {(s.x0, s.v0) for s in held}

    def plants(s):
        return json.dumps([s.to_dict()[k] for k in ("perturbation", "disturbance")],
                          sort_keys=True, default=str)

    assert not {plants(s) for s in train} & {plants(s) for s in held}
    assert len({plants(s) for s in held}) == 3
    v_ref = np.array(base.scenario.reference(0.0)[1])
    dv = np.array([s.v0 for s in train]) - v_ref
    assert np.abs(dv).max() <= 0.1 and np.abs(dv).max() > 0.01
    q_ref = np.array(base.scenario.reference(0.0)[0])
    assert (np.abs(np.array([s.x0 for s in held]) - q_ref).max(axis=1) > 0.3 - 1e-12).all()
    for argv, msg in ((["--heldout-conditions", "1:1,2:2"], "repeats the training plant"),
                      (["--heldout-seed", "0"], "needs another seed"),
                      (["--heldout-band", "0.2"], "wider than the training band")):
        with pytest.raises(UsageError, match=msg):
            config_from_args(parser.parse_args(["tune", "--controller", "pid", "--out", "x",
                                                *argv]))


def test_the_default_objective_is_the_board_score():
    """fxst tune's default objective: per run fxst.measures.cost.run_cost (effort over the robot's
    effort limits, the bench's weight), failures (diverged or final accuracy above the band) NaN,
    and the study's value −board_score with each condition a task (the tuned track's and the
    board's aggregate, one definition)."""
    from fxst.bench.verdict.aggregate import board_score
    from fxst.bench.verdict.scores import CLIP_L

    cfg = tiny_config(controller="pid")
    assert cfg.objective.name == "bench"
    base = base_run(cfg)
    score = evaluate(cfg, base, cfg.default_gains(base), cfg.train)
    from fxst.sweep.batch import simulate_batch
    from fxst.tune.sets import batches

    (_, scen), = batches(base, cfg.train, cfg.default_gains(base))
    res = simulate_batch(scen, base.robot, threads=1)
    scale = effort_scales(base.robot)
    assert scale.shape == (2,) and (scale > 0).all()
    want = []
    for m, e0, f in zip(res.metrics, res.e0, res.failure, strict=True):
        bad = bool(f) or max(m.accuracy_rad) > cfg.objective.band_rad
        want.append(run_cost(m, failed=bad, e0_norm_rad=float(np.linalg.norm(e0)),
                             duration_s=0.2, effort_scale_Nm=scale,
                             effort_weight=cfg.objective.effort_weight).total)
    np.testing.assert_array_equal(score.costs.cost, np.array(want))
    assert score.value == -board_score([np.where(np.isnan(want), np.inf, want)])
    # by hand: cost 0.01 scores ln 100, a failed run (NaN) −2 ln 100; conditions are tasks,
    # averaged (a wholly failed condition costs its share, however many runs the other has)
    obj = Objective()
    assert obj.aggregate(np.array([0.01, 0.01])) == pytest.approx(-CLIP_L)
    assert obj.aggregate(np.array([0.01, np.nan])) == pytest.approx(CLIP_L / 2)
    assert obj.aggregate_sets([np.full(6, 0.01), np.array([np.nan])]) == pytest.approx(CLIP_L / 2)
    assert obj.aggregate(np.array([1.0, 1.0])) == pytest.approx(0.0)
    assert Objective("iae").aggregate_sets([np.array([1.0]), np.array([2.0, 3.0])]) == 2.0


def test_objectives_and_failure_penalty():
    cost = np.arange(1.0, 11.0)
    assert Objective("iae").aggregate(cost) == pytest.approx(5.5)
    assert Objective("cvar").aggregate(cost) == 10.0
    assert Objective("cvar", cvar_fraction=0.3).aggregate(cost) == pytest.approx(9.0)
    # pid on ur5 at the default step diverges: every run costs the penalty 10·‖e0‖·T
    cfg = TuneConfig(controller="pid", robot="ur5",
                     search=(gain_ranges(get_controller("pid"))["kd"],),
                     train=EvalSet("train", 0.1, 3, 0, (Condition(),)),
                     heldout=EvalSet("held-out", 0.2, 3, 1, (Condition(2.0, 2.0),), 0.0, 0.1),
                     duration_s=0.02, objective=Objective("iae"))
    base = base_run(cfg)
    score = evaluate(cfg, base, cfg.default_gains(base), cfg.train)
    assert score.costs.failed.all()
    np.testing.assert_allclose(score.costs.cost, 10 * np.linalg.norm(score.e0, axis=1) * 0.02)
    # and a run that does not fail: IAE plus λ·energy
    cfg2 = tiny_config()
    from fxst.sweep.batch import simulate_batch
    from fxst.tune.sets import batches

    _, scen = batches(base_run(cfg2), cfg2.train, {})[0]
    res = simulate_batch(scen[:2], base_run(cfg2).robot, threads=1, record_every=1)
    c = run_costs(Objective("iae", energy_weight=0.0), res, 0.2)
    iae = np.trapezoid(np.linalg.norm(res.trajectory["e"], axis=1), res.t, axis=0)
    engine = getattr(res.metrics[0], "iae_norm_rad_s", None)
    np.testing.assert_allclose(c.cost, iae, rtol=1e-2 if engine is not None else 1e-12)
    c1 = run_costs(Objective("iae", energy_weight=1e-6), res, 0.2)
    energy = np.array([sum(m.energy_N2m2s) for m in res.metrics])
    np.testing.assert_allclose(c1.cost - c.cost, 1e-6 * energy)


def _tune_cmd(out: Path, trials: int, workers: int = 1) -> list[str]:
    return [sys.executable, "-c", "import sys; from fxst.cli import main; sys.exit(main())",
            "tune", "--controller", "stsmc", "--trials", str(trials), "--workers", str(workers),
            "--out", str(out), *TINY]


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT),
                                                         os.environ.get("PYTHONPATH", "")]))


@pytest.mark.slow
def test_resume_after_kill_9_loses_and_repeats_no_trial(tmp_path):
    """kill -9 while a trial runs; the same command completes the study: the finished trials
    are kept as they were, the interrupted one is run again once (same gains), no gains are
    evaluated twice, and the study ends with exactly the trials asked for."""
    out = tmp_path / "study"
    log = tmp_path / "child.stderr"
    with open(log, "w") as err:  # kept: shown when the child ends before the kill
        proc = subprocess.Popen(_tune_cmd(out, 6), env=_env(), stdout=subprocess.DEVNULL,
                                stderr=err, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            if not (out / "study.db").exists():
                continue
            try:
                ts = trials_of_copy(out, tmp_path)
            except Exception:  # the database is being created
                continue
            done = [t for t in ts if t.state.name in ("COMPLETE", "PRUNED")]
            running = [t for t in ts if t.state.name == "RUNNING" and "pid" in t.user_attrs]
            if len(done) >= 2 and running:
                break
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, (proc.returncode, log.read_text())
    before = trials_of(out)
    kept = {t.number: (t.state.name, t.value, t.params) for t in before
            if t.state.name in ("COMPLETE", "PRUNED")}
    cut = [t for t in before if t.state.name == "RUNNING"]
    assert len(kept) >= 2 and len(cut) == 1 and len(kept) < 6
    done = subprocess.run(_tune_cmd(out, 6), env=_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    after = trials_of(out)
    finished = [t for t in after if t.state.name in ("COMPLETE", "PRUNED")]
    assert len(finished) == 6
    for t in after:  # the trials finished before the kill are untouched
        if t.number in kept:
            assert (t.state.name, t.value, t.params) == kept[t.number]
    stale = [t for t in after if t.number == cut[0].number][0]
    assert stale.state.name == "FAIL"
    retries = [t for t in after if t.user_attrs.get("retry_of") == stale.number]
    if stale.params:  # killed while it ran: run again once, with the gains it had drawn (a
        # kill between two draws leaves some undrawn: the retry draws those)
        assert len(retries) == 1
        assert {k: retries[0].params[k] for k in stale.params} == stale.params
        assert set(retries[0].params) == set(finished[0].params)
        assert retries[0].state.name in ("COMPLETE", "PRUNED")
    else:  # killed between asking and tagging it (no gains drawn yet): failed, not retried
        assert retries == []
    params = [tuple(sorted(t.params.items())) for t in finished]
    assert len(set(params)) == 6  # none evaluated twice
    assert json.loads((out / "tuned.json").read_text())
    # once complete, the same command runs no trial and writes the same gains
    again = subprocess.run(_tune_cmd(out, 6), env=_env(), capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0 and "trial " not in again.stderr.replace("best: trial", "")
    assert len(trials_of(out)) == len(after)


@pytest.mark.slow
def test_two_worker_processes_share_one_study(tmp_path):
    out = tmp_path / "study"
    cfg = tiny_config(trials=4)
    result = tune(cfg, out, workers=2)
    ts = trials_of(out)
    finished = [t for t in ts if t.state.name in ("COMPLETE", "PRUNED")]
    assert len(finished) == 4 and result.trials == 4
    assert len({t.user_attrs["pid"] for t in finished}) == 2  # both workers ran trials
    assert len({tuple(sorted(t.params.items())) for t in finished}) == 4


PLUGIN = '''
from dataclasses import dataclass, field

import numpy as np

from fxst.controllers import ControllerBase, ControlOutput


@dataclass(frozen=True)
class Gains:
    k: float = field(default=10.0, metadata={"range": (5.0, 5.0), "log": True})


class Empty(ControllerBase):
    """PD with an empty search range (a test plug-in)."""

    name = "empty_range"
    Params = Gains

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        k = self.params.k
        return ControlOutput(u=self.nominal.rnea(q, v, a_ref - 2 * np.sqrt(k) * de - k * e))

    def derivative(self, t, q, v, e, de, u, x, out):
        return x
'''


@pytest.mark.parametrize("argv, needle", [
    (["--controller", "fixtc", "--tune", "p1"], "gain 'p1' declares no search range"),
    (["--controller", "fixtc", "--tune", "nope"], "unknown gain 'nope'"),
    (["--controller", "fixtc", "--range", "ks1=100:100"], "empty or invalid range (100, 100)"),
    (["--controller", "fixtc", "--range", "ks1=0:10:log"], "a log range needs low > 0"),
    (["--controller", "fixtc", "--range", "ks1=ten"], "is not LOW:HIGH[:log|lin]"),
    (["--controller", "stsmc", "--objective", "mse"],
     "unknown objective 'mse'; accepted: bench, iae"),
    (["--controller", "stsmc", "--train-conditions", "x"], "--train-conditions 'x' is not P:D"),
    (["--controller", "stsmc", "--sampler", "grid"], "unknown sampler 'grid'"),
    (["--controller", "./empty.py:Empty"], "gain k has the empty or invalid range (5, 5)"),
    (["--controller", "stsmc", "--gain", "k1=3", "--tune", "k1"], "both fixed"),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, monkeypatch, capsys, argv,
                                                   needle):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty.py").write_text(PLUGIN)
    out = tmp_path / "never"
    code, _, err = run_cli(capsys, "tune", *TINY, *argv, "--trials", "1", "--out", out)
    assert code == 2, err
    assert needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_help_lists_the_objectives(capsys):
    code, out, _ = run_cli(capsys, "tune", "--help")
    text = " ".join(out.split())
    assert code == 0 and "cvar: mean of the worst 10 % of runs" in text
    assert "bench: the board's aggregate" in text and "(default bench)" in text


def test_another_study_in_dir_is_refused_and_kept(tmp_path, capsys):
    out = tmp_path / "study"
    assert run_cli(capsys, "tune", "--controller", "stsmc", "--trials", "1", "--out", out,
                   *TINY)[0] == 0
    files = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    code, _, err = run_cli(capsys, "tune", "--controller", "ctc", "--trials", "1", "--out", out,
                           *TINY)
    assert code == 2 and "holds another study (it differs in controller, search)" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == files
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    code, _, err = run_cli(capsys, "tune", "--controller", "ctc", "--out", tmp_path / "other",
                           *TINY)
    assert code == 2 and "is not empty and holds no study" in err
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def test_a_training_set_every_trial_fails_is_a_stated_result(tmp_path, capsys):
    """PID on the UR5 with kd in 1000–5000 at dt 1e-4 (kd·T/M66 ≥ 5.8): every run diverges in
    the first batch, every trial is pruned, and no gains are written."""
    out = tmp_path / "study"
    code, _, err = run_cli(capsys, "tune", "--controller", "pid", "--robot", "ur5", "--tune",
                           "kd", "--range", "kd=1000:5000", "--trials", "2", "--out", out,
                           "--duration", "0.02", "--train-count", "4", "--train-conditions",
                           "1:1")
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert "every one of the 2 trials failed on the training set" in last, err
    assert err.count(": pruned ") == 2 and err.count("(every run of the first batch failed)") == 2
    assert not (out / "tuned.json").exists() and not (out / "report.md").exists()


def test_a_study_of_the_former_bench_aggregate_is_not_resumed(tmp_path):
    """tune.json records how the objective aggregates (bench: the board score); a folder
    written when bench was f·1000 + IQM (no such record) holds another study: refused, kept."""
    from fxst.errors import OutDirError
    from fxst.tune import prepare_study_dir

    cfg = tiny_config()
    out = prepare_study_dir(tmp_path / "s", cfg)
    d = json.loads((out / "tune.json").read_text())
    assert d["objective"]["aggregate"] == "board_score"
    assert TuneConfig.from_dict(d) == cfg
    del d["objective"]["aggregate"]
    (out / "tune.json").write_text(json.dumps(d))
    with pytest.raises(OutDirError, match="differs in objective"):
        prepare_study_dir(out, cfg)
    assert "aggregate" not in json.loads((out / "tune.json").read_text())["objective"]


def test_a_table_created_by_another_process_is_a_race_to_retry(tmp_path, monkeypatch):
    """Two processes creating a PostgreSQL study at once: psycopg's DuplicateObject (the enum
    type ``studydirection``) is retried like SQLite's IntegrityError; another database error
    is not."""
    import optuna
    import sqlalchemy.exc

    from fxst.tune.study import creation_race, open_storage

    class DuplicateObject(Exception):
        pass

    race = sqlalchemy.exc.ProgrammingError("CREATE TYPE studydirection", {},
                                           DuplicateObject('type "studydirection" exists'))
    other = sqlalchemy.exc.ProgrammingError("SELECT", {}, ValueError("syntax error"))
    assert creation_race(race) and not creation_race(other)
    calls = []

    def flaky(url, **kw):
        calls.append(url)
        if len(calls) == 1:
            raise race
        return "storage"

    monkeypatch.setattr(optuna.storages, "RDBStorage", flaky)
    assert open_storage(tmp_path, "postgresql+psycopg://x@/y") == "storage"
    assert len(calls) == 2
    calls.clear()
    monkeypatch.setattr(optuna.storages, "RDBStorage",
                        lambda url, **kw: (_ for _ in ()).throw(other))
    from fxst.errors import UsageError
    with pytest.raises(UsageError, match="cannot open the database: .*syntax error"):
        open_storage(tmp_path, "postgresql+psycopg://x@/y")
