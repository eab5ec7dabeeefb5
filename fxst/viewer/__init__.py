"""See a run in a browser with meshcat: live, as one self-contained HTML file, or in a notebook.

>>> from fxst.viewer import write_html, serve, notebook_view
>>> write_html("results/run1", "run1.html")            # doctest: +SKIP
>>> with serve("results/run1") as live:                # doctest: +SKIP
...     print(live.url)                                # http://127.0.0.1:7000/static/
>>> notebook_view("results/run1")                      # doctest: +SKIP

What is drawn (see :mod:`fxst.viewer.scene`): the arm at ``q(t)``, a translucent ghost at the
reference ``q_ref(t)``, the end-effector's actual and reference paths, a camera that holds all
of it; the recorded samples down-sampled to ~60 frames per second of playback, played at real
time × ``speed``. The meshcat server binds to 127.0.0.1 only (:mod:`fxst.viewer.server`).
"""

from __future__ import annotations

import html as html_lib
import os
from dataclasses import dataclass
from pathlib import Path

from fxst.errors import OutDirError
from fxst.robots.robot import Robot
from fxst.simulation import RunResult
from fxst.viewer.motion import (
    DEFAULT_FPS,
    Motion,
    MotionError,
    frame_indices,
    load_motion,
    make_motion,
    motion_from_result,
)
from fxst.viewer.scene import SceneInfo, build_scene
from fxst.viewer.server import HOST, MeshcatServer, PortInUseError

__all__ = ["Motion", "MotionError", "SceneInfo", "LiveView", "PortInUseError", "HOST",
           "as_motion", "check_html_target", "make_motion", "load_motion", "motion_from_result",
           "frame_indices", "html_animation", "write_html", "serve", "notebook_view"]

Source = Motion | RunResult | str | Path


def as_motion(source: Source, robot: Robot | None = None) -> Motion:
    """A :class:`Motion` from a run folder, a :class:`~fxst.simulation.RunResult` or a motion."""
    if isinstance(source, Motion):
        return source
    if isinstance(source, RunResult):
        return motion_from_result(source, robot)
    return load_motion(source, robot)


def html_animation(source: Source, speed: float = 1.0, fps: float = DEFAULT_FPS
                   ) -> tuple[str, SceneInfo]:
    """The run as one self-contained HTML page (meshcat's viewer script, meshes and animation
    inlined by ``Visualizer.static_html()``; opens offline) and what was drawn."""
    motion = as_motion(source)
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        info = build_scene(vis, motion, speed=speed, fps=fps)
        page = vis.static_html()
    return page, info


def write_html(source: Source, path: str | Path, speed: float = 1.0, force: bool = False,
               fps: float = DEFAULT_FPS) -> SceneInfo:
    """Write :func:`html_animation` to ``path`` (refused if it exists, unless ``force``).

    The file is written to a temporary name and renamed, so an existing file is never left
    half-written.
    """
    from fxst.rundir import atomic_write_text

    p = check_html_target(path, force)
    page, info = html_animation(source, speed=speed, fps=fps)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(p, page)
    except OSError as exc:
        raise OutDirError(f"cannot write --html {str(path)!r}: {exc.strerror or exc}") from None
    return info


def check_html_target(path: str | Path, force: bool) -> Path:
    """Check, before any work, that an HTML file can be written at ``path`` (its folder is
    created only when the file is written).

    Raises:
        OutDirError: ``path`` is empty, a folder, exists (without ``force``), or cannot be written.
    """
    if not str(path).strip():
        raise OutDirError(f"--html {str(path)!r} is empty; give a file name, e.g. run.html")
    p = Path(path)
    if p.is_dir():
        raise OutDirError(f"--html {str(path)!r} is a folder; give a file name, e.g. run.html")
    if p.exists() and not force:
        raise OutDirError(f"--html {str(path)!r} already exists; use --force to overwrite it or "
                         "choose another name")
    folder = p.absolute().parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise OutDirError(f"--html {str(path)!r} cannot be written: {str(folder)!r} is not a "
                         "writable folder")
    return p


@dataclass
class LiveView:
    """A running live view (from :func:`serve`): ``url`` to open, ``info`` on what was drawn;
    :meth:`close` (or leaving the ``with`` block) stops the server."""

    server: MeshcatServer
    info: SceneInfo

    @property
    def url(self) -> str:
        """The page to open in a browser."""
        return self.server.web_url

    def close(self) -> None:
        """Stop the meshcat server."""
        self.server.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(source: Source, port: int | None = None, speed: float = 1.0,
          fps: float = DEFAULT_FPS) -> LiveView:
    """Start meshcat on 127.0.0.1 (``port``: ``None`` = first free from 7000, ``0`` = any free
    one) with the run playing; every browser that opens :attr:`LiveView.url` gets the scene."""
    motion = as_motion(source)
    server = MeshcatServer(port=port)
    try:
        info = build_scene(server.visualizer(), motion, speed=speed, fps=fps)
    except BaseException:
        server.close()
        raise
    return LiveView(server, info)


def notebook_view(source: Source, speed: float = 1.0, height_px: int = 480):
    """The run embedded in a Jupyter notebook: the static HTML inline (an ``<iframe srcdoc>``;
    live meshcat in a notebook is fragile). Returns an ``IPython.display.HTML``."""
    from IPython.display import HTML

    page, _ = html_animation(source, speed=speed)
    return HTML(f'<div style="width: 100%; height: {int(height_px)}px">'
                f'<iframe srcdoc="{html_lib.escape(page, quote=True)}" '
                'style="width: 100%; height: 100%; border: none"></iframe></div>')
