"""Provenance of a result: what computed it (``manifest.json`` of a run folder, ``manifest`` of
``bench.json``).

:func:`manifest` gives fxst's version and, when fxst runs from a git checkout, its commit and
whether the work tree had changes (``git`` in a subprocess; no git, or not a checkout: ``None``);
Python's version and implementation, the platform, the CPU model (``/proc/cpuinfo``; ``None``
where it cannot be read), and the versions of the libraries that decide or store the numbers
(:data:`LIBRARIES`, read by :mod:`importlib.metadata`: nothing is imported).
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

__all__ = ["manifest", "library_versions", "git_state", "cpu_model", "LIBRARIES",
           "DECIDING", "NOT_INSTALLED"]

#: the distributions whose versions a manifest records
LIBRARIES = ("fxst", "pin", "numpy", "scipy", "mujoco", "optuna", "example-robot-data",
             "pandas", "pyarrow")
#: those whose version decides a run's numbers (a bench resumes only with the same ones)
DECIDING = ("fxst", "pin", "numpy", "scipy", "mujoco")
#: the version recorded for a distribution that is not installed
NOT_INSTALLED = "not installed"
_GIT_TIMEOUT_S = 5.0


def library_versions() -> dict[str, str]:
    """``{distribution: version}`` for every one of :data:`LIBRARIES`."""
    out = {}
    for dist in LIBRARIES:
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = NOT_INSTALLED
    return out


def _git(root: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=_GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state(path: Path | None = None) -> dict[str, Any]:
    """``{"commit": sha or None, "dirty": bool or None}`` of the checkout holding ``path``
    (default: this fxst package): ``None`` values when it is not in a git work tree or git is
    absent."""
    pkg = Path(path) if path is not None else Path(__file__).resolve().parent
    top = _git(pkg, "rev-parse", "--show-toplevel")
    if not top or (path is None and Path(top).resolve() / "fxst" != pkg):
        return {"commit": None, "dirty": None}  # not fxst's own checkout (e.g. a venv in one)
    commit = _git(Path(top), "rev-parse", "HEAD")
    status = _git(Path(top), "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def cpu_model() -> str | None:
    """The CPU's ``model name`` from ``/proc/cpuinfo`` (else :func:`platform.processor`, or
    None)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def manifest() -> dict[str, Any]:
    """What computed a result: fxst's version and git state, Python, the platform, the CPU
    and the library versions (JSON-ready; see the module docstring)."""
    libs = library_versions()
    return {
        "fxst": libs["fxst"], "git": git_state(),
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "platform": platform.platform(), "machine": platform.machine(),
        "cpu": cpu_model(), "cpu_count": os.cpu_count(),
        "versions": libs,
    }

