"""The one rule for numbers from another machine (fxst.measures.tolerance): exact, close,
different."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxst.measures.tolerance import RULES, bound, compare, relative_difference, rule


def test_rules_by_name():
    assert rule("convergence_time_s_j2") == rule("score_settling_time_s") == "time"
    assert rule("saturated_time_s_j1") == "time"
    assert rule("accuracy_rad_j1") == rule("rmse_norm_rad") == "error"
    assert rule("q_final") == "position" and rule("v_final") == "velocity"
    assert rule("energy_N2m2s_j1") == rule("score_total_variation_Nm") == "torque_integral"
    assert rule("score_iae_norm_rad_s") == rule("cost_tracking") == "error_integral"
    assert rule("cost") == rule("cost_effort") == "torque_integral"
    assert rule("peak_torque_Nm_j3") == "peak" and rule("something_else") == "relative"


def test_sums_are_relative_to_their_scale():
    e = 19280537.38269072
    assert compare("energy_N2m2s_j1", e, e) == "exact"
    assert compare("energy_N2m2s_j1", 19280537.388337705, e) == "close"  # 3e-10, measured
    rtol = RULES["torque_integral"][1]
    assert compare("energy_N2m2s_j1", e * (1 + 2 * rtol), e) == "different"
    # a small joint's energy is judged against the run's total (its chattering share)
    assert compare("energy_N2m2s_j5", 7.76, 7.56) == "different"
    assert compare("energy_N2m2s_j5", 7.76, 7.56, scale=155885.0) == "close"
    assert compare("energy_N2m2s", [7.66, 98556.0], [7.56, 98720.0]) == "close"
    assert compare("iae_norm_rad_s", 1e-12, 0.0) == "different"  # no floor on an integral
    assert bound("iae_norm_rad_s", 2.0) == pytest.approx(2e-5)


def test_errors_have_an_absolute_floor():
    # an accuracy at the 1e-9 rad noise floor, 3 % apart across machines (measured)
    assert compare("accuracy_rad_j1", 7.761117304383447e-10, 8.031929565888163e-10) == "close"
    atol, rtol = RULES["error"]
    assert compare("accuracy_rad_j1", 0.5 * atol, 0.0) == "close"
    assert compare("accuracy_rad_j1", 2 * atol + 1e-9, 1e-9) == "different"
    assert compare("max_abs_error_rad_j1", 0.5 * (1 + 0.5 * rtol), 0.5) == "close"
    assert compare("max_abs_error_rad_j1", 0.5 * (1 + 3 * rtol), 0.5) == "different"


def test_times_within_two_control_periods():
    assert compare("convergence_time_s_j1", 0.4502, 0.4500, control_period_s=1e-4) == "close"
    assert compare("convergence_time_s_j1", 0.4503, 0.4500, control_period_s=1e-4) == "different"
    assert compare("convergence_time_s_j1", math.nan, 0.45, control_period_s=1e-4) == "different"
    assert compare("convergence_time_s_j1", math.nan, None, control_period_s=1e-4) == "exact"
    with pytest.raises(ValueError, match="control period"):
        compare("convergence_time_s_j1", 0.4502, 0.45)


def test_failures_equal_and_sequences_worst():
    assert compare("failure", "", "") == "exact"
    assert compare("failure", "diverged at t=0.1 s", "") == "different"
    assert compare("q_final", [1.0, 2.0 + 1e-7], np.array([1.0, 2.0])) == "close"
    assert compare("q_final", [1.0, 2.1], [1.0, 2.0]) == "different"
    assert compare("q_final", [1.0], [1.0, 2.0]) == "different"


def test_relative_difference():
    assert relative_difference(1.01, 1.0) == pytest.approx(0.01)
    assert relative_difference(math.nan, None) == 0.0
    assert relative_difference(1e-9, 0.0) == math.inf
    assert relative_difference("a", "a") == 0.0 and relative_difference("a", "") == math.inf
