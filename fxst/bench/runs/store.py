"""The output folder of a bench: resumable Parquet parts, one per (controller, task, plant
draw) chunk, every part of one explicit schema (:func:`row_schema`), so that
``pandas.read_parquet("DIR/runs.parquet")`` reads the whole folder.

The sweep store (:class:`fxst.sweep.store.SweepDir`) is keyed by a sweep spec's plan and its
fixed row schema (sweep axes: gains, perturbation and disturbance scales); a bench's runs are
keyed by suite, task and condition instead, so this adapter keeps the same guarantees with its
own rows: each part is written to a hidden name and renamed
(:func:`fxst.rundir.atomic_write_bytes`), a rerun computes only the chunks whose part is
missing or holds runs that could not be computed (``failure_kind`` ``infrastructure``), and a
folder of another bench (other suite hash, seed, mode, controllers or tasks) or of a sweep is
refused before anything is written, as is one computed with other versions of the libraries
that decide the numbers (:data:`fxst.provenance.DECIDING`; ``force`` resumes it anyway).

Layout of ``--out DIR``: ``bench.json`` (suite name, version, hash, seed; mode; controllers;
tasks, skipped tasks with the reason; ``manifest``: what computed it,
:func:`fxst.provenance.manifest`, and ``manifest_last_session``),
``runs.parquet/chunk-NNNNNN.parquet`` (one row per run, see
:func:`fxst.bench.runs.runner.chunk_rows`), ``leaderboard.md``, ``leaderboard.html``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import pyarrow as pa
import pyarrow.parquet as pq

from fxst.bench.tasks.suite import BenchError
from fxst.families.figures import FIGURE_COLUMNS
from fxst.loop.failures import INFRASTRUCTURE
from fxst.provenance import DECIDING, manifest
from fxst.rundir import atomic_write_bytes, atomic_write_text
from fxst.sweep.store import metric_fields

__all__ = ["FORMAT", "BenchDir", "read_bench", "read_bench_runs", "is_bench_dir", "row_schema",
           "read_bench_folders", "definition_differences", "DEFINING", "MAX_JOINTS",
           "IDENTITY"]

FORMAT = "fxst-bench/2"
#: the keys of bench.json that must match for a rerun to resume (``tuned``: the tuned track's
#: budget, search ranges and sampler settings, :func:`fxst.bench.runs.tuned.track_identity`; a rerun
#: that differs in it alone resumes the default track and replaces the tuned rows)
IDENTITY = ("format", "suite_hash", "seed", "mode", "controllers", "tasks", "tuned")
#: per-joint columns are written for joints 1..MAX_JOINTS (null beyond a robot's own)
MAX_JOINTS = 7
#: the per-run scores written as ``score_<name>`` (those of fxst.bench.verdict.scores.RUN_SCORES)
SCORE_COLUMNS = ("iae_norm_rad_s", "ise_norm_rad2_s", "itae_norm_rad_s2", "rmse_norm_rad",
                 "settling_time_s", "peak_torque_Nm", "energy_N2m2s", "total_variation_Nm")


def row_schema() -> pa.Schema:
    """The columns of every part of a bench's ``runs.parquet`` (``docs/bench.md``): one
    schema, every nullable column typed (never null-typed)."""
    i64, f64, s, b = pa.int64(), pa.float64(), pa.string(), pa.bool_()
    fields: list[tuple[str, pa.DataType]] = [
        ("run_id", i64), ("chunk_id", i64), ("suite", s), ("suite_version", s),
        ("suite_hash", s), ("seed", i64), ("mode", s), ("task", s), ("robot", s),
        ("condition", s), ("factor", f64), ("scored", b), ("kind_of_task", s), ("ladder", s),
        ("rung", f64), ("rung_index", i64), ("controller", s), ("controller_spec", s),
        ("track", s), ("searched_gains", i64), ("state", i64), ("plant_draw", i64), ("status", s),
        ("failure_kind", s), ("failure", s), ("saturated", b), ("t_fail_s", f64),
        ("e0_norm_rad", f64), ("converged", b)]
    fields += [(f"e0_j{i}", f64) for i in range(1, MAX_JOINTS + 1)]
    for name, per_joint in metric_fields():
        fields += ([(f"{name}_j{i}", f64) for i in range(1, MAX_JOINTS + 1)] if per_joint
                   else [(name, f64)])
    fields += [(f"score_{k}", f64) for k in SCORE_COLUMNS]
    fields += [("cost", f64), ("cost_tracking", f64), ("cost_effort", f64), ("family", s)]
    fields += [(name, f64) for name in FIGURE_COLUMNS]  # fxst.families.figures
    fields += [("velocity_limit_violation_s", f64), ("not_converged_band_rad", f64),
               ("effort_weight", f64), ("primary", s), ("scenario", s)]
    return pa.schema(fields)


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
    """Every finished run of the bench in ``path``, one row per run, sorted by ``run_id``
    (``pandas.read_parquet`` of its ``runs.parquet``)."""
    import pandas as pd

    read_bench(path)
    parts = Path(path) / "runs.parquet"
    if not any(parts.glob("chunk-*.parquet")):
        return pd.DataFrame({f.name: pd.Series(dtype=object) for f in row_schema()})
    df = pd.read_parquet(parts, schema=row_schema())
    return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def read_bench_folders(dirs: Sequence[str | Path], *, stream: TextIO | None = None
                       ):  # -> tuple[pandas.DataFrame, list[dict]]
    """The rows of several bench folders to rank together, each with a ``source`` column (its
    folder, as given), and their ``bench.json``.

    Refuses (BenchError, one line naming both folders, the field(s) that differ and both
    values: :func:`definition_differences`) folders of different suite hashes or modes;
    warns on ``stream`` (one line each) where their manifests' library versions differ.
    """
    import pandas as pd

    metas = [(str(d), read_bench(d)) for d in dirs]
    first_dir, first = metas[0]
    for d, m in metas[1:]:
        if m.get("mode") != first.get("mode"):
            raise BenchError(f"{d!r} and {first_dir!r} ran different modes (mode "
                             f"{m.get('mode')} vs {first.get('mode')}); their scores cannot "
                             "be ranked together")
        if m.get("suite_hash") != first.get("suite_hash"):
            diffs = definition_differences(m, first)
            raise BenchError(
                f"{d!r} and {first_dir!r} ran different suite versions or definitions "
                f"(suite_hash {m.get('suite_hash')} vs {first.get('suite_hash')}; differs in: "
                + "; ".join(f"{k} {a} vs {b}" for k, a, b in diffs)
                + "); their scores cannot be ranked together")
    if stream is not None:
        ref = (first.get("manifest") or {}).get("versions", {})
        for d, m in metas[1:]:
            vers = (m.get("manifest") or {}).get("versions", {})
            for lib in sorted(set(ref) | set(vers)):
                if ref.get(lib) != vers.get(lib):
                    print(f"warning: {d!r} was computed with {lib} {vers.get(lib)}, "
                          f"{first_dir!r} with {lib} {ref.get(lib)}", file=stream)
    frames = []
    for d, _ in metas:
        df = read_bench_runs(d)
        df.insert(0, "source", d)
        frames.append(df)
    return pd.concat(frames, ignore_index=True), [m for _, m in metas]


#: the fields of bench.json that enter the suite hash, compared first by
#: :func:`definition_differences` (``scoring_version`` where a bench.json records it)
DEFINING = ("suite", "suite_version", "seed", "effort_weight", "not_converged_band_rad",
            "reference_best", "reference_worst", "scoring_version")


def _flat(obj: Any, prefix: str = "") -> dict[str, Any]:
    """A TOML document as ``{"[table] key": value}`` (arrays of tables by index)."""
    out: dict[str, Any] = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(obj, list) and obj and all(isinstance(v, dict) for v in obj):
        for i, v in enumerate(obj):
            out.update(_flat(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = obj
    return out


def _suite_document(source: Any) -> dict[str, Any] | None:
    """The suite file ``source`` of a bench.json as TOML data (None if it cannot be read)."""
    import sys
    from importlib import resources

    from fxst.bench.tasks.suite import DEFAULT_SUITE

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    try:
        if source == DEFAULT_SUITE:
            text = resources.files("fxst.bench.tasks").joinpath("suite.toml").read_text("utf-8")
        elif isinstance(source, str) and source:
            text = Path(source).read_text(encoding="utf-8")
        else:
            return None
        return tomllib.loads(text)
    except (OSError, ValueError):
        return None


def definition_differences(a: dict[str, Any], b: dict[str, Any]
                           ) -> list[tuple[str, Any, Any]]:
    """What makes two bench.json of different suite hashes differ: ``(field, value in a,
    value in b)`` for each of :data:`DEFINING` that differs, else each key of their suite
    files (``suite_source``, read now) that differs (``[suite] seed`` aside: the seed used is
    compared above), else one line naming what the hash also covers and bench.json does not
    record (the scoring version, the reference controllers' default gains, the robots'
    defaults and limits) with the fxst version and commit of each.
    """
    out = [(k, a.get(k), b.get(k)) for k in DEFINING
           if (k in a or k in b) and a.get(k) != b.get(k)]
    if out:
        return out
    da, db = _suite_document(a.get("suite_source")), _suite_document(b.get("suite_source"))
    if da is not None and db is not None:
        fa, fb = _flat(da), _flat(db)
        out = [(f"suite key {k}", fa.get(k, "(absent)"), fb.get(k, "(absent)"))
               for k in sorted(set(fa) | set(fb))
               if k != "suite.seed" and fa.get(k, "(absent)") != fb.get(k, "(absent)")]
        if out:
            return out

    def fxst_of(m: dict[str, Any]) -> str:
        man = m.get("manifest") or {}
        commit = (man.get("git") or {}).get("commit") or "?"
        return f"fxst {man.get('fxst', '?')} (commit {str(commit)[:12]})"

    return [("scoring version, reference default gains or robot defaults (not recorded in "
             "bench.json; computed by)", fxst_of(a), fxst_of(b))]


def _drop_track(parts: Path, track: str) -> None:
    """Remove the parts of ``parts`` (``runs.parquet``) whose rows are of track ``track``."""
    for f in sorted(parts.glob("chunk-*.parquet")):
        try:
            tracks = set(pq.read_table(f, columns=["track"]).column("track").to_pylist())
        except (OSError, pa.ArrowException, KeyError):
            continue  # unreadable: done_chunks names it
        if track in tracks:
            f.unlink()


class BenchDir:
    """The output folder of one bench: :meth:`open` checks it before anything is written."""

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        self.path = path
        self.meta = meta
        self.parts = path / "runs.parquet"

    @classmethod
    def open(cls, path: str | Path, meta: dict[str, Any], *, force: bool = False,
             deciding: Sequence[str] = DECIDING) -> BenchDir:
        """Create, or reopen to resume, the folder for the bench described by ``meta``
        (``IDENTITY`` keys; ``meta["manifest"]`` what computes it now). ``force``: start a
        folder of another bench afresh (its runs and leaderboard are removed; anything else in
        it is kept), or resume one whose manifest has other versions of ``deciding``."""
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise BenchError(f"--out {str(path)!r} is a file, not a folder")
        if (p / "sweep.json").is_file():
            raise BenchError(f"--out {str(path)!r} holds a sweep (sweep.json), not a bench; "
                             "choose another folder")
        if (p / "bench.json").is_file():
            try:
                old = read_bench(p)
            except BenchError as exc:
                if not force:  # another format (an older fxst): --force starts it afresh
                    raise BenchError(f"{exc}; use --force to start it afresh, or choose "
                                     "another folder") from None
                old = {}
            diff = [k for k in IDENTITY if old.get(k) != meta.get(k)]
            # the tuned track added, or its settings (budget, ranges, sampler) changed: its
            # rows are replaced, the default track's resumed (a rerun without --tuned of a
            # tuned folder is refused)
            retune = diff == ["tuned"] and bool(meta.get("tuned")) and not force
            if retune:
                diff = []
            if "seed" in diff and set(diff) <= {"seed", "suite_hash"} and not force:
                raise BenchError(f"--out {str(path)!r} holds a bench of seed {old.get('seed')}, "
                                 f"not {meta.get('seed')}: resuming with another seed is "
                                 "refused; rerun with its seed, use --force to start it "
                                 "afresh, or choose another folder")
            was = (old.get("manifest") or {}).get("versions", {})
            now = (meta.get("manifest") or {}).get("versions", {})
            other = [f"{lib} {was.get(lib)} (then) vs {now.get(lib)} (now)" for lib in deciding
                     if was.get(lib) != now.get(lib)]
            if other and not diff and not force:
                raise BenchError(f"--out {str(path)!r} was computed with other versions: "
                                 f"{'; '.join(other)}; its numbers would mix; use --force to "
                                 "resume it anyway, or choose another folder")
            if retune:  # after the versions' check: the default rows are resumed
                _drop_track(p / "runs.parquet", "tuned")
                (p / "bench.json").unlink()
            if not diff:
                meta = {**meta, "manifest": old.get("manifest", meta.get("manifest"))}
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
        """(Re)write ``bench.json``: ``meta`` (its ``manifest`` that of the first session),
        ``manifest_last_session`` and ``extra``."""
        data = {**self.meta, "manifest_last_session": manifest(), **extra}
        atomic_write_text(self.path / "bench.json",
                          json.dumps(data, indent=2, default=str) + "\n")

    def part_path(self, chunk_id: int) -> Path:
        """Where the part of chunk ``chunk_id`` goes."""
        return self.parts / f"chunk-{chunk_id:06d}.parquet"

    def done_chunks(self, run_ids: dict[int, tuple[int, ...]]) -> set[int]:
        """Chunks whose part is in place, checked against ``run_ids`` (chunk id → run ids);
        a part holding runs that could not be computed (``infrastructure``) is not done."""
        done = set()
        for f in sorted(self.parts.glob("chunk-*.parquet")):
            try:
                cid = int(f.stem.split("-")[1])
                table = pq.read_table(f, columns=["run_id", "failure_kind"])
                ids = tuple(table.column("run_id").to_pylist())
                kinds = set(table.column("failure_kind").to_pylist())
            except (ValueError, IndexError, OSError, pa.ArrowException, KeyError):
                raise BenchError(f"{f} is not a part of this bench (unreadable); remove it to "
                                 "recompute its chunk") from None
            if run_ids.get(cid) != ids:
                raise BenchError(f"{f} does not hold the runs of chunk {cid} of this bench; "
                                 "remove it to recompute that chunk")
            if INFRASTRUCTURE not in kinds:
                done.add(cid)
        return done

    def write_chunk(self, chunk_id: int, rows: list[dict[str, Any]]) -> None:
        """Commit one finished chunk's rows (one Parquet part of :func:`row_schema`, written
        atomically)."""
        schema = row_schema()
        for row in rows:
            if set(row) != set(schema.names):
                extra, missing = set(row) - set(schema.names), set(schema.names) - set(row)
                raise AssertionError(f"bench row columns differ from row_schema(): extra "
                                     f"{sorted(extra)}, missing {sorted(missing)}")
        sink = pa.BufferOutputStream()
        pq.write_table(pa.Table.from_pylist(rows, schema=schema), sink, compression="zstd")
        atomic_write_bytes(self.part_path(chunk_id), sink.getvalue().to_pybytes())
