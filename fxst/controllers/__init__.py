"""Controllers behind one protocol, registered by name.

The paper's ``fixtc``, ``pid``, ``finitetc``; the baselines ``stsmc``, ``ctc``, ``ntsmc``; the
FixTC ablation presets (:mod:`fxst.controllers.presets`); and plug-ins from outside fxst
(:mod:`fxst.controllers.plugins`).
"""

from fxst.controllers.base import (
    Controller,
    ControllerBase,
    ControllerError,
    ControlOutput,
    NoParams,
    controller_names,
    default_params,
    get_controller,
    make_controller,
    register,
)
from fxst.controllers.ctc import CTC, CTCParams
from fxst.controllers.finitetc import FiniteTC, FiniteTCParams
from fxst.controllers.fixtc import FixTC, FixTCParams
from fxst.controllers.ntsmc import NTSMC, NTSMCParams
from fxst.controllers.pid import PID, PIDParams
from fxst.controllers.presets import PRESETS, preset
from fxst.controllers.stsmc import STSMC, STSMCParams

__all__ = ["Controller", "ControllerBase", "ControllerError", "ControlOutput", "controller_names",
           "get_controller", "make_controller", "register", "NoParams", "default_params",
           "FixTC", "FixTCParams", "PID", "PIDParams", "FiniteTC", "FiniteTCParams", "STSMC",
           "STSMCParams", "CTC", "CTCParams", "NTSMC", "NTSMCParams", "PRESETS", "preset"]
