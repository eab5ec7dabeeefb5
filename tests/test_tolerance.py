"""The one rule for numbers from another machine (fxst.tolerance): exact, close, different."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fxst.tolerance import ERROR_FLOOR_RAD, RELATIVE, compare, relative_difference, rule


def test_rules_by_name():
    assert rule("convergence_time_s_j2") == rule("score_settling_time_s") == "time"
    assert rule("saturated_time_s_j1") == "time"
    assert rule("accuracy_rad_j1") == rule("q_final") == rule("rmse_norm_rad") == "error"
    assert rule("energy_N2m2s_j1") == rule("score_iae_norm_rad_s") == rule("cost") == "relative"


def test_sums_are_relative():
    e = 19280537.38269072
    assert compare("energy_N2m2s_j1", e, e) == "exact"
    assert compare("energy_N2m2s_j1", 19280537.388337705, e) == "close"  # 3e-10, measured
    assert compare("energy_N2m2s_j1", e * (1 + 2 * RELATIVE), e) == "different"
    assert compare("iae_norm_rad_s", 1e-12, 0.0) == "different"  # no floor on a sum


def test_errors_have_an_absolute_floor():
    # an accuracy at the 1e-9 rad noise floor, 3 % apart across machines (measured)
    assert compare("accuracy_rad_j1", 7.761117304383447e-10, 8.031929565888163e-10) == "close"
    assert compare("accuracy_rad_j1", 0.5 * ERROR_FLOOR_RAD, 0.0) == "close"
    assert compare("accuracy_rad_j1", 2e-7 + 1e-9, 1e-9) == "different"
    assert compare("max_abs_error_rad_j1", 0.5 * (1 + 0.5 * RELATIVE), 0.5) == "close"
    assert compare("max_abs_error_rad_j1", 0.5 * (1 + 3 * RELATIVE), 0.5) == "different"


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
    assert compare("q_final", [1.0, 2.0 + 1e-9], np.array([1.0, 2.0])) == "close"
    assert compare("q_final", [1.0, 2.1], [1.0, 2.0]) == "different"
    assert compare("q_final", [1.0], [1.0, 2.0]) == "different"


def test_relative_difference():
    assert relative_difference(1.01, 1.0) == pytest.approx(0.01)
    assert relative_difference(math.nan, None) == 0.0
    assert relative_difference(1e-9, 0.0) == math.inf
    assert relative_difference("a", "a") == 0.0 and relative_difference("a", "") == math.inf
