"""fxst: a reference benchmark for robust manipulator control.

Reproduces Xu, Zhang, Yin, Dai, *A Novel Fixed-Time Super-Twisting Control with I&I Disturbance
Observer for Uncertain Manipulators* (Sensors 2025) on Pinocchio models.

>>> from fxst import Scenario, simulate
>>> result = simulate(Scenario(controller="fixtc", duration_s=1.0))   # doctest: +SKIP
>>> result.metrics.accuracy_rad                                        # doctest: +SKIP

OpenMP threads sleep when idle: ``OMP_WAIT_POLICY=PASSIVE`` is set here (unless already set)
before anything loads Pinocchio's OpenMP runtime, and worker processes inherit it. Spinning
threads (``active``) made a sweep 5.8× slower beside one busy process on a 2-core machine;
passive ones cost a fair share (``benchmarks/bench_load.py``). Import fxst before pinocchio, or
set the variable yourself, for it to apply.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

from fxst.catalog import load_robot, load_urdf  # noqa: E402
from fxst.controllers import controller_names, get_controller, make_controller, register  # noqa: E402
from fxst.robot import Robot  # noqa: E402
from fxst.scenario import Scenario  # noqa: E402
from fxst.simulation import RunResult, Trajectory, simulate  # noqa: E402

try:
    __version__ = version("fxst")
except PackageNotFoundError:  # a source checkout that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["Scenario", "simulate", "RunResult", "Trajectory", "Robot", "load_robot", "load_urdf",
           "controller_names", "get_controller", "make_controller", "register", "__version__"]
