"""The robots available by name.

Only ``two_link`` (the paper's arm, shipped in ``robots/``) for now; a name that is not in the
catalogue is taken as a path to a URDF file.
"""

from __future__ import annotations

import difflib
from pathlib import Path

from fxst.robot import Robot, RobotError, load_urdf, robots_dir

__all__ = ["available_robots", "load"]


def _own_robots() -> dict[str, Path]:
    root = robots_dir()
    return {p.stem: p for p in sorted(root.glob("*/*.urdf"))}


def available_robots() -> dict[str, str]:
    """Names of the robots loadable by name, each with a one-line description of its source."""
    return {name: f"fxst robots/{path.parent.name}/{path.name}"
            for name, path in _own_robots().items()}


def load(name_or_path: str, package_dirs: tuple[str, ...] = ()) -> Robot:
    """Load a robot by name, or by path when the string names an existing file or ends in .urdf."""
    own = _own_robots()
    if name_or_path in own:
        path = own[name_or_path]
        return load_urdf(path, name=name_or_path, package_dirs=(str(path.parent),) + package_dirs)
    if name_or_path.endswith(".urdf") or Path(name_or_path).exists():
        return load_urdf(name_or_path, package_dirs=package_dirs)
    close = difflib.get_close_matches(name_or_path, list(available_robots()), n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise RobotError(f"unknown robot {name_or_path!r}{hint}; "
                     f"known: {', '.join(available_robots())}, or a path to a .urdf file")
