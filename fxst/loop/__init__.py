"""The fixed-step loop and its parts: the driver, ``N`` runs in lock-step
(:mod:`~fxst.loop.driver`), a batch of scenarios on one engine path (:mod:`~fxst.loop.engine`),
the clock (:mod:`~fxst.loop.clock`), RK4 with zero-order hold (:mod:`~fxst.loop.integrator`),
the trajectory recorder (:mod:`~fxst.loop.recorder`), failed columns and their kinds
(:mod:`~fxst.loop.failures`), a run's wall-time limit (:mod:`~fxst.loop.timeout`) and a batch's
OpenMP threads (:mod:`~fxst.loop.threads`).

This package replaced the module ``fxst.loop``: its names are in :mod:`fxst.loop.driver`.
"""

from fxst.moved import moved_attribute


def __getattr__(name: str) -> object:
    moved_attribute(__name__, name)
