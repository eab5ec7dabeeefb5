"""What a finished sweep prints and draws: a summary per controller, and convergence time
against initial error (the fixed-time question: is the convergence time bounded whatever
``e(0)``?)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from tabulate import tabulate

from fxst.rundir import atomic_write_bytes

__all__ = ["summary_rows", "summary_table", "plot_convergence"]

_HEADERS = ["controller", "runs", "failed", "not converged", "conv. time median (s)",
            "conv. time p95 (s)", "conv. time max (s)", "accuracy median (rad)",
            "|e(0)| range (rad)"]


def summary_rows(df) -> list[list]:
    """One row per controller: counts, convergence-time quantiles (of the max over joints,
    converged runs only), median accuracy and the range of ``|e(0)|``."""
    rows = []
    for name, g in df.groupby("controller", sort=True):
        ok = g[g["status"] == "ok"]
        t = ok["convergence_time_s_max"].to_numpy(dtype=float)
        conv = t[np.isfinite(t)]

        def q(p: float, conv: np.ndarray = conv) -> float:
            return float(np.quantile(conv, p)) if conv.size else float("nan")

        acc = ok["accuracy_rad_max"].to_numpy(dtype=float)
        e0 = g["e0_norm_rad"].to_numpy(dtype=float)
        rows.append([name, len(g), int((g["status"] != "ok").sum()),
                     int(len(ok) - conv.size), q(0.5), q(0.95),
                     float(conv.max()) if conv.size else float("nan"),
                     float(np.median(acc)) if acc.size else float("nan"),
                     f"{e0.min():.3g}–{e0.max():.3g}" if e0.size else ""])
    return rows


def summary_table(df) -> str:
    """:func:`summary_rows` as a text table."""
    return tabulate(summary_rows(df), headers=_HEADERS, floatfmt=".4g")


def plot_convergence(df, path: str | Path, tol_rad: float | None = None) -> Path:
    """Histogram of the convergence time and scatter against ``|e(0)|``, per controller
    (converged runs; the others are counted in the legend). Written to ``path`` (PNG)."""
    from matplotlib.figure import Figure  # no pyplot: the caller's backend stays as it is

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_h, ax_s = fig.subplots(1, 2)
    times = df.loc[df["status"] == "ok", "convergence_time_s_max"].to_numpy(dtype=float)
    times = times[np.isfinite(times)]
    bins = np.histogram_bin_edges(times, bins=40) if times.size else 40
    for name, g in df.groupby("controller", sort=True):
        ok = g[g["status"] == "ok"]
        t = ok["convergence_time_s_max"].to_numpy(dtype=float)
        good = np.isfinite(t)
        lost = len(g) - int(good.sum())
        label = f"{name} ({int(good.sum())} runs" + (f", {lost} not converged/failed)"
                                                      if lost else ")")
        if good.any():
            ax_h.hist(t[good], bins=bins, alpha=0.6, label=label)
            ax_s.scatter(ok["e0_norm_rad"].to_numpy(dtype=float)[good], t[good], s=6,
                         alpha=0.6, label=label)
    tol = f" (|e_i| ≤ {tol_rad:g} rad)" if tol_rad else ""
    ax_h.set(xlabel=f"convergence time{tol}, max over joints (s)", ylabel="runs")
    ax_s.set(xlabel="initial error |e(0)| (rad)", ylabel="convergence time (s)")
    for ax in (ax_h, ax_s):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("Convergence time against initial error")
    out = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    atomic_write_bytes(out, buf.getvalue())
    return out
