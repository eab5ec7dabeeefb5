"""What fails, and only that: a raising column fails alone (the others equal their single runs
bit for bit), fxst's own errors are crashes, the failure's stamp and frozen state, what a
controller is told of its torque, the recorded η under a sensor, the shape of ``x0``, and the
torques the metrics count (the applied ones)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from fxst import Scenario, simulate
from fxst.cli import main
from fxst.controllers.base import ControlOutput
from fxst.engine import Backend, run_batch
from fxst.errors import ScenarioError
from fxst.loop.failures import CONTROLLER_ERROR, DIVERGED, FailureTracker
from fxst.measures.metrics import compute_metrics
from fxst.measures.running_metrics import RunningMetrics
from fxst.plants.disturbance import zero
from fxst.plants.perturbation import NO_PERTURBATION
from fxst.plants.sensors import Sensor, SensorModel
from fxst.scenario import resolve

#: initial states; the runs that start with q1 > 1 rad (columns 0 and 3) are the "bad" ones
X0 = np.array([(1.5, 0.2), (-1.0, 2.0), (0.3, -2.4), (1.2, 0.5), (-2.0, -2.5), (0.9, 0.1)]).T
BAD = (0, 3)
T_BAD = 0.02  # s: when the bad columns start to fail


class Breaks:
    """Computed torque that breaks, from t = 0.02 s, on the runs that start with q1 > 1 rad:
    its law raises a LinAlgError (``mode="law"``), its derivative does (``"derivative"``), its
    torque is NaN (``"nan"``) or huge (``"huge"``: the state diverges). Column-wise: the flag
    is its state ``x`` (set in reset)."""

    name = "breaks"

    def __init__(self, mode: str) -> None:
        self.mode = mode

    def reset(self, nominal, q, v, e, de):
        self.nominal = nominal
        return (q[:1] > 1.0).astype(float)  # (1, N): the flag

    def law(self, t, q, v, e, de, a_ref, x):
        bad = (x[0] > 0.5) & (t >= T_BAD)
        if self.mode == "law" and bad.any():
            raise np.linalg.LinAlgError("Singular matrix")
        a = a_ref - 400.0 * e - 40.0 * de
        u = self.nominal.rnea(q, v, a)
        if self.mode == "nan":
            u = np.where(bad, np.nan, u)
        if self.mode == "huge":
            u = np.where(bad, 1e9, u)
        return ControlOutput(u, a_cmd=a)

    def derivative(self, t, q, v, e, de, u, x, out):
        if self.mode == "derivative" and ((x[0] > 0.5) & (t >= T_BAD)).any():
            raise np.linalg.LinAlgError("Singular matrix")
        return np.zeros_like(x)


@pytest.fixture(scope="module")
def run(two_link):
    return resolve(Scenario(duration_s=0.1, perturbation=NO_PERTURBATION), two_link)


def _batch(run, mode, **kw):
    return run_batch(run, x0=X0, v0=np.zeros_like(X0), controller=Breaks(mode), **kw)


@pytest.mark.parametrize("mode,why", [("law", "raised LinAlgError: Singular matrix"),
                                      ("derivative", "raised LinAlgError: Singular matrix"),
                                      ("nan", "returned a non-finite torque")])
def test_only_the_columns_that_raise_fail(run, mode, why):
    """A LinAlgError (or a NaN torque) in 2 of 6 columns fails those 2 only, as
    controller_error; the other 4 go on and their metrics equal their single runs (==).
    Before, an exception in one column failed the whole batch."""
    batch = _batch(run, mode, backend=Backend("pool", 1))
    for j in range(X0.shape[1]):
        single = run_batch(run, x0=X0[:, j], v0=np.zeros(2), controller=Breaks(mode))
        assert batch.failure[j] == single.failure[0]
        assert batch.failure_kind[j] == single.failure_kind[0]
        if j in BAD:
            assert batch.failure_kind[j] == CONTROLLER_ERROR
            assert batch.failure[j] == f"controller 'breaks' {why}"
            assert batch.t_fail_s[j] == pytest.approx(T_BAD)
            assert not batch.metrics[j].ok
        else:
            assert batch.failure[j] == ""
            assert batch.metrics[j] == single.metrics[0]  # bit for bit


def test_a_failed_column_is_frozen_at_the_state_of_its_stamp(run):
    """The controller raises at tick k (t_k): the column stays at its state of t_k (before, it
    was put back to the state of t_{k-1} but stamped t_k)."""
    res = _batch(run, "law", record_every=1)
    t, q = res.t, res.arrays["q"]
    assert t[-1] == pytest.approx(run.scenario.duration_s)  # the other columns ran to the end
    for j in BAD:
        kf = int(np.flatnonzero(t == res.t_fail_s[j])[0])
        assert not np.array_equal(q[kf, :, j], q[kf - 1, :, j])  # it was moving
        assert (q[kf + 1:, :, j] == q[kf, :, j]).all()


def test_a_diverged_column_is_stamped_with_the_time_of_its_frozen_state(run):
    """A torque of 1e9 N·m from 0.02 s: the state leaves v_max over one period. The column is
    frozen at its last good state, that of the tick the period began at, and stamped with that
    tick's time."""
    res = _batch(run, "huge", record_every=1)
    t, q = res.t, res.arrays["q"]
    for j in range(X0.shape[1]):
        assert res.failure_kind[j] == (DIVERGED if j in BAD else "")
    for j in BAD:
        assert res.t_fail_s[j] == pytest.approx(T_BAD)
        kf = int(np.flatnonzero(t == res.t_fail_s[j])[0])
        assert not np.array_equal(q[kf, :, j], q[kf - 1, :, j])
        assert (q[kf + 1:, :, j] == q[kf, :, j]).all()


def test_a_column_that_failed_earlier_keeps_its_frozen_state():
    """FailureTracker.fail froze every failed column at the latest state given."""
    tr = FailureTracker(3)
    q1, v1 = np.full((2, 3), 1.0), np.full((2, 3), 10.0)
    q2, v2 = np.full((2, 3), 2.0), np.full((2, 3), 20.0)
    tr.fail(np.array([True, False, False]), "first", 0.1, q1, v1, DIVERGED)
    tr.fail(np.array([True, True, False]), "second", 0.2, q2, v2, CONTROLLER_ERROR)
    q, v = np.zeros((2, 3)), np.zeros((2, 3))
    tr.restore(q, v)
    np.testing.assert_array_equal(q, [[1.0, 2.0, 0.0]] * 2)
    np.testing.assert_array_equal(v, [[10.0, 20.0, 0.0]] * 2)
    assert tr.reasons == ["first", "second", ""] and tr.kinds == [DIVERGED, CONTROLLER_ERROR, ""]
    np.testing.assert_array_equal(tr.t_fail, [0.1, 0.2, np.nan])


# -- fxst's own errors are not the controller's ----------------------------------------------

class Boom(RuntimeError):
    """An error of fxst's own code (a stand-in for a bug)."""


def _boom(*args, **kwargs):
    raise Boom("a bug in fxst")


@pytest.mark.parametrize("part", ["sensor", "plant", "actuator", "recorder", "dynamics"])
def test_an_error_of_fxst_itself_propagates(two_link, monkeypatch, part):
    """Only the controller's own calls are guarded: the sensor, the plant, the actuator, the
    recorder and the ABA of the recorded η raise through (not a failed run)."""
    import fxst.engine
    import fxst.loop.recorder
    import fxst.robots.dynamics
    from fxst.plants.actuator import Actuator

    s = Scenario(duration_s=0.01, controller="pid",
                 sensors=SensorModel(q_noise_rad=1e-4, seed=1), actuator_delay_ticks=1)
    if part == "sensor":
        monkeypatch.setattr(Sensor, "measure", _boom)
    elif part == "actuator":
        monkeypatch.setattr(Actuator, "__call__", _boom)
    elif part == "recorder":
        monkeypatch.setattr(fxst.loop.recorder.Recorder, "record", _boom)
    elif part == "dynamics":  # pid never calls its model: the loop's η does
        monkeypatch.setattr(fxst.robots.dynamics.Dynamics, "aba", _boom)
    else:
        make = fxst.engine._plant

        class BrokenPlant:
            def __init__(self, plant):
                self.plant = plant

            def accel(self, *args):
                return self.plant.accel(*args)

            def first_accel(self, *args):
                return self.plant.first_accel(*args)

            def advance(self, *args):
                raise Boom("a bug in fxst")

        monkeypatch.setattr(fxst.engine, "_plant", lambda *a, **k: BrokenPlant(make(*a, **k)))
    with pytest.raises(Boom, match="a bug in fxst"):
        simulate(s, two_link)


def test_fxst_run_exits_3_with_the_traceback_of_a_bug(monkeypatch, capsys):
    monkeypatch.setattr(Sensor, "measure", _boom)
    code = main(["run", "--duration", "0.01", "--q-noise", "1e-4"])
    err = capsys.readouterr().err
    assert code == 3
    assert "Traceback" in err and "a bug in fxst" in err and "measure" in err


# -- what a controller knows of its torque ------------------------------------------------

class Witness:
    """A stiff PD law that keeps what its derivative is told: (own command, u received)."""

    name = "witness"

    def reset(self, nominal, q, v, e, de):
        self.told_limits = self.effort_limit_Nm
        self.seen: list[tuple[np.ndarray, np.ndarray]] = []
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        return ControlOutput(-3000.0 * e - 200.0 * de)

    def derivative(self, t, q, v, e, de, u, x, out):
        self.seen.append((out.u.copy(), u.copy()))
        return x


@pytest.mark.parametrize("saturate", [False, True])
def test_derivative_gets_the_own_command_not_the_delayed_lagged_torque(two_link, saturate):
    """Under delay 2 ticks and a 50-Hz lag, ``derivative``'s ``u`` is the law's own command
    (clipped at the limits it was told, when the run saturates), never the applied torque;
    the limits are set on the controller before reset."""
    model = pin.Model(two_link.model)
    model.effortLimit = np.array([150.0, 40.0])
    robot = dataclasses.replace(two_link, model=model)
    s = Scenario(duration_s=0.05, actuator_delay_ticks=2, actuator_bandwidth_hz=50.0,
                 saturate=saturate)
    ctl = Witness()
    res = run_batch(resolve(s, robot), x0=X0, v0=np.zeros_like(X0), controller=ctl,
                    record_every=1)
    assert res.failure == ("",) * X0.shape[1]
    lim = np.array([[150.0], [40.0]])
    if saturate:
        np.testing.assert_array_equal(ctl.told_limits, [150.0, 40.0])
    else:
        assert ctl.told_limits is None
    own = np.stack([c for c, _ in ctl.seen])
    got = np.stack([u for _, u in ctl.seen])
    want = np.clip(own, -lim, lim) if saturate else own
    np.testing.assert_array_equal(got, want)
    applied = res.arrays["u"][:-1]  # the torque after delay, lag (and saturation)
    assert np.abs(applied - got).max() > 1.0  # not what the plant got
    if saturate:
        assert (np.abs(own) > lim).any()  # clipping did happen


# -- the recorded η, the shape of x0 --------------------------------------------------------

def test_recorded_eta_is_taken_at_the_true_state_under_a_sensor(two_link):
    """Plant = nominal model and no disturbance: η = a_true − aba_nominal(q, v, u) is 0 at the
    true state. Before, the loop reused the law's a_cmd, computed at the measured state."""
    s = Scenario(duration_s=0.05, perturbation=NO_PERTURBATION, disturbance=zero(2),
                 sensors=SensorModel(q_noise_rad=1e-3, v_noise_rad_s=1e-2, seed=3))
    r = simulate(s, two_link)
    assert r.ok
    assert np.abs(r.trajectory.eta).max() <= 1e-9
    exact = simulate(s.replace(sensors=None), two_link)  # the sensor did change what it saw
    assert np.abs(exact.trajectory.e - r.trajectory.e).max() > 1e-6


def test_x0_of_another_shape_is_refused(run):
    with pytest.raises(ScenarioError, match=r"x0 has shape \(5, 2\); accepted: \(2, N\) .*"
                                            r"or \(2,\); a \(5, 2\) array holds one state"):
        run_batch(run, x0=np.zeros((5, 2)))
    with pytest.raises(ScenarioError, match=r"v0 has shape \(3,\); accepted: \(2, 4\)"):
        run_batch(run, x0=np.zeros((2, 4)), v0=np.zeros(3))
    with pytest.raises(ScenarioError, match=r"x0 has shape \(2, 2, 1\)"):
        run_batch(run, x0=np.zeros((2, 2, 1)))


def test_a_square_x0_is_one_column_per_run(two_link):
    """N = nv: the shape cannot tell, and columns are states, as everywhere."""
    run = resolve(Scenario(duration_s=0.01, controller="pid"), two_link)
    x0 = np.array([[0.5, -0.5], [1.0, 2.0]])  # runs (0.5, 1.0) and (-0.5, 2.0)
    res = run_batch(run, x0=x0)
    for j in range(2):
        alone = run_batch(run, x0=x0[:, j])
        np.testing.assert_array_equal(res.e0[j], alone.e0[0])
        assert res.metrics[j] == alone.metrics[0]


# -- the torques the metrics count ---------------------------------------------------------

class SpikeAtEnd:
    """PD; with ``spike``, a torque of 1e6 N·m at the last tick (never applied)."""

    name = "spike"

    def __init__(self, spike: bool, duration: float) -> None:
        self.spike, self.duration = spike, duration

    def reset(self, nominal, q, v, e, de):
        return np.zeros((0, q.shape[1]))

    def law(self, t, q, v, e, de, a_ref, x):
        u = -400.0 * e - 40.0 * de
        return ControlOutput(u + 1e6 if self.spike and t >= self.duration - 1e-9 else u)

    def derivative(self, t, q, v, e, de, u, x, out):
        return x


@pytest.mark.parametrize("saturate", [False, True])
def test_the_last_ticks_torque_is_in_no_metric(two_link, saturate):
    """The torque of the last tick is held over no period: energy, peak, chattering, total
    variation and saturated time ignore it (before, all but the saturated time counted it)."""
    model = pin.Model(two_link.model)
    model.effortLimit = np.array([150.0, 40.0])
    robot = dataclasses.replace(two_link, model=model)
    s = Scenario(duration_s=0.05, saturate=saturate)
    run = resolve(s, robot)
    plain = run_batch(run, controller=SpikeAtEnd(False, 0.05), record_every=1)
    spiked = run_batch(run, controller=SpikeAtEnd(True, 0.05), record_every=1)
    spike = spiked.arrays["u"][-1] - plain.arrays["u"][-1]
    assert np.abs(spike).min() > 5.0  # the spike is there (recorded, clipped if saturating)
    np.testing.assert_array_equal(spiked.arrays["u"][:-1], plain.arrays["u"][:-1])
    assert spiked.metrics == plain.metrics
    assert max(spiked.metrics[0].peak_torque_Nm) < 1e3


def test_energy_is_that_of_the_held_torque():
    """u_0 = 100 N·m, then 1 N·m: ∫u² dt = 100² T_c + 1² (T − T_c) (zero-order hold), online and
    offline; a trapezoid over the ticks would count half of the first period."""
    tc, k_ticks = 1e-3, 50
    t = np.arange(k_ticks + 1) * tc
    u = np.ones((k_ticks + 1, 1))
    u[0] = 100.0
    u[-1] = 1e4  # the last tick's torque: never applied
    e = np.zeros((k_ticks + 1, 1))
    want = 100.0**2 * tc + (k_ticks - 1) * tc
    rm = RunningMetrics(1, 1, t[-1])
    for k in range(k_ticks + 1):
        rm.update(k, t[k], e[k][:, None], u[k][:, None])
    online, offline = rm.metrics(0), compute_metrics(t, e, u)
    for m in (online, offline):
        assert m.energy_N2m2s[0] == pytest.approx(want, rel=1e-12)
        assert m.peak_torque_Nm == (100.0,)
        assert m.total_variation_Nm[0] == pytest.approx(99.0, rel=1e-12)
