"""Robustness ladders: the suite's ``[ladders]`` table → unscored rung tasks → per-rung
scenarios (fxst.bench.tasks.ladders), their aggregation (fxst.bench.verdict.ladders) and section
(fxst.bench.board.robustness) on rows whose answer is known, and a tiny bench end to end."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fxst.bench.board.robustness import robustness_figure, robustness_json, robustness_section
from fxst.bench.tasks.ladders import LadderError, apply_rung, ladder_columns, ladder_tasks
from fxst.bench.tasks.suite import load_suite, plan_tasks, task_scenarios
from fxst.bench.verdict.ladders import (
    ladder_infrastructure_runs,
    ladder_scores,
    rung_stats,
    wilson_interval,
)
from fxst.bench.verdict.scores import iqm

DATA = Path(__file__).parent / "data"
LADDERS = DATA / "bench_ladders_suite.toml"


# --- aggregation on synthetic rows ------------------------------------------------------------

def _rows(outcomes: dict[str, list[list[str]]], robot: str = "ur5", ladder: str = "payload",
          rungs: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0)):
    """Rows of one ladder: ``outcomes[controller][rung_index]`` a list of failure kinds per
    state ("" for ok); an ok run's cost is 1 + its state index."""
    import pandas as pd

    rows = []
    for ctrl, per_rung in outcomes.items():
        for i, kinds in enumerate(per_rung):
            for j, kind in enumerate(kinds):
                ok = kind == ""
                rows.append({"robot": robot, "task": f"{robot}/ladder:{ladder}@{rungs[i]:g}",
                             "kind_of_task": "ladder", "ladder": ladder, "rung": rungs[i],
                             "rung_index": i, "controller": ctrl, "state": j,
                             "status": "ok" if ok else "failed", "failure_kind": kind,
                             "cost": float(1 + j) if ok else math.nan, "track": "default"})
    rows.append({"robot": robot, "task": f"{robot}/nominal", "kind_of_task": "scored",
                 "ladder": None, "rung": None, "rung_index": None, "controller": "a",
                 "state": 0, "status": "failed", "failure_kind": "diverged", "cost": math.nan,
                 "track": "default"})
    return pd.DataFrame(rows)


OK4 = ["", "", "", ""]
BAD4 = ["diverged", "not_converged", "timed_out", "controller_error"]


def test_fraction_passed_auc_and_non_monotone_success():
    df = _rows({
        "a": [OK4, OK4, BAD4, BAD4],                          # passes rungs 1-2 of 4
        "b": [OK4, BAD4, OK4, OK4],                           # non-monotone: stops at rung 2
        "c": [["", "", "diverged", "not_converged"], OK4, OK4, OK4],  # 50 % < 75 % at rung 1
        "d": [["", "", "", "diverged"], OK4, OK4, OK4],       # 75 % passes
    })
    scores = {s.controller: s for s in ladder_scores(rung_stats(df, resamples=50), 0.75)}
    assert scores["a"].fraction_passed == 0.5 and scores["a"].auc == 0.5
    assert scores["a"].first_failed_rung == 2.0
    assert scores["b"].fraction_passed == 0.25 and scores["b"].auc == 0.75
    assert scores["c"].fraction_passed == 0.0 and scores["c"].auc == pytest.approx(0.875)
    assert scores["d"].fraction_passed == 1.0 and math.isnan(scores["d"].first_failed_rung)
    assert {s.n_rungs for s in scores.values()} == {4}
    # a stricter pass rate: d's first rung (3/4) is no longer passed
    strict = {s.controller: s for s in ladder_scores(rung_stats(df, resamples=50), 1.0)}
    assert strict["d"].fraction_passed == 0.0 and strict["a"].fraction_passed == 0.5


def test_rung_success_ci_iqm_and_infrastructure_rows_left_out():
    df = _rows({"a": [["", "", "", "diverged"], ["", "", "", ""]]}, rungs=(0.5, 1.0))
    infra = df.iloc[[0]].assign(status="failed", failure_kind="infrastructure", cost=math.nan)
    import pandas as pd

    df = pd.concat([df, infra, infra], ignore_index=True)
    st = {s.rung_index: s for s in rung_stats(df, resamples=400)}
    s0 = st[0]
    assert (s0.n, s0.n_ok, s0.success) == (4, 3, 0.75)  # the infrastructure rows left out
    assert (round(s0.success_low, 3), round(s0.success_high, 3)) == (0.301, 0.954)  # Wilson
    assert s0.iqm_cost == pytest.approx(2.0)                # IQM of costs 1, 2, 3 (ok runs)
    assert st[1].iqm_cost == pytest.approx(2.5)             # middle half of 1, 2, 3, 4
    assert st[1].cost_low <= st[1].iqm_cost <= st[1].cost_high
    assert 1.0 <= st[1].cost_low < st[1].cost_high <= 4.0
    assert robustness_json(df)["n_infrastructure"] == 2
    assert ladder_infrastructure_runs(df) == 2
    assert ladder_infrastructure_runs(df.drop(columns="ladder")) == 0
    # Wilson on the edges, and its known values
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    lo, hi = wilson_interval(0, 4)
    assert lo == 0.0 and hi == pytest.approx(0.490, abs=1e-3)
    lo, hi = wilson_interval(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.722, abs=1e-3)
    x = np.array([[5.0, 1, 3, 100, 2, 4, -50, 6]])
    assert iqm(x)[0] == pytest.approx(np.mean([2, 3, 4, 5]))


def test_robustness_json_and_section_shapes():
    import pandas as pd

    a = _rows({"pid": [OK4, BAD4], "fixtc": [OK4, OK4]}, rungs=(1.0, 2.0))
    b = _rows({"pid": [OK4, OK4]}, robot="ur5", ladder="lag", rungs=(30.0, 10.0))
    tuned = b[b["kind_of_task"] == "ladder"].assign(track="tuned")
    df = pd.concat([a, b, tuned], ignore_index=True)
    data = robustness_json(df, pass_rate=0.75, resamples=50)
    assert set(data["robots"]) == {"ur5"}
    pay = data["robots"]["ur5"]["payload"]
    assert pay["unit"] == "kg" and pay["rungs"] == [1.0, 2.0]
    assert pay["controllers"]["pid"]["fraction_passed"] == 0.5
    assert pay["controllers"]["fixtc"]["fraction_passed"] == 1.0
    rung1 = pay["controllers"]["pid"]["per_rung"][1]
    assert rung1["n_ok"] == 0 and rung1["iqm_cost"] is None and rung1["iqm_cost_ci"] == [None,
                                                                                          None]
    lag = data["robots"]["ur5"]["lag"]
    assert lag["rungs"] == [30.0, 10.0]  # by rung index (decreasing bandwidth), not value
    assert set(lag["controllers"]) == {"pid", "pid (tuned)"}
    json.dumps(data, allow_nan=False)  # strict JSON: NaN written as null
    sec = robustness_section(df, pass_rate=0.75, resamples=50)
    assert sec is not None and sec.data == data and sec.title == "Robustness ladders"
    assert "| payload | kg | 1, 2 |" in sec.markdown
    assert "0.50 (AUC 0.50)" in sec.markdown and len(sec.figures) == 1
    assert sec.figures[0][1].startswith("data:image/png;base64,")
    png = robustness_figure(df, "ur5")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert robustness_figure(df, "panda") == b""
    assert robustness_section(df[df["kind_of_task"] != "ladder"]) is None


def test_section_cells_are_looked_up_by_rung_index_not_position():
    """Rows of the 2nd and 3rd rungs only (rung_index 1, 2: e.g. a --task selection): each
    rung's cells are its own, none shifted onto its neighbour or lost."""
    df = _rows({"a": [OK4, ["", "diverged", "diverged", "diverged"]]}, rungs=(2.0, 4.0))
    lad = df["kind_of_task"] == "ladder"
    df.loc[lad, "rung_index"] = df.loc[lad, "rung_index"] + 1
    sec = robustness_section(df, pass_rate=0.75, resamples=50)
    assert sec is not None
    assert "| payload | 2 | 4/4 [0.51, 1.00] |" in sec.markdown, sec.markdown
    assert "| payload | 4 | 1/4 [0.05, 0.70] |" in sec.markdown, sec.markdown
    per_rung = sec.data["robots"]["ur5"]["payload"]["controllers"]["a"]["per_rung"]
    assert [(p["rung"], p["rung_index"], p["n_ok"]) for p in per_rung] == [(2.0, 1, 4),
                                                                           (4.0, 2, 1)]


def test_pass_rate_comes_from_the_suite_whatever_the_seed(tmp_path):
    """A suite with pass_rate 0.5, its rows drawn with --seed 7 (another hash than the file's
    own seed): the section uses 0.5, not the 0.75 default; a board of another suite (hash)
    falls back to the default."""
    from types import SimpleNamespace

    from fxst.bench.board.robustness import leaderboard_section, suite_pass_rate

    path = tmp_path / "s.toml"
    path.write_text(LADDERS.read_text().replace("pass_rate = 0.75", "pass_rate = 0.5"))
    assert load_suite(path, seed=7).hash != load_suite(path).hash
    half = ["", "", "diverged", "diverged"]  # 50 %: passed at 0.5, not at 0.75
    df = _rows({"a": [half, OK4]}, rungs=(0.5, 5.0), robot="two_link").assign(seed=7)
    board = SimpleNamespace(suite_source=str(path), suite_hash=load_suite(path, seed=7).hash)
    assert suite_pass_rate(board, df) == 0.5  # type: ignore[arg-type]
    sec = leaderboard_section(board, df)  # type: ignore[arg-type]
    assert sec is not None and sec.data["pass_rate"] == 0.5
    assert sec.data["robots"]["two_link"]["payload"]["controllers"]["a"][
        "fraction_passed"] == 1.0
    assert suite_pass_rate(board, df.assign(seed=8)) == 0.75  # type: ignore[arg-type]
    own = SimpleNamespace(suite_source=str(path), suite_hash=load_suite(path).hash)
    assert suite_pass_rate(own, df.assign(seed=0)) == 0.5  # type: ignore[arg-type]


def test_robot_glob_selects_the_robots_ladder_rungs():
    suite = load_suite(LADDERS)
    everything, _ = plan_tasks(suite, quick=True)
    ids = [t.task_id for t in plan_tasks(suite, quick=True, only=("two_link/*",))[0]]
    assert ids == [t.task_id for t in everything]
    assert "two_link/ladder:payload@5" in ids and "two_link/nominal" in ids
    assert [t.task_id for t in plan_tasks(suite, quick=True, only=("*/nominal",))[0]] == [
        "two_link/nominal"]
    ids = [t.task_id for t in plan_tasks(suite, quick=True,
                                         only=("two_link/ladder:payload@*",))[0]]
    assert ids == ["two_link/ladder:payload@0.5", "two_link/ladder:payload@5"]
    from fxst.bench.tasks.suite import BenchError

    with pytest.raises(BenchError, match="unknown task 'ur5/\\*'"):
        plan_tasks(suite, quick=True, only=("ur5/*",))


# --- the suite's ladders ----------------------------------------------------------------------

def test_shipped_ladders_per_robot_and_run_budget():
    suite = load_suite()
    assert suite.ladders is not None and suite.ladders.base == "nominal"
    for quick in (True, False):
        tasks, skipped = plan_tasks(suite, quick=quick)
        lad = [t for t in tasks if t.ladder is not None]
        states = suite.modes["quick" if quick else "full"].states
        main_runs = states * sum(1 for t in tasks if t.ladder is None and t.scored)
        if quick:  # the shipped suite runs its ladders in the full mode only
            assert lad == [] and suite.ladders.quick_states == 0
            continue
        assert 0 < sum(t.ladder.states for t in lad) <= main_runs
        assert all(not t.scored and t.condition == "nominal" for t in lad)
        robots = ("two_link", "ur5", "panda", "kinova", "xarm7", "so101")
        assert {t.robot for t in lad} == set(robots)
        for robot in robots:
            names = {t.ladder.ladder for t in lad if t.robot == robot}
            assert len(names) >= 6, (robot, names)
            for name in names:  # rung indices 0..n-1, in the order given
                idx = [t.ladder.rung_index for t in lad
                       if t.robot == robot and t.ladder.ladder == name]
                assert idx == list(range(len(idx))) and len(idx) >= 2
        if quick:
            continue
        per_link = {t.ladder.ladder for t in lad if t.robot == "ur5"
                    and t.ladder.kind == "link_mass"}
        assert per_link == {f"mass_j{i}" for i in range(1, 7)}
        mujoco = importlib.util.find_spec("mujoco") is not None
        assert any(t.task_id == "ur5/ladder:mujoco@0" for t in tasks) == mujoco
        assert {t.task_id for t in lad} >= {"ur5/ladder:payload@8", "so101/ladder:lag@10",
                                            "panda/ladder:delay@32"}


def test_rung_scenarios_per_kind():
    from fxst import load_robot
    from fxst.plants.actuator import TorqueNoise
    from fxst.scenario import resolve

    suite = load_suite()
    tasks, _ = plan_tasks(suite, quick=False)
    by_id = {t.task_id: t for t in tasks}
    robots = {n: load_robot(n) for n in ("ur5", "panda")}

    def scen(tid: str):
        t = by_id[tid]
        out = task_scenarios(suite, t, "ctc", robots[t.robot], quick=False)
        resolve(out[0], robots[t.robot])  # every rung is a valid run
        return out

    s = scen("ur5/ladder:mass_j2@3")
    (lp,) = s[0].perturbation.links
    assert lp.joint == "shoulder_lift_joint" and lp.mass.offset == 3.0 == lp.inertia.offset
    assert len(s) == 4  # the full mode's states per rung
    s = scen("ur5/ladder:mass_all@3")
    assert {lp.mass.offset for lp in s[0].perturbation.links} == {3.0}
    assert len(s[0].perturbation.links) == 6
    assert scen("ur5/ladder:payload@8")[0].payload.mass_kg == 8.0
    assert scen("ur5/ladder:delay@32")[0].actuator_delay_ticks == 32
    assert scen("ur5/ladder:lag@10")[0].actuator_bandwidth_hz == 10.0
    enc = scen("ur5/ladder:encoder_noise@0.01")
    assert enc[0].sensors.q_noise_rad == 0.01
    assert enc[0].sensors.seed == scen("ur5/ladder:encoder_noise@0.001")[0].sensors.seed
    tn = scen("ur5/ladder:torque_noise@0.2")[0].torque_noise
    assert isinstance(tn, TorqueNoise) and (tn.multiplicative, tn.additive_Nm) == (0.2, 0.2)
    if importlib.util.find_spec("mujoco") is not None:
        fr = scen("ur5/ladder:friction@4")[0]
        assert fr.friction == "0.5,0.2*4" and fr.plant == "mujoco-native"  # stated B,F
        assert scen("panda/ladder:friction@4")[0].friction == "urdf*4"    # the URDF's
        mj = scen("ur5/ladder:mujoco@0")[0]
        assert mj.plant == "mujoco" and mj.perturbation.is_zero
    # the base condition's plant: nominal perturbation and disturbance otherwise
    d = scen("ur5/ladder:delay@2")[0]
    assert d.perturbation.is_zero and d.payload is None and d.torque_noise is None
    # common random numbers: the same initial states on every rung of a ladder and for every
    # controller; the rows' columns
    a = scen("ur5/ladder:payload@0.5")
    b = task_scenarios(suite, by_id["ur5/ladder:payload@8"], "pid", robots["ur5"], quick=True)
    assert [x.x0 for x in a] == [x.x0 for x in b] and [x.v0 for x in a] == [x.v0 for x in b]
    cols = ladder_columns(by_id["ur5/ladder:payload@8"].ladder, False)
    assert cols == {"kind_of_task": "ladder", "ladder": "payload", "rung": 8.0,
                    "rung_index": 2}
    assert ladder_columns(None, True)["kind_of_task"] == "scored"
    assert ladder_columns(None, False)["kind_of_task"] == "margin"
    assert apply_rung(d, None, robots["ur5"], 0) is d


@pytest.mark.parametrize("edit, needle", [
    (('kind = "payload"', 'kind = "gravity"'), "kind = 'gravity'"),
    (("rungs = [0.05, 0.5]", "rungs = [-0.05, 0.5]"), "rung -0.05"),
    (("rungs = [0.5, 5.0]", "rungs = []"), "non-empty list"),
    (("rungs = [0.5, 5.0]", "rungs = [0.5, 0.5]"), "twice"),
    (("rungs = [0.5, 5.0]", "rungs = [5.0, 0.5]"), "not in order: 5 before 0.5"),
    (("rungs = [0.05, 0.5]", "rungs = [0.05, 0.5, 0.2]"), "0.5 before 0.2"),
    (('base = "nominal"', 'base = "moon"'), "base = 'moon'"),
    (("pass_rate = 0.75", "pass_rate = 1.5"), "pass_rate"),
    (("quick_states = 2", "quick_states = -1"), "quick_states"),
    (("quick_states = 2", "quick_states = 2\nrobots = [\"ur5\"]"), "'ur5'"),
    (('name = "payload"', 'name = "pay load"'), "letters, digits"),
    (('name = "payload"', 'name = "torque_noise"'), "given twice"),
    (("additive_Nm = 2.0", "additive_Nm = 2.0\nnoise = 1"), "unknown key(s) noise"),
])
def test_bad_ladder_tables_are_refused_in_one_line(tmp_path, edit, needle):
    text = LADDERS.read_text()
    assert edit[0] in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(LadderError) as exc:
        load_suite(path)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_ladder_kinds_with_bad_rungs(tmp_path):
    text = LADDERS.read_text()
    for kind, rungs, needle in (("lag", "[100.0, 0.0]", "> 0 Hz"),
                                ("lag", "[10.0, 100.0]", "10 before 100; lag rungs are "
                                 "given decreasing"),
                                ("delay", "[8, 2]", "increasing"),
                                ("delay", "[1, 2.5]", "whole ticks"),
                                ("mass_all", "[0.5, -1.0]", "> -1")):
        path = tmp_path / "s.toml"
        path.write_text(text.replace('kind = "payload"\nrungs = [0.5, 5.0]',
                                     f'kind = "{kind}"\nrungs = {rungs}'))
        with pytest.raises(LadderError, match=needle):
            load_suite(path)
    assert ladder_tasks(None, ("ur5",), quick=True) == ((), ())
    path.write_text(text.replace('name = "payload"\nkind = "payload"',
                                 'name = "mass"\nkind = "link_mass"').replace(
        'name = "torque_noise"\nkind = "torque_noise"', 'name = "mass_j1"\nkind = "payload"'))
    with pytest.raises(LadderError, match="two ladders"):
        plan_tasks(load_suite(path), quick=True)


def test_cli_bad_ladder_is_exit_2(tmp_path, capsys):
    from fxst.cli import main

    path = tmp_path / "s.toml"
    path.write_text(LADDERS.read_text().replace('kind = "payload"', 'kind = "gravity"'))
    assert main(["bench", "--suite", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "gravity" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


# --- end to end -------------------------------------------------------------------------------

def test_tiny_bench_writes_ladder_rows_and_the_section(tmp_path):
    from fxst.bench.runs.options import BenchOptions
    from fxst.bench.runs.replay import replay
    from fxst.bench.runs.runner import run_bench
    from fxst.bench.runs.store import read_bench_runs

    out = tmp_path / "b"
    res = run_bench(LADDERS, out, BenchOptions(controllers=("ctc",), quick=True, workers=1,
                                               progress=False))
    df = read_bench_runs(out)
    assert res.n_runs == len(df) == 2 * (4 + 2 * 2 * 2)  # ctc and pd_gravity (reference)
    assert list(df["run_id"]) == list(range(len(df)))
    lad = df[df["kind_of_task"] == "ladder"]
    assert len(lad) == 16 and not lad["scored"].any()
    assert set(lad["task"]) == {"two_link/ladder:payload@0.5", "two_link/ladder:payload@5",
                                "two_link/ladder:torque_noise@0.05",
                                "two_link/ladder:torque_noise@0.5"}
    assert set(zip(lad["ladder"], lad["rung"], lad["rung_index"], strict=True)) == {
        ("payload", 0.5, 0), ("payload", 5.0, 1), ("torque_noise", 0.05, 0),
        ("torque_noise", 0.5, 1)}
    main_rows = df[df["kind_of_task"] != "ladder"]
    assert (main_rows["kind_of_task"] == "scored").all() and main_rows["ladder"].isna().all()
    tn = json.loads(lad[lad["task"] == "two_link/ladder:torque_noise@0.5"]
                    ["scenario"].iloc[0])["torque_noise"]
    assert tn["multiplicative"] == 0.5 and tn["additive_Nm"] == 1.0
    # a noisy ladder row replays bit for bit (one noise draw per tick, alone or in a batch)
    rid = int(lad[lad["task"] == "two_link/ladder:torque_noise@0.5"]["run_id"].iloc[1])
    assert replay(out, rid).mismatches == ()
    sec = robustness_section(df)
    assert sec is not None
    data = sec.data
    assert set(data["robots"]["two_link"]) == {"payload", "torque_noise"}
    ctc = data["robots"]["two_link"]["payload"]["controllers"]["ctc"]
    assert [p["n"] for p in ctc["per_rung"]] == [2, 2]
    assert sec.figures and "data:image/png;base64," in (out / "leaderboard.html").read_text()
    board = json.loads((out / "leaderboard.json").read_text())
    assert board["sections"]["robustness"]["robots"]["two_link"]["payload"]["rungs"] == [0.5, 5.0]
    text = (out / "leaderboard.md").read_text()
    assert "## Robustness ladders" in text and "ladder:payload" not in text.split(
        "## Robustness ladders")[0]


def test_bench_with_another_seed_keeps_the_suites_pass_rate(tmp_path):
    """End to end: a bench of a suite with pass_rate 0.5 run with --seed 3 (its hash is not the
    file's own): leaderboard.json's ladders use 0.5, not the 0.75 default."""
    from fxst.bench.runs.options import BenchOptions
    from fxst.bench.runs.runner import run_bench

    path = tmp_path / "s.toml"
    path.write_text(LADDERS.read_text().replace("pass_rate = 0.75", "pass_rate = 0.5"))
    out = tmp_path / "b"
    run_bench(path, out, BenchOptions(controllers=("ctc",), quick=True, workers=1,
                                      progress=False, seed=3,
                                      tasks=("two_link/ladder:payload@*",)))
    board = json.loads((out / "leaderboard.json").read_text())
    assert board["sections"]["robustness"]["pass_rate"] == 0.5
    assert "≥ 50 % of its runs succeed" in (out / "leaderboard.md").read_text()


def test_the_suite_and_its_ladders_read_keys_alike_with_their_own_errors():
    """One reader of a TOML key (fxst.bench.tasks.tables.table_value) behind the suite's and the
    ladders' tables: an int is read as a float, a bool is no int, a missing key without a
    default is named, each in the error class of its table."""
    from fxst.bench.tasks.suite import BenchError
    from fxst.bench.tasks.tables import table_value

    assert table_value({"x": 2}, "x", float, "[t]") == 2.0
    assert isinstance(table_value({"x": 2}, "x", float, "[t]"), float)
    assert table_value({}, "x", int, "[t]", 7) == 7
    with pytest.raises(LadderError, match=r"suite \[t\]: x = True must be a int"):
        table_value({"x": True}, "x", int, "[t]", error=LadderError)
    with pytest.raises(BenchError, match=r"suite \[t\]: missing key 'x'"):
        table_value({}, "x", int, "[t]", error=BenchError)
    with pytest.raises(LadderError, match="must be a str/list"):
        table_value({"x": 1.5}, "x", (str, list), "[t]", error=LadderError)
