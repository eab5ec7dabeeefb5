"""Controllers behind one protocol, registered by name (``fixtc``, ``pid``, ``finitetc``)."""

from fxst.controllers.base import (
    Controller,
    ControllerBase,
    ControllerError,
    ControlOutput,
    controller_names,
    get_controller,
    make_controller,
    register,
)
from fxst.controllers.finitetc import FiniteTC, FiniteTCParams
from fxst.controllers.fixtc import FixTC, FixTCParams
from fxst.controllers.pid import PID, PIDParams

__all__ = ["Controller", "ControllerBase", "ControllerError", "ControlOutput", "controller_names",
           "get_controller", "make_controller", "register", "FixTC", "FixTCParams", "PID",
           "PIDParams", "FiniteTC", "FiniteTCParams"]
