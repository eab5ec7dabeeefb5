"""Controllers behind one protocol, registered by name.

Layers (no import cycle): :mod:`~fxst.controllers.protocol` (the protocol, ``ControlOutput``)
and :mod:`~fxst.controllers.params` (gains, their parsing and search ranges) are leaves;
:mod:`~fxst.controllers.plugins` loads specs; :mod:`~fxst.controllers.registry` sits above it;
:mod:`~fxst.controllers.base` (``ControllerBase``) above all three; the controllers above that.

The paper's ``fixtc``, ``pid``, ``finitetc``; the baselines ``stsmc``, ``ctc``, ``ntsmc``; the
bench's 0-point reference ``pd_gravity``; the FixTC ablation presets
(:mod:`fxst.controllers.presets`); per-column gains (:mod:`fxst.controllers.columns`); and
plug-ins from outside fxst (:mod:`fxst.controllers.plugins`).
"""

from fxst.controllers.base import ControllerBase
from fxst.controllers.ctc import CTC, CTCParams
from fxst.controllers.finitetc import FiniteTC, FiniteTCParams
from fxst.controllers.fixtc import FixTC, FixTCParams
from fxst.controllers.ntsmc import NTSMC, NTSMCParams
from fxst.controllers.params import (
    Gain,
    GainRange,
    NoParams,
    check_positive,
    default_params,
    gain_range,
    gain_ranges,
    params_to_dict,
    set_params,
    tunable,
)
from fxst.controllers.pd_gravity import PDGravity, PDGravityParams
from fxst.controllers.pid import PID, PIDParams
from fxst.controllers.presets import PRESETS, preset
from fxst.controllers.protocol import Controller, ControlOutput
from fxst.controllers.registry import controller_names, get_controller, make_controller, register
from fxst.controllers.stsmc import STSMC, STSMCParams
from fxst.errors import ControllerError

__all__ = ["Controller", "ControllerBase", "ControllerError", "ControlOutput", "controller_names",
           "get_controller", "make_controller", "register", "NoParams", "default_params",
           "set_params", "params_to_dict", "check_positive", "Gain", "GainRange", "gain_range",
           "gain_ranges", "tunable",
           "FixTC", "FixTCParams", "PID", "PIDParams", "FiniteTC", "FiniteTCParams", "STSMC",
           "STSMCParams", "CTC", "CTCParams", "NTSMC", "NTSMCParams", "PDGravity",
           "PDGravityParams", "PRESETS", "preset"]
