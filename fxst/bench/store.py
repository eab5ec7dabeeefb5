"""The output folder of a bench: resumable Parquet parts, one per (controller, task) chunk.

The sweep store (:class:`fxst.sweep.store.SweepDir`) is keyed by a sweep spec's plan and its
fixed row schema (sweep axes: gains, perturbation and disturbance scales); a bench's runs are
keyed by suite, task and condition instead, so this adapter keeps the same guarantees with its
own rows: each part is written to a hidden name and renamed
(:func:`fxst.rundir.atomic_write_bytes`), a rerun computes only the chunks whose part is
missing, and a folder of another bench (other suite hash, mode, controllers or tasks) or of a
sweep is refused before anything is written.

Layout of ``--out DIR``: ``bench.json`` (suite name, version, hash; mode; controllers; tasks,
skipped tasks with the reason; library versions), ``runs.parquet/chunk-NNNNNN.parquet`` (one
row per run, see :func:`fxst.bench.runner.chunk_rows`), ``leaderboard.md``,
``leaderboard.html``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from fxst.bench.suite import BenchError
from fxst.rundir import atomic_write_bytes, atomic_write_text, versions

__all__ = ["FORMAT", "BenchDir", "read_bench", "read_bench_runs", "is_bench_dir"]

FORMAT = "fxst-bench/1"
#: the keys of bench.json that must match for a rerun to resume
IDENTITY = ("format", "suite_hash", "mode", "controllers", "tasks")


def is_bench_dir(path: str | Path) -> bool:
    """True when ``path`` holds a ``bench.json``."""
    return (Path(path) / "bench.json").is_file()


def read_bench(path: str | Path) -> dict[str, Any]:
    """The ``bench.json`` of a bench folder (BenchError if there is none, or it is unreadable)."""
    p = Path(path)
    meta = p / "bench.json"
    if not meta.is_file():
        what = "a sweep (sweep.json), not a bench" if (p / "sweep.json").is_file() else \
            "no bench.json"
        raise BenchError(f"{str(path)!r} holds {what}; give a folder written by fxst bench")
    try:
        data = json.loads(meta.read_text(encoding="utf-8"))
        if data.get("format") != FORMAT:
            raise ValueError
    except (OSError, ValueError):
        raise BenchError(f"{str(meta)!r} is not a bench.json of format {FORMAT}") from None
    return data


def read_bench_runs(path: str | Path):  # -> pandas.DataFrame
    """Every finished run of the bench in ``path``, one row per run, sorted by ``run_id``."""
    import pandas as pd

    read_bench(path)
    parts = sorted((Path(path) / "runs.parquet").glob("chunk-*.parquet"))
    if not parts:
        return pd.DataFrame()
    frames = [pq.read_table(f).to_pandas() for f in parts]
    return pd.concat(frames, ignore_index=True).sort_values("run_id", kind="stable") \
        .reset_index(drop=True)


class BenchDir:
    """The output folder of one bench: :meth:`open` checks it before anything is written."""

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        self.path = path
        self.meta = meta
        self.parts = path / "runs.parquet"

    @classmethod
    def open(cls, path: str | Path, meta: dict[str, Any], *, force: bool = False) -> BenchDir:
        """Create, or reopen to resume, the folder for the bench described by ``meta``
        (``IDENTITY`` keys). ``force``: start a folder of another bench afresh (its runs and
        leaderboard are removed; anything else in it is kept)."""
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise BenchError(f"--out {str(path)!r} is a file, not a folder")
        if (p / "sweep.json").is_file():
            raise BenchError(f"--out {str(path)!r} holds a sweep (sweep.json), not a bench; "
                             "choose another folder")
        if (p / "bench.json").is_file():
            old = read_bench(p)
            diff = [k for k in IDENTITY if old.get(k) != meta.get(k)]
            if diff and not force:
                raise BenchError(f"--out {str(path)!r} holds another bench (differs in: "
                                 f"{', '.join(diff)}); rerun the same command to resume it, "
                                 "use --force to start it afresh, or choose another folder")
            if diff:
                shutil.rmtree(p / "runs.parquet", ignore_errors=True)
                for name in ("leaderboard.md", "leaderboard.html", "bench.json"):
                    (p / name).unlink(missing_ok=True)
        elif p.is_dir() and any(p.iterdir()):
            raise BenchError(f"--out {str(path)!r} is not empty and holds no bench.json; "
                             "choose an empty or new folder")
        try:
            (p / "runs.parquet").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BenchError(f"--out {str(path)!r} cannot be created: "
                             f"{exc.strerror or exc}") from None
        out = cls(p, meta)
        if not (p / "bench.json").is_file():
            out.write_meta(status="running")
        return out

    def write_meta(self, **extra: Any) -> None:
        """(Re)write ``bench.json`` with the library versions and ``extra``."""
        first = versions()
        meta = self.path / "bench.json"
        if meta.is_file():
            try:
                first = json.loads(meta.read_text(encoding="utf-8")).get("versions", first)
            except ValueError:
                pass
        data = {**self.meta, "versions": first, "versions_last_session": versions(), **extra}
        atomic_write_text(meta, json.dumps(data, indent=2, default=str) + "\n")

    def part_path(self, chunk_id: int) -> Path:
        """Where the part of chunk ``chunk_id`` goes."""
        return self.parts / f"chunk-{chunk_id:06d}.parquet"

    def done_chunks(self, run_ids: dict[int, tuple[int, ...]]) -> set[int]:
        """Chunks whose part is in place, checked against ``run_ids`` (chunk id → run ids)."""
        done = set()
        for f in sorted(self.parts.glob("chunk-*.parquet")):
            try:
                cid = int(f.stem.split("-")[1])
                ids = tuple(pq.read_table(f, columns=["run_id"]).column("run_id").to_pylist())
            except (ValueError, IndexError, OSError, pa.ArrowException):
                raise BenchError(f"{f} is not a part of this bench (unreadable); remove it to "
                                 "recompute its chunk") from None
            if run_ids.get(cid) != ids:
                raise BenchError(f"{f} does not hold the runs of chunk {cid} of this bench; "
                                 "remove it to recompute that chunk")
            done.add(cid)
        return done

    def write_chunk(self, chunk_id: int, rows: list[dict[str, Any]]) -> None:
        """Commit one finished chunk's rows (one Parquet part, written atomically)."""
        sink = pa.BufferOutputStream()
        pq.write_table(pa.Table.from_pylist(rows), sink, compression="zstd")
        atomic_write_bytes(self.part_path(chunk_id), sink.getvalue().to_pybytes())
