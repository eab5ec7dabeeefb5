"""fxst bench: the suite, the scores, the resumable store, the leaderboard (in a real headless
Chromium, offline), plug-ins, comparison, bad input. A tiny test suite keeps it fast."""

from __future__ import annotations

import copy
import importlib.util
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fxst.bench import BenchOptions, load_suite, run_bench
from fxst.bench.runs.store import read_bench_runs
from fxst.bench.tasks.suite import BenchError, plan_tasks
from fxst.bench.verdict.scores import cvar, iqm, margin
from fxst.cli import main

TINY = Path(__file__).parent / "data" / "bench_tiny_suite.toml"
CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]

PLUGIN = '''
import numpy as np
from fxst.controllers import ControllerBase, ControlOutput
from fxst.errors import ControllerError


class Flaky(ControllerBase):
    """Computed torque that gives up (NaN torque) on runs starting more than 0.4 rad off."""

    name = "flaky"

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        self.bad = np.abs(e).max(axis=0) > 0.4
        return np.zeros((0, e.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        u = self.nominal.rnea(q, v, a_ref - 20 * de - 100 * e)
        u[:, self.bad] = np.nan
        return ControlOutput(u=u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


class Picky(Flaky):
    """Refuses every arm in reset (bad input for the engine: it raises instead of failing)."""

    name = "picky"

    def reset(self, nominal, q, v, e, de):
        raise ControllerError("picky drives no arm of this suite")
'''


def _cli(*args: str) -> int:
    return main(["bench", *args, "--no-progress"])


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory):
    """fixtc and the two references on the tiny suite, in this process."""
    out = tmp_path_factory.mktemp("bench") / "b"
    assert _cli("--suite", str(TINY), "--controller", "fixtc", "--out", str(out),
                "--workers", "1") == 0
    return out


@pytest.fixture(scope="module")
def plugin_dir(tmp_path_factory):
    """The flaky plug-in on the tiny suite."""
    tmp = tmp_path_factory.mktemp("plugin")
    (tmp / "mine.py").write_text(PLUGIN)
    out = tmp / "d2"
    mine = tmp / "mine.py"
    assert _cli("--suite", str(TINY), "--controller", f"{mine}:Flaky,{mine}:Picky", "--out",
                str(out), "--workers", "1") == 0
    return out


# --- the suite ------------------------------------------------------------------------------

def test_shipped_suite_tasks_and_pending_conditions():
    suite = load_suite()
    tasks, skipped = plan_tasks(suite, quick=False)
    ids = {t.task_id for t in tasks}
    robots = {t.robot for t in tasks}
    assert robots == {"two_link", "ur5", "panda", "kinova", "xarm7", "so101"}
    assert {"ur5/nominal", "ur5/inertial", "ur5/random20", "ur5/sensors",
            "so101/unlimited"} <= ids
    # the plant conditions run: their Scenario fields exist (MuJoCo's need the extra)
    assert {"ur5/payload", "ur5/actuator", "xarm7/payload"} <= ids
    mujoco = importlib.util.find_spec("mujoco") is not None
    assert ({"xarm7/friction", "ur5/mujoco"} <= ids) == mujoco
    reasons = dict((s.task_id, s.reason) for s in skipped)
    assert mujoco == ("ur5/mujoco" not in reasons)
    assert "kinova/sensors" in ids  # sensor models act on a continuous joint's angle
    assert any(not t.scored and t.factor == 4.0 for t in tasks)  # margin tasks
    assert len(suite.hash) == 16 and load_suite("fxst-bench").hash == suite.hash


def test_pending_condition_note_printed(bench_dir, capsys):
    # rerunning the finished bench resumes everything and prints the skip note again
    assert _cli("--suite", str(TINY), "--controller", "fixtc", "--out", str(bench_dir)) == 0
    out = capsys.readouterr().out
    assert "24 from before, 0 now" in out
    assert ("two_link/future: condition 'future' needs Scenario.joint_backlash_rad"
            in out)
    assert "`two_link/future`" in (bench_dir / "leaderboard.md").read_text()


# --- scores ---------------------------------------------------------------------------------

def test_score_statistics():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 100.0])
    assert iqm(x) == pytest.approx(4.5)                   # middle half: 3, 4, 5, 6
    assert cvar(x) == 100.0 and cvar(x, 0.25) == pytest.approx(53.5)
    assert margin([1, 2, 3, 4], [1.0, 0.96, 0.9, 1.0], 0.95) == 2


# --- the bench folder -----------------------------------------------------------------------

def test_rows_scores_and_leaderboard(bench_dir):
    df = read_bench_runs(bench_dir)
    suite = load_suite(TINY)
    assert len(df) == 3 * 2 * 4 and df["run_id"].tolist() == list(range(24))
    assert set(df["controller"]) == {"fixtc", "ctc", "pd_gravity"}
    assert (df["suite_hash"] == suite.hash).all()
    assert set(df["task"]) == {"two_link/inertial", "two_link/sensors"}
    ok = df["status"] == "ok"
    assert ok.mean() > 0.5 and (df["failure_kind"][ok] == "").all()
    assert set(df["failure_kind"]) <= {"", "not_converged"}
    assert np.isfinite(df.loc[ok, "score_iae_norm_rad_s"]).all() and (df.loc[ok, "cost"] > 0).all()
    assert df.loc[~ok, "cost"].isna().all()  # a failed run has no cost of its own
    # the physical regime: every torque within the URDF effort limits (600, 100 N·m)
    assert (df["peak_torque_Nm_j1"][ok] <= 600 + 1e-9).all()
    assert (df["peak_torque_Nm_j2"][ok] <= 100 + 1e-9).all()
    assert df["saturated"].any() and (df["velocity_limit_violation_s"] == 0).all()
    assert np.allclose(df.loc[ok, "cost"], df.loc[ok, "cost_tracking"] + df.loc[ok, "cost_effort"])
    # the same initial states for every controller
    e0 = df.pivot_table(index=["task", "state"], columns="controller", values="e0_norm_rad")
    assert np.allclose(e0["fixtc"], e0["ctc"]) and np.allclose(e0["fixtc"], e0["pd_gravity"])
    md = (bench_dir / "leaderboard.md").read_text()
    ranking = md.split("## Ranking")[1].split("##")[0]
    assert all(f"| {c} |" in ranking for c in ("fixtc", "ctc", "pd_gravity"))
    # the reference's paired difference to itself ("Δ vs ctc") is 0
    assert re.search(r"\| ctc \| default \| [^|]+ \| 0\.00 \[0\.00, 0\.00\] \|", ranking)
    assert suite.hash in md
    board = json.loads((bench_dir / "leaderboard.json").read_text())
    assert board["suite_hash"] == suite.hash and board["reference"] == "ctc"
    assert {r["key"] for r in board["ranking"]} == {"fixtc", "ctc", "pd_gravity"}
    ranks = [r["rank"] for r in board["ranking"]]
    assert ranks == sorted(ranks) and ranks[0] == 1  # best first
    assert len(board["tasks_table"]) == 3 * 2 and len(board["pairwise"]) == 3 * 2


@pytest.mark.slow
def test_resume_after_kill_9(tmp_path, bench_dir):
    """A bench killed with SIGKILL mid-way resumes: only the missing chunks are computed and the
    rows equal an uninterrupted bench's, bit for bit."""
    out = tmp_path / "k"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "fxst.cli", "bench", "--suite", str(TINY), "--controller",
           "fixtc", "--out", str(out), "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = out / "runs.parquet"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(parts.glob("chunk-*.parquet"))) < 2:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(list(parts.glob("chunk-*.parquet")))
    assert 2 <= n_before < 6 and not list(parts.glob(".*"))  # only whole parts
    outcome = run_bench(TINY, out, BenchOptions(controllers=("fixtc",), workers=1,
                                                progress=False))
    assert outcome.n_resumed == 4 * n_before and outcome.n_computed == 24 - 4 * n_before
    a, b = read_bench_runs(out), read_bench_runs(bench_dir)
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.slow
def test_dask_local_gives_the_same_rows(tmp_path, bench_dir):
    out = tmp_path / "dask"
    assert _cli("--suite", str(TINY), "--controller", "fixtc", "--out", str(out),
                "--dask", "local") == 0
    pd.testing.assert_frame_equal(read_bench_runs(out), read_bench_runs(bench_dir))


def test_plugin_failing_on_some_runs_is_scored(plugin_dir):
    df = read_bench_runs(plugin_dir)
    mine = df[df["controller"] == "flaky"]
    e0_max = mine[["e0_j1", "e0_j2"]].abs().max(axis=1)
    failed = mine["failure_kind"] == "controller_error"
    assert failed.any() and not failed.all()
    assert (failed == (e0_max > 0.4)).all()
    assert mine.loc[failed, "failure"].str.contains("non-finite torque").all()
    assert mine.loc[failed, "cost"].isna().all() and (mine.loc[failed, "status"] == "failed").all()
    md = (plugin_dir / "leaderboard.md").read_text()
    assert "| flaky |" in md and "| picky |" in md
    board = json.loads((plugin_dir / "leaderboard.json").read_text())
    for cell in board["tasks_table"]:  # failures counted per task, by kind
        if cell["key"] == "flaky":
            n = int(((mine["task"] == cell["task"]) & (mine["status"] != "ok")).sum())
            assert sum(cell["failure_kinds"].values()) == n
            assert cell["success_rate"] == pytest.approx(1 - n / 4)
    picky_row = next(r for r in board["ranking"] if r["key"] == "picky")
    # failing every run puts it last (tied with any other that fails every run: pd_gravity
    # cannot follow the paper arm's 3 rad/s reference within its effort limits)
    assert picky_row["success_rate"] == 0
    assert picky_row["rank"] == max(r["rank"] for r in board["ranking"]) > 1
    picky = df[df["controller"] == "picky"]
    assert len(picky) == 8 and (picky["failure_kind"] == "controller_error").all()
    assert picky["failure"].str.contains("cannot run: picky drives no arm").all()


def test_compare_ranks_together_without_recomputing(tmp_path, bench_dir, plugin_dir, capsys):
    out = tmp_path / "d3"
    assert _cli("--compare", str(bench_dir), str(plugin_dir), "--out", str(out)) == 0
    md = (out / "leaderboard.md").read_text()
    ranking = md.split("## Ranking")[1].split("##")[0]
    for name in ("fixtc", "flaky", "picky", "ctc", "pd_gravity"):
        assert f"| {name} |" in ranking
    assert sorted(p.name for p in out.iterdir()) == ["leaderboard.html", "leaderboard.json",
                                                     "leaderboard.md"]
    # an existing leaderboard is not overwritten without --force
    before = (out / "leaderboard.md").read_bytes()
    assert _cli("--compare", str(bench_dir), "--out", str(out)) == 2
    assert "use --force" in capsys.readouterr().err
    assert (out / "leaderboard.md").read_bytes() == before


def test_compare_refuses_other_suite_versions(tmp_path, bench_dir, capsys):
    other = tmp_path / "other.toml"
    other.write_text(TINY.read_text().replace('version = "t1"', 'version = "t2"'))
    d = tmp_path / "v2"
    assert _cli("--suite", str(other), "--controller", "ctc", "--out", str(d),
                "--workers", "1", "--task", "two_link/inertial") == 0
    capsys.readouterr()
    out = tmp_path / "cmp"
    assert _cli("--compare", str(bench_dir), str(d), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "different suite versions" in err
    assert "suite_version t2 vs t1" in err
    assert not out.exists()
    part = tmp_path / "part"  # the same suite, one task only
    assert _cli("--suite", str(TINY), "--controller", "fixtc", "--out", str(part),
                "--workers", "1", "--task", "two_link/inertial") == 0
    capsys.readouterr()
    assert _cli("--compare", str(bench_dir), str(part), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert "ran different tasks" in err and "two_link/sensors" in err and not out.exists()


def _edited_copy(src: Path, dst: Path, **changes) -> Path:
    """A copy of the bench folder ``src`` whose bench.json has ``changes`` and another hash."""
    shutil.copytree(src, dst)
    meta = json.loads((dst / "bench.json").read_text())
    meta = {**copy.deepcopy(meta), **changes, "suite_hash": "0123456789abcdef"}
    (dst / "bench.json").write_text(json.dumps(meta))
    return dst


def test_compare_names_the_field_that_differs(tmp_path, bench_dir, capsys):
    """Folders that differ only in seed or effort_weight (both "fxst-bench v2" on issue 22's
    board) or in one key of the suite file: the one-line refusal names the field and both
    values, and writes nothing."""
    out = tmp_path / "cmp"
    for name, changes, want in (
            ("seed", {"seed": 1}, "seed 1 vs 0"),
            ("ew", {"effort_weight": 0.5}, "effort_weight 0.5 vs 1.0")):
        d = _edited_copy(bench_dir, tmp_path / name, **changes)
        assert _cli("--compare", str(bench_dir), str(d), "--out", str(out)) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "different suite versions or definitions" in err
        assert f"differs in: {want})" in err  # the second folder's value first, as named
        assert not out.exists()
    toml = tmp_path / "dt.toml"
    toml.write_text(TINY.read_text().replace("dt_s = 2e-4", "dt_s = 1e-4"))
    d = _edited_copy(bench_dir, tmp_path / "dt", suite_source=str(toml))
    assert _cli("--compare", str(d), str(bench_dir), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert "differs in: suite key suite.dt_s 0.0002 vs 0.0001)" in err and not out.exists()


def test_bad_input_one_line_nothing_written(tmp_path, bench_dir, capsys):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.json").write_text("{}")
    bad_margin = tmp_path / "bad.toml"
    bad_margin.write_text(TINY.read_text() + '\n[margin]\ncondition = "nope"\nfactors = [1]\n')
    cases = [
        (["--suite", "no-such-suite", "--out", str(tmp_path / "a")], "unknown suite"),
        (["--suite", str(TINY), "--task", "two_link/nope", "--out", str(tmp_path / "a")],
         "unknown task"),
        (["--suite", str(bad_margin), "--out", str(tmp_path / "a")], "unknown condition"),
        (["--suite", str(TINY), "--controller", "nope", "--out", str(tmp_path / "a")],
         "unknown controller"),
        (["--suite", str(TINY), "--controller", "fixtc", "--out", str(sweep)], "a sweep"),
        (["--suite", str(TINY), "--controller", "pid", "--out", str(bench_dir)],
         "holds another bench"),
        (["--compare", str(sweep), "--out", str(tmp_path / "c")], "not a bench"),
    ]
    before = {p: p.stat().st_mtime_ns for p in bench_dir.rglob("*")}
    for args, needle in cases:
        assert _cli(*args) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, (args, err)
        assert "Traceback" not in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()
    assert {p: p.stat().st_mtime_ns for p in bench_dir.rglob("*")} == before
    typo = tmp_path / "typo.toml"
    typo.write_text(TINY.read_text().replace("seed = 0", "seeds = 0"))
    with pytest.raises(BenchError, match="unknown key.*seeds"):
        load_suite(typo)
    with pytest.raises(BenchError, match="primary"):
        bad = tmp_path / "p.toml"
        bad.write_text(TINY.read_text().replace('primary = "iae_norm_rad_s"', 'primary = "x"'))
        load_suite(bad)


def test_kinova_batch_column_equals_single_run():
    """Continuous joints in a batch: each column's error is its own (pin.difference against the
    reference broadcast over the columns), so a column equals the same run alone."""
    from fxst import Scenario, load_robot, simulate
    from fxst.scenario import resolve
    from fxst.sweep.batch import simulate_batch

    robot = load_robot("kinova")
    s0 = resolve(Scenario(robot="kinova", duration_s=0.02, dt_s=2e-4), robot).scenario
    scen = [s0.replace(x0=tuple(np.array(s0.x0) + d)) for d in (0.0, 0.1, -0.1)]
    b = simulate_batch(scen, robot, threads=1)
    for j in (1, 2):
        alone = simulate(scen[j], robot).metrics
        assert np.allclose(b.metrics[j].energy_N2m2s, alone.energy_N2m2s, rtol=1e-12)
    assert not np.allclose(b.metrics[1].energy_N2m2s, b.metrics[2].energy_N2m2s)


# --- the leaderboard page in a real browser -------------------------------------------------

def test_leaderboard_html_renders_offline(bench_dir):
    if not os.path.exists(CHROMIUM) or shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing")
        pytest.skip(f"{CHROMIUM} is not installed")
    sync_api = pytest.importorskip("playwright.sync_api")
    page_url = (bench_dir / "leaderboard.html").resolve().as_uri()
    requested: list[str] = []

    def block(route):
        if route.request.url == page_url:
            route.continue_()
        else:
            requested.append(route.request.url)
            route.abort()

    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--enable-unsafe-swiftshader"])
        try:
            ctx = b.new_context()
            ctx.route("**/*", block)
            page = ctx.new_page()
            page.goto(page_url)
            widths = page.eval_on_selector_all("img", "els => els.map(e => e.naturalWidth)")
            rows = page.eval_on_selector_all("table tbody tr", "els => els.length")
            text = page.inner_text("body")
        finally:
            b.close()
    assert requested == []
    board = json.loads((bench_dir / "leaderboard.json").read_text())
    pareto = board["pareto"]
    failing = sum(1 for c in board["tasks_table"] if c["failure_kinds"])
    # score, profiles, settling, and Pareto when the rows have the cost components
    assert len(widths) == 3 + bool(pareto) and min(widths) > 100
    # ranking 3, task scores 2, IQM costs 2, failures per (task, controller) that failed,
    # P(X<Y) 3, differences 3, Pareto
    assert rows == 3 + 2 + 2 + failing + 3 + 3 + len(pareto)
    assert "Performance profiles" in text and "fixtc" in text
    assert "`" not in text  # the Markdown is rendered: no literal backticks
    assert "Probability of improvement" in text and "100 %" in text  # per-task success


def test_sections_added_by_providers(tmp_path, bench_dir):
    """Another part of fxst (the robustness ladders) adds a section: its Markdown in the .md
    and rendered in the .html, its data under ``sections`` in leaderboard.json."""
    from fxst.bench.board.data import BoardSection
    from fxst.bench.board.leaderboard import write_leaderboard

    seen = []

    def ladders(board, rows):
        seen.append((len(board.ranking), len(rows)))
        return BoardSection("ladders", "Robustness ladders", "Rung `payload@2`: **ok**",
                            (), {"rungs": [2.0]})

    md, page, js = write_leaderboard([bench_dir], tmp_path, sections=[ladders, lambda b, r: None])
    assert seen == [(3, 24)]
    assert "## Robustness ladders\n\nRung `payload@2`: **ok**" in md.read_text()
    assert "<h2>Robustness ladders</h2><p>Rung <code>payload@2</code>: <b>ok</b></p>" in \
        page.read_text().replace("\n", "")
    assert json.loads(js.read_text())["sections"] == {"ladders": {"rungs": [2.0]}}


def test_condition_switches_on_when_its_field_exists(tmp_path):
    """A condition whose required field exists runs, with its ``scenario`` table applied (the
    mechanism by which payload / friction / delay / plant switch on when their fields land)."""
    from fxst import load_robot
    from fxst.bench.tasks.suite import task_scenarios

    text = TINY.read_text().replace(
        'requires = "joint_backlash_rad"\nscenario = { joint_backlash_rad = 0.01 }',
        'requires = ["v_max_rad_s", "saturate"]\nscenario = { v_max_rad_s = 500.0 }')
    path = tmp_path / "s.toml"
    path.write_text(text)
    suite = load_suite(path)
    tasks, skipped = plan_tasks(suite, quick=True)
    assert skipped == () and [t.task_id for t in tasks][-1] == "two_link/future"
    scen = task_scenarios(suite, tasks[-1], "fixtc", load_robot("two_link"), quick=True)
    assert len(scen) == 4 and all(s.v_max_rad_s == 500.0 for s in scen)
    path.write_text(text.replace("scenario = { v_max_rad_s = 500.0 }",
                                 "scenario = { no_such_field = 1 }"))
    with pytest.raises(BenchError, match="no_such_field"):
        task_scenarios(load_suite(path), tasks[-1], "fixtc", load_robot("two_link"), quick=True)


def test_run_scores_come_from_the_metric_path():
    """e(t) = (e^{−t}, 0) through fxst.measures.metrics: IAE = 1 − e^{−T}, ISE = (1 − e^{−2T})/2,
    ITAE = 1 − (1 + T)e^{−T}; the scores are those metrics."""
    from fxst.bench.verdict.scores import run_scores
    from fxst.measures.metrics import compute_metrics

    T = 10.0
    t = np.linspace(0.0, T, 20001)
    e = np.stack([np.exp(-t), np.zeros_like(t)], axis=1)
    u = np.stack([3.0 * (1.0 - np.exp(-t)), 4.0 * np.ones_like(t)], axis=1)  # monotonic
    scores = run_scores(compute_metrics(t, e, u, tol=1e-3, window=0.2))
    assert scores["iae_norm_rad_s"] == pytest.approx(1 - math.exp(-T), rel=1e-6)
    assert scores["ise_norm_rad2_s"] == pytest.approx((1 - math.exp(-2 * T)) / 2, rel=1e-6)
    assert scores["itae_norm_rad_s2"] == pytest.approx(1 - (1 + T) * math.exp(-T), rel=1e-6)
    assert scores["settling_time_s"] == pytest.approx(math.log(1e3), abs=1e-3)  # e^-t = tol
    assert scores["peak_torque_Nm"] == 4.0
    # the torques applied, t_0 … t_{K−1}: the last tick's is held over no period
    t_applied = t[-2]
    assert scores["total_variation_Nm"] == pytest.approx(3.0 * (1 - math.exp(-t_applied)),
                                                         rel=1e-9)
