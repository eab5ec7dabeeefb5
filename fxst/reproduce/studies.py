"""Beyond the paper: ablations, observer quality, the fixed-time claim, step sizes, sensors.

Each study returns ``(numbers, runs)``: a JSON-ready dict for ``summary.json`` and the runs its
figure needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fxst.blocks.sliding import lemma3_bound
from fxst.engine import run_batch
from fxst.plants.disturbance import Disturbance, DisturbanceTerm
from fxst.plants.perturbation import NO_PERTURBATION
from fxst.plants.sensors import SensorModel
from fxst.reference import Reference
from fxst.reproduce.runs import run_many
from fxst.robots.robot import Robot
from fxst.scenario import Scenario, resolve
from fxst.schedule import Sinusoid
from fxst.simulation import RunResult

__all__ = ["StudySizes", "ABLATIONS", "ablations", "observer_quality", "fixed_time_claim",
           "step_size_study", "realism", "SENSOR_CASES"]


@dataclass(frozen=True)
class StudySizes:
    """How big each study is (``quick()`` for tests and notebooks)."""

    duration_s: float = 5.0
    fixed_time_states: int = 50
    fixed_time_duration_s: float = 2.0
    steps: tuple[float, ...] = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5)
    step_duration_s: float = 1.8
    observer_gains: tuple[float, ...] = (5.0, 10.0, 20.0)

    @classmethod
    def quick(cls) -> StudySizes:
        """Small versions of every study (seconds, not minutes)."""
        return cls(duration_s=1.0, fixed_time_states=6, fixed_time_duration_s=1.2,
                   steps=(3e-4, 1e-4), step_duration_s=0.6, observer_gains=(10.0,))


#: The three ablations, each isolating one of the paper's contributions: registered presets of
#: FixTC (:mod:`fxst.controllers.presets`), keyed by controller name.
ABLATIONS = {
    "fixtc": "FixTC (paper)",
    "fixtc_no_observer": "FixTC without the I&I observer (η̂ ≡ 0)",
    "fixtc_linear_st": "I&I observer + conventional super-twisting on S = ė + ke1 e",
    "fixtc_sign": "fixed-time surface + I&I observer + −ks1 sign(S) reaching law",
}


def _summary(r: RunResult) -> dict:
    m = r.metrics
    return {"ok": r.ok, "failure": r.trajectory.failure,
            "convergence_time_s": list(m.convergence_time_s), "accuracy_rad": list(m.accuracy_rad),
            "energy_N2m2s": list(m.energy_N2m2s), "peak_torque_Nm": list(m.peak_torque_Nm),
            "chattering_index_Nm": list(m.chattering_index_Nm)}


def ablations(sizes: StudySizes, workers: int | None, progress: bool,
              base: RunResult | None = None) -> tuple[dict, dict[str, RunResult]]:
    """The paper scenario with each ablation of :data:`ABLATIONS` (same metrics)."""
    names = [n for n in ABLATIONS if not (n == "fixtc" and base is not None)]
    scen = [Scenario(controller=n, duration_s=sizes.duration_s) for n in names]
    runs = dict(zip(names, run_many(scen, workers, "ablations", progress), strict=True))
    if base is not None:
        runs = {"fixtc": base, **runs}
    return {n: {"label": ABLATIONS[n], **_summary(r)} for n, r in runs.items()}, runs


def observer_quality(paper_fixtc: RunResult, sizes: StudySizes, workers: int | None,
                     progress: bool) -> tuple[dict, dict[str, RunResult]]:
    """η̂ against the true η in the paper scenario, and the decay rate of η̃ against kII with a
    constant lumped disturbance (the arm held still, no parameter error)."""
    tr = paper_fixtc.trajectory
    after = min(1.0, 0.5 * float(tr.t[-1]))
    late = tr.t >= after
    err = tr.eta - tr.eta_hat
    paper = {
        "after_s": after,
        "rms_eta_rad_s2": np.sqrt((tr.eta[late] ** 2).mean(axis=0)).tolist(),
        "rms_error_rad_s2": np.sqrt((err[late] ** 2).mean(axis=0)).tolist(),
        "correlation": [float(np.corrcoef(tr.eta[late, j], tr.eta_hat[late, j])[0, 1])
                        for j in range(tr.eta.shape[1])],
    }
    hold = Reference((Sinusoid(0, 1, 0, 0.3), Sinusoid(0, 1, 0, 0.5)), "hold")
    d = Disturbance((DisturbanceTerm(offset=2.0), DisturbanceTerm(offset=-1.0)), "constant")
    scen = [Scenario(gains={"kII": k}, x0=(0.3, 0.5), v0=(0.0, 0.0), reference=hold,
                     perturbation=NO_PERTURBATION, disturbance=d, duration_s=0.5)
            for k in sizes.observer_gains]
    runs = run_many(scen, workers, "observer", progress)
    rates = []
    for r in runs:
        t = r.trajectory.t
        e = np.linalg.norm(r.trajectory.eta - r.trajectory.eta_hat, axis=1)
        w = (t > 0.02) & (t < 0.3)
        rates.append(float(-np.polyfit(t[w], np.log(e[w]), 1)[0]))
    const = {"kII": list(sizes.observer_gains), "fitted_rate_per_s": rates}
    return {"paper_scenario": paper, "constant_disturbance": const}, \
        {f"kII={k:g}": r for k, r in zip(sizes.observer_gains, runs, strict=True)}


def fixed_time_claim(robot: Robot, sizes: StudySizes, seed: int = 0) -> dict:
    """Convergence time against the initial error for FixTC and FiniteTC.

    Initial states ``x0 = x_d(0) + r (cos φ, sin φ)`` with ``r`` log-uniform in [0.01, 5] rad
    and ``φ`` uniform, seeded; ``v0 = [0.1, 0.1]``; all states of a controller advance in one
    batch (columns of the loop). Returns the states, the times, and the Lemma 3 bound.
    """
    rng = np.random.default_rng(seed)
    n = sizes.fixed_time_states
    r = np.exp(rng.uniform(math.log(0.01), math.log(5.0), n))
    phi = rng.uniform(0, 2 * math.pi, n)
    run = resolve(Scenario(duration_s=sizes.fixed_time_duration_s), robot)
    s, robot = run.scenario, run.robot
    th0 = np.array(run.reference(0.0)[0])
    x0 = th0[:, None] + np.vstack([r * np.cos(phi), r * np.sin(phi)])
    out = {"initial_error_norm_rad": r.tolist(), "x0": x0.T.tolist(),
           "lemma3_bound_s": lemma3_bound(5, 5, 5, 3, 5, 3), "controllers": {}}
    every = 10  # the recorded S of the slowest run; the metrics are taken at every tick
    for name in ("fixtc", "finitetc"):
        raw = run_batch(resolve(s.replace(controller=name), robot), x0=x0,
                        record_every=every)
        times: list[float | None] = []
        accs: list[float | None] = []
        for j in range(n):
            if raw.failure[j]:
                times.append(None)
                accs.append(None)
                continue
            ct = np.array(raw.metrics[j].convergence_time_s)
            times.append(float(ct.max()) if np.isfinite(ct).all() else None)
            accs.append(float(max(raw.metrics[j].accuracy_rad)))
        ct_arr = np.array([np.nan if x is None else x for x in times])
        bins = []
        for lo, hi in FIXED_TIME_BINS:
            sel = (r >= lo) & (r < hi) & np.isfinite(ct_arr)
            bins.append({"initial_error_rad": [lo, hi], "states": int(sel.sum()),
                         "min_s": float(ct_arr[sel].min()) if sel.any() else None,
                         "max_s": float(ct_arr[sel].max()) if sel.any() else None})
        slow = int(np.nanargmax(ct_arr)) if np.isfinite(ct_arr).any() else None
        slowest = None
        if slow is not None:
            sj = raw.arrays["s"][:, :, slow]
            at = {f"{tt:g}": float(np.abs(sj[np.searchsorted(raw.t, tt)]).max())
                  for tt in (0.0, 0.05, 0.2, 0.5) if tt <= raw.t[-1]}
            slowest = {"initial_error_rad": float(r[slow]), "x0": x0[:, slow].tolist(),
                       "convergence_time_s": float(ct_arr[slow]), "max_abs_S_at": at}
        out["controllers"][name] = {"convergence_time_s": times, "accuracy_rad": accs,
                                    "failed": list(raw.failure),
                                    "by_initial_error": bins, "slowest": slowest}
    return out


#: Initial-error bins (rad) of the fixed-time summary.
FIXED_TIME_BINS = ((0.0, 0.1), (0.1, 1.0), (1.0, 4.0), (4.0, np.inf))


def step_size_study(sizes: StudySizes, workers: int | None, progress: bool) -> dict:
    """Accuracy and chattering of FixTC against (a) the plant step with the control period equal
    to it, and (b) the control period at the finest plant step."""
    finest = min(sizes.steps)
    dur = sizes.step_duration_s
    a = [Scenario(duration_s=dur, dt_s=h, control_period_s=h) for h in sizes.steps]
    b = [Scenario(duration_s=dur, dt_s=finest, control_period_s=h) for h in sizes.steps
         if h != finest]
    runs = run_many(a + b, workers, "step sizes", progress)
    ra, rb = runs[:len(a)], runs[len(a):]
    rb_full = rb + [ra[sizes.steps.index(finest)]]
    periods_b = [h for h in sizes.steps if h != finest] + [finest]
    return {"duration_s": dur,
            "plant_step": {"dt_s": list(sizes.steps), "runs": [_summary(r) for r in ra]},
            "control_period": {"dt_s": finest, "control_period_s": periods_b,
                               "runs": [_summary(r) for r in rb_full]}}


#: Sensor cases of the realism study (16-bit encoder: 2π/65536 ≈ 9.6e-5 rad per count).
SENSOR_CASES = {
    "ideal": None,
    "encoder_16bit": SensorModel(encoder_counts_per_rev=2**16),
    "encoder_20bit": SensorModel(encoder_counts_per_rev=2**20),
    "noise": SensorModel(q_noise_rad=1e-5, v_noise_rad_s=1e-3, seed=1),
    "encoder_16bit+noise": SensorModel(encoder_counts_per_rev=2**16, q_noise_rad=1e-5,
                                       v_noise_rad_s=1e-3, seed=1),
}


def realism(sizes: StudySizes, workers: int | None, progress: bool,
            base: RunResult | None = None) -> tuple[dict, dict[str, RunResult]]:
    """The paper scenario with FixTC seeing quantised and noisy measurements."""
    names = [n for n in SENSOR_CASES if not (n == "ideal" and base is not None)]
    scen = [Scenario(duration_s=sizes.duration_s, sensors=SENSOR_CASES[n]) for n in names]
    runs = dict(zip(names, run_many(scen, workers, "sensors", progress), strict=True))
    if base is not None:
        runs = {"ideal": base, **runs}
    out = {}
    for n, r in runs.items():
        sm = SENSOR_CASES[n]
        out[n] = {"sensors": None if sm is None else {
            "encoder_counts_per_rev": sm.encoder_counts_per_rev,
            "resolution_rad": sm.resolution_rad, "q_noise_rad": sm.q_noise_rad,
            "v_noise_rad_s": sm.v_noise_rad_s}, **_summary(r)}
    return out, runs
