"""One key of a suite's TOML table, checked: the reader the suite (:mod:`fxst.bench.tasks.suite`)
and its ladders (:mod:`fxst.bench.tasks.ladders`) share, each raising its own error class."""

from __future__ import annotations

from typing import Any

from fxst.errors import FxstError

__all__ = ["table_value"]


def table_value(table: dict, key: str, typ: type | tuple[type, ...], where: str,
                default: Any = ..., *, error: type[FxstError] = FxstError) -> Any:
    """``table[key]`` checked to be a ``typ`` (an int is read as a float where ``typ`` is
    float; a bool is never an int or a float), else ``default`` when the key is absent.

    Args:
        where: the table as the message names it (``"[suite]"``, ``"[[robots]] ur5"``).
        default: the value of an absent key (``...``: the key is required).
        error: the class of the one-line error raised.
    Raises:
        error: a required key that is missing, or a value of another type.
    """
    if key not in table:
        if default is ...:
            raise error(f"suite {where}: missing key {key!r}")
        return default
    val = table[key]
    if typ is float and isinstance(val, int) and not isinstance(val, bool):
        val = float(val)
    if not isinstance(val, typ) or (isinstance(val, bool) and typ is not bool):
        name = typ.__name__ if isinstance(typ, type) else "/".join(t.__name__ for t in typ)
        raise error(f"suite {where}: {key} = {val!r} must be a {name}")
    return val
