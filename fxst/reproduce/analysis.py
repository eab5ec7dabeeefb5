"""Experiments that explain where our numbers and the paper's differ.

Each function takes finished runs (or a robot) and returns a small dict of numbers for the
report and ``summary.json``.
"""

from __future__ import annotations

import numpy as np

from fxst.blocks.sliding import surface_and_psi
from fxst.clock import control_ticks
from fxst.controllers import FixTC
from fxst.plants.perturbation import PerturbedModel
from fxst.robots.dynamics import Dynamics
from fxst.robots.robot import Robot
from fxst.scenario import Scenario, resolve
from fxst.simulation import RunResult

__all__ = ["initial_torque", "torque_at_start", "energy_breakdown", "oscillation",
           "extrema_per_second", "step_power_law"]


def torque_at_start(scenario: Scenario, robot: Robot, **gains: float) -> dict:
    """FixTC's law at ``t = 0`` (22), split into its terms, for ``scenario``'s initial state.

    Returns ``u`` (N·m) and the contributions ``M0 a_term`` of each acceleration term of
    ``a_cmd = ẍd − Ψ ė − ks1 f1(S) + χ − η̂`` (``χ(0) = 0``, ``η̂(0) = 0``), plus ``S(0)``.
    """
    run = resolve(scenario.replace(gains={**scenario.gains, **gains}), robot)
    s, robot = run.scenario, run.robot
    nominal = Dynamics(robot.model)
    ctrl = FixTC(**s.gains)
    q = np.array(s.x0)[:, None]
    v = np.array(s.v0)[:, None]
    th, dth, ddth = (x[:, None] for x in run.reference(0.0))
    e, de = q - th, v - dth
    x = ctrl.reset(nominal, q, v, e, de)
    out = ctrl.law(0.0, q, v, e, de, ddth, x)
    assert out.a_cmd is not None and out.s is not None  # FixTC returns both
    m0 = nominal.mass_matrix(q[:, 0])
    reach = out.a_cmd - ddth  # −Ψė − ks1 f1(S) (χ = η̂ = 0)
    _, psi_diag = surface_and_psi(e, de, ctrl.ke1, ctrl.ke2, ctrl.r1, ctrl.r2,
                                  ctrl.params.epsilon, ctrl.params.psi_switch)
    psi_term = -(psi_diag * de)
    st_term = reach - psi_term
    return {
        "u_Nm": out.u[:, 0].tolist(),
        "S0_rad_s": out.s[:, 0].tolist(),
        "feedforward_Nm": nominal.rnea(q, v, ddth)[:, 0].tolist(),
        "psi_term_Nm": (m0 @ psi_term[:, 0]).tolist(),
        "reaching_term_Nm": (m0 @ st_term[:, 0]).tolist(),
    }


def initial_torque(scenario: Scenario, robot: Robot, paper_peak_Nm: float) -> dict:
    """The peak-torque question: what Table 2 gives at ``t = 0`` and what would give the paper's.

    Experiments: (a) Table 2 literally; (b) without the ``γ3 sig^α2`` term of f1 (γ3 → tiny);
    (c) the ``ks1`` that makes ``|u1(0)|`` equal the paper's peak (``u`` is affine in ``ks1``);
    (d) starting on the reference (``e(0) = 0``, ``ė(0) = 0``).
    """
    base = torque_at_start(scenario, robot)
    no_a2 = torque_at_start(scenario, robot, gamma3=1e-12)
    k0 = float(np.atleast_1d(FixTC.Params().ks1)[0])
    rest = np.array(base["feedforward_Nm"]) + np.array(base["psi_term_Nm"])
    per_ks1 = np.array(base["reaching_term_Nm"]) / k0
    target = paper_peak_Nm * np.sign(base["u_Nm"][0])
    ks1_match = float((target - rest[0]) / per_ks1[0])
    th, dth, _ = resolve(scenario, robot).reference(0.0)
    on_ref = torque_at_start(scenario.replace(x0=tuple(th), v0=tuple(dth)), robot)
    return {"table2": base, "without_alpha2_term": no_a2, "ks1_for_paper_peak": ks1_match,
            "start_on_reference": on_ref}


def energy_breakdown(run: RunResult, robot: Robot, after_s: float = 0.5) -> dict:
    """Where ``∫ u² dt`` comes from: the first ``after_s`` seconds, the rest, the rest with the
    torque averaged over 1 ms (chattering removed), and the torque the true plant needs to
    follow the reference exactly (``rnea_true(x_d, ẋ_d, ẍ_d) − d``), per joint (N²·m²·s)."""
    tr, s = run.trajectory, run.scenario
    t, u = tr.t, tr.u

    def integral(mask: np.ndarray, y: np.ndarray) -> list[float]:
        tt, yy = t[mask], y[mask] ** 2
        return (0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)[:, None]).sum(axis=0).tolist()

    early = t <= after_s
    late = t >= after_s
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(1e-3 / dt)))
    kernel = np.ones(w) / w
    smooth = np.column_stack([np.convolve(u[:, i], kernel, mode="same") for i in range(u.shape[1])])
    assert s.perturbation is not None and s.reference is not None and s.disturbance is not None
    plant = PerturbedModel(robot.model, s.perturbation)  # a run's scenario is resolved
    true = Dynamics(plant.model)
    th, dth, ddth = s.reference.sample(t)
    d = s.disturbance.sample(t)
    ff = np.empty_like(u)
    for k in range(len(t)):
        plant.at(float(t[k]))
        ff[k] = true.rnea(th[k][:, None], dth[k][:, None], ddth[k][:, None])[:, 0] - d[k]
    everything = np.ones_like(t, dtype=bool)
    return {"total": integral(everything, u), "first_s": after_s,
            "first_part": integral(early, u), "after": integral(late, u),
            "after_smoothed_1ms": integral(late, smooth),
            "exact_tracking_total": integral(everything, ff),
            "exact_tracking_after": integral(late, ff)}


def step_power_law(steps: list[float], accuracy: list[float], target: float) -> dict:
    """Fit ``accuracy = c · step^p`` (log-log least squares) and invert it at ``target`` (rad):
    the step (s) that would give the paper's accuracy."""
    x, y = np.log(np.asarray(steps)), np.log(np.asarray(accuracy))
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return {"exponent": None, "step_for_paper_accuracy_s": None}
    p, logc = np.polyfit(x[ok], y[ok], 1)
    return {"exponent": float(p), "step_for_paper_accuracy_s":
            float(np.exp((np.log(target) - logc) / p))}


def extrema_per_second(t: np.ndarray, u: np.ndarray, window: float = 0.2) -> list[float]:
    """Local extrema of each ``u_i`` per second over the final ``window`` fraction (1/s):
    a smooth torque following a 3 rad/s reference has ~2; a chattering one thousands."""
    mask = t >= t[-1] - window * (t[-1] - t[0])
    du = np.diff(u[mask], axis=0)
    flips = (np.sign(du[1:]) * np.sign(du[:-1]) < 0).sum(axis=0)
    return (flips / (t[mask][-1] - t[mask][0])).tolist()


def oscillation(runs: dict[str, RunResult]) -> dict:
    """Chattering index and extrema per second of each run's torque (final 20 %)."""
    return {name: {"chattering_index_Nm": list(r.metrics.chattering_index_Nm),
                   "extrema_per_s": extrema_per_second(r.trajectory.t, r.trajectory.u),
                   "control_period_s": r.scenario.control_period_s,
                   "dt_s": r.scenario.dt_s,
                   "ticks": control_ticks(r.scenario.duration_s,
                                          r.scenario.control_period_s or r.scenario.dt_s)}
            for name, r in runs.items()}
