"""Run directories: ``trajectory.npz``, ``metrics.json``, ``config.json``.

Writing never loses what is there: the folder is checked before any work starts
(:func:`prepare_out_dir`), and each file is written to a temporary name and renamed into place.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from fxst.errors import OutDirError
from fxst.scenario import Scenario
from fxst.simulation import RunResult

__all__ = ["RUN_FILES", "OutDirError", "prepare_out_dir", "write_run", "read_run", "read_config",
           "versions", "atomic_write_bytes", "atomic_write_text"]

RUN_FILES = ("trajectory.npz", "metrics.json", "config.json")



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
    that cannot be created or written.
    """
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


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # what open() would give, not mkstemp's 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"


def write_run(result: RunResult, path: str | Path) -> Path:
    """Write the run directory of ``result`` (into a folder checked by :func:`prepare_out_dir`)."""
    p = Path(path)
    buf = io.BytesIO()
    np.savez_compressed(buf, **result.trajectory.arrays())
    atomic_write_bytes(p / "trajectory.npz", buf.getvalue())
    metrics = result.metrics.to_dict()
    metrics["joints"] = list(result.trajectory.joint_names)
    metrics["status"] = "ok" if result.ok else "failed"
    metrics["failure"] = result.trajectory.failure
    metrics["wall_time_s"] = result.wall_time_s
    atomic_write_text(p / "metrics.json", _json(_finite(metrics)))
    config = {"scenario": result.scenario.to_dict(), "versions": versions()}
    atomic_write_text(p / "config.json", _json(config))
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
    """The scenario of a ``config.json`` (or of the run folder holding one)."""
    p = Path(path)
    if p.is_dir():
        p = p / "config.json"
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise OutDirError(f"config file not found: {str(p)!r}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise OutDirError(f"config file {str(p)!r} is not JSON: {exc}") from None
    if not isinstance(data, dict) or "scenario" not in data:
        raise OutDirError(f"config file {str(p)!r} has no 'scenario' object")
    return Scenario.from_dict(data["scenario"])


def read_run(path: str | Path) -> tuple[Scenario, dict[str, np.ndarray]]:
    """The scenario and trajectory arrays of a run folder."""
    p = Path(path)
    traj = p / "trajectory.npz"
    if not traj.is_file():
        raise OutDirError(f"run folder {str(path)!r} has no trajectory.npz")
    with np.load(traj) as z:
        arrays = {k: z[k] for k in z.files}
    return read_config(p), arrays
