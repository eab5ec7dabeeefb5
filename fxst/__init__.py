"""fxst: a reference benchmark for robust manipulator control.

Reproduces Xu, Zhang, Yin, Dai, *A Novel Fixed-Time Super-Twisting Control with I&I Disturbance
Observer for Uncertain Manipulators* (Sensors 2025) on Pinocchio models.

>>> from fxst import Scenario, simulate
>>> result = simulate(Scenario(controller="fixtc", duration_s=1.0))   # doctest: +SKIP
>>> result.metrics.accuracy_rad                                        # doctest: +SKIP

A batch's OpenMP threads are the cores not busy with other work when it starts
(:mod:`fxst.threads`), so a busy machine costs a fair share, not a multiple.
"""

from importlib.metadata import PackageNotFoundError, version

from fxst import moved
from fxst.controllers import controller_names, get_controller, make_controller, register
from fxst.robots.catalog import load_robot, load_urdf
from fxst.robots.robot import Robot
from fxst.scenario import Scenario
from fxst.simulation import RunResult, Trajectory, simulate

moved.install()  # the old module paths of the flat layout (fxst.plant, …) keep working

try:
    __version__ = version("fxst")
except PackageNotFoundError:  # a source checkout that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["Scenario", "simulate", "RunResult", "Trajectory", "Robot", "load_robot", "load_urdf",
           "controller_names", "get_controller", "make_controller", "register", "__version__"]
