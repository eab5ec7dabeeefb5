"""Gains per column: ``K`` gain sets of one controller as one ``Params`` whose differing gains
are ``(nv, N)`` arrays, so ``K`` trials of a study step as one batch (the tuned track,
:mod:`fxst.bench.runs.tuned`).

Column ``j`` of such a gain holds the value of the gain set that owns column ``j``; a
controller reads it through :meth:`fxst.controllers.base.ControllerBase.gain`, which gives
``(nv, N)`` instead of ``(nv, 1)``, and every law is elementwise in its gains, so each column
computes what it computes in a batch of its own set (tested bit for bit). Only a controller
that reads every searchable gain through ``gain`` can take gains per column: it says so with
the class attribute ``column_gains = True`` (every built-in does; a plug-in may). Only gains
with a declared range may differ between the sets; every other field must be equal.

A law that raises on some columns is called again on subsets of the columns
(:mod:`fxst.controllers.protocol`), where per-column gains no longer line up: a caller that
needs each set's own numbers reruns such a batch set by set (:mod:`fxst.bench.runs.tuned` does).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from fxst.controllers.params import gain_ranges
from fxst.errors import ControllerError

__all__ = ["supports_column_gains", "column_params"]


def supports_column_gains(cls: type) -> bool:
    """True when controller class ``cls`` takes gains per column (``column_gains = True``)."""
    return bool(getattr(cls, "column_gains", False))


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and bool(np.array_equal(np.asarray(a), np.asarray(b)))


def column_params(cls: type, params: Sequence[Any], columns: Sequence[int], nv: int) -> Any:
    """One ``Params`` of controller class ``cls`` for a batch of several gain sets.

    Args:
        cls: the controller class (its declared ranges say which fields may differ).
        params: ``K`` ``Params`` instances of ``cls`` (each one a set the controller accepts).
        columns: ``K`` column counts ``n_k >= 1``: set ``k`` owns the next ``n_k`` columns.
        nv: the robot's joints.

    Returns:
        ``params[0]`` with every gain that differs between the sets an ``(nv, N)`` array
        (``N = Σ n_k``), column ``j`` the value of the set that owns it (a scalar repeated over
        the joints, or the set's per-joint values).

    Raises:
        ControllerError: no set, sets of another class, a count < 1, or a field without a
            declared range that differs between the sets.
    """
    if not params or len(params) != len(columns) or min(columns) < 1:
        raise ControllerError(f"column_params needs K >= 1 gain sets and K counts >= 1; got "
                              f"{len(params)} sets, counts {list(columns)}")
    kind = type(params[0])
    if any(type(p) is not kind for p in params):
        raise ControllerError("column_params: the gain sets are not of one Params class")
    searchable = set(gain_ranges(cls))
    changes: dict[str, np.ndarray] = {}
    for f in dataclasses.fields(kind):
        values = [getattr(p, f.name) for p in params]
        if all(_same(v, values[0]) for v in values[1:]):
            continue
        if f.name not in searchable:
            raise ControllerError(f"column_params: {f.name} differs between the gain sets but "
                                  "declares no search range (only searched gains may differ)")
        blocks = []
        for v, n in zip(values, columns, strict=True):
            a = np.atleast_1d(np.asarray(v, dtype=float)).reshape(-1, 1)
            if a.shape[0] not in (1, nv):
                raise ControllerError(f"gain {f.name}={v!r} has {a.shape[0]} values; the robot "
                                      f"has {nv} joints (give 1 or {nv})")
            blocks.append(np.broadcast_to(a, (nv, n)))
        changes[f.name] = np.concatenate(blocks, axis=1)
    return dataclasses.replace(params[0], **changes) if changes else params[0]
