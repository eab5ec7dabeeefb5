"""The output folder of a sweep, written so that nothing is lost and nothing is duplicated.

Layout of ``--out DIR``:

- ``sweep.json``: the canonical spec, the number of runs and chunks, the library versions;
  written first, and compared on every rerun (a different spec is refused);
- ``runs.parquet/``: a Parquet dataset, one part ``chunk-NNNNNN.parquet`` per finished chunk,
  one row per run (read it whole with ``pandas.read_parquet(DIR / "runs.parquet")`` or
  :func:`read_runs`). A part is written to a hidden temporary name and renamed into place, so a
  sweep killed at any moment leaves only whole parts; a rerun skips the chunks whose part exists;
- ``trajectories/chunk-NNNNNN.npz`` (with ``trajectory_every > 0``): ``run_id`` ``(N,)``,
  ``t`` ``(K,)``, ``q, v, e, u`` ``(K, n, N)``, written before the chunk's part.

Row columns: ``run_id``, ``chunk_id``, ``status`` (``ok`` / ``failed``), ``failure``,
``t_fail_s``, the run's parameters (``robot``, ``controller``, ``gains`` as JSON, ``gain_<name>``
for every gain the spec names, ``dt_s``, ``control_period_s``, ``duration_s``,
``perturbation_scale``, ``disturbance_scale``, the plant axes ``payload_kg``, ``friction``,
``actuator_delay_ticks``, ``actuator_bandwidth_hz`` (inf: none), ``plant``, ``x0_jI`` rad,
``v0_jI`` rad/s), the initial error
``e0_jI`` and its norm ``e0_norm_rad``, every metric of :mod:`fxst.metrics` per joint
(``convergence_time_s_jI``, ``accuracy_rad_jI``, ``energy_N2m2s_jI``, ``peak_torque_Nm_jI``,
``chattering_index_Nm_jI``, ``saturated_time_s_jI``; NaN for a failed run, inf for a time that
never converged), the maxima over joints ``convergence_time_s_max``, ``accuracy_rad_max``, the
``joints`` (names) and the full ``scenario`` (JSON, as ``config.json`` holds it). Joints are
numbered from 1.
"""

from __future__ import annotations

import io
import json
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fxst.rundir import OutDirError, atomic_write_bytes, atomic_write_text
from fxst.sweep.batch import BatchResult
from fxst.sweep.spec import Chunk, Plan

__all__ = ["SweepDir", "METRIC_COLUMNS", "schema", "chunk_table", "read_runs", "sweep_versions"]

FORMAT = 1
METRIC_COLUMNS = ("convergence_time_s", "accuracy_rad", "energy_N2m2s", "peak_torque_Nm",
                  "chattering_index_Nm", "saturated_time_s")
TRAJECTORY_ARRAYS = ("q", "v", "e", "u")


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
    fields = [("run_id", pa.int64()), ("chunk_id", pa.int64()), ("status", s), ("failure", s),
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
    for m in METRIC_COLUMNS:
        fields += [(f"{m}_j{i}", f64) for i in joints]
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
    for j, run_id in enumerate(chunk.run_ids):
        run = plan.runs[run_id]
        s, vals = run.scenario, run.values
        m = result.metrics[j]
        row: dict[str, Any] = {
            "run_id": run_id, "chunk_id": chunk.chunk_id,
            "status": "failed" if result.failure[j] else "ok", "failure": result.failure[j],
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
        for i in range(plan.nv_max):
            inside = i < len(s.x0)
            row[f"x0_j{i + 1}"] = s.x0[i] if inside else None
            row[f"v0_j{i + 1}"] = s.v0[i] if inside else None
            row[f"e0_j{i + 1}"] = float(e0[i]) if inside else None
        row["e0_norm_rad"] = float(np.linalg.norm(e0))
        per = {"convergence_time_s": m.convergence_time_s, "accuracy_rad": m.accuracy_rad,
               "energy_N2m2s": m.energy_N2m2s, "peak_torque_Nm": m.peak_torque_Nm,
               "chattering_index_Nm": m.chattering_index_Nm,
               "saturated_time_s": m.saturated_time_s}
        for name, values in per.items():
            for i in range(plan.nv_max):
                if values is None:
                    row[f"{name}_j{i + 1}"] = nan if i < len(s.x0) else None
                else:
                    row[f"{name}_j{i + 1}"] = values[i] if i < len(values) else None
        row["convergence_time_s_max"] = float(np.max(m.convergence_time_s))
        row["accuracy_rad_max"] = float(np.max(m.accuracy_rad))
        for k, v in row.items():
            cols[k].append(v)
    return pa.table({k: pa.array(v, type=sch.field(k).type) for k, v in cols.items()},
                    schema=sch)


class SweepDir:
    """The output folder of one sweep (see the module docstring).

    :meth:`open` checks the folder against the plan before anything is written: a path that is a
    file, a non-empty folder that is not a sweep, or a sweep of a different spec is refused
    (:class:`fxst.rundir.OutDirError`, nothing touched).
    """

    def __init__(self, path: Path, plan: Plan) -> None:
        self.path = path
        self.plan = plan
        self.parts = path / "runs.parquet"
        self.trajectories = path / "trajectories"

    @classmethod
    def open(cls, path: str | Path, plan: Plan) -> SweepDir:
        """Create (or reopen for resuming) the output folder of ``plan``."""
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
            new_spec = json.loads(plan.spec.canonical_json())
            if old_spec != new_spec:
                keys = sorted(k for k in set(old_spec) | set(new_spec)
                              if old_spec.get(k) != new_spec.get(k))
                raise OutDirError(f"--out {str(path)!r} holds a sweep of a different spec "
                                  f"(differs in: {', '.join(keys)}); rerun with the same spec "
                                  "to resume it, or choose another folder")
        elif p.is_dir() and any(p.iterdir()):
            raise OutDirError(f"--out {str(path)!r} is not empty and holds no sweep.json; "
                              "choose an empty or new folder")
        try:
            p.mkdir(parents=True, exist_ok=True)
            (p / "runs.parquet").mkdir(exist_ok=True)
        except OSError as exc:
            raise OutDirError(f"--out {str(path)!r} cannot be created: "
                              f"{exc.strerror or exc}") from None
        out = cls(p, plan)
        if not meta.is_file():
            out.write_meta(status="running")
        return out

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
        atomic_write_text(meta, json.dumps(data, indent=2) + "\n")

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
        """Commit one finished chunk: its trajectories (if recorded), then its part."""
        if result.trajectory:
            self.trajectories.mkdir(exist_ok=True)
            buf = io.BytesIO()
            arrays = {k: result.trajectory[k] for k in TRAJECTORY_ARRAYS}
            np.savez_compressed(buf, run_id=np.array(chunk.run_ids), t=result.t, **arrays)
            atomic_write_bytes(self.trajectories / f"chunk-{chunk.chunk_id:06d}.npz",
                               buf.getvalue())
        sink = pa.BufferOutputStream()
        pq.write_table(chunk_table(self.plan, chunk, result), sink, compression="zstd")
        atomic_write_bytes(self.part_path(chunk.chunk_id), sink.getvalue().to_pybytes())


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
    table = pa.concat_tables([pq.read_table(f) for f in parts])
    return table.to_pandas().sort_values("run_id", kind="stable").reset_index(drop=True)
