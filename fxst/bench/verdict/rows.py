"""The rows the verdict reads: the runs of one or more bench folders (:func:`load_results`),
with the columns of rows written before them filled in (:func:`board_rows`), and one entry's
rows (:func:`entry_rows`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from fxst.bench.runs.store import read_bench_folders
from fxst.bench.tasks.suite import BenchError
from fxst.bench.verdict.data import Entry

__all__ = ["load_results", "board_rows", "entry_rows"]


def load_results(dirs: Sequence[str | Path], *, stream: TextIO | None = None
                 ):  # -> tuple[pandas.DataFrame, dict]
    """The rows of every folder, concatenated with a ``source`` column (the folder), and the
    first folder's ``bench.json``. A controller (and track) present in several folders is
    taken from the first. Folders of another suite hash or mode are refused, and other
    library versions warned about on ``stream`` (:func:`fxst.bench.runs.store.read_bench_folders`);
    folders of other task sets are refused too (BenchError naming both)."""
    import pandas as pd

    rows, metas = read_bench_folders(dirs, stream=stream)
    first_dir, first = str(dirs[0]), metas[0]
    for d, m in zip(map(str, dirs[1:]), metas[1:], strict=True):
        if m.get("tasks") != first.get("tasks"):
            only = sorted(set(m.get("tasks", [])) ^ set(first.get("tasks", [])))
            raise BenchError(f"{d!r} and {first_dir!r} ran different tasks of the same suite "
                             f"({', '.join(only[:4])}{' ...' if len(only) > 4 else ''} in one "
                             "only: --task, or a condition this fxst skipped); their suite "
                             "scores cannot be ranked together")
    frames: list = []
    seen: set[tuple[str, str]] = set()
    for d in map(str, dirs):
        df = rows[rows["source"] == d]
        if not len(df):
            continue
        df = board_rows(df)
        pairs = list(zip(df["controller_spec"], df["track"], strict=True))
        dup = np.array([k in seen for k in pairs], dtype=bool)
        df = df[~dup].copy()
        seen |= set(pairs)
        df["source"] = d
        frames.append(df)
    if not frames:
        raise BenchError(f"no finished runs in {', '.join(map(str, dirs))}")
    return pd.concat(frames, ignore_index=True), first


def board_rows(df):  # (pandas.DataFrame) -> pandas.DataFrame
    """The rows with the columns the board reads, defaults filled in for rows written before
    them: ``source`` "", ``track`` "default", ``plant_draw`` 0, ``kind_of_task`` from
    ``scored`` ("scored"/"margin"), ``cost_tracking``/``cost_effort`` NaN, ``converged``
    (succeeded and settled)."""
    df = df.copy()
    defaults: dict[str, Any] = {"source": "", "track": "default", "plant_draw": 0,
                                "cost_tracking": math.nan, "cost_effort": math.nan,
                                "score_total_variation_Nm": math.nan, "failure_kind": ""}
    for col, val in defaults.items():
        if col not in df.columns:
            df[col] = val
    if "kind_of_task" not in df.columns:
        df["kind_of_task"] = np.where(df["scored"].astype(bool), "scored", "margin")
    if "converged" not in df.columns:
        df["converged"] = (df["status"] == "ok") & np.isfinite(
            df.get("score_settling_time_s", math.nan))
    df["failure_kind"] = df["failure_kind"].fillna("").astype(str)
    df["plant_draw"] = df["plant_draw"].fillna(0).astype(np.int64)
    df["track"] = df["track"].fillna("default").astype(str)
    df["source"] = df["source"].fillna("").astype(str)
    return df


def entry_rows(df, entry: Entry):  # (pandas.DataFrame, Entry) -> pandas.DataFrame
    """The rows of ``df`` of one entry: those of its folder (``source``), ``track`` and
    ``controller_spec``."""
    return df[(df["source"] == entry.source) & (df["track"] == entry.track)
              & (df["controller_spec"] == entry.spec)]
