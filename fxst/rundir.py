"""Run directories: ``trajectory.npz``, ``metrics.json``, ``config.json``, ``manifest.json``
(what computed the run: :func:`fxst.provenance.manifest`).

Writing never loses what is there: the folder is checked before any work starts
(:func:`prepare_out_dir`), and the files are written to temporary names first and renamed
into place only when all are written (a full disk leaves the folder as it was and names the
file: ``OSError`` with ``filename``). Reading checks what it reads: ``config.json`` through
:func:`fxst.config.scenario_from_config`, ``trajectory.npz`` without pickles.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import tempfile
import zipfile
import zlib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from fxst.config import scenario_from_config
from fxst.errors import MotionError, OutDirError, ScenarioError
from fxst.measures.metrics import Metrics
from fxst.provenance import manifest
from fxst.scenario import Scenario
from fxst.simulation import RunResult

__all__ = ["RUN_FILES", "OutDirError", "prepare_out_dir", "write_run", "read_run", "read_config",
           "read_trajectory", "metrics_document", "metrics_json", "versions", "atomic_write_bytes",
           "atomic_write_text", "atomic_write_files", "METRIC_SETTINGS"]

RUN_FILES = ("trajectory.npz", "metrics.json", "config.json", "manifest.json")



def versions() -> dict[str, str]:
    """Versions of fxst and of the libraries that decide the numbers."""
    out = {}
    for dist in ("fxst", "pin", "numpy", "example-robot-data"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def prepare_out_dir(path: str | Path, force: bool, owned: tuple[str, ...] = RUN_FILES,
                    refuse_other_files: bool = False) -> Path:
    """Check (and create) an output folder before any work is done.

    Refuses: a path that is a file; a folder already holding any of ``owned`` (unless
    ``force``); with ``refuse_other_files``, a non-empty folder (unless ``force``); a folder
    that cannot be created or written; an empty path.
    """
    if not str(path).strip():
        raise OutDirError(f"--out {str(path)!r} is empty; give a folder name, e.g. runs/run1")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutDirError(f"--out {str(path)!r} is a file, not a folder")
    if p.is_dir() and not force:
        held = [f for f in owned if (p / f).exists()]
        if held:
            raise OutDirError(f"--out {str(path)!r} already holds a run ({', '.join(held)}); "
                              "use --force to overwrite it or choose another folder")
        if refuse_other_files and any(p.iterdir()):
            raise OutDirError(f"--out {str(path)!r} is not empty; use --force to write into it "
                              "or choose an empty or new folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p, prefix=".fxst-write-test-"):
            pass
    except OSError as exc:
        raise OutDirError(f"--out {str(path)!r} is not writable: {exc.strerror or exc}") from None
    return p


def _stage(path: Path, data: bytes) -> Path:
    """Write ``data`` to a new temporary file beside ``path``; return its name.

    Raises:
        OSError: with ``filename = path`` (a full disk names the file it was writing).
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # what open() would give, not mkstemp's 0600
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def atomic_write_files(files: dict[Path, bytes]) -> None:
    """Write every file of ``files`` or none: each to a temporary name first, then all renamed.

    Raises:
        OSError: naming the file (``filename``) that could not be written; every file is then
            as it was before the call.
    """
    staged: dict[Path, Path] = {}
    try:
        for path, data in files.items():
            staged[path] = _stage(path, data)
        for path, tmp in staged.items():
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    finally:
        for tmp in staged.values():
            tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder (an ``OSError``
    names ``path``)."""
    atomic_write_files({Path(path): data})


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"


METRIC_SETTINGS = ("convergence_tol_rad", "accuracy_window_fraction")
"""The fields of :class:`fxst.measures.metrics.Metrics` that are settings, not measured values."""

STATUS_DEFINITIONS = {
    "status": "'ok': the run reached its horizon; 'failed': it stopped early (see failure), and "
              "every metric is then null",
    "failure": "why the run failed ('' for an ok run): the loop's reason, e.g. a non-finite "
               "state or a controller that raised",
}


def metrics_document(result: RunResult) -> dict[str, Any]:
    """The content of ``metrics.json``: ``status`` (``"ok"`` | ``"failed"``), ``failure`` (the
    reason, ``""`` if ok), every metric (all ``null`` for a failed run), the joints, the wall
    time and the definitions (those of the metrics, with ``status`` and ``failure``)."""
    metrics = result.metrics.to_dict()
    ok = bool(result.ok)
    doc: dict[str, Any] = {"status": "ok" if ok else "failed",
                           "failure": "" if ok else str(result.trajectory.failure or "failed")}
    if not ok:
        for f in dataclasses.fields(Metrics):
            if f.name not in METRIC_SETTINGS and f.name in metrics:
                metrics[f.name] = None
    doc.update(metrics)
    doc["definitions"] = {**metrics.get("definitions", {}), **STATUS_DEFINITIONS}
    doc["joints"] = list(result.trajectory.joint_names)
    doc["wall_time_s"] = result.wall_time_s
    return doc


def metrics_json(result: RunResult) -> str:
    """:func:`metrics_document` as standard JSON (a non-finite number written as ``null``): the
    text of ``metrics.json`` and of ``fxst run --json``."""
    return _json(_finite(metrics_document(result)))


def write_run(result: RunResult, path: str | Path) -> Path:
    """Write the run directory of ``result`` (into a folder checked by :func:`prepare_out_dir`):
    all of :data:`RUN_FILES`, or none of them.

    Raises:
        OSError: naming the file that could not be written (the folder is left as it was).
    """
    p = Path(path)
    buf = io.BytesIO()
    np.savez_compressed(buf, **result.trajectory.arrays())  # type: ignore[arg-type]
    config = {"scenario": result.scenario.to_dict(), "versions": versions()}
    atomic_write_files({
        p / "trajectory.npz": buf.getvalue(),
        p / "metrics.json": metrics_json(result).encode("utf-8"),
        p / "config.json": _json(config).encode("utf-8"),
        p / "manifest.json": _json(manifest()).encode("utf-8"),
    })
    return p


def _finite(obj: Any) -> Any:
    """Replace NaN/inf floats by None so that the JSON is standard."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def read_config(path: str | Path) -> Scenario:
    """The scenario of a ``config.json`` (or of the run folder holding one), validated by
    :func:`fxst.config.scenario_from_config`.

    Raises:
        OutDirError: no such file, or not JSON.
        ScenarioError: a key missing, unknown or of the wrong type (the message names the file
            and the key).
    """
    if not str(path).strip():
        raise OutDirError(f"--config {str(path)!r} is empty; give a config.json or its run "
                          "folder")
    p = Path(path)
    if p.is_dir():
        p = p / "config.json"
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OutDirError(f"config file not found: {str(p)!r}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise OutDirError(f"config file {str(p)!r} is not JSON: {exc}") from None
    try:
        return scenario_from_config(data)
    except ScenarioError as exc:
        raise ScenarioError(f"config file {str(p)!r}: {exc}") from None


TRAJECTORY_FORMAT_ERRORS = (ValueError, EOFError, zipfile.BadZipFile, zlib.error)
"""What ``numpy.load`` raises on a file that is not an ``.npz`` (random bytes: "pickled data"
with ``allow_pickle=False``; truncated: ``BadZipFile``, ``EOFError``; corrupt: ``zlib.error``)."""


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a ``trajectory.npz`` (no pickles: ``allow_pickle=False``).

    Raises:
        MotionError: the file is truncated, corrupt or not an ``.npz``.
        OSError: it cannot be opened (naming it).
    """
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except TRAJECTORY_FORMAT_ERRORS:
        raise MotionError(f"{p} is not a readable trajectory file (truncated or not an "
                          ".npz)") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise MotionError(f"{p} is not a readable trajectory file (an .npy array, not an .npz)")
    with z:
        try:
            return {k: z[k] for k in z.files}
        except TRAJECTORY_FORMAT_ERRORS:
            raise MotionError(f"{p} is not a readable trajectory file (truncated or not an "
                              ".npz)") from None


def read_run(path: str | Path) -> tuple[Scenario, dict[str, np.ndarray]]:
    """The scenario and trajectory arrays of a run folder."""
    p = Path(path)
    traj = p / "trajectory.npz"
    if not traj.is_file():
        raise OutDirError(f"run folder {str(path)!r} has no trajectory.npz")
    arrays = read_trajectory(traj)
    return read_config(p), arrays
