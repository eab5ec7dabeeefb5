"""``ControllerBase``: the convenience base class of controllers with gains.

The protocol and :class:`ControlOutput` are in :mod:`fxst.controllers.protocol`, the gains'
parsing and ranges in :mod:`fxst.controllers.params`, the registry in
:mod:`fxst.controllers.registry`; their names are re-exported here (and from
:mod:`fxst.controllers`) for the code that imports them from ``fxst.controllers.base``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from fxst.controllers.params import (
    NoParams,
    default_params,
    params_to_dict,
    set_params,
)
from fxst.controllers.protocol import Controller, ControlOutput
from fxst.controllers.registry import controller_names, get_controller, make_controller, register
from fxst.errors import ControllerError
from fxst.robots.dynamics import Dynamics

__all__ = ["ControlOutput", "Controller", "ControllerBase", "ControllerError", "register",
           "get_controller", "controller_names", "make_controller", "NoParams", "default_params",
           "set_params", "params_to_dict"]


class ControllerBase:
    """Convenience base: a frozen ``Params`` dataclass of gains and options, and per-joint gains.

    Subclasses set ``name`` and ``Params``; numeric gains may be a scalar or one value per joint
    (a tuple), and :meth:`gain` turns them into ``(nv, 1)`` arrays that broadcast over columns.
    A gain may also be one value per column, a 2-D array ``(1, N)`` or ``(nv, N)``
    (:mod:`fxst.controllers.columns`: several gain sets in one batch); :meth:`gain` gives it
    as ``(nv, N)``.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    #: the controller reads every searchable gain through :meth:`gain`, so its gains may be
    #: given per column (:mod:`fxst.controllers.columns`); a subclass that does sets it True
    column_gains: ClassVar[bool] = False
    #: the nominal model, set by the subclass's ``reset`` (before any ``law``)
    nominal: Dynamics
    #: ``(nv,)`` the torque limits (N·m, ``inf`` for a joint without one) the loop gives the
    #: controller before ``reset`` (its ``derivative`` gets its command clipped at them); None
    #: when the run does not saturate (:mod:`fxst.controllers.protocol`)
    effort_limit_Nm: np.ndarray | None = None

    def __init__(self, params: Any = None, **overrides: Any) -> None:
        base = params if params is not None else self.Params()
        self.params = set_params(base, overrides) if overrides else base

    def gain(self, name: str, nv: int) -> np.ndarray:
        """Gain ``name`` as a ``(nv, 1)`` array (scalar repeated, or one value per joint), or
        ``(nv, N)`` for a gain given per column (a 2-D ``(1, N)`` or ``(nv, N)`` array)."""
        raw = getattr(self.params, name)
        if isinstance(raw, np.ndarray) and raw.ndim == 2:  # per column
            if raw.shape[0] not in (1, nv):
                raise ControllerError(f"gain {name} per column has shape {raw.shape}; the "
                                      f"robot has {nv} joints (give (1, N) or ({nv}, N))")
            return np.array(np.broadcast_to(raw.astype(float), (nv, raw.shape[1])))
        value = np.atleast_1d(np.asarray(raw, dtype=float))
        if value.size == 1:
            return np.full((nv, 1), float(value[0]))
        if value.size != nv:
            raise ControllerError(f"gain {name}={getattr(self.params, name)!r} has {value.size} "
                                  f"values; the robot has {nv} joints (give 1 or {nv})")
        return value.reshape(nv, 1)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"
