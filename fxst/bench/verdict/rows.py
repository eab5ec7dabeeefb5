"""The rows the verdict reads: one entry's rows (:func:`entry_rows`)."""

from __future__ import annotations

from fxst.bench.verdict.data import Entry

__all__ = ["entry_rows"]


def entry_rows(df, entry: Entry):  # (pandas.DataFrame, Entry) -> pandas.DataFrame
    """The rows of ``df`` of one entry: those of its folder (``source``), ``track`` and
    ``controller_spec``."""
    return df[(df["source"] == entry.source) & (df["track"] == entry.track)
              & (df["controller_spec"] == entry.spec)]
