"""``fxst view``: play a run in the browser with meshcat (live), or write it as one HTML file."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import warnings
import webbrowser
from collections.abc import Iterator

from fxst.cli.common import (
    add_force_argument,
    add_html_argument,
    add_view_arguments,
    port_number,
)
from fxst.errors import UsageError

#: ``add_view_arguments`` and ``port_number`` live in :mod:`fxst.cli.common` (named here too)
__all__ = ["add_parser", "add_view_arguments", "port_number", "play_live", "one_line_warnings"]


@contextlib.contextmanager
def one_line_warnings(prog: str, file=None) -> Iterator[None]:
    """Print each warning raised inside the block as one line ``<prog>: warning: <message>``
    (e.g. a mesh file that cannot be found), not as the ``warnings`` module's two lines."""
    with warnings.catch_warnings(record=True) as caught:
        for category in (DeprecationWarning, PendingDeprecationWarning):  # libraries' own
            warnings.simplefilter("ignore", category)
        warnings.simplefilter("default", UserWarning)  # fxst's RobotWarning among them
        try:
            yield
        finally:
            out = file if file is not None else sys.stderr
            seen = set()
            for w in caught:
                msg = " ".join(str(w.message).split())
                if msg not in seen:
                    seen.add(msg)
                    print(f"{prog}: warning: {msg}", file=out, flush=True)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst view``."""
    p = sub.add_parser("view", help="see a run in the browser (meshcat), live or as an HTML file",
                       description="Play a run directory in the browser with meshcat: the arm, "
                       "a translucent ghost at the reference q_ref(t), the end-effector's actual "
                       "and reference paths. Live (default): starts meshcat on 127.0.0.1, prints "
                       "the URL and serves until Ctrl-C. With --html: writes one self-contained "
                       "HTML file (opens offline) and exits.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (trajectory.npz, "
                   "config.json), e.g. written by `fxst run --out`")
    add_html_argument(p, "write a self-contained HTML animation to FILE instead of serving")
    add_force_argument(p, "overwrite --html FILE if it exists")
    add_view_arguments(p)
    p.set_defaults(func=view_command)


def play_live(source, port: int | None, speed: float, open_browser: bool = False,
              file=None, prog: str = "fxst view") -> int:
    """Serve ``source`` (run folder, RunResult or Motion) on 127.0.0.1 until Ctrl-C; stop the
    server cleanly then. Returns the exit status (0). Warnings (a missing mesh) are one line
    each on stderr, ``<prog>: warning: ...``."""
    from fxst.viewer import serve

    file = file if file is not None else sys.stdout  # looked up now: stdout may be replaced
    with one_line_warnings(prog):
        live = serve(source, port=port, speed=speed)
    try:
        info = live.info
        print(f"meshcat: {live.url}", file=file)
        print(f"playing {info.frames} frames, {info.playback_s:.3g} s at {info.speed:g}× real "
              "time, looped; Ctrl-C to stop", file=file, flush=True)
        if open_browser:
            webbrowser.open(live.url, new=2)
        while live.server.running:
            time.sleep(0.2)
        raise RuntimeError("the meshcat server stopped unexpectedly")
    except KeyboardInterrupt:
        print("stopped", file=file, flush=True)
        return 0
    finally:
        live.close()


def view_command(args: argparse.Namespace) -> int:
    """``fxst view``."""
    from fxst.viewer import check_html_target, load_motion, write_html

    if args.html is not None:
        if args.port is not None:
            raise UsageError("--port is for the live viewer; --html writes a file and serves "
                             "nothing")
        if args.open:
            raise UsageError("--open is for the live viewer; --html writes a file and serves "
                             "nothing")
        check_html_target(args.html, args.force)
    elif args.force:
        raise UsageError("--force applies to --html FILE only")
    motion = load_motion(args.run_dir)
    if motion.truncated_at_s is not None:
        print(f"note: the run failed at t = {motion.truncated_at_s:g} s; showing it up to there",
              file=sys.stderr)
    if args.html is None:
        return play_live(motion, args.port, args.speed, args.open)
    with one_line_warnings("fxst view"):
        info = write_html(motion, args.html, speed=args.speed, force=args.force)
    size_mb = os.path.getsize(args.html) / 1e6
    print(f"wrote {args.html} ({size_mb:.2f} MB, {info.frames} frames, {info.playback_s:.3g} s "
          f"at {info.speed:g}× real time)")
    return 0
