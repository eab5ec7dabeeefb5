"""The fixed-step loop: the driver over its parts, ``N`` runs in lock-step
(:mod:`~fxst.loop.driver`: ``LoopParts``, ``run_loop``), the trajectory recorder
(:mod:`~fxst.loop.recorder`), failed columns and their kinds (:mod:`~fxst.loop.failures`) and a
run's wall-time limit (:mod:`~fxst.loop.timeout`). A batch of scenarios is built into its parts
by :mod:`fxst.engine`.

This package replaced the module ``fxst.loop``: its names are in :mod:`fxst.loop.driver`.
"""

from fxst.moved import moved_attribute


def __getattr__(name: str) -> object:
    moved_attribute(__name__, name)
