"""The plants study: the paper's controllers and the baselines when the plant is not the model.

On the paper's arm and a UR5, each controller (FixTC, PID, FiniteTC and the baselines STSMC, CTC,
NTSMC) runs the robot's default scenario with one plant part at a time (``docs/plants.md``):
joint friction (the URDF's, or where the URDF has none :data:`STUDY_FRICTION`, ×1, ×2, ×5), a
payload at the end-effector (0.5, 1, 2 kg), an actuator delay (1–3 control ticks), an actuator
lag (200, 50, 20 Hz), and MuJoCo as the plant (its forward dynamics under the loop's RK4, and
its own integrator with the friction as exact Coulomb friction). The numbers: accuracy (max over
joints of the final-window max ``|e|``, rad) and convergence time (max over joints, s), in one
table (:func:`plants_table_md`) and one figure (:func:`plants_figure`).

:func:`plants_study` runs it (parallel processes, :func:`fxst.reproduce.runs.run_many`) and
returns the JSON-ready numbers; :func:`plants_section` is its ``REPORT.md`` section.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fxst.plants.payload import Payload
from fxst.reproduce.figures import save
from fxst.reproduce.runs import run_many
from fxst.robots.catalog import load_robot
from fxst.scenario import Scenario

__all__ = ["STUDY_FRICTION", "CONTROLLERS", "ROBOTS", "plant_cases", "plants_study",
           "plants_table_md", "plants_figure", "plants_section"]

#: the friction of the study on an arm whose URDF has none: b = 1 N·m·s/rad, f_c = 1 N·m per
#: joint (the order of xarm7's, z1's and talos' URDF values)
STUDY_FRICTION = "1,1"
#: the paper's three controllers, then the baselines
CONTROLLERS = ("fixtc", "pid", "finitetc", "stsmc", "ctc", "ntsmc")
ROBOTS = ("two_link", "ur5")


def plant_cases(robot: str, *, quick: bool = False) -> dict[str, dict[str, Any]]:
    """The study's cases for ``robot``: name → :class:`fxst.scenario.Scenario` changes
    (``quick``: one case per part)."""
    model = load_robot(robot).model
    has_urdf = bool(np.any(model.damping) or np.any(model.friction))
    base = "urdf" if has_urdf else STUDY_FRICTION
    cases: dict[str, dict[str, Any]] = {"nominal plant": {}}
    for k in ((1,) if quick else (1, 2, 5)):
        spec = base if k == 1 else f"{base}*{k}"
        cases[f"friction {spec}"] = {"friction": spec}
    for kg in ((1.0,) if quick else (0.5, 1.0, 2.0)):
        cases[f"payload {kg:g} kg"] = {"payload": Payload(kg)}
    for ticks in ((2,) if quick else (1, 2, 3)):
        cases[f"delay {ticks} tick{'s' if ticks > 1 else ''}"] = {"actuator_delay_ticks": ticks}
    for hz in ((50.0,) if quick else (200.0, 50.0, 20.0)):
        cases[f"lag {hz:g} Hz"] = {"actuator_bandwidth_hz": hz}
    cases["MuJoCo (RK4)"] = {"plant": "mujoco"}
    if not quick:
        cases[f"MuJoCo native, friction {base}"] = {"plant": "mujoco-native", "friction": base}
    return cases


def _worst(values: Sequence[float]) -> float | None:
    """The max over joints, None (JSON null) when undefined."""
    vals = [float(v) for v in values]
    if any(math.isnan(v) for v in vals):
        return None
    return max(vals)


def plants_study(*, robots: Sequence[str] = ROBOTS, controllers: Sequence[str] = CONTROLLERS,
                 duration_s: float = 2.0, quick: bool = False, workers: int | None = None,
                 progress: bool = False) -> dict[str, Any]:
    """Run every (robot, case, controller) once; the numbers, JSON-ready:
    ``{"duration_s", "controllers", "robots": {robot: {case: {controller: {ok, failure,
    accuracy_rad, convergence_time_s, peak_torque_Nm}}}}}`` (max over joints; inf: never
    converged; None: the run failed)."""
    plan: list[tuple[str, str, str]] = []
    scenarios: list[Scenario] = []
    for robot in robots:
        for case, changes in plant_cases(robot, quick=quick).items():
            for c in controllers:
                plan.append((robot, case, c))
                scenarios.append(Scenario(robot=robot, controller=c, duration_s=duration_s,
                                          **changes))
    results = run_many(scenarios, workers, "plants", progress)
    out: dict[str, Any] = {"duration_s": duration_s, "controllers": list(controllers),
                           "robots": {}}
    for (robot, case, c), r in zip(plan, results, strict=True):
        m = r.metrics
        cell = {"ok": r.ok, "failure": r.trajectory.failure,
                "accuracy_rad": _worst(m.accuracy_rad),
                "convergence_time_s": _worst(m.convergence_time_s),
                "peak_torque_Nm": _worst(m.peak_torque_Nm)}
        out["robots"].setdefault(robot, {}).setdefault(case, {})[c] = cell
    return out


def _cell(d: dict) -> str:
    if not d["ok"]:
        return "failed"
    acc, conv = d["accuracy_rad"], d["convergence_time_s"]
    conv_text = "—" if conv is None or conv == math.inf else f"{conv:.2f} s"
    return f"{acc:.1e} · {conv_text}"


def plants_table_md(numbers: dict[str, Any]) -> str:
    """One Markdown table: a row per (robot, case), a column per controller, each cell
    ``accuracy (rad) · convergence time`` (``—``: did not converge to the tolerance)."""
    ctrls = numbers["controllers"]
    lines = ["| robot | plant | " + " | ".join(ctrls) + " |",
             "|---|---|" + "---|" * len(ctrls)]
    for robot, cases in numbers["robots"].items():
        for case, row in cases.items():
            lines.append(f"| {robot} | {case} | " + " | ".join(_cell(row[c]) for c in ctrls)
                         + " |")
    return "\n".join(lines)


def plants_figure(numbers: dict[str, Any], path: Path) -> Path:
    """Accuracy (top) and convergence time (bottom) per case, a column per robot, a marker
    per controller (failed runs and runs that never converged are left out)."""
    import matplotlib.pyplot as plt

    robots = list(numbers["robots"])
    fig, axes = plt.subplots(2, len(robots), figsize=(7.0 * len(robots), 9.5), squeeze=False)
    markers = "osD^vP*X"
    for j, robot in enumerate(robots):
        cases = list(numbers["robots"][robot])
        x = np.arange(len(cases))
        for i, c in enumerate(numbers["controllers"]):
            for row, key in ((0, "accuracy_rad"), (1, "convergence_time_s")):
                y = [numbers["robots"][robot][case][c][key] for case in cases]
                y = [v if v is not None and math.isfinite(v) and v > 0 else np.nan for v in y]
                axes[row, j].plot(x + 0.06 * (i - 2.5), y, markers[i % len(markers)],
                                  label=c, ms=5)
        for row, label in ((0, "accuracy, max |e| (rad)"), (1, "convergence time (s)")):
            ax = axes[row, j]
            ax.set_yscale("log")
            ax.set_xticks(x, cases, rotation=60, ha="right", fontsize=7)
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
        axes[0, j].set_title(robot)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.subplots_adjust(bottom=0.2, hspace=0.75)
    fig.suptitle(f"Plants that are not the controller's model ({numbers['duration_s']:g}-s runs)")
    return save(fig, path)


def plants_section(numbers: dict[str, Any], figure: str | None = "plants.png") -> list[str]:
    """The ``REPORT.md`` section of the study (lines)."""
    out = ["## Plants that are not the model", "",
           "Each controller on the robot's default scenario with one plant part the nominal "
           "model does not know (docs/plants.md): joint friction (the URDF's, or "
           f"`{STUDY_FRICTION}` — b = 1 N·m·s/rad, f_c = 1 N·m — where the URDF has none), a "
           "payload at the end-effector, an actuator delay and lag, and MuJoCo as the plant. "
           "Cells: accuracy (rad, max over joints) · convergence time (s; — never within the "
           "tolerance).", ""]
    if figure:
        out += [f"![plants]({figure})", ""]
    out += [plants_table_md(numbers), ""]
    return out
