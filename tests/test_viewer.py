"""The meshcat viewer: the scene and animation it exports (checked against the two_link closed
form), the loopback-only server, the CLI's bad input, and — in a real headless Chromium driven
by Playwright — the HTML export (file://, every network request blocked) and the live page."""

from __future__ import annotations

import base64
import glob
import io
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest
import umsgpack

from fxst import Scenario, load_robot, simulate
from fxst.cli import main
from fxst.rundir import prepare_out_dir, write_run
from fxst.viewer import (
    MotionError,
    PortInUseError,
    frame_indices,
    html_animation,
    load_motion,
    make_motion,
    notebook_view,
    serve,
    write_html,
)
from fxst.viewer.scene import ARM_NODE, CAMERA_FOV_DEG, REFERENCE_NODE, end_effector_frame
from fxst.viewer.server import HOST, MeshcatServer

CHROMIUM = "/usr/bin/chromium"
L1, L2 = 1.0, 0.5  # Table 1 link lengths, m


# --- fixtures -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def two_link_run(tmp_path_factory):
    """A 5-s section 5.1 run (FixTC) at a 5e-4 s step, as a run directory."""
    result = simulate(Scenario(duration_s=5.0, dt_s=5e-4, control_period_s=5e-4))
    assert result.ok
    out = tmp_path_factory.mktemp("view") / "two_link"
    write_run(result, prepare_out_dir(out, force=False))
    return out


@pytest.fixture(scope="module")
def ur5_run(tmp_path_factory):
    """A 5-s ur5 run (its default scenario) at a 1e-3 s step, as a run directory."""
    result = simulate(Scenario(robot="ur5", duration_s=5.0, dt_s=1e-3, control_period_s=1e-3))
    assert result.ok
    out = tmp_path_factory.mktemp("view") / "ur5"
    write_run(result, prepare_out_dir(out, force=False))
    return out


def commands(page: str) -> list[dict]:
    """The meshcat commands inlined in a static HTML page (base64 msgpack, in order)."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)',
                       page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def closed_form(q: np.ndarray) -> dict[str, np.ndarray]:
    """World positions (m) of the two_link's link-box centres and tool, from the URDF by hand:
    links along +y, joints about +x, so a point (0, y, 0) of link i is at
    (0, y cos θ, y sin θ) from its joint, θ = q1 (+ q2)."""
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    elbow = np.stack([0 * q1, L1 * np.cos(q1), L1 * np.sin(q1)], axis=1)
    along = np.stack([0 * q1, np.cos(q12), np.sin(q12)], axis=1)
    along1 = np.stack([0 * q1, np.cos(q1), np.sin(q1)], axis=1)
    return {"link1_0": 0.5 * along1, "link2_0": elbow + 0.25 * along, "tool": elbow + L2 * along}


# --- frames and motion --------------------------------------------------------------------

def test_frame_indices_downsample_to_60_fps():
    t = np.arange(50001) * 1e-4  # 5 s at the paper's plant step
    idx = frame_indices(t)
    assert idx[0] == 0 and idx[-1] == 50000 and np.all(np.diff(idx) > 0)
    assert len(idx) == 301
    np.testing.assert_allclose(np.diff(t[idx]), 1 / 60, atol=1e-4)
    fast = frame_indices(t, speed=2.0)
    assert len(fast) == 151
    np.testing.assert_allclose(np.diff(t[fast]), 2 / 60, atol=1e-4)
    coarse = np.arange(11) * 0.1  # fewer samples than frames: every sample, once
    np.testing.assert_array_equal(frame_indices(coarse), np.arange(11))
    with pytest.raises(ValueError, match="speed"):
        frame_indices(t, speed=0.0)


def test_motion_checks_the_joint_count_and_cuts_a_failed_run(two_link):
    t = np.linspace(0, 1, 11)
    with pytest.raises(MotionError, match="3 joint columns.*nq = 2"):
        make_motion(two_link, t, np.zeros((11, 3)), np.zeros((11, 3)))
    with pytest.raises(MotionError, match=r"shape \(10, 2\)"):
        make_motion(two_link, t, np.zeros((10, 2)), np.zeros((11, 2)))
    q = np.zeros((11, 2))
    q[7:] = np.nan
    m = make_motion(two_link, t, q, np.zeros((11, 2)))
    assert len(m.t) == 7 and m.truncated_at_s == pytest.approx(0.7)
    with pytest.raises(MotionError, match="increase"):
        make_motion(two_link, t[::-1].copy(), np.zeros((11, 2)), np.zeros((11, 2)))


def test_end_effector_frames(two_link):
    assert two_link.model.frames[end_effector_frame(two_link.model)].name == "tool"
    ur5 = load_robot("ur5")
    assert ur5.model.frames[end_effector_frame(ur5.model)].name == "tool0"


# --- the exported scene, against the closed form ------------------------------------------

def test_html_holds_arm_ghost_paths_camera_and_animation(two_link_run):
    motion = load_motion(two_link_run)
    page, info = html_animation(motion, speed=2.0)
    cmds = commands(page)
    assert "MeshCat.Viewer" in page and "<script src" not in page  # the viewer is inlined

    idx = frame_indices(motion.t, speed=2.0)
    assert info.frames == len(idx) == 151 and info.playback_s == pytest.approx(2.5)
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    for node in ("link1_0", "link1_1", "link2_0", "link2_1", "base_link_0"):
        assert f"/meshcat/{ARM_NODE}/visuals/{node}" in objects
        ghost = objects[f"/meshcat/{REFERENCE_NODE}/visuals/{node}"]
        material = ghost["materials"][0]
        assert material["transparent"] and 0 < material["opacity"] < 1

    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"]["play"] and math.isinf(anim["options"]["repetitions"])
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    for root, q in ((ARM_NODE, motion.q[idx]), (REFERENCE_NODE, motion.q_ref[idx])):
        expected = closed_form(q)
        clip = clips[f"/meshcat/{root}/visuals/link2_0"]
        assert clip["fps"] == 2.0  # key times are simulated seconds: played at 2× real time
        tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
        times = np.array([k["time"] for k in tracks[".position"]])
        np.testing.assert_allclose(times, motion.t[idx] - motion.t[0], atol=1e-12)
        pos = np.array([k["value"] for k in tracks[".position"]])
        np.testing.assert_allclose(pos, expected["link2_0"], atol=1e-9)
        quat = np.array([k["value"] for k in tracks[".quaternion"]])  # x, y, z, w
        half = (q[:, 0] + q[:, 1]) / 2
        np.testing.assert_allclose(np.abs(quat[:, 0] * np.sin(half) + quat[:, 3] * np.cos(half)),
                                   1.0, atol=1e-9)  # a rotation about x by q1 + q2
        np.testing.assert_allclose(quat[:, 1:3], 0.0, atol=1e-9)

    lines = {p.rsplit("/", 1)[1]: o for p, o in objects.items() if "/paths/" in p}
    assert set(lines) == {"actual", "reference"}
    for name, q in (("actual", motion.q[idx]), ("reference", motion.q_ref[idx])):
        geom = lines[name]["geometries"][0]["data"]["attributes"]["position"]
        pts = np.frombuffer(geom["array"].data, dtype=np.float32).reshape(-1, 3)
        np.testing.assert_allclose(pts, closed_form(q)["tool"], atol=1e-5)

    # the camera: set through the scene tree, and every point drawn is inside its view cone
    (cam,) = [c for c in cmds if c["type"] == "set_property"
              and c["path"] == "/Cameras/default/rotated/<object>"]
    assert cam["property"] == "position"
    x, y_up, minus_y = cam["value"]
    cam_world = np.array([x, -minus_y, y_up])
    np.testing.assert_allclose(cam_world, info.camera_position_m, atol=1e-12)
    drawn = np.concatenate([closed_form(motion.q[idx])[k] for k in ("link1_0", "tool")]
                           + [closed_form(motion.q_ref[idx])["tool"], np.zeros((1, 3))])
    to_points = drawn - cam_world
    cos = to_points @ (-cam_world) / (np.linalg.norm(to_points, axis=1)
                                      * np.linalg.norm(cam_world))
    assert np.degrees(np.arccos(cos.min())) < CAMERA_FOV_DEG / 2 - 3


def test_notebook_view_inlines_the_static_page(two_link_run):
    import html

    out = notebook_view(two_link_run).data
    m = re.fullmatch(r'<div style="[^"]*"><iframe srcdoc="([^"]*)" style="[^"]*"></iframe></div>',
                     out)
    assert m is not None
    inner = html.unescape(m.group(1))
    assert "MeshCat.Viewer" in inner and len(commands(inner)) > 20


def test_html_sizes_and_mesh_inlining(two_link_run, ur5_run, tmp_path):
    """Performance targets that are not timings (timings: benchmarks/bench_viewer.py)."""
    a = tmp_path / "two_link.html"
    b = tmp_path / "ur5.html"
    write_html(two_link_run, a)
    write_html(ur5_run, b)
    assert a.stat().st_size <= 5e6
    assert b.stat().st_size <= 15e6
    ur5_objects = [c for c in commands(b.read_text()) if c["type"] == "set_object"]
    dae = [c for c in ur5_objects if c["object"]["object"].get("format") == "dae"]
    assert len(dae) == 7  # the arm's visual meshes, inlined (the ghost uses collision meshes)


# --- the server -----------------------------------------------------------------------------

def _refused(host: str, port: int) -> bool:
    try:
        socket.create_connection((host, port), timeout=2).close()
    except OSError:
        return True
    return False


def test_server_listens_on_loopback_only_and_stops():
    threads_before = set(threading.enumerate())
    with MeshcatServer(port=0) as server:
        assert server.web_url == f"http://{HOST}:{server.port}/static/"
        assert server.zmq_url.startswith(f"tcp://{HOST}:")
        assert urllib.request.urlopen(server.web_url, timeout=5).status == 200
        # bound to 127.0.0.1, not to every interface: another loopback address is refused
        assert _refused("127.0.1.1", server.port)
        with pytest.raises(PortInUseError, match=f"port {server.port} on 127.0.0.1"):
            MeshcatServer(port=server.port)
    assert not server.running
    assert _refused(HOST, server.port)
    assert set(threading.enumerate()) <= threads_before


# --- CLI: bad input -------------------------------------------------------------------------

def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_view_bad_input(two_link_run, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run_cli(capsys, "view", empty)
    assert code == 2 and "has no trajectory.npz" in err and err.count("\n") == 1

    wrong = tmp_path / "wrong"
    shutil.copytree(two_link_run, wrong)
    with np.load(wrong / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["q"] = np.hstack([arrays["q"], arrays["q"][:, :1]])
    np.savez(wrong / "trajectory.npz", **arrays)
    code, _, err = run_cli(capsys, "view", wrong, "--html", tmp_path / "w.html")
    assert code == 2 and "3 joint columns" in err and "nq = 2" in err
    assert err.count("\n") == 1 and not (tmp_path / "w.html").exists()

    with socket.socket() as busy:
        busy.bind((HOST, 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, _, err = run_cli(capsys, "view", two_link_run, "--port", port)
    assert code == 2 and f"port {port} on 127.0.0.1 is already in use" in err
    assert err.count("\n") == 1

    kept = tmp_path / "kept.html"
    kept.write_text("mine")
    code, _, err = run_cli(capsys, "view", two_link_run, "--html", kept)
    assert code == 2 and "already exists" in err and kept.read_text() == "mine"
    code, _, err = run_cli(capsys, "view", two_link_run, "--speed", "-1")
    assert code == 2 and "--speed" in err


def test_view_html_command(two_link_run, tmp_path, capsys):
    out = tmp_path / "sub" / "run.html"
    code, stdout, _ = run_cli(capsys, "view", two_link_run, "--html", out, "--speed", "0.5")
    assert code == 0 and f"wrote {out}" in stdout and "601 frames" in stdout
    assert out.stat().st_size > 0 and oct(out.stat().st_mode & 0o777) != "0o600"


# --- in a real browser ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def browser():
    """Debian's headless Chromium driven by Playwright (never `playwright install`)."""
    if not os.path.exists(CHROMIUM) or shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing: .ci/run installs Debian's chromium")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--enable-unsafe-swiftshader"])
        yield b
        b.close()


def _node_names(robot, root: str, collision_for_ghost: bool = False) -> list[str]:
    coll, vis = robot.geometry_models()
    geoms = coll if collision_for_ghost and coll.ngeoms else vis
    return [f"meshcat/{root}/visuals/{g.name}" for g in geoms.geometryObjects]


WAIT_MESHES = """(nodes) => typeof viewer !== 'undefined' && nodes.every(path => {
    let n = viewer.scene_tree;
    for (const k of path.split('/')) { n = n.children[k]; if (n === undefined) return false; }
    const o = n.children['<object>'];
    return o !== undefined && o.object.isMesh
        && o.object.geometry.attributes.position !== undefined
        && o.object.geometry.attributes.position.count > 0;
}) && viewer.animator.actions.length > 0"""

SET_VISIBLE = """([path, visible]) => {
    let n = viewer.scene_tree;
    for (const k of path.split('/')) n = n.children[k];
    n.object.visible = visible;
    viewer.set_dirty();
}"""


def _frame(page) -> np.ndarray:
    """The canvas as an (H, W, 3) uint8 array, after a fresh render."""
    from PIL import Image

    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    png = page.locator("#meshcat-pane canvas").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def _hsv(pixels: np.ndarray) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.fromarray(pixels.reshape(1, -1, 3)).convert("HSV")).reshape(-1, 3)


def _arm_pixels(page) -> np.ndarray:
    """The arm alone at the current time: with the ghost and paths hidden, the pixels that
    change when the arm is hidden too; returns their colours ``(P, 3)``."""
    page.evaluate(SET_VISIBLE, [f"meshcat/{REFERENCE_NODE}", False])
    page.evaluate(SET_VISIBLE, ["meshcat/fxst/paths", False])
    shown = _frame(page)
    page.evaluate(SET_VISIBLE, [f"meshcat/{ARM_NODE}", False])
    hidden = _frame(page)
    page.evaluate(SET_VISIBLE, [f"meshcat/{ARM_NODE}", True])
    page.evaluate(SET_VISIBLE, [f"meshcat/{REFERENCE_NODE}", True])
    page.evaluate(SET_VISIBLE, ["meshcat/fxst/paths", True])
    mask = np.abs(shown.astype(int) - hidden).max(axis=2) > 30
    return shown[mask]


def _assert_arm_colour(robot_name: str, pixels: np.ndarray) -> None:
    """Pixels of the arm's own colours: two_link's blue and orange links (URDF materials);
    the UR5's greys and grey-blue (its Collada materials, low saturation)."""
    assert len(pixels) > 1500, f"only {len(pixels)} pixels of the arm drawn"
    h, s, _ = _hsv(pixels).T.astype(int)
    if robot_name == "two_link":
        orange = (h >= 8) & (h <= 30) & (s > 120)   # link_orange 0.90 0.45 0.10: hue 25°
        blue = (h >= 145) & (h <= 170) & (s > 120)  # link_blue 0.15 0.35 0.80: hue 222°
        assert orange.sum() > 200 and blue.sum() > 500, (orange.sum(), blue.sum())
    else:
        grey = s < 110  # the UR5's materials have a saturation of at most 0.39 (= 99/255)
        assert grey.mean() > 0.8, grey.mean()


@pytest.mark.parametrize("robot_name", ["two_link", "ur5"])
def test_html_plays_offline_in_chromium(browser, robot_name, two_link_run, ur5_run, tmp_path):
    run_dir = two_link_run if robot_name == "two_link" else ur5_run
    robot = load_robot(robot_name)
    html = tmp_path / f"{robot_name}.html"
    write_html(run_dir, html)
    url = html.resolve().as_uri()
    context = browser.new_context(viewport={"width": 800, "height": 600}, offline=True)
    requested = _block_requests(context, lambda u: u == url or u.startswith("data:"))
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    nodes = _node_names(robot, ARM_NODE) + _node_names(robot, REFERENCE_NODE, True)
    page.wait_for_function(WAIT_MESHES, arg=nodes, timeout=30_000)
    assert page.evaluate("() => fetch('http://127.0.0.1:9/').then(() => 'ok', () => 'blocked')"
                         ) == "blocked"
    assert requested == ["http://127.0.0.1:9/"] and errors == []

    # it plays by itself
    t0 = page.evaluate("() => viewer.animator.actions[0].time")
    time.sleep(0.3)
    assert page.evaluate("() => viewer.animator.playing")
    # time moved on (it may have wrapped past the end of a looping clip meanwhile)
    assert page.evaluate("() => viewer.animator.actions[0].time") != t0

    # the arm is drawn in its colours, and a later frame differs from the first
    page.evaluate("() => { viewer.animator.pause(); viewer.animator.seek(0); }")
    first = _arm_pixels(page)
    _assert_arm_colour(robot_name, first)
    page.evaluate(SET_VISIBLE, [f"meshcat/{REFERENCE_NODE}", False])
    page.evaluate(SET_VISIBLE, ["meshcat/fxst/paths", False])
    at_start = _frame(page)
    page.evaluate("() => viewer.animator.seek(viewer.animator.duration / 2)")
    later = _frame(page)
    moved = (np.abs(at_start.astype(int) - later).max(axis=2) > 30).sum()
    assert moved > 500, f"only {moved} pixels changed between t = 0 and mid-run"
    context.close()


def _block_requests(context, allowed) -> list[str]:
    """Abort every request of ``context`` whose URL ``allowed(url)`` rejects; returns the list
    the aborted URLs are appended to."""
    requested: list[str] = []

    def block(route):
        if allowed(route.request.url):
            route.continue_()
        else:
            requested.append(route.request.url)
            route.abort()

    context.route("**/*", block)
    return requested


def _children(pid: int) -> list[str]:
    return [c for f in glob.glob(f"/proc/{pid}/task/*/children")
            for c in open(f).read().split()]


def test_live_view_in_chromium_then_ctrl_c(browser, two_link_run, two_link):
    proc = subprocess.Popen([sys.executable, "-m", "fxst.cli", "view", str(two_link_run),
                             "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("meshcat: http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split()[1]
        port = int(url.split(":")[2].split("/")[0])
        assert "Ctrl-C" in proc.stdout.readline()
        assert _children(proc.pid) == []  # the server runs in the process: nothing to leave

        context = browser.new_context(viewport={"width": 800, "height": 600})
        requested = _block_requests(
            context, lambda u: u.startswith(f"http://127.0.0.1:{port}/"))
        page = context.new_page()
        page.goto(url)
        nodes = _node_names(two_link, ARM_NODE) + _node_names(two_link, REFERENCE_NODE, True)
        page.wait_for_function(WAIT_MESHES, arg=nodes, timeout=30_000)
        assert requested == []
        page.evaluate("() => { viewer.animator.pause(); viewer.animator.seek(0.5); }")
        _assert_arm_colour("two_link", _arm_pixels(page))
        # Ctrl-C with the browser still connected
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
        context.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "stopped" in out and "Traceback" not in err
    assert _refused(HOST, port)


def test_run_view_serves_then_stops(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "fxst.cli", "run", "--duration", "0.2",
                             "--view"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 60
        url = None
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("meshcat: "):
                url = line.split()[1]
                break
        assert url is not None and url.startswith("http://127.0.0.1:"), proc.stderr.read()
        assert urllib.request.urlopen(url, timeout=5).status == 200
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0 and "Traceback" not in err, err


def test_serve_api_starts_and_stops(two_link_run):
    with serve(two_link_run, port=0) as live:
        page = urllib.request.urlopen(live.url, timeout=5).read().decode()
        assert "viewer.connect()" in page and live.info.frames == 301
    assert _refused(HOST, live.server.port)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-x", "-q"]))
