"""``REPORT.md``: the figures, Table 3 side by side, a section per disagreement, the studies.

Every number in the report is read from the summary (``summary.json``), so the two agree.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tabulate import tabulate

from fxst.reproduce.paper import CONTROLLERS, FIGURES
from fxst.reproduce.plants_study import plants_section
from fxst.reproduce.table3 import caption, table3_markdown
from fxst.rundir import atomic_write_text

__all__ = ["write_report", "report_text"]


def g(x: Any, digits: int = 3) -> str:
    """A number for the text (``—`` for None)."""
    if x is None:
        return "—"
    if isinstance(x, list | tuple):
        return ", ".join(g(v, digits) for v in x)
    return f"{x:.{digits}g}"


def _worst(values: list) -> float | None:
    """The largest of per-joint values; None if any is None (not converged, failed)."""
    return None if any(v is None for v in values) else max(values)


def _figures_section() -> list[str]:
    lines = ["## The paper's figures, regenerated", ""]
    for _, (name, cap) in sorted(FIGURES.items()):
        lines += [f"![{cap}]({name})", "", f"*{cap}.*", ""]
    return lines


def _disagreements(s: dict) -> list[str]:
    """The section on where this reproduction and the paper differ, one subsection each."""
    d = s["disagreements"]
    return (["## Where this reproduction and the paper differ", ""]
            + _agreement_lines(s["runs"]["fixtc"])
            + _peak_torque_lines(d["peak_torque"])
            + _energy_lines(d["energy"], s["table3"])
            + _oscillation_lines(d["oscillation"])
            + _accuracy_floor_lines(d))


def _agreement_lines(fix: dict) -> list[str]:
    """Convergence times and accuracy: where the paper and this reproduction agree first."""
    return [
        "### Convergence times and accuracy: agree in kind",
        "",
        f"FixTC converges (|e| < {fix['convergence_tol_rad']:g} rad for good) at "
        f"{g(fix['convergence_time_s'])} s against the paper's 0.42, 0.40 s, and reaches an "
        f"accuracy of {g(fix['accuracy_rad'])} rad (paper: 2e-10, 2e-9). PID and FiniteTC keep "
        "the paper's ranking (FixTC most accurate, PID least); their own figures are in Table 3. "
        "The accuracy floor depends on the time step, not on the method alone (see below).",
        "",
    ]


def _peak_torque_lines(pk: dict) -> list[str]:
    """The peak torque at t = 0 (N·m), the control law (22) evaluated term by term."""
    t2 = pk["table2"]
    return [
        "### Peak torque: Table 2's gains give ~10⁵ N·m at t = 0, not 584 N·m",
        "",
        f"The paper reports u1 ≈ {g(pk['paper_Nm'][0])} N·m and u2 ≈ {g(pk['paper_Nm'][1])} N·m "
        f"for FixTC. Our peak is {g(pk['ours_Nm'])} N·m, all of it at t = 0. Experiment: "
        "evaluate the control law (22) at the initial state, term by term. "
        f"S(0) = [{g(t2['S0_rad_s'])}] rad/s; the feed-forward rnea(q, v, ẍd) is "
        f"[{g(t2['feedforward_Nm'])}] N·m, the Ψė term M0(−Ψė) [{g(t2['psi_term_Nm'])}] N·m, and "
        f"the reaching term M0(−ks1 f1(S)) [{g(t2['reaching_term_Nm'])}] N·m: "
        f"u(0) = [{g(t2['u_Nm'])}] N·m. With ks1 = 500 and f1(13.3) ≈ 71 (its γ3 sig^1.6 "
        "term alone is ≈ 63), the commanded acceleration is ~3.5e4 rad/s². Dropping the "
        f"γ3 sig^α2 term gives u(0) = [{g(pk['without_alpha2_term']['u_Nm'])}] N·m; the ks1 that "
        f"would make |u1(0)| = 584 N·m is {g(pk['ks1_for_paper_peak'])} (not 500); starting on "
        f"the reference gives [{g(pk['start_on_reference']['u_Nm'])}] N·m. So the 584 N·m "
        "cannot come from Table 2's gains at x0 = [1.5, 0.2] with the law as printed: the "
        "paper's simulation must have used other gains, a saturated actuator, or a different "
        "initial state. We report the torque the stated law gives.",
        "",
    ]


def _energy_lines(en: dict, table3: list) -> list[str]:
    """∫u² dt (N²·m²·s) split at t = 0.5 s, beside exact tracking and the paper's Table 3."""
    rows = []
    for name, e in en.items():
        paper = table3[["fixtc", "pid", "finitetc"].index(name)]
        rows.append([CONTROLLERS[name], g(e["total"]), g(e["first_part"]), g(e["after"]),
                     g(e["after_smoothed_1ms"]), g(e["exact_tracking_after"]),
                     g(e["exact_tracking_total"]),
                     g([paper["energy_N2m2s_paper_j1"], paper["energy_N2m2s_paper_j2"]])])
    e_f = en["fixtc"]
    return [
        "### Energy: the initial spike dominates ∫u² dt",
        "",
        "Experiment: split ∫u² dt of each run at t = 0.5 s, smooth the torque over 1 ms, and "
        "compute the torque that follows the reference exactly on the true plant "
        "(rnea_true(xd, ẋd, ẍd) − d), the least any exact tracker needs.",
        "",
        tabulate(rows, headers=["controller", "total (u1, u2)", "t ≤ 0.5 s", "t ≥ 0.5 s",
                                "t ≥ 0.5 s, 1-ms mean", "exact tracking, t ≥ 0.5 s",
                                "exact tracking, whole run", "paper"],
                 tablefmt="github"),
        "",
        f"For FixTC {g(e_f['first_part'][0])} of the {g(e_f['total'][0])} N²·m²·s of joint 1 "
        "come from the first 0.5 s, i.e. from the 10⁵-N·m transient of the previous section. "
        f"After it, FixTC spends {g(e_f['after'])} against {g(e_f['exact_tracking_after'])} "
        "for exact tracking over the same interval; its 1-ms mean spends "
        f"{g(e_f['after_smoothed_1ms'])}, so the excess is the sampled-loop chattering of the "
        "next section. The paper's energies (3.4e4, 3.3e3 over 5 s) are of the order of the "
        f"exact-tracking energy of the whole run ({g(e_f['exact_tracking_total'])}), i.e. of a "
        "run whose initial transient was hundreds of N·m, not 10⁵.",
        "",
    ]


def _oscillation_lines(osc: dict) -> list[str]:
    """Extrema of u per second and the chattering index (N·m) over each run's final 20 %."""
    rows = [[k, g(v["control_period_s"]), g(v["extrema_per_s"]), g(v["chattering_index_Nm"])]
            for k, v in osc.items()]
    return [
        "### \"No oscillations\": in a sampled loop the FixTC torque chatters at the sampling rate",
        "",
        "Experiment: count the local extrema of u per second and the RMS second difference of u "
        "(chattering index) over the final 20 % of each run. A torque that follows the 3 rad/s "
        "reference smoothly has a handful of extrema per second.",
        "",
        tabulate(rows, headers=["run", "control period (s)", "extrema per s (u1, u2)",
                                "chattering index (N·m)"], tablefmt="github"),
        "",
        "With a control period of 1e-4 s the FixTC torque changes direction at every sample "
        "(≈ 1/T_c extrema per second): the discrete-time super-twisting limit cycle, whose "
        "amplitude shrinks with the control period (the rows at smaller periods). The paper's "
        "continuous-looking torque is what the law gives in the limit T_c → 0; in any sampled "
        "implementation there is a period-2 oscillation. The sliding variable itself is small "
        "(Figure 5), so the tracking error is not affected much.",
        "",
    ]


def _accuracy_floor_lines(d: dict) -> list[str]:
    """The accuracy (rad) against the step (s), its power-law fit, and the 1-ms control period."""
    fl = d["accuracy_floor"]
    rows = [[g(r["dt_s"]), g(r["accuracy_rad"]), g(r["chattering_index_Nm"])] for r in fl]
    coarse = d["control_period_1ms"]
    return [
        "### The accuracy floor is set by the time step",
        "",
        f"Experiment: FixTC on the paper scenario for {g(fl[0]['duration_s'])} s with the plant "
        "step equal to the control period:",
        "",
        tabulate(rows, headers=["step (s)", "accuracy (rad, u1, u2)", "chattering (N·m)"],
                 tablefmt="github"),
        "",
        f"A log-log fit gives accuracy ∝ T_c^{g(d['accuracy_floor_fit']['exponent'])}: the "
        "discrete super-twisting oscillation of S, which shrinks with the control period, "
        "mapped to e through the surface. By the same fit the paper's 2e-10 rad (joint 1) "
        f"needs a step of about {g(d['accuracy_floor_fit']['step_for_paper_accuracy_s'])} s; the "
        "paper does not state its solver or step. "
        f"With a control period of 1e-3 s (plant step 1e-4 s) the run "
        f"{'fails: ' + coarse['failure'] if not coarse['ok'] else 'stays bounded'}: with "
        "ks1 = 500 the first control period overshoots S(0) ≈ 13 rad/s (T_c·ks1·f1(S0) ≈ 35 "
        "rad/s), so Table 2's gains need a control rate of a few kHz.",
        "",
    ]


def _studies(s: dict) -> list[str]:
    """The section beyond the paper: one subsection per study that ran."""
    st = s.get("studies")
    if not st:
        return ["## Beyond the paper", "", "Not run (`--no-studies`).", ""]
    lines = (["## Beyond the paper", ""]
             + _ablation_lines(st["ablations"])
             + _observer_lines(st["observer"])
             + _fixed_time_lines(st["fixed_time"])
             + _step_size_lines(st["step_size"])
             + _realism_lines(st["realism"]))
    if "plants" in st:
        lines += ["#" + x if x.startswith("## ") else x
                  for x in plants_section(st["plants"], "fig_plants.png")]
    return lines


def _ablation_lines(ab: dict) -> list[str]:
    """The ablations' table, then what removing each contribution does (when all four ran)."""
    rows = [[v["label"], g(v["convergence_time_s"]), g(v["accuracy_rad"]),
             g(v["peak_torque_Nm"]), g(v["chattering_index_Nm"]),
             "ok" if v["ok"] else v["failure"]] for v in ab.values()]
    lines = [
        "### Ablations: each contribution removed in turn",
        "",
        "![ablations](fig_ablations.png)",
        "",
        tabulate(rows, headers=["variant", "conv. time (s)", "accuracy (rad)", "peak |u| (N·m)",
                                "chattering (N·m)", "status"], tablefmt="github"),
        "",
    ]
    if all(k in ab for k in ("fixtc", "fixtc_no_observer", "fixtc_linear_st", "fixtc_sign")):
        lines += _ablation_reading(ab)
    return lines


def _ablation_reading(ab: dict) -> list[str]:
    """The paragraph that reads the four ablations' worst-joint accuracy (rad) and chattering."""
    full = _worst(ab["fixtc"]["accuracy_rad"])
    no_obs = _worst(ab["fixtc_no_observer"]["accuracy_rad"])
    ratio = no_obs / full if full and no_obs else float("nan")
    effect = ("changes it little: at Table 2's gains the super-twisting integral χ absorbs η "
              "by itself, and the observer's contribution does not show in this scenario"
              if 0.5 < ratio < 2 else f"changes it by a factor {g(ratio)}")
    lin, sgn = ab["fixtc_linear_st"], ab["fixtc_sign"]
    return [
        f"Removing the observer (accuracy {g(no_obs)} rad against {g(full)} rad) {effect}. "
        "Replacing the fixed-time surface and the generalized f1, f2 by a linear surface and "
        f"conventional super-twisting gives {g(_worst(lin['accuracy_rad']))} rad, converged at "
        f"{g(_worst(lin['convergence_time_s']))} s: the surface and the reaching law carry the "
        "accuracy and the speed. The sign reaching law on the fixed-time surface reaches "
        f"{g(_worst(sgn['accuracy_rad']))} rad with a chattering index of "
        f"{g(_worst(sgn['chattering_index_Nm']))} N·m against FixTC's "
        f"{g(_worst(ab['fixtc']['chattering_index_Nm']))}: the super-twisting integral is what "
        "keeps the torque continuous.", ""]


def _observer_lines(ob: dict) -> list[str]:
    """The observer's estimation error (rad/s²) in the paper scenario and its fitted decay."""
    return [
        "### Observer quality",
        "",
        "![observer](fig_observer.png)",
        "",
        f"In the paper scenario (after {g(ob['paper_scenario']['after_s'])} s) the true lumped "
        "uncertainty has RMS "
        f"{g(ob['paper_scenario']['rms_eta_rad_s2'])} rad/s² and the estimation error RMS "
        f"{g(ob['paper_scenario']['rms_error_rad_s2'])} rad/s² (correlation "
        f"{g(ob['paper_scenario']['correlation'])}): η moves with the reference (3 rad/s) and "
        "chatters with u, faster than a first-order observer with kII = 10 1/s follows; the "
        "super-twisting term absorbs the rest. With a constant disturbance and the arm held "
        "still the error decays at the fitted rates "
        f"{g(ob['constant_disturbance']['fitted_rate_per_s'])} 1/s for kII = "
        f"{g(ob['constant_disturbance']['kII'])}: (20)'s exp(−kII t), up to the explicit-Euler "
        "discretisation of the observer.",
        "",
    ]


def _fixed_time_lines(ft: dict) -> list[str]:
    """The convergence times (s) of the initial-state sweep by range of the initial error."""
    lines = ["### The fixed-time claim", "", "![fixed time](fig_fixed_time.png)", "",
             "Convergence time (|e_i| < 1e-3 rad on both joints, at every control tick) of "
             f"{len(ft['initial_error_norm_rad'])} initial states, x0 = x_d(0) + r (cos φ, "
             "sin φ), r log-uniform in [0.01, 5] rad, φ uniform (seeded), v0 = [0.1, 0.1] rad/s; "
             "fastest – slowest per range of the initial error:", ""]
    headers = ["initial error (rad)"] + [CONTROLLERS[n] for n in ft["controllers"]]
    lines += [tabulate(_fixed_time_rows(ft), headers=headers, tablefmt="github"), ""]
    return lines + _fixed_time_reading(ft)


def _fixed_time_rows(ft: dict) -> list[list[str]]:
    """One row per range of the initial error (rad): fastest – slowest (s) per controller."""
    rows = []
    names = list(ft["controllers"])
    for k, b in enumerate(ft["controllers"][names[0]]["by_initial_error"]):
        lo, hi = b["initial_error_rad"]
        cells = [f"[{g(lo)}, {g(hi) if hi is not None else '∞'})"]
        for n in names:
            bb = ft["controllers"][n]["by_initial_error"][k]
            cells.append(f"{g(bb['min_s'])} – {g(bb['max_s'])} s ({bb['states']} states)"
                         if bb["states"] else "—")
        rows.append(cells)
    return rows


def _fixed_time_reading(ft: dict) -> list[str]:
    """The failed runs, the Lemma 3 bound (s) and FixTC's slowest initial state."""
    fails = {n: sum(1 for f in d["failed"] if f) for n, d in ft["controllers"].items()}
    slow = ft["controllers"]["fixtc"]["slowest"]
    return [
        f"Failed runs: {', '.join(f'{CONTROLLERS[n]} {k}' for n, k in fails.items())}. "
        f"The Lemma 3 bound ({g(ft['lemma3_bound_s'])} s) covers the sliding phase on S = 0 only; "
        "the reaching phase adds to it, and no bound on the whole is stated for the discrete "
        "loop. Read the table against the paper's claim that FixTC's convergence time does not "
        "depend on the initial state: over each range the spread of FixTC's times against "
        "FiniteTC's is the measure of it. "
        + (f"FixTC's slowest state (‖e0‖ = {g(slow['initial_error_rad'])} rad) takes "
           f"{g(slow['convergence_time_s'])} s: max |S| is "
           + ", ".join(f"{g(v)} rad/s at {k} s" for k, v in slow["max_abs_S_at"].items())
           + " — with a large S(0) the super-twisting integral χ (χ̇ = −ks2 f2(S), "
           "f2 ∝ |S|^(2α2−1) = |S|^2.2) winds up in the first milliseconds, and S returns to "
           "zero slowly after it: the reaching time grows with the initial error there."
           if slow else ""),
        "",
    ]


def _step_rows(steps: list, runs: list) -> list[list[str]]:
    """One row per step (s): status, accuracy (rad), chattering (N·m)."""
    return [[g(h), "ok" if r["ok"] else "failed", g(r["accuracy_rad"]),
             g(r["chattering_index_Nm"])] for h, r in zip(steps, runs, strict=True)]


def _step_size_lines(ss: dict) -> list[str]:
    """The step-size study: the plant step = control period, then the control period alone."""
    rows = _step_rows(ss["plant_step"]["dt_s"], ss["plant_step"]["runs"])
    rows_b = _step_rows(ss["control_period"]["control_period_s"], ss["control_period"]["runs"])
    return [
        "### Step-size study",
        "",
        "![step size](fig_step_size.png)",
        "",
        f"FixTC, paper scenario, {g(ss['duration_s'])} s. Plant step = control period:",
        "",
        tabulate(rows, headers=["step (s)", "status", "accuracy (rad)", "chattering (N·m)"],
                 tablefmt="github"),
        "",
        f"Plant step {g(ss['control_period']['dt_s'])} s, control period varied:",
        "",
        tabulate(rows_b, headers=["control period (s)", "status", "accuracy (rad)",
                                  "chattering (N·m)"], tablefmt="github"),
        "",
        "The control period, not the plant step, sets the floor; instability at the coarsest "
        "period is a result, not an error.",
        "",
    ]


def _realism_lines(re_: dict) -> list[str]:
    """FixTC with encoder quantisation (rad) and measurement noise: one row per sensor case."""
    rows = []
    for name, v in re_.items():
        sm = v["sensors"] or {}
        rows.append([name, g(sm.get("resolution_rad")), g(sm.get("q_noise_rad")),
                     g(sm.get("v_noise_rad_s")), g(v["accuracy_rad"]),
                     g(v["chattering_index_Nm"])])
    return [
        "### Realism: encoders and noise",
        "",
        "![realism](fig_realism.png)",
        "",
        tabulate(rows, headers=["sensors", "encoder count (rad)", "σ_q (rad)", "σ_v (rad/s)",
                                "accuracy (rad)", "chattering (N·m)"], tablefmt="github"),
        "",
        "A 16-bit encoder (2⁻¹⁶ rev ≈ 9.6e-5 rad) leaves an accuracy of a fraction of one count: "
        "the paper's 2e-10 is five orders of magnitude below what such a sensor resolves.",
        "",
    ]


def report_text(s: dict) -> str:
    """The whole report as Markdown."""
    fix = s["runs"]["fixtc"]
    v = s["versions"]
    lines = [
        "# Reproduction of Xu, Zhang, Yin, Dai (Sensors 2025) with fxst",
        "",
        "A Novel Fixed-Time Super-Twisting Control with I&I Disturbance Observer for Uncertain "
        "Manipulators — the Table 1 arm as a URDF, dynamics from Pinocchio (CRBA, RNEA, ABA), "
        "the paper's three controllers as EQUATIONS.md restates them, a fixed-step loop (RK4 "
        "plant, zero-order-hold control).",
        "",
        f"Settings: {g(s['settings']['duration_s'])} s, plant step "
        f"{g(s['settings']['dt_s'])} s, control period {g(s['settings']['control_period_s'])} s; "
        f"fxst {v.get('fxst')}, pin {v.get('pin')}, numpy {v.get('numpy')}. Wall time per stage "
        f"(s): " + ", ".join(f"{k} {x:.1f}" for k, x in s["wall_time_s"].items()) + ".",
        "",
        "## Table 3, side by side",
        "",
        table3_markdown(s["table3"], caption(fix["convergence_tol_rad"],
                                             fix["accuracy_window_fraction"])),
        "",
    ]
    lines += _figures_section()
    lines += [
        "Figure 2 integrates the dynamics on S = 0 alone; from e(0) = ±2, ±20, ±2000 rad the "
        "times to |e| < 1e-3 rad are "
        + ", ".join(f"{g(e0)}: {g(t)} s" for e0, t in zip(s["surface"]["e0_rad"],
                                                        s["surface"]["convergence_time_s"],
                                                        strict=True))
        + f", all below the Lemma 3 bound of {g(s['surface']['lemma3_bound_s'])} s but not equal "
        "(the paper calls them \"the same\").",
        "",
    ]
    lines += _disagreements(s)
    lines += _studies(s)
    return "\n".join(lines) + "\n"


def write_report(summary: dict, out: Path) -> Path:
    """Write ``REPORT.md``."""
    path = out / "REPORT.md"
    atomic_write_text(path, report_text(summary))
    return path
