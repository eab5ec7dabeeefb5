"""Shared fixtures: the paper's arm and its scenario runs (computed once per session)."""

from __future__ import annotations

import pytest

from fxst import Scenario, load_robot, simulate


@pytest.fixture(scope="session")
def two_link():
    """The Table 1 arm."""
    return load_robot("two_link")


@pytest.fixture(scope="session")
def paper_runs(two_link):
    """The section 5.1 scenario (5 s, dt = 1e-4) with each of the paper's controllers."""
    return {c: simulate(Scenario(controller=c), two_link) for c in ("fixtc", "pid", "finitetc")}
