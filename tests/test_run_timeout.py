"""A per-run time limit (``--run-timeout``): a plug-in that never returns on some states fails
those runs as ``timed_out``; the sweep ends in bounded time and the other runs of the chunk keep
the numbers they have without the hanging ones, bit for bit.

Each sweep runs in a subprocess under ``timeout`` so that a broken limit fails the test instead
of hanging CI.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fxst.loop.timeout import RunTimeout, time_limit
from fxst.sweep import SweepOptions, SweepSpec, read_runs, run_sweep

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 120  # the subprocess is killed after this: the limit did not work

#: a PD law that sleeps for an hour at its first tick when any column starts with q1 > 0.4
PLUGIN = '''
import time
from dataclasses import dataclass

import numpy as np

from fxst.controllers import ControllerBase, ControlOutput


@dataclass(frozen=True)
class Gains:
    k: float = 100.0


class HangPD(ControllerBase):
    """PD on the nominal model that never returns for initial states with q1 > 0.4."""

    name = "hang_pd"
    Params = Gains

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        if t == 0.0 and (q[0] > 0.4).any():
            time.sleep(3600)
        k = self.params.k
        a = a_ref - 2 * np.sqrt(k) * de - k * e
        return ControlOutput(u=self.nominal.rnea(q, v, a), a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x
'''

OK_STATES = ([0.1, 0.0], [-0.2, 0.1])
HANG_STATES = ([0.5, 0.0], [0.6, 0.1])
METRICS = ("accuracy_rad_j1", "accuracy_rad_j2", "energy_N2m2s_j1", "iae_norm_rad_s",
           "convergence_time_s_j2")


@pytest.fixture
def plugin_dir(tmp_path: Path) -> Path:
    (tmp_path / "laws.py").write_text(PLUGIN)
    return tmp_path


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


@pytest.mark.parametrize("workers", ["1", "2", "dask"])
def test_a_hanging_plugin_times_out_its_runs_and_the_others_keep_their_numbers(plugin_dir,
                                                                               workers):
    """With 1 worker the plug-in runs in a child process, with 2 in the workers, on Dask in a
    child process of the Dask worker (whose task threads get no alarm)."""
    if workers == "dask":
        pytest.importorskip("distributed", reason="Dask is the optional extra fxst[dask]")
    out = plugin_dir / "out"
    states = [OK_STATES[0], HANG_STATES[0], OK_STATES[1], HANG_STATES[1]]
    x0 = [a for s in states for a in ("--x0", f"{s[0]},{s[1]}")]
    cmd = [sys.executable, "-m", "fxst", "sweep", "--out", str(out), "--controller",
           "./laws.py:HangPD", "--duration", "0.05", "--dt", "1e-3", *x0, "--run-timeout", "1",
           *(["--dask", "local", "--dask-workers", "1"] if workers == "dask" else
             ["--workers", workers]), "--no-progress", "--no-plot"]
    t0 = time.monotonic()
    res = subprocess.run(cmd, cwd=plugin_dir, env=_env(), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    wall = time.monotonic() - t0
    assert res.returncode == 1, res.stdout + res.stderr  # some runs failed
    df = read_runs(out).sort_values("run_id")
    hung = df[df["x0_j1"] > 0.4]
    ok = df.drop(hung.index)
    assert len(hung) == 2 and len(ok) == 2
    assert (hung["status"] == "failed").all() and (ok["status"] == "ok").all()
    assert hung["failure"].str.contains("did not finish: the run time limit of 1 s passed").all()
    assert hung[list(METRICS)].isna().all().all()
    # the chunk (1 s), then each run alone: the two hanging ones 1 s each; not an hour
    assert wall < 60, wall

    # the others: the numbers of a sweep without the hanging states, bit for bit
    ref_out = plugin_dir / "ref"
    cwd = os.getcwd()
    os.chdir(plugin_dir)
    try:
        spec = SweepSpec.from_dict({"duration": 0.05, "dt": 1e-3,
                                    "controller": ["./laws.py:HangPD"], "x0": list(OK_STATES)})
        run_sweep(spec, ref_out, SweepOptions(workers=1, progress=False, plot=False,
                                              run_timeout_s=None))
    finally:
        os.chdir(cwd)
    ref = read_runs(ref_out).sort_values("run_id")
    for name in METRICS:
        np.testing.assert_array_equal(ok[name].to_numpy(), ref[name].to_numpy(), err_msg=name)


def test_fxst_run_with_a_time_limit_fails_the_run(plugin_dir):
    cmd = [sys.executable, "-m", "fxst", "run", "--controller", "./laws.py:HangPD", "--x0",
           "0.5,0.0", "--duration", "0.05", "--dt", "1e-3", "--run-timeout", "0.5", "--json"]
    res = subprocess.run(cmd, cwd=plugin_dir, env=_env(), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "timed_out" in res.stdout + res.stderr or "time limit" in res.stdout + res.stderr
    assert "run time limit of 0.5 s passed" in res.stdout + res.stderr


def test_the_limit_interrupts_python_code_and_is_disarmed_after():
    t0 = time.monotonic()
    with pytest.raises(RunTimeout, match="0.2 s"), time_limit(0.2) as enforced:
        assert enforced
        while True:
            pass
    assert time.monotonic() - t0 < 5
    with time_limit(0.2):
        pass
    time.sleep(0.4)  # the alarm of a block that ended does not fire
    with time_limit(None) as enforced:
        assert not enforced


def test_a_timer_running_before_is_re_armed():
    import signal

    fired = []
    old = signal.signal(signal.SIGALRM, lambda *a: fired.append(time.monotonic()))
    try:
        t0 = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, 0.5)
        with time_limit(5.0):
            time.sleep(0.1)
        assert not fired and signal.getitimer(signal.ITIMER_REAL)[0] > 0.2
        time.sleep(1.0)
        assert len(fired) == 1 and 0.4 < fired[0] - t0 < 0.9
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
