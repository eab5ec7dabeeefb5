"""What the paper reports (Xu et al., Sensors 2025): Table 3 and the numbers in its text.

These are the paper's published values, kept to be printed *beside* ours — never used to
compute or tune anything.
"""

from __future__ import annotations

__all__ = ["TABLE3", "PEAK_TORQUE_NM", "INITIAL_STATES", "CONTROLLERS", "FIGURES"]

#: Table 3: convergence time (s), tracking accuracy (rad), total energy ∫u² (N²·m²·s),
#: per joint. The paper defines none of the three.
TABLE3: dict[str, dict[str, tuple[float, float]]] = {
    "fixtc": {"convergence_time_s": (0.42, 0.40), "accuracy_rad": (2e-10, 2e-9),
              "energy_N2m2s": (3.3792e4, 0.3258e4)},
    "pid": {"convergence_time_s": (0.44, 0.55), "accuracy_rad": (4e-2, 1e-3),
            "energy_N2m2s": (3.9479e4, 0.2944e4)},
    "finitetc": {"convergence_time_s": (0.55, 0.43), "accuracy_rad": (2e-7, 2e-5),
                 "energy_N2m2s": (3.9005e4, 0.3322e4)},
}

#: Section 5.2: "u1 attaining 584 Nm ... u2 ... a maximum value of 50 Nm" (FixTC).
PEAK_TORQUE_NM = (584.0, 50.0)

#: Section 5.3: the initial angles of Figures 11–13 (initial velocity [0.1, 0.1] rad/s).
INITIAL_STATES = ((0.5, 2.5), (-1.5, -2.5), (1.5, 0.2))

#: Display names of the paper's controllers.
CONTROLLERS = {"fixtc": "FixTC", "pid": "PID", "finitetc": "FiniteTC"}

#: The paper's figures 2–13: file name and caption.
FIGURES = {
    2: ("fig02_surface.png", "Trajectory tracking error on S = 0 for different initial values"),
    3: ("fig03_tracking.png", "Angle tracking performance (FixTC)"),
    4: ("fig04_error.png", "Angle tracking error (FixTC)"),
    5: ("fig05_sliding.png", "Sliding mode surface (FixTC)"),
    6: ("fig06_control_fixtc.png", "Control input (FixTC)"),
    7: ("fig07_tracking_compare.png", "Angle tracking: FixTC, PID, FiniteTC"),
    8: ("fig08_error_compare.png", "Angle tracking error: FixTC, PID, FiniteTC"),
    9: ("fig09_sliding_compare.png", "Sliding mode surface: FiniteTC and FixTC"),
    10: ("fig10_control_compare.png", "Control input: FixTC, PID, FiniteTC"),
    11: ("fig11_error_initial.png", "Angle tracking error for three initial states: "
         "(a) FixTC, (b) FiniteTC"),
    12: ("fig12_sliding_initial.png", "Sliding mode surface for three initial states: "
         "(a) FixTC, (b) FiniteTC"),
    13: ("fig13_control.png", "Control input for three initial states: (a) FixTC, "
         "(b) FiniteTC"),
}
