"""The paper's Figures 2–13, regenerated from our runs (matplotlib, Agg backend).

Every figure is ``FIG_SIZE_IN`` at ``DPI`` (so ``1000 × 600`` px), axes labelled with units.
Errors and sliding variables are drawn as ``|·|`` on a log scale (the paper's claims are about
1e-9-sized numbers), torques on a symmetric-log scale (the initial spike and the steady state
differ by five orders of magnitude).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fxst.reproduce.paper import CONTROLLERS  # noqa: E402
from fxst.simulation import RunResult  # noqa: E402

__all__ = ["FIG_SIZE_IN", "DPI", "fig_surface", "fig_tracking", "fig_error", "fig_sliding",
           "fig_control", "fig_by_initial_state", "save", "FigureJob", "draw_all",
           "CHILD_TIMEOUT_S"]

#: a figure to draw: a function of this module and its arguments (it writes its own file)
FigureJob = tuple[Callable[..., Any], tuple[Any, ...]]
#: how long the second process may take to draw its figures before this one draws them, s
CHILD_TIMEOUT_S = 600.0

FIG_SIZE_IN = (10.0, 6.0)
DPI = 100
FLOOR = 1e-16  # |e| = 0 drawn at this level on log axes
COLORS = {"fixtc": "tab:blue", "pid": "tab:green", "finitetc": "tab:red"}
ZORDER = {"fixtc": 3, "pid": 2, "finitetc": 1}  # FixTC drawn on top
IC_STYLES = ("-", "--", ":")


def save(fig: plt.Figure, path: Path) -> Path:
    """Write ``fig`` as PNG at the fixed size (through a temporary file) and close it."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        fig.savefig(tmp, dpi=DPI, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path


def draw_all(here: Sequence[FigureJob], there: Sequence[FigureJob], *,
             processes: int) -> list[Any]:
    """Draw the jobs ``here`` in this process and ``there`` in one forked child at the same
    time (all of them here when ``processes < 2`` or without ``fork``); returns what the jobs
    ``here`` returned, in order. A figure's file is the same bytes either way. The child only
    draws (no simulation, so no OpenMP call after the fork); if it fails or takes over
    :data:`CHILD_TIMEOUT_S`, this process draws ``there`` again, so a figure's error is raised
    here, with its traceback."""
    if processes < 2 or not there or "fork" not in multiprocessing.get_all_start_methods():
        results = _draw(here)
        _draw(there)
        return results
    child = multiprocessing.get_context("fork").Process(target=_draw, args=(there,),
                                                        daemon=True)
    child.start()
    try:
        results = _draw(here)
    finally:
        child.join(CHILD_TIMEOUT_S)
        if child.is_alive():
            child.kill()
            child.join()
    if child.exitcode != 0:
        _draw(there)
    return results


def _draw(jobs: Sequence[FigureJob]) -> list[Any]:
    return [fn(*args) for fn, args in jobs]


def _figure(nrows: int, ncols: int, title: str) -> tuple[plt.Figure, np.ndarray]:
    fig, axes = plt.subplots(nrows, ncols, figsize=FIG_SIZE_IN, squeeze=False,
                             layout="constrained")
    fig.suptitle(title)
    return fig, axes


def fig_surface(t: np.ndarray, e: np.ndarray, e0: Sequence[float],
                times: Sequence[float] | np.ndarray, bound_s: float, path: Path) -> Path:
    """Figure 2: ``e(t)`` on ``S = 0`` from several ``e(0)``; convergence times and the Lemma 3
    bound marked. ``t`` ``(K,)`` s, ``e`` ``(K, M)`` rad."""
    fig, axes = _figure(1, 2, "Fig. 2 — error dynamics on S = 0 "
                        "(ė = −ke1 sig^(5/3)(e) − ke2 sig^(3/5)(e))")
    lin, log = axes[0]
    for j, x0 in enumerate(e0):
        lin.plot(t, e[:, j], label=f"e(0) = {x0:g} rad")
        log.semilogy(t, np.maximum(np.abs(e[:, j]), FLOOR),
                     label=f"e(0) = {x0:g}: |e| < 1e-3 at {times[j]:.3f} s")
    for ax in (lin, log):
        ax.axvline(bound_s, color="k", ls="--", lw=1, label=f"Lemma 3 bound {bound_s:.3f} s")
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    lin.set_ylabel("tracking error e (rad)")
    lin.set_xlim(0, min(t[-1], 1.0))
    log.set_ylabel("|e| (rad, log scale)")
    log.axhline(1e-3, color="gray", lw=0.8)
    log.set_ylim(1e-12, None)
    log.legend(fontsize=7)
    lin.legend(fontsize=7)
    return save(fig, path)


def _joint_axes(fig_title: str) -> tuple[plt.Figure, np.ndarray]:
    fig, axes = _figure(1, 2, fig_title)
    return fig, axes[0]


def fig_tracking(runs: Mapping[str, RunResult], path: Path, title: str) -> Path:
    """Figures 3 and 7: joint angles against the reference (rad)."""
    fig, axes = _joint_axes(title)
    first = next(iter(runs.values())).trajectory
    for i, ax in enumerate(axes):
        ax.plot(first.t, first.q_ref[:, i], "k", lw=2.5, alpha=0.35, label="reference x_d")
        for name, r in runs.items():
            tr = r.trajectory
            ax.plot(tr.t, tr.q[:, i], color=COLORS.get(name), lw=1,
                    label=CONTROLLERS.get(name, name))
        ax.set_title(f"joint {i + 1}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"x{i + 1} (rad)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return save(fig, path)


def _abs_log(runs: Mapping[str, RunResult], key: str, symbol: str, unit: str,
             ylim: tuple[float, float], path: Path, title: str, tol: float | None) -> Path:
    """``|trajectory.<key>_i|`` of each run on a log scale, the first second linear in an
    inset; one panel per joint."""
    fig, axes = _joint_axes(title)
    for i, ax in enumerate(axes):
        inset = ax.inset_axes([0.55, 0.6, 0.42, 0.35])
        for name, r in runs.items():
            tr = r.trajectory
            y = getattr(tr, key)[:, i]
            ax.semilogy(tr.t, np.maximum(np.abs(y), FLOOR), color=COLORS.get(name), lw=0.7,
                        label=CONTROLLERS.get(name, name), zorder=ZORDER.get(name, 2))
            early = tr.t <= 1.0
            inset.plot(tr.t[early], y[early], color=COLORS.get(name), lw=0.8)
        inset.set_title(f"{symbol} ({unit}), first 1 s", fontsize=7)
        inset.tick_params(labelsize=6)
        inset.grid(True, alpha=0.3)
        if tol is not None:
            ax.axhline(tol, color="gray", lw=0.8, ls="--")
        ax.set_title(f"joint {i + 1}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"|{symbol}{i + 1}| ({unit}, log scale)")
        ax.set_ylim(*ylim)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    return save(fig, path)


def fig_error(runs: Mapping[str, RunResult], path: Path, title: str) -> Path:
    """Figures 4 and 8: ``|e_i|`` on a log scale (rad), the first second linear in an inset,
    the convergence tolerance 1e-3 rad dashed."""
    return _abs_log(runs, "e", "e", "rad", (1e-13, 10), path, title, 1e-3)


def fig_sliding(runs: Mapping[str, RunResult], path: Path, title: str) -> Path:
    """Figures 5 and 9: ``|S_i|`` on a log scale (rad/s), the first second linear in an inset."""
    return _abs_log(runs, "s", "S", "rad/s", (1e-10, 1e3), path, title, None)


def fig_control(runs: Mapping[str, RunResult], path: Path, title: str) -> Path:
    """Figures 6 and 10: torques (N·m) on a symmetric-log scale, the last second in an inset."""
    fig, axes = _joint_axes(title)
    for i, ax in enumerate(axes):
        inset = ax.inset_axes([0.5, 0.62, 0.47, 0.33])
        for name, r in runs.items():
            tr = r.trajectory
            ax.plot(tr.t, tr.u[:, i], color=COLORS.get(name), lw=0.6,
                    label=CONTROLLERS.get(name, name), zorder=ZORDER.get(name, 2))
            late = tr.t >= tr.t[-1] - 0.05
            inset.plot(tr.t[late], tr.u[late, i], color=COLORS.get(name), lw=0.6)
        inset.set_title("u (N·m), last 50 ms", fontsize=7)
        inset.tick_params(labelsize=6)
        ax.set_yscale("symlog", linthresh=100)
        ax.set_title(f"joint {i + 1}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"u{i + 1} (N·m, symlog)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    return save(fig, path)


def fig_by_initial_state(runs: Mapping[str, Sequence[RunResult]], quantity: str, path: Path,
                         title: str) -> Path:
    """Figures 11–13: one row per controller ((a) FixTC, (b) FiniteTC), one column per joint,
    one line per initial state. ``quantity``: ``"e"`` (|e|, log), ``"s"`` (|S|, log) or
    ``"u"`` (torque, symlog)."""
    names = list(runs)
    fig, axes = _figure(len(names), 2, title)
    unit = {"e": "rad", "s": "rad/s", "u": "N·m"}[quantity]
    for row, name in enumerate(names):
        for i in range(2):
            ax = axes[row, i]
            for k, r in enumerate(runs[name]):
                tr = r.trajectory
                y = getattr(tr, quantity)[:, i]
                x0 = r.scenario.x0 or ()
                label = f"x0 = [{x0[0]:g}, {x0[1]:g}]"
                if quantity == "u":
                    ax.plot(tr.t, y, ls=IC_STYLES[k % 3], lw=0.7, label=label)
                else:
                    ax.semilogy(tr.t, np.maximum(np.abs(y), FLOOR), ls=IC_STYLES[k % 3], lw=0.7,
                                label=label)
            if quantity == "u":
                ax.set_yscale("symlog", linthresh=100)
            else:
                ax.set_ylim(1e-13 if quantity == "e" else 1e-10, 1e3)
            letter = "ab"[row] if row < 2 else str(row)
            ax.set_title(f"({letter}) {CONTROLLERS.get(name, name)}, joint {i + 1}",
                         fontsize=9)
            ax.set_xlabel("time (s)")
            sym = {"e": f"|e{i + 1}|", "s": f"|S{i + 1}|", "u": f"u{i + 1}"}[quantity]
            ax.set_ylabel(f"{sym} ({unit})")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    return save(fig, path)


def fig_error_variants(runs: Mapping[str, RunResult], labels: Mapping[str, str], path: Path,
                       title: str) -> Path:
    """Ablations / sensor cases: ``|e_i|`` (rad, log) of each variant."""
    fig, axes = _joint_axes(title)
    for i, ax in enumerate(axes):
        for name, r in runs.items():
            tr = r.trajectory
            ax.semilogy(tr.t, np.maximum(np.abs(tr.e[:, i]), FLOOR), lw=0.7,
                        label=labels.get(name, name))
        ax.set_title(f"joint {i + 1}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"|e{i + 1}| (rad, log scale)")
        ax.set_ylim(1e-13, 10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    return save(fig, path)


def fig_observer(run: RunResult, constant: Mapping[str, RunResult], path: Path) -> Path:
    """Observer quality: η̂ against η in the paper scenario (left, joint 1 and 2) and the
    estimation error's decay with a constant disturbance (right, log scale)."""
    fig, axes = _figure(1, 2, "I&I observer: estimate against the true lumped uncertainty")
    left, right = axes[0]
    tr = run.trajectory
    for i, c in enumerate(("tab:blue", "tab:orange")):
        left.plot(tr.t, tr.eta[:, i], color=c, lw=0.5, alpha=0.5, label=f"η{i + 1} (true)")
        left.plot(tr.t, tr.eta_hat[:, i], color=c, lw=1.5, label=f"η̂{i + 1} (estimate)")
    left.set_xlabel("time (s)")
    left.set_ylabel("η (rad/s²)")
    left.set_ylim(np.percentile(tr.eta, 0.5) - 1, np.percentile(tr.eta, 99.5) + 1)
    left.grid(True, alpha=0.3)
    left.legend(fontsize=7)
    left.set_title("paper scenario (FixTC)", fontsize=9)
    for label, r in constant.items():
        t = r.trajectory.t
        err = np.linalg.norm(r.trajectory.eta - r.trajectory.eta_hat, axis=1)
        k = float(label.split("=")[1])
        line, = right.semilogy(t, err, label=f"|η − η̂|, {label}")
        right.semilogy(t, err[0] * np.exp(-k * t), ls="--", color=line.get_color(), lw=0.8,
                       label=f"exp(−{k:g} t)")
    right.set_xlabel("time (s)")
    right.set_ylabel("|η − η̂| (rad/s², log scale)")
    right.set_title("constant disturbance, arm held still", fontsize=9)
    right.grid(True, alpha=0.3)
    right.legend(fontsize=7)
    return save(fig, path)


def fig_fixed_time(study: Mapping, path: Path) -> Path:
    """Convergence time (s) against the initial error norm (rad, log) for FixTC and FiniteTC,
    with the Lemma 3 bound of the sliding phase."""
    fig, axes = _figure(1, 1, "Fixed-time claim: convergence time (|e| < 1e-3 rad on both "
                        "joints) against the initial error")
    ax = axes[0, 0]
    r = np.array(study["initial_error_norm_rad"])
    for name, d in study["controllers"].items():
        ct = np.array([np.nan if x is None else x for x in d["convergence_time_s"]])
        ax.semilogx(r, ct, "o", ms=4, color=COLORS.get(name), label=CONTROLLERS.get(name, name))
    ax.axhline(study["lemma3_bound_s"], color="k", ls="--", lw=1,
               label=f"Lemma 3 bound on S = 0: {study['lemma3_bound_s']:.3f} s")
    ax.set_xlabel("initial error ‖x0 − x_d(0)‖ (rad, log scale)")
    ax.set_ylabel("convergence time (s)")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend()
    return save(fig, path)


def fig_step_size(study: Mapping, path: Path) -> Path:
    """Accuracy (rad) and chattering index (N·m) of FixTC against the plant step (control period
    equal) and against the control period (finest plant step); failed runs are marked ×."""
    fig, axes = _figure(1, 2, "FixTC against the plant step and the control period")
    acc_ax, ch_ax = axes[0]
    for key, xs, label in (("plant_step", study["plant_step"]["dt_s"],
                            "plant step = control period"),
                           ("control_period", study["control_period"]["control_period_s"],
                            f"control period, plant step {study['control_period']['dt_s']:g} s")):
        runs = study[key]["runs"]
        ok = np.array([r["ok"] for r in runs])
        xs = np.array(xs)
        acc = np.array([max(r["accuracy_rad"]) if r["ok"] else np.nan for r in runs])
        ch = np.array([max(r["chattering_index_Nm"]) if r["ok"] else np.nan for r in runs])
        line, = acc_ax.loglog(xs[ok], acc[ok], "o-", label=label)
        ch_ax.loglog(xs[ok], ch[ok], "o-", color=line.get_color(), label=label)
        for k, x in enumerate(xs[~ok]):
            for ax in (acc_ax, ch_ax):
                ax.axvline(x, color=line.get_color(), ls=":", lw=1)
                ax.plot([x], [ax.get_ylim()[1] if ax.has_data() else 1], "x",
                        color=line.get_color(), label="diverged" if k == 0 else None)
    acc_ax.set_xlabel("step (s)")
    acc_ax.set_ylabel("accuracy max |e_i|, final 20 % (rad)")
    ch_ax.set_xlabel("step (s)")
    ch_ax.set_ylabel("chattering index, RMS Δ²u (N·m)")
    for ax in (acc_ax, ch_ax):
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
    return save(fig, path)
