"""The meshcat scene of a run: the arm, its reference ghost, the end-effector paths, the camera,
and one meshcat animation that plays them.

The geometry is loaded by Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer`; the
placements of every geometry object at every frame come from Pinocchio
(``forwardKinematics`` + ``updateGeometryPlacements``) and are written into a
:class:`meshcat.animation.Animation` (position and quaternion tracks per object), so the browser
plays the run by itself, live or from a static HTML file.

Pinocchio 4.1's camera helpers call ``set_cam_pos``/``set_cam_target``, which meshcat 0.3.2 does
not have; the camera is set here through meshcat's scene tree instead (``/Cameras/default``
and the ``position`` property of ``/Cameras/default/rotated/<object>``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from fxst.viewer.motion import DEFAULT_FPS, Motion, frame_indices

with warnings.catch_warnings():  # meshcat 0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", message="zmq.eventloop.ioloop is deprecated",
                            category=DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import loadMesh as _pin_load_mesh

try:  # Pinocchio's meshes are coal BVH models when Pinocchio is built with coal
    import coal as _coal
except ImportError:  # pragma: no cover
    _coal = None

__all__ = ["ARM_NODE", "REFERENCE_NODE", "PATHS_NODE", "GHOST_RGBA", "SceneInfo",
           "end_effector_frame", "build_scene"]

ARM_NODE = "fxst/arm"
"""meshcat path (under ``/meshcat``) of the arm at ``q(t)``."""
REFERENCE_NODE = "fxst/reference"
"""meshcat path of the translucent ghost at ``q_ref(t)``."""
PATHS_NODE = "fxst/paths"
"""meshcat path of the end-effector path lines (``actual`` and ``reference``)."""

GHOST_RGBA = (0.15, 0.75, 0.35, 0.35)
"""Colour and opacity of the reference ghost."""
ACTUAL_PATH_COLOR = 0xC0178A
"""Colour of the end-effector's actual path (magenta)."""
REFERENCE_PATH_COLOR = 0x1E9E4A
"""Colour of the end-effector's reference path (green, like the ghost)."""

CAMERA_FOV_DEG = 75.0
"""Vertical field of view of meshcat's default perspective camera, degrees."""
_CAMERA_ELEVATION_RAD = math.radians(20.0)


@dataclass(frozen=True)
class SceneInfo:
    """What :func:`build_scene` put in the scene.

    Attributes:
        frames: number of animation frames.
        playback_s: duration of one play-through, s (simulated time / speed).
        speed: playback speed, × real time.
        arm_nodes, reference_nodes: meshcat paths of the geometry objects of the arm and ghost.
        end_effector_frame: Pinocchio frame whose path is drawn.
        camera_position_m: camera position in the world frame, m (it looks at the origin).
        scene_radius_m: radius about the origin of everything drawn, m.
        times_s: ``(F,)`` simulated time of each frame, s (from the first sample).
        end_effector_path_m, reference_path_m: ``(F, 3)`` end-effector positions at ``q`` and
            at ``q_ref``, world frame, m (the two lines drawn).
    """

    frames: int
    playback_s: float
    speed: float
    arm_nodes: tuple[str, ...]
    reference_nodes: tuple[str, ...]
    end_effector_frame: str
    camera_position_m: tuple[float, float, float]
    scene_radius_m: float
    times_s: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.zeros(0))
    end_effector_path_m: np.ndarray = field(repr=False, compare=False,
                                            default_factory=lambda: np.zeros((0, 3)))
    reference_path_m: np.ndarray = field(repr=False, compare=False,
                                         default_factory=lambda: np.zeros((0, 3)))


def end_effector_frame(model: pin.Model) -> int:
    """Id of the end-effector frame: of the frames attached to the last joint, the one farthest
    from it (the tip of a serial arm, e.g. ``tool`` for two_link); the last such frame on ties."""
    last = model.njoints - 1
    best, best_d = None, -1.0
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != last or frame.type == pin.FrameType.JOINT:
            continue
        d = float(np.linalg.norm(frame.placement.translation))
        if d >= best_d - 1e-12:
            best, best_d = fid, max(d, best_d)
    if best is None:
        return model.getFrameId(model.names[last])
    return best


class _GhostVisualizer(MeshcatVisualizer):
    """Pinocchio's meshcat visualizer, with mesh files sent as plain triangle geometry (taken
    from the mesh Pinocchio loaded) so that the override colour applies and the shading does not
    depend on the file: meshcat 0.3.2 ignores a material given with a Collada *object* (it keeps
    the file's colours), and STL files with zero normals (UR5's collision meshes) render black.
    Normals are then computed by meshcat in the browser."""

    def loadMeshFromFile(self, geometry_object):  # noqa: N802 (Pinocchio's name)
        geom = geometry_object.geometry
        if _coal is not None and isinstance(geom, _coal.BVHModelBase) and geom.num_tris > 0:
            mesh = _pin_load_mesh(geom)
            # the loaded vertices are already scaled; Pinocchio scales the placement as well
            mesh.vertices = (mesh.vertices / np.asarray(geometry_object.meshScale)
                             ).astype(np.float32)
            return mesh
        if Path(geometry_object.meshPath).suffix.lower() == ".dae":
            return mg.DaeMeshGeometry.from_file(geometry_object.meshPath)
        return super().loadMeshFromFile(geometry_object)


def _ghost_geometry(visual: pin.GeometryModel, collision: pin.GeometryModel
                    ) -> pin.GeometryModel:
    """The ghost is drawn from the collision geometry when the URDF has one (simpler meshes:
    a translucent shape needs no detail, and the HTML file stays small), else from the visual
    geometry."""
    return collision if collision.ngeoms > 0 else visual


def _load(vis: meshcat.Visualizer, model: pin.Model, geometry: pin.GeometryModel, node: str,
          rgba: tuple[float, float, float, float] | None) -> MeshcatVisualizer:
    cls = MeshcatVisualizer if rgba is None else _GhostVisualizer
    viz = cls(model, None, geometry)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=node, visual_color=None if rgba is None else list(rgba))
    return viz


def _local_box_corners(geometry: pin.GeometryModel) -> np.ndarray:
    """``(G, 8, 3)`` corners (m) of each geometry object's axis-aligned bounding box in its own
    frame (coal's ``aabb_local``); a point at the origin where the shape has none."""
    corners = np.zeros((geometry.ngeoms, 8, 3))
    signs = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=float)
    for g, go in enumerate(geometry.geometryObjects):
        try:
            go.geometry.computeLocalAABB()
            box = go.geometry.aabb_local
            lo, hi = np.asarray(box.min_), np.asarray(box.max_)
        except (AttributeError, RuntimeError):
            continue
        if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
            corners[g] = lo + signs * (hi - lo)
    return corners


def _placements(viz: MeshcatVisualizer, q: np.ndarray, ee_id: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For configurations ``q`` ``(F, nq)``, per frame: geometry positions ``(F, G, 3)`` m,
    quaternions ``(F, G, 4)`` (x, y, z, w), end-effector positions ``(F, 3)`` m, and the world
    corners of every object's bounding box ``(F, 8 G, 3)`` m (what the camera must hold)."""
    model, data = viz.model, viz.data
    gm, gd = viz.visual_model, viz.visual_data
    n_frames, n_geoms = q.shape[0], gm.ngeoms
    local = _local_box_corners(gm)
    pos = np.empty((n_frames, n_geoms, 3))
    quat = np.empty((n_frames, n_geoms, 4))
    ee = np.empty((n_frames, 3))
    corners = np.empty((n_frames, n_geoms, 8, 3))
    for k in range(n_frames):
        pin.forwardKinematics(model, data, q[k])
        pin.updateGeometryPlacements(model, data, gm, gd)
        for g in range(n_geoms):
            m = gd.oMg[g]
            pos[k, g] = m.translation
            quat[k, g] = pin.Quaternion(m.rotation).coeffs()
            corners[k, g] = local[g] @ m.rotation.T + m.translation
        ee[k] = pin.updateFramePlacement(model, data, ee_id).translation
    return pos, quat, ee, corners.reshape(n_frames, -1, 3)


def _add_clips(anim: Animation, vis: meshcat.Visualizer, viz: MeshcatVisualizer,
               times: list[float], pos: np.ndarray, quat: np.ndarray, fps: float) -> list[str]:
    nodes = []
    for g, go in enumerate(viz.visual_model.geometryObjects):
        node = viz.getViewerNodeName(go, pin.GeometryType.VISUAL)
        clip = AnimationClip(fps=fps)
        clip.tracks["position"] = AnimationTrack("position", "vector3", list(times),
                                                 pos[:, g].tolist())
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", list(times),
                                                   quat[:, g].tolist())
        anim.clips[vis[node].path] = clip
        nodes.append(node)
    return nodes


def _camera(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Camera position (m, world frame) looking at the origin with every point of ``points``
    ``(P, 3)`` in view; and the radius (m) of the sphere about the origin that holds them
    (15 % margin). meshcat's orbit controls turn about the origin, so the camera aims there.

    The camera looks along the normal of the plane that best fits the points (a planar arm is
    seen face on), tilted 20° up, from the side of +x."""
    radius = float(np.max(np.linalg.norm(points, axis=1))) if len(points) else 1.0
    radius = 1.15 * max(radius, 0.1)
    centred = points - points.mean(axis=0)
    normal = np.array([1.0, 0.0, 0.0])
    if len(points) >= 3 and np.linalg.norm(centred) > 0:
        normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    horizontal = np.array([normal[0], normal[1], 0.0])
    if np.linalg.norm(horizontal) < 0.3:  # a horizontal motion: view it from the side
        horizontal = np.array([1.0, 0.0, 0.0])
    horizontal /= np.linalg.norm(horizontal)
    if horizontal @ np.array([1.0, 0.1, 0.0]) < 0:
        horizontal = -horizontal
    direction = (math.cos(_CAMERA_ELEVATION_RAD) * horizontal
                 + math.sin(_CAMERA_ELEVATION_RAD) * np.array([0.0, 0.0, 1.0]))
    distance = radius / math.sin(math.radians(CAMERA_FOV_DEG) / 2)
    return distance * direction, radius


def build_scene(vis: meshcat.Visualizer, motion: Motion, speed: float = 1.0,
                fps: float = DEFAULT_FPS, loop: bool = True) -> SceneInfo:
    """Draw ``motion`` into the meshcat visualizer ``vis`` and start its animation.

    Args:
        vis: a meshcat visualizer (its server keeps the scene for browsers and static HTML).
        motion: robot, ``t``, ``q``, ``q_ref``.
        speed: playback speed, × real time (1: one simulated second per second).
        fps: frames per second of playback; the recorded samples are down-sampled to it.
        loop: play again and again (the meshcat panel can pause, reset and scrub).
    """
    robot = motion.robot
    idx = frame_indices(motion.t, speed, fps)
    times = (motion.t[idx] - motion.t[0]).tolist()
    collision, visual = robot.geometry_models()
    vis[ARM_NODE].delete()
    vis[REFERENCE_NODE].delete()
    vis[PATHS_NODE].delete()
    arm = _load(vis, robot.model, visual, ARM_NODE, None)
    ghost = _load(vis, robot.model, _ghost_geometry(visual, collision), REFERENCE_NODE,
                  GHOST_RGBA)
    ee_id = end_effector_frame(robot.model)
    pos_a, quat_a, ee_a, box_a = _placements(arm, motion.q[idx], ee_id)
    pos_r, quat_r, ee_r, box_r = _placements(ghost, motion.q_ref[idx], ee_id)

    anim = Animation(default_framerate=speed)
    arm_nodes = _add_clips(anim, vis, arm, times, pos_a, quat_a, speed)
    ref_nodes = _add_clips(anim, vis, ghost, times, pos_r, quat_r, speed)
    for name, ee, color in (("actual", ee_a, ACTUAL_PATH_COLOR),
                            ("reference", ee_r, REFERENCE_PATH_COLOR)):
        if len(ee) >= 2:
            vis[f"{PATHS_NODE}/{name}"].set_object(mg.Line(
                mg.PointsGeometry(ee.T.astype(np.float32)),
                mg.LineBasicMaterial(color=color, linewidth=2)))

    points = np.concatenate([box_a.reshape(-1, 3), box_r.reshape(-1, 3), ee_a, ee_r])
    cam, radius = _camera(points)
    vis["/Cameras/default"].set_transform(np.eye(4))
    # the camera's node is rotated +90° about x (three.js is y-up): world (x, y, z) is
    # (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(cam[0]), float(cam[2]), float(-cam[1])])
    vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)
    return SceneInfo(frames=len(idx), playback_s=times[-1] / speed, speed=speed,
                     arm_nodes=tuple(arm_nodes), reference_nodes=tuple(ref_nodes),
                     end_effector_frame=robot.model.frames[ee_id].name,
                     camera_position_m=(float(cam[0]), float(cam[1]), float(cam[2])),
                     scene_radius_m=radius, times_s=np.asarray(times),
                     end_effector_path_m=ee_a, reference_path_m=ee_r)

