"""Table 3 beside the paper's values: ``table3.csv`` and ``table3.md``."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from pathlib import Path

from tabulate import tabulate

from fxst.reproduce.paper import CONTROLLERS, TABLE3
from fxst.rundir import atomic_write_text
from fxst.simulation import RunResult

__all__ = ["table3_rows", "write_table3", "COLUMNS"]

METRICS = (("convergence_time_s", "convergence time (s)"), ("accuracy_rad", "accuracy (rad)"),
           ("energy_N2m2s", "energy ∫u² dt (N²·m²·s)"))
COLUMNS = ["controller"] + [f"{m}_{side}_j{j}" for m, _ in METRICS for j in (1, 2)
                            for side in ("ours", "paper")]


def table3_rows(runs: Mapping[str, RunResult]) -> list[dict[str, object]]:
    """One row per controller: ours and the paper's value for each metric and joint."""
    rows = []
    for name in ("fixtc", "pid", "finitetc"):
        m = runs[name].metrics
        row: dict[str, object] = {"controller": CONTROLLERS[name]}
        for key, _ in METRICS:
            ours = getattr(m, key)
            for j in (1, 2):
                row[f"{key}_ours_j{j}"] = ours[j - 1]
                row[f"{key}_paper_j{j}"] = TABLE3[name][key][j - 1]
        rows.append(row)
    return rows


def caption(tol: float, window: float) -> str:
    """The definitions of the three metrics (the paper gives none)."""
    return (f"Convergence time: the last time |e_i| > {tol:g} rad (inf: still above at the end). "
            f"Accuracy: max |e_i| over the final {window:.0%} of the run. Energy: ∫ u_i² dt "
            "over the whole run (trapezoidal rule), u the control torque without the "
            "disturbance. 'paper' columns: Table 3 of Xu et al. (2025), whose definitions are "
            "not stated.")


def write_table3(runs: Mapping[str, RunResult], out: Path) -> tuple[Path, Path]:
    """Write ``table3.csv`` (a comment line with the definitions, then the header) and
    ``table3.md``."""
    rows = table3_rows(runs)
    m = runs["fixtc"].metrics
    cap = caption(m.convergence_tol_rad, m.accuracy_window_fraction)
    buf = io.StringIO()
    buf.write(f"# {cap}\n")
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    # inf (not converged by the end of the run) is written as 'inf'; the caption says so
    csv_path = out / "table3.csv"
    atomic_write_text(csv_path, buf.getvalue())
    md_path = out / "table3.md"
    atomic_write_text(md_path, table3_markdown(rows, cap) + "\n")
    return csv_path, md_path


def _cell(x: object) -> str:
    """A table cell: 3 significant digits; inf/None (not converged by the end) as '> end'."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "> end"
    return f"{x:.3g}"


def table3_markdown(rows: list[dict[str, object]], cap: str) -> str:
    """Table 3 as a Markdown table, ours beside the paper's, with its caption."""
    headers = ["controller"]
    for _, label in METRICS:
        for j in (1, 2):
            headers += [f"{label} e{j} / u{j}: ours", "paper"]
    body = []
    for r in rows:
        line = [r["controller"]]
        for key, _ in METRICS:
            for j in (1, 2):
                line += [_cell(r[f"{key}_ours_j{j}"]), _cell(r[f"{key}_paper_j{j}"])]
        body.append(line)
    table = tabulate(body, headers=headers, tablefmt="github")
    return f"**Table 3, reproduced.** {cap}\n\n{table}"
