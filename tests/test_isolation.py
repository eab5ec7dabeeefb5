"""Crashes and refusals scored as the controller's failures, nothing else disturbed.

A plug-in controller runs in a child process (also with ``--workers 1``); a chunk whose process
dies is run again once, then bisected down to the runs that kill their process twice alone:
those fail as ``crashed``, every other run keeps its numbers bit for bit. A ``reset`` that raises
on some states fails those runs only (``controller_error``), as a raising ``law`` does.

The fixtures are fxst's CTC except for one thing each: ``Twin`` returns a NaN torque on so101,
``Crasher`` ends its process (``os._exit``) in ``law`` on so101, ``BadReset`` raises FxstError in
``reset`` when a column has ``e[0] > 0`` (column-wise, as the protocol asks of every call). The
benches and sweeps that may lose a process run in a subprocess with a timeout, so that a broken
isolation fails the test instead of ending pytest.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fxst.bench.runs.store import read_bench_runs
from fxst.engine import run_batch
from fxst.loop.failures import CONTROLLER_ERROR, CRASHED, ControllerRefusal
from fxst.scenario import Scenario, resolve
from fxst.sweep import SweepOptions, SweepSpec, read_runs, run_sweep
from fxst.sweep.execute import isolated, simulate_chunk

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 300  # a bench that hangs (or lost its isolation) fails the test after this

PLUGINS = '''
import os
import time

import numpy as np

from fxst.controllers.ctc import CTC
from fxst.errors import FxstError


def _so101(nominal):
    return nominal.model.name.startswith("so101")


class Twin(CTC):
    """fxst's CTC, except a NaN torque on so101."""

    name = "twin"

    def law(self, t, q, v, e, de, a_ref, x):
        out = super().law(t, q, v, e, de, a_ref, x)
        if _so101(self.nominal):
            return out._replace(u=np.full_like(out.u, np.nan))
        return out


class Crasher(CTC):
    """fxst's CTC, except that its law ends its process on so101."""

    name = "crasher"

    def law(self, t, q, v, e, de, a_ref, x):
        if _so101(self.nominal):
            os._exit(1)
        return super().law(t, q, v, e, de, a_ref, x)


class BadReset(CTC):
    """fxst's CTC, except that reset raises FxstError when a column has e[0] > 0."""

    name = "bad_reset"

    def reset(self, nominal, q, v, e, de):
        if (e[0] > 0).any():
            raise FxstError(f"bad_reset refuses e[0] = {float(e[0].max()):.3f} rad > 0")
        return super().reset(nominal, q, v, e, de)


class RaisingReset(CTC):
    """fxst's CTC, except that reset raises KeyError when a column has e[0] > 0."""

    name = "raising_reset"

    def reset(self, nominal, q, v, e, de):
        if (e[0] > 0).any():
            raise KeyError("no calibration")
        return super().reset(nominal, q, v, e, de)


class LateExit(CTC):
    """fxst's CTC, sleeping 2 ms a tick, that ends its process at t >= 0.03 s when a column
    has e[0] > 0 (after its chunk has reported some progress)."""

    name = "late_exit"

    def law(self, t, q, v, e, de, a_ref, x):
        time.sleep(0.002)
        if t >= 0.03 and (e[0] > 0).any():
            os._exit(1)
        return super().law(t, q, v, e, de, a_ref, x)


class DeafHang(CTC):
    """fxst's CTC whose law, when a column has e[0] > 0, blocks SIGALRM and sleeps an hour
    (as a C call that never returns to Python would: the run time limit's alarm cannot stop
    it)."""

    name = "deaf_hang"

    def law(self, t, q, v, e, de, a_ref, x):
        if (e[0] > 0).any():
            import signal

            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            time.sleep(3600)
        return super().law(t, q, v, e, de, a_ref, x)


class RefuseOrExit(BadReset):
    """BadReset whose law ends its process (every state it does not refuse crashes)."""

    name = "refuse_or_exit"

    def law(self, t, q, v, e, de, a_ref, x):
        os._exit(1)
'''

#: the bench's float columns that hold a run's numbers (metrics, scores, costs, e0)
NUMBERS = ("e0_", "accuracy_rad_j", "iae", "energy", "score_", "cost", "settling",
           "convergence_time", "velocity_limit")


@pytest.fixture(scope="module")
def laws(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("laws")
    (folder / "laws.py").write_text(PLUGINS)
    return folder


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def _bench(laws: Path, out: Path, workers: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "fxst", "bench", "--quick", "--task",
           "so101/nominal,ur5/nominal", "--controller",
           "ctc,./laws.py:Twin,./laws.py:Crasher,./laws.py:BadReset", "--workers", workers,
           "--out", str(out), "--no-progress"]
    return subprocess.run(cmd, cwd=laws, env=_env(), capture_output=True, text=True,
                          timeout=TIMEOUT_S)


@pytest.fixture(scope="module", params=["1", "2"])
def bench(request, laws: Path) -> tuple[pd.DataFrame, Path, subprocess.CompletedProcess]:
    """ctc and the three fixtures on so101/nominal and ur5/nominal (quick), 1 or 2 workers."""
    out = laws / f"bench-{request.param}"
    res = _bench(laws, out, request.param)
    assert res.returncode == 0, res.stdout + res.stderr  # fxst survived the crashes
    return read_bench_runs(out), out, res


def _by_run(df: pd.DataFrame, controller: str) -> pd.DataFrame:
    mine = df[df["controller"] == controller]
    return mine.sort_values(["task", "plant_draw", "state"]).reset_index(drop=True)


def _numbers(df: pd.DataFrame) -> np.ndarray:
    cols = [c for c in df.columns if c.startswith(NUMBERS) and df[c].dtype.kind == "f"]
    assert len(cols) > 20, cols
    return df[cols].to_numpy(dtype=float)


def _assert_bit_equal(got: pd.DataFrame, want: pd.DataFrame) -> None:
    assert len(got) == len(want) > 0
    assert list(got["state"]) == list(want["state"])
    assert (got["status"] == want["status"]).all() and (got["failure"] == want["failure"]).all()
    np.testing.assert_array_equal(_numbers(got), _numbers(want))


def test_plugins_run_isolated_builtins_here():
    assert isolated("./laws.py:Crasher") and isolated("pkg.mod:Class")
    assert not isolated("ctc") and not isolated("fixtc")


@pytest.mark.slow  # a quick bench of 5 controllers on 2 tasks: ~50 s here, loaded
def test_the_crasher_fails_its_so101_runs_as_crashed_the_rest_equal_ctcs(bench):
    df, _, res = bench
    crasher, ctc = _by_run(df, "crasher"), _by_run(df, "ctc")
    so101 = crasher["robot"] == "so101"
    assert so101.sum() == 4 and (crasher.loc[so101, "failure_kind"] == CRASHED).all()
    assert (crasher.loc[so101, "status"] == "failed").all()
    assert crasher.loc[so101, "failure"].str.contains("each of the 2 times this run was "
                                                      "computed alone").all()
    assert crasher.loc[so101, "cost"].isna().all()
    _assert_bit_equal(crasher[~so101], ctc[~so101])
    assert "failed as crashed" in res.stderr and "fxst bench:" in res.stderr


@pytest.mark.slow  # a quick bench of 5 controllers on 2 tasks: ~50 s here, loaded
def test_crashed_runs_count_in_the_success_rate(bench):
    _, out, _ = bench
    board = json.loads((out / "leaderboard.json").read_text())
    rate = {r["key"]: r["success_rate"] for r in board["ranking"]}
    assert rate["ctc"] == 1.0
    assert rate["crasher"] == pytest.approx(0.5)  # 4 crashed of 8, none left out
    assert rate["twin"] == pytest.approx(0.5)
    assert not board["infrastructure"]


@pytest.mark.slow  # a quick bench of 5 controllers on 2 tasks: ~50 s here, loaded
def test_the_twin_fails_its_so101_runs_the_rest_equal_ctcs(bench):
    df, _, _ = bench
    twin, ctc = _by_run(df, "twin"), _by_run(df, "ctc")
    so101 = twin["robot"] == "so101"
    assert (twin.loc[so101, "failure_kind"] == CONTROLLER_ERROR).all() and so101.sum() == 4
    _assert_bit_equal(twin[~so101], ctc[~so101])


@pytest.mark.slow  # a quick bench of 5 controllers on 2 tasks: ~50 s here, loaded
def test_a_reset_refusing_some_states_fails_those_runs_the_rest_equal_ctcs(bench):
    df, _, _ = bench
    bad, ctc = _by_run(df, "bad_reset"), _by_run(df, "ctc")
    refused = bad["e0_j1"] > 0
    assert 0 < refused.sum() < len(bad)  # so101/nominal: 3 of its 4 states; ur5: none
    assert (bad.loc[refused, "failure_kind"] == CONTROLLER_ERROR).all()
    assert bad.loc[refused, "failure"].str.contains(
        "controller 'bad_reset' raised FxstError in reset: bad_reset refuses e").all()
    assert (bad.loc[refused, "t_fail_s"] == 0.0).all()
    _assert_bit_equal(bad[~refused], ctc[~refused])


@pytest.mark.slow  # a quick bench of 5 controllers on 2 tasks: ~50 s here, loaded
def test_crashed_runs_are_not_computed_again_on_resume(bench, laws):
    _, out, _ = bench
    res = _bench(laws, out, "1")
    assert res.returncode == 0, res.stderr
    assert "40 runs (40 from before, 0 now)" in res.stdout, res.stdout
    assert "crashed" not in res.stderr


# -- reset, in the engine ------------------------------------------------------------------------

def _load(laws: Path, name: str) -> type:
    from fxst.controllers.plugins import load_spec

    return load_spec(f"{laws / 'laws.py'}:{name}")


def _same_metrics(a, b) -> None:
    """Every field of two Metrics equal bit for bit (NaN where the other has NaN)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        np.testing.assert_array_equal(np.array(x, dtype=float), np.array(y, dtype=float),
                                      err_msg=f.name)


X0 = np.array([[0.3, -0.2, 0.5, -0.4], [0.1, 0.2, -0.1, 0.0]])  # e[0] > 0 in columns 0 and 2


@pytest.mark.parametrize("name, kind", [("BadReset", "FxstError"),
                                        ("RaisingReset", "KeyError")])
def test_reset_raising_on_some_columns_fails_those_only(two_link, laws, name, kind):
    run = resolve(Scenario(duration_s=0.05, controller="ctc"), two_link)
    res = run_batch(run, x0=X0, controller=_load(laws, name)())
    ref = run_batch(run, x0=X0)  # fxst's CTC on the same states
    e0 = X0[0] - run.reference(0.0)[0][0]
    assert (e0 > 0).tolist() == [True, False, True, False]  # the states chosen so
    for j in range(4):
        if e0[j] > 0:
            assert res.failure_kind[j] == CONTROLLER_ERROR and res.t_fail_s[j] == 0.0
            assert f"raised {kind} in reset" in res.failure[j]
        else:
            assert res.failure[j] == ""
            _same_metrics(res.metrics[j], ref.metrics[j])


def test_reset_refusing_every_state_is_one_refusal(two_link, laws):
    run = resolve(Scenario(duration_s=0.05, controller="ctc"), two_link)
    with pytest.raises(ControllerRefusal, match=r"^controller 'bad_reset' cannot run: bad_reset "
                                                r"refuses e\[0\] = 0\.300 rad > 0$"):
        run_batch(run, x0=X0[:, [0, 2]], controller=_load(laws, "BadReset")())


def test_fxst_run_with_a_refusing_reset_is_one_line_exit_2(laws):
    cmd = [sys.executable, "-m", "fxst", "run", "--controller", "./laws.py:BadReset", "--x0",
           "1.5,0.2", "--duration", "0.01"]
    res = subprocess.run(cmd, cwd=laws, env=_env(), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert res.returncode == 2, res.stderr
    assert "cannot run: bad_reset refuses" in res.stderr and "Traceback" not in res.stderr


# -- sweeps ----------------------------------------------------------------------------------------

SWEEP_X0 = [[0.3, 0.1], [-0.2, 0.2], [0.5, -0.1], [-0.4, 0.0], [0.1, 0.3], [-0.1, -0.3],
            [0.2, 0.0], [-0.3, 0.1]]


def test_an_8_run_sweep_with_a_bad_reset_completes_with_those_runs_failed(laws, monkeypatch):
    monkeypatch.chdir(laws)
    spec = {"duration": 0.05, "dt": 1e-3, "x0": SWEEP_X0}
    quiet = SweepOptions(workers=1, progress=False, plot=False)
    run_sweep(SweepSpec.from_dict({**spec, "controller": ["ctc"]}), laws / "sweep-ctc", quiet)
    outcome = run_sweep(SweepSpec.from_dict({**spec, "controller": ["./laws.py:BadReset"]}),
                        laws / "sweep-bad", quiet)
    got = read_runs(laws / "sweep-bad").sort_values("run_id").reset_index(drop=True)
    want = read_runs(laws / "sweep-ctc").sort_values("run_id").reset_index(drop=True)
    refused = got["x0_j1"] > 0  # e[0] = x0[0] - θ_ref,1(0), θ_ref,1(0) = 0 on the paper's arm
    assert outcome.n_runs == 8 and outcome.n_failed == int(refused.sum()) == 4
    assert (got.loc[refused, "failure_kind"] == CONTROLLER_ERROR).all()
    assert (got.loc[~refused, "status"] == "ok").all()
    cols = [c for c in got.columns if c.startswith(("accuracy_rad_j", "iae", "energy"))]
    np.testing.assert_array_equal(got.loc[~refused, cols].to_numpy(float),
                                  want.loc[~refused, cols].to_numpy(float))


def test_the_sweep_progress_bar_never_goes_back(laws, monkeypatch):
    """Two workers, chunks of 4; a law that ends its process after 60 % of its chunk on the
    states with e[0] > 0: its progress is lost, it is rerun and bisected. The bar's count only
    grows, and ends at the number of runs."""
    import tqdm

    seen: list[float] = []

    class Recording(tqdm.tqdm):  # type: ignore[misc]
        def __setattr__(self, name, value):
            if name == "n":
                seen.append(float(value))
            super().__setattr__(name, value)

    monkeypatch.setattr(tqdm, "tqdm", Recording)
    monkeypatch.chdir(laws)
    spec = SweepSpec.from_dict({"duration": 0.05, "dt": 1e-3, "x0": SWEEP_X0[:4] + [
        [-0.2, 0.0], [-0.1, 0.1], [-0.3, 0.2], [-0.4, 0.3]], "chunk_size": 4,
        "controller": ["./laws.py:LateExit"]})
    outcome = run_sweep(spec, laws / "sweep-progress", SweepOptions(workers=2, plot=False))
    assert outcome.n_failed == 2  # x0 0.3 and 0.5: crashed
    df = read_runs(laws / "sweep-progress")
    assert sorted(df.loc[df["status"] != "ok", "failure_kind"]) == [CRASHED, CRASHED]
    assert len(seen) > 10 and seen[-1] == 8
    # (up to the rounding of the partial updates: the bar is set to the exact count)
    assert all(b >= a - 1e-9 for a, b in zip(seen, seen[1:], strict=False)), str(seen)


def test_simulate_chunk_isolates_a_plugin_and_limits_each_run(two_link, laws, monkeypatch):
    monkeypatch.chdir(laws)
    base = resolve(Scenario(duration_s=0.05, controller=str(laws / "laws.py") + ":LateExit"),
                   two_link)
    scen = [base.scenario.replace(x0=tuple(X0[:, j])) for j in range(2)]
    events: list[str] = []
    res = simulate_chunk(scen, two_link, 60.0, on_event=events.append)  # fxst lives on
    assert res.failure_kind == (CRASHED, "") and res.metrics[1].ok
    alone = simulate_chunk(scen[1:], two_link, None)
    _same_metrics(res.metrics[1], alone.metrics[0])
    assert any("failed as crashed" in e for e in events)


def test_a_part_of_a_crashing_chunk_refused_in_reset_fails_its_runs(two_link, laws,
                                                                    monkeypatch):
    """The chunk got past reset (its other run crashed in law): when its bisection reaches the
    refused run alone, that run fails (controller_error), it does not stop the batch."""
    monkeypatch.chdir(laws)
    base = resolve(Scenario(duration_s=0.05,
                            controller=str(laws / "laws.py") + ":RefuseOrExit"), two_link)
    scen = [base.scenario.replace(x0=tuple(X0[:, j])) for j in range(2)]  # e[0] > 0, < 0
    res = simulate_chunk(scen, two_link, None, on_event=lambda m: None)
    assert res.failure_kind == (CONTROLLER_ERROR, CRASHED)
    assert res.failure[0] == ("controller 'refuse_or_exit' cannot run: bad_reset refuses "
                              "e[0] = 0.300 rad > 0")


@pytest.mark.slow  # two attempts of ~10 s each, by design
def test_a_run_deaf_to_the_alarm_is_stopped_by_its_hard_limit(two_link, laws, monkeypatch):
    """A child process whose run never returns to Python is killed after its hard limit
    (``S × (n + 1)`` + the grace, here 8 s), twice: the run fails as timed_out; fxst goes on."""
    import fxst.sweep.execute as execute

    monkeypatch.setattr(execute, "HARD_LIMIT_GRACE_S", 8.0)
    monkeypatch.chdir(laws)
    base = resolve(Scenario(duration_s=0.05, controller=str(laws / "laws.py") + ":DeafHang"),
                   two_link)
    events: list[str] = []
    res = simulate_chunk([base.scenario.replace(x0=tuple(X0[:, 0]))], two_link, 1.0,
                         on_event=events.append)
    assert res.failure_kind == ("timed_out",)
    assert res.failure[0] == ("the run did not finish: its process was stopped after 10 s, "
                              "each of the 2 times it was computed alone")
    assert sum("its hard limit" in e for e in events) == 2, events
