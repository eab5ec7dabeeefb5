"""What a finished sweep prints and draws: a summary per combination of the axes that vary,
and convergence time against initial error (the fixed-time question: is the convergence time
bounded whatever ``e(0)``?)."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np
from tabulate import tabulate

from fxst.rundir import atomic_write_bytes

__all__ = ["summary_axes", "summary_rows", "summary_table", "failure_note", "plot_convergence"]

#: The run columns that are axes of a sweep (besides ``gain_<name>``), with their headers.
AXIS_HEADERS = {"robot": "robot", "controller": "controller", "dt_s": "dt (s)",
                "perturbation_scale": "perturbation ×", "disturbance_scale": "disturbance ×"}
_STATS = ["runs", "failed", "not converged", "conv. time median (s)", "conv. time p95 (s)",
          "conv. time max (s)", "accuracy median (rad)", "|e(0)| range (rad)"]


def summary_axes(df) -> list[str]:
    """The columns of ``df`` (the runs) that the summary groups by: ``controller`` always, and
    every other axis column (robot, dt, perturbation and disturbance scale, each gain) that
    takes more than one value in the sweep."""
    candidates = [*AXIS_HEADERS, *sorted(c for c in df.columns if c.startswith("gain_"))]
    return [c for c in candidates if c in df.columns
            and (c == "controller" or df[c].nunique(dropna=False) > 1)]


def _cell(value: Any) -> str:
    """An axis value as text: numbers as ``%g``, "–" for none (a gain of another controller)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, float | np.floating):
        return f"{value:g}"
    return str(value)


def summary_rows(df) -> list[list]:
    """One row per combination of :func:`summary_axes`: the axis values, counts,
    convergence-time quantiles (of the max over joints, converged runs only), median accuracy
    and the range of ``|e(0)|``."""
    axes = summary_axes(df)
    rows = []
    for key, g in df.groupby(axes, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        ok = g[g["status"] == "ok"]
        t = ok["convergence_time_s_max"].to_numpy(dtype=float)
        conv = t[np.isfinite(t)]

        def q(p: float, conv: np.ndarray = conv) -> float:
            return float(np.quantile(conv, p)) if conv.size else float("nan")

        acc = ok["accuracy_rad_max"].to_numpy(dtype=float)
        e0 = g["e0_norm_rad"].to_numpy(dtype=float)
        e0 = e0[np.isfinite(e0)]  # NaN for runs never computed (their worker died)
        rows.append([*(_cell(k) for k in key), len(g), int((g["status"] != "ok").sum()),
                     int(len(ok) - conv.size), q(0.5), q(0.95),
                     float(conv.max()) if conv.size else float("nan"),
                     float(np.median(acc)) if acc.size else float("nan"),
                     f"{e0.min():.3g}–{e0.max():.3g}" if e0.size else ""])
    return rows


def summary_table(df) -> str:
    """:func:`summary_rows` as a text table."""
    headers = [AXIS_HEADERS.get(c, c.removeprefix("gain_")) for c in summary_axes(df)]
    return tabulate(summary_rows(df), headers=[*headers, *_STATS], floatfmt=".4g")


def failure_note(df) -> str:
    """"" when every run is ok, else ``"N of M runs failed; see the status/failure columns"``
    with the most common reasons."""
    bad = df[df["status"] != "ok"] if len(df) else df
    if not len(bad):
        return ""
    reasons = bad["failure"].str.split(":").str[0].value_counts()
    top = "; ".join(f"{n}× {r}" for r, n in reasons.head(3).items())
    return (f"{len(bad)} of {len(df)} runs failed; see the status/failure columns of "
            f"runs.parquet ({top})")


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
