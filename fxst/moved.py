"""Where each module of fxst's flat layout went when the modules became packages.

``import fxst.plant`` (an old path) still works: it gives the module at its new path,
``fxst.plants.plant``, with a ``DeprecationWarning`` naming it. Two old modules are now packages
(``fxst.loop``, ``fxst.bench.board``); a name asked of one of them that lived in the old module
fails with an ``AttributeError`` naming its new module (:func:`moved_attribute`).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType
from typing import NoReturn

__all__ = ["MOVED", "PACKAGES", "install", "moved_attribute"]

#: old module path → new module path
MOVED: dict[str, str] = {
    # the robot models
    "fxst.robot": "fxst.robots.robot",
    "fxst.catalog": "fxst.robots.catalog",
    "fxst.joint_limits": "fxst.robots.joint_limits",
    "fxst.dynamics": "fxst.robots.dynamics",
    "fxst.urdf_check": "fxst.robots.urdf_check",
    # the plant's parts
    "fxst.identified": "fxst.plants.identified",
    "fxst.integrator": "fxst.plants.integrator",
    "fxst.plant": "fxst.plants.plant",
    "fxst.mujoco_plant": "fxst.plants.mujoco_plant",
    "fxst.plant_urdf": "fxst.plants.plant_urdf",
    "fxst.actuator": "fxst.plants.actuator",
    "fxst.sensors": "fxst.plants.sensors",
    "fxst.payload": "fxst.plants.payload",
    "fxst.joint_friction": "fxst.plants.joint_friction",
    "fxst.perturbation": "fxst.plants.perturbation",
    "fxst.disturbance": "fxst.plants.disturbance",
    # the paper's building blocks
    "fxst.sliding": "fxst.blocks.sliding",
    "fxst.super_twisting": "fxst.blocks.super_twisting",
    "fxst.observer": "fxst.blocks.observer",
    # the loop's parts
    "fxst.recorder": "fxst.loop.recorder",
    "fxst.failures": "fxst.loop.failures",
    "fxst.timeout": "fxst.loop.timeout",
    # the measures
    "fxst.metrics": "fxst.measures.metrics",
    "fxst.running_metrics": "fxst.measures.running_metrics",
    "fxst.cost": "fxst.measures.cost",
    "fxst.tolerance": "fxst.measures.tolerance",
    # the bench: what is run, the runs, the verdict's statistics, the board drawn
    "fxst.bench.suite": "fxst.bench.tasks.suite",
    "fxst.bench.ladders": "fxst.bench.tasks.ladders",
    "fxst.bench.version": "fxst.bench.tasks.version",
    "fxst.bench.runner": "fxst.bench.runs.runner",
    "fxst.bench.store": "fxst.bench.runs.store",
    "fxst.bench.tuned": "fxst.bench.runs.tuned",
    "fxst.bench.replay": "fxst.bench.runs.replay",
    "fxst.bench.scores": "fxst.bench.verdict.scores",
    "fxst.bench.aggregate": "fxst.bench.verdict.aggregate",
    "fxst.bench.pairwise": "fxst.bench.verdict.pairwise",
    "fxst.bench.board_json": "fxst.bench.board.as_json",
    "fxst.bench.leaderboard": "fxst.bench.board.leaderboard",
    "fxst.bench.markup": "fxst.bench.board.markup",
    "fxst.bench.robustness": "fxst.bench.board.robustness",
    "fxst.bench.families_board": "fxst.bench.board.families",
}

#: an old module that is now a package → the modules that hold what it held
PACKAGES: dict[str, tuple[str, ...]] = {
    "fxst.loop": ("fxst.loop.driver",),
    "fxst.bench.board": ("fxst.bench.verdict.data", "fxst.bench.board.data"),
}


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old path of :data:`MOVED` and loads it as the module at its new path."""

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} is now {new}", DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module is the one at the new path, already run."""


def install() -> None:
    """Put the old paths' finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.append(_Alias())


def moved_attribute(package: str, name: str) -> NoReturn:
    """Raise the ``AttributeError`` of ``package.name``, naming ``name``'s new module if it is
    one that lived in the module ``package`` replaced (``PACKAGES``)."""
    for holder in PACKAGES.get(package, ()) if not name.startswith("__") else ():
        if hasattr(importlib.import_module(holder), name):
            raise AttributeError(f"{package}.{name} is now {holder}.{name}")
    raise AttributeError(f"module {package!r} has no attribute {name!r}")
