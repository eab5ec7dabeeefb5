"""The output folder of a sweep, written so that nothing is lost and nothing is duplicated.

Layout of ``--out DIR``:

- ``.lock``: an OS file lock (``fcntl.flock``) held for the whole sweep, its text the holder
  (pid, host, start time); a second sweep into the same folder is refused at once, naming the
  holder. The lock goes with its process (``kill -9`` included); the file stays;
- ``sweep.json``: its ``format`` (:data:`FORMAT`), the canonical spec, the number of runs and
  chunks, the library versions; written first, and compared on every rerun (a different spec,
  or another format, is refused; ``fxst sweep --force`` starts a folder of another format
  afresh, :func:`start_afresh`);
- ``runs.parquet/``: a Parquet dataset, one part ``chunk-NNNNNN.parquet`` per finished chunk,
  one row per run (read it whole with ``pandas.read_parquet(DIR / "runs.parquet")`` or
  :func:`read_runs`). A part is written to a hidden temporary name and renamed into place, so a
  sweep killed at any moment leaves only whole parts; a rerun skips the chunks whose part exists;
- ``trajectories/chunk-NNNNNN.npz`` (with ``trajectory_every > 0``): ``run_id`` ``(N,)``,
  ``t`` ``(K,)``, ``q, v, e, u`` ``(K, n, N)``, written before the chunk's part.

Row columns: ``run_id``, ``chunk_id``, ``status`` (``ok`` / ``failed``), ``failure_kind``
(``""`` or one of :data:`fxst.loop.failures.FAILURE_KINDS`), ``failure``, ``t_fail_s``, the run's
parameters (``robot``, ``controller``, ``gains`` as JSON, ``gain_<name>`` for every gain the
spec names, ``dt_s``, ``control_period_s``, ``duration_s``,
``perturbation_scale``, ``disturbance_scale``, the plant axes ``payload_kg``, ``friction``,
``actuator_delay_ticks``, ``actuator_bandwidth_hz`` (inf: none), ``plant``, ``x0_jI`` rad,
``v0_jI`` rad/s), the initial error
``e0_jI`` and its norm ``e0_norm_rad``, the maxima over joints ``convergence_time_s_max``,
``accuracy_rad_max``, then every field of :class:`fxst.measures.metrics.Metrics`, read from the
dataclass (:func:`metric_fields`; a field added there is a column here with no other change): a
per-joint tuple as ``<field>_jI`` (``convergence_time_s_jI``, ``accuracy_rad_jI``, …,
``saturated_time_s_jI``), a number as ``<field>`` (scalars on the error norm, the tolerance and
window of the definitions); NaN for a failed run, inf for a time that never converged, null
for a joint the robot does not have. Then the ``joints`` (names) and the full ``scenario``
(JSON, as ``config.json`` holds it). Joints are numbered from 1.

Nothing is half written: every file goes to a hidden name first and is renamed into place; a
write that fails (a full disk) is :class:`fxst.errors.OutDirError` naming the file, and what was
committed before stays (rerun to resume). :meth:`SweepDir.check` refuses a folder that is not
writable before anything is computed.
"""

from __future__ import annotations

import dataclasses
import datetime
import fcntl
import io
import json
import os
import socket
import tempfile
import time
import typing
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import IO, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fxst.errors import OutDirError
from fxst.measures.metrics import Metrics
from fxst.rundir import atomic_write_bytes, atomic_write_text
from fxst.sweep.batch import BatchResult
from fxst.sweep.spec import Chunk, Plan

__all__ = ["SweepDir", "SweepLock", "METRIC_COLUMNS", "METRIC_SCALARS", "metric_fields",
           "schema", "chunk_table", "read_runs", "sweep_versions", "LOCK_NAME", "FORMAT",
           "other_format", "start_afresh"]

FORMAT = 1
TRAJECTORY_ARRAYS = ("q", "v", "e", "u")
LOCK_NAME = ".lock"


def metric_fields() -> tuple[tuple[str, bool], ...]:
    """``(name, per_joint)`` for every field of :class:`fxst.measures.metrics.Metrics`, in order:
    ``per_joint`` for a tuple field (optional or not), else a number."""
    hints = typing.get_type_hints(Metrics)
    out = []
    for f in dataclasses.fields(Metrics):
        hint = hints[f.name]
        per_joint = typing.get_origin(hint) is tuple or any(
            typing.get_origin(a) is tuple for a in typing.get_args(hint))
        out.append((f.name, per_joint))
    return tuple(out)


#: The per-joint metrics (columns ``<name>_jI``) and the scalar ones (column ``<name>``).
METRIC_COLUMNS = tuple(n for n, per_joint in metric_fields() if per_joint)
METRIC_SCALARS = tuple(n for n, per_joint in metric_fields() if not per_joint)


def sweep_versions() -> dict[str, str]:
    """Versions of the libraries that decide a sweep's numbers."""
    out = {}
    for dist in ("fxst", "pin", "numpy", "scipy", "pyarrow"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _gain_type(values: list[Any]) -> pa.DataType:
    if all(isinstance(v, float) for v in values):
        return pa.float64()
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    return pa.string()


def _gain_cell(value: Any, typ: pa.DataType) -> Any:
    if value is None or typ != pa.string():
        return value
    return json.dumps(list(value)) if isinstance(value, tuple) else str(value)


def _gain_types(plan: Plan) -> dict[str, pa.DataType]:
    spec = plan.spec
    out = {}
    for name in plan.gain_names:
        vals = list(spec.gains.get(name, ()))
        for table in spec.controller_gains.values():
            vals += list(table.get(name, ()))
        out[name] = _gain_type(vals)
    return out


def schema(plan: Plan) -> pa.Schema:
    """The columns of ``runs.parquet`` for this plan (the same for every part)."""
    f64, s = pa.float64(), pa.string()
    fields = [("run_id", pa.int64()), ("chunk_id", pa.int64()), ("status", s),
              ("failure_kind", s), ("failure", s),
              ("t_fail_s", f64), ("robot", s), ("controller", s), ("gains", s),
              ("dt_s", f64), ("control_period_s", f64), ("duration_s", f64),
              ("perturbation_scale", f64), ("disturbance_scale", f64),
              ("payload_kg", f64), ("friction", s), ("actuator_delay_ticks", pa.int64()),
              ("actuator_bandwidth_hz", f64), ("plant", s)]
    fields += [(f"gain_{n}", t) for n, t in _gain_types(plan).items()]
    joints = range(1, plan.nv_max + 1)
    for prefix in ("x0", "v0", "e0"):
        fields += [(f"{prefix}_j{i}", f64) for i in joints]
    fields += [("e0_norm_rad", f64), ("convergence_time_s_max", f64), ("accuracy_rad_max", f64)]
    for name, per_joint in metric_fields():
        fields += [(f"{name}_j{i}", f64) for i in joints] if per_joint else [(name, f64)]
    fields += [("joints", s), ("scenario", s)]
    return pa.schema(fields)


def chunk_table(plan: Plan, chunk: Chunk, result: BatchResult) -> pa.Table:
    """The rows of one finished chunk, in run-id order, as a table of :func:`schema`."""
    sch = schema(plan)
    gain_types = _gain_types(plan)
    cols: dict[str, list] = {name: [] for name in sch.names}
    robot = plan.robots[chunk.robot]
    joints = ",".join(robot.joint_names)
    nan = float("nan")
    mfields = metric_fields()
    for j, run_id in enumerate(chunk.run_ids):
        run = plan.runs[run_id]
        s, vals = run.scenario, run.values
        m = result.metrics[j]
        row: dict[str, Any] = {
            "run_id": run_id, "chunk_id": chunk.chunk_id,
            "status": "failed" if result.failure[j] else "ok",
            "failure_kind": result.failure_kind[j], "failure": result.failure[j],
            "t_fail_s": float(result.t_fail_s[j]), "robot": s.robot,
            "controller": s.controller,
            "gains": json.dumps({k: list(v) if isinstance(v, tuple) else v
                                 for k, v in sorted(s.gains.items())}),
            "dt_s": s.dt_s, "control_period_s": s.control_period_s,
            "duration_s": s.duration_s, "perturbation_scale": vals["perturbation_scale"],
            "disturbance_scale": vals["disturbance_scale"],
            "payload_kg": vals["payload_kg"], "friction": vals["friction"],
            "actuator_delay_ticks": vals["actuator_delay_ticks"],
            "actuator_bandwidth_hz": vals["actuator_bandwidth_hz"], "plant": vals["plant"],
            "joints": joints, "scenario": json.dumps(s.to_dict(), default=str),
        }
        for name, typ in gain_types.items():
            row[f"gain_{name}"] = _gain_cell(vals.get(f"gain_{name}"), typ)
        e0 = result.e0[j]
        x0, v0 = s.x0 or (), s.v0 or ()  # resolved: both set
        for i in range(plan.nv_max):
            inside = i < len(x0)
            row[f"x0_j{i + 1}"] = x0[i] if inside else None
            row[f"v0_j{i + 1}"] = v0[i] if inside else None
            row[f"e0_j{i + 1}"] = float(e0[i]) if inside else None
        row["e0_norm_rad"] = float(np.linalg.norm(e0))
        for name, per_joint in mfields:
            values = getattr(m, name)
            if not per_joint:
                row[name] = nan if values is None else float(values)
                continue
            for i in range(plan.nv_max):
                if values is None:
                    row[f"{name}_j{i + 1}"] = nan if i < len(x0) else None
                else:
                    row[f"{name}_j{i + 1}"] = values[i] if i < len(values) else None
        row["convergence_time_s_max"] = float(np.max(m.convergence_time_s))
        row["accuracy_rad_max"] = float(np.max(m.accuracy_rad))
        for k, v in row.items():
            cols[k].append(v)
    return pa.table({k: pa.array(v, type=sch.field(k).type) for k, v in cols.items()},
                    schema=sch)


def _writable(folder: Path) -> str:
    """"" if a file can be created in ``folder`` (a probe, removed at once), else the reason."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-probe.")
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(probe)
    return ""


def _own_hidden(name: str) -> bool:
    """A hidden file fxst makes in a sweep folder: the lock, a temporary sweep.json, a probe."""
    return name == LOCK_NAME or name.startswith((".sweep.json.", ".write-probe."))


def _nearest_existing(p: Path) -> Path:
    p = p.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


class SweepLock:
    """The OS file lock on ``DIR/.lock`` (``fcntl.flock``, exclusive) that one sweep holds on
    its folder; its text names the holder (``pid N on HOST since YYYY-MM-DD HH:MM:SS UTC``).

    The lock is the kernel's: it goes with the file descriptor, so a killed sweep holds nothing
    (the file stays, with its old text, and is taken over by the next sweep).
    """

    def __init__(self, path: Path, file: IO[str]) -> None:
        self.path = path
        self._file: IO[str] | None = file

    @classmethod
    def acquire(cls, folder: Path) -> SweepLock:
        """Take the lock of ``folder`` (which exists) at once, or OutDirError naming who holds
        it (pid, host, since when)."""
        path = folder / LOCK_NAME
        try:
            f = open(path, "a+", encoding="utf-8")  # noqa: SIM115 - held until release()
        except OSError as exc:
            raise OutDirError(f"--out {str(folder)!r}: cannot create its lock file {path}: "
                              f"{exc.strerror or exc}") from None
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = cls._holder(f)
            f.close()
            raise OutDirError(f"--out {str(folder)!r} is in use by another sweep ({holder}); "
                              "wait until it ends, or choose another folder") from None
        except BaseException:
            f.close()
            raise
        return cls(path, f)

    @staticmethod
    def _holder(f: IO[str], wait_s: float = 2.0) -> str:
        """The holder's text (it writes it just after taking the lock: wait a moment)."""
        deadline = time.monotonic() + wait_s
        while True:
            f.seek(0)
            text = f.read().strip()
            if text or time.monotonic() > deadline:
                return text.splitlines()[0] if text else "holder not known yet"
            time.sleep(0.05)

    def write_holder(self) -> None:
        """Write this process as the holder (pid, host, now)."""
        if self._file is None:
            raise OutDirError(f"the lock {self.path} was released")
        now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
        text = f"pid {os.getpid()} on {socket.gethostname()} since {now}\n"
        try:
            self._file.seek(0)
            self._file.truncate()
            self._file.write(text)
            self._file.flush()
        except OSError as exc:
            raise OutDirError(f"cannot write {self.path}: {exc.strerror or exc}") from None

    def release(self) -> None:
        """Give the lock up (closing the file does); again is a no-op."""
        if self._file is not None:
            self._file.close()
            self._file = None


class SweepDir:
    """The output folder of one sweep (see the module docstring).

    :meth:`check` (called by :meth:`open`) looks at the folder against the plan without writing
    anything: a path that is a file, a non-empty folder that is not a sweep, a sweep of a
    different spec, or a folder where no file can be created is refused
    (:class:`fxst.errors.OutDirError`, nothing touched). :meth:`open` then takes the folder's
    lock (:class:`SweepLock`, held until :meth:`close`) and checks again under it.
    """

    def __init__(self, path: Path, plan: Plan, lock: SweepLock | None = None) -> None:
        self.path = path
        self.plan = plan
        self.parts = path / "runs.parquet"
        self.trajectories = path / "trajectories"
        self.lock = lock

    @staticmethod
    def check(path: str | Path, plan: Plan) -> None:
        """Refuse (OutDirError) a folder ``plan`` cannot be written to or resumed in; writes
        nothing (but a probe file in a folder that exists, removed at once)."""
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise OutDirError(f"--out {str(path)!r} is a file, not a folder")
        meta = p / "sweep.json"
        if meta.is_file():
            try:
                old = json.loads(meta.read_text(encoding="utf-8"))
                old_spec = old["spec"]
            except (OSError, ValueError, KeyError, TypeError):
                raise OutDirError(f"--out {str(path)!r} has a sweep.json that cannot be read; "
                                  "choose another folder") from None
            if (was := other_format(old)) is not None:
                raise OutDirError(f"--out {str(path)!r} holds a sweep of format {was}, not "
                                  f"format {FORMAT} (this fxst's): its rows cannot be resumed; "
                                  "use --force to start it afresh, or choose another folder")
            new_spec = json.loads(plan.spec.canonical_json())
            if old_spec != new_spec:
                keys = sorted(k for k in set(old_spec) | set(new_spec)
                              if old_spec.get(k) != new_spec.get(k))
                raise OutDirError(f"--out {str(path)!r} holds a sweep of a different spec "
                                  f"(differs in: {', '.join(keys)}); rerun with the same spec "
                                  "to resume it, or choose another folder")
        elif p.is_dir() and any(not _own_hidden(c.name) for c in p.iterdir()):
            raise OutDirError(f"--out {str(path)!r} is not empty and holds no sweep.json; "
                              "choose an empty or new folder")
        # where files will be created: the folder (or the nearest folder above that exists),
        # and its subfolders that exist
        targets = [p if p.is_dir() else _nearest_existing(p)]
        targets += [d for d in (p / "runs.parquet", p / "trajectories") if d.is_dir()]
        for where in targets:
            if why := _writable(where):
                raise OutDirError(f"--out {str(path)!r} cannot be written: {where} is not "
                                  f"writable ({why})")

    @classmethod
    def open(cls, path: str | Path, plan: Plan) -> SweepDir:
        """Create (or reopen for resuming) the output folder of ``plan``, holding its lock.

        A folder this call created is removed again if its first file cannot be written (not
        when another sweep holds its lock: that sweep uses it).
        """
        p = Path(path)
        cls.check(p, plan)
        created = not p.exists()
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutDirError(f"--out {str(path)!r} cannot be created: "
                              f"{exc.strerror or exc}") from None
        # refused: nothing is removed (even a folder this call made: the holder uses it now)
        lock = SweepLock.acquire(p)
        try:
            cls.check(p, plan)  # again: another sweep may have written it before we locked
            lock.write_holder()
            out = cls(p, plan, lock)
            if not (p / "sweep.json").is_file():
                out.write_meta(status="running")
            try:
                out.parts.mkdir(exist_ok=True)
            except OSError as exc:
                raise OutDirError(f"cannot create {out.parts}: {exc.strerror or exc}") from None
        except BaseException:
            if created:
                _remove_empty(p)  # while holding the lock: no other sweep is in it
            lock.release()
            raise
        return out

    def close(self) -> None:
        """Release the folder's lock (the files stay)."""
        if self.lock is not None:
            self.lock.release()

    def __enter__(self) -> SweepDir:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _write(self, path: Path, data: bytes | str) -> None:
        """Write a file through a hidden name and a rename; OutDirError naming it on failure."""
        try:
            if isinstance(data, str):
                atomic_write_text(path, data)
            else:
                atomic_write_bytes(path, data)
        except OSError as exc:
            raise OutDirError(f"cannot write {path}: {exc.strerror or exc} (nothing of it is "
                              "left behind; the chunks written before are kept: rerun the same "
                              "command to go on)") from None

    def write_meta(self, **extra: Any) -> None:
        """(Re)write ``sweep.json``: the spec and sizes, the versions the sweep was started with
        (kept from the first session) and those of this session, and ``extra``."""
        plan = self.plan
        meta = self.path / "sweep.json"
        now = sweep_versions()
        first = now
        if meta.is_file():
            try:
                first = json.loads(meta.read_text(encoding="utf-8")).get("versions", now)
            except ValueError:
                pass
        data = {"format": FORMAT, "spec": json.loads(plan.spec.canonical_json()),
                "n_runs": len(plan.runs), "n_chunks": len(plan.chunks), "versions": first,
                "versions_last_session": now, **extra}
        self._write(meta, json.dumps(data, indent=2) + "\n")

    def version_change(self) -> str:
        """"" or a one-line note naming the libraries whose versions differ from those the
        sweep was started with (rows of earlier chunks come from those)."""
        try:
            first = json.loads((self.path / "sweep.json").read_text(encoding="utf-8"))["versions"]
        except (OSError, ValueError, KeyError):
            return ""
        now = sweep_versions()
        diff = [f"{k} {first.get(k)} → {v}" for k, v in now.items() if first.get(k) != v]
        return ("this sweep was started with other versions (" + ", ".join(diff) + "); earlier "
                "chunks were computed with those") if diff else ""

    def part_path(self, chunk_id: int) -> Path:
        """Where the Parquet part of chunk ``chunk_id`` goes."""
        return self.parts / f"chunk-{chunk_id:06d}.parquet"

    def done_chunks(self) -> set[int]:
        """Ids of the chunks whose part is in place (checked against the plan)."""
        done = set()
        for f in sorted(self.parts.glob("chunk-*.parquet")):
            try:
                cid = int(f.stem.split("-")[1])
                ids = pq.read_table(f, columns=["run_id"]).column("run_id").to_pylist()
            except (ValueError, IndexError, OSError, pa.ArrowException):
                raise OutDirError(f"{f} is not a part of this sweep (unreadable); remove it to "
                                  "recompute its chunk") from None
            if cid >= len(self.plan.chunks) or tuple(ids) != self.plan.chunks[cid].run_ids:
                raise OutDirError(f"{f} does not hold the runs of chunk {cid} of this spec; "
                                  "remove it to recompute that chunk")
            done.add(cid)
        return done

    def write_chunk(self, chunk: Chunk, result: BatchResult) -> None:
        """Commit one finished chunk: its trajectories (if recorded), then its part.

        Raises:
            OutDirError: a file could not be written (its name and the reason).
        """
        if result.trajectory:
            try:
                self.trajectories.mkdir(exist_ok=True)
            except OSError as exc:
                raise OutDirError(f"cannot create {self.trajectories}: "
                                  f"{exc.strerror or exc}") from None
            buf = io.BytesIO()
            arrays = {k: result.trajectory[k] for k in TRAJECTORY_ARRAYS}
            np.savez_compressed(buf, run_id=np.array(chunk.run_ids), t=result.t,
                                **arrays)  # type: ignore[arg-type]
            self._write(self.trajectories / f"chunk-{chunk.chunk_id:06d}.npz", buf.getvalue())
        sink = pa.BufferOutputStream()
        pq.write_table(chunk_table(self.plan, chunk, result), sink, compression="zstd")
        self._write(self.part_path(chunk.chunk_id), sink.getvalue().to_pybytes())


def other_format(meta: dict[str, Any]) -> str | None:
    """None when the ``sweep.json`` content ``meta`` is of this fxst's :data:`FORMAT`, else
    its format as printed (``"?"`` where it has none)."""
    was = meta.get("format")
    return None if was == FORMAT and not isinstance(was, bool) else \
        ("?" if was is None else repr(was))


def start_afresh(path: str | Path) -> bool:
    """Remove the sweep of another :data:`FORMAT` held in the folder ``path`` (``--force``):
    its ``sweep.json``, ``runs.parquet/``, ``trajectories/`` and ``convergence.png``, under its
    lock. False (nothing removed) when the folder holds no sweep, or a sweep of this format
    (resumed as it is).

    Raises:
        OutDirError: the folder holds other files too (nothing removed: a sweep folder holds
            nothing else), another sweep holds it, or a file cannot be removed.
    """
    import shutil

    p = Path(path)
    meta = p / "sweep.json"
    if not meta.is_file():
        return False
    try:
        old = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False  # check() refuses it, naming the file
    if not isinstance(old, dict) or other_format(old) is None:
        return False
    own = {"sweep.json", "runs.parquet", "trajectories", "convergence.png"}
    others = sorted(c.name for c in p.iterdir()
                    if c.name not in own and not _own_hidden(c.name))
    if others:  # a sweep folder holds nothing else: refused before anything is removed
        raise OutDirError(f"--out {str(path)!r} holds a sweep of another format and files that "
                          f"are not a sweep's ({', '.join(others[:3])}); --force removes only "
                          "a sweep: choose another folder, or move them out")
    lock = SweepLock.acquire(p)
    try:
        for name in ("runs.parquet", "trajectories"):
            if (p / name).is_dir():
                shutil.rmtree(p / name)
        for name in ("convergence.png", "sweep.json"):
            (p / name).unlink(missing_ok=True)
    except OSError as exc:
        raise OutDirError(f"--force: cannot remove the old sweep in {str(path)!r}: "
                          f"{exc.strerror or exc}") from None
    finally:
        lock.release()
    return True


def _remove_empty(folder: Path) -> None:
    """Remove a folder this session created and left with nothing but its lock (best effort:
    a file someone else put there keeps it)."""
    for name in ("runs.parquet", LOCK_NAME):
        child = folder / name
        try:
            child.rmdir() if child.is_dir() else child.unlink(missing_ok=True)
        except OSError:
            pass
    try:
        folder.rmdir()
    except OSError:
        pass


def read_runs(path: str | Path):  # -> pandas.DataFrame
    """Every finished run of the sweep in ``path`` (its folder or its ``runs.parquet``), one row
    per run, sorted by ``run_id``, as a ``pandas.DataFrame``."""
    p = Path(path)
    if (p / "runs.parquet").is_dir():
        p = p / "runs.parquet"
    if not p.is_dir():
        raise OutDirError(f"{str(path)!r} holds no runs.parquet")
    parts = sorted(p.glob("chunk-*.parquet"))
    if not parts:
        import pandas as pd

        return pd.DataFrame()
    # parts of a sweep resumed by another fxst may lack newer metric columns: null there
    table = pa.concat_tables([pq.read_table(f) for f in parts], promote_options="default")
    return table.to_pandas().sort_values("run_id", kind="stable").reset_index(drop=True)
