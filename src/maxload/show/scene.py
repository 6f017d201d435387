"""The meshcat scene of a solution: robot, payload, tool path and keyframes.

:func:`build_scene` draws into any meshcat ``Visualizer`` (a live server's,
or the recording window of :mod:`maxload.show.html_export`): the robot's
geometry from its URDF (through :class:`pinocchio.visualize.MeshcatVisualizer`),
the payload as a sphere at the
payload frame, the tool path as a line, and the motion as a meshcat
*animation* (keyframes sent once), so the browser replays, scrubs and loops
it without Python.

The robot is drawn with its URDF's ``<visual>`` geometry (``geometry="visual"``,
the default) or its ``<collision>`` geometry (``geometry="collision"``): see
:mod:`maxload.show.geometry`.

The payload sphere grows with the mass as a steel ball does, but never beyond
:data:`PAYLOAD_MAX_FRACTION` of the arm's reach (the largest distance from the
arm's first joint to its other joints and the payload frame along the
motion), so a heavy payload does not hide the arm it rides on.  meshcat 0.3
has no text geometry: the mass is written in the page's title and caption
(:mod:`~maxload.show.html_export`) and in the log of :func:`~maxload.show.viz.play`.

Every meshcat and Pinocchio-visualizer import happens inside these functions.
"""

from __future__ import annotations

import contextlib
import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.show.geometry import check_geometry, robot_geometry, viewer_class
from maxload.show.motion import PLAY_FPS

if TYPE_CHECKING:
    from maxload.task import Task
    from maxload.trajectory import Trajectory

log = logging.getLogger(__name__)

#: Density of the drawn payload sphere [kg/m³] (steel): its radius grows as ∛mass.
PAYLOAD_DENSITY = 7850.0
#: Radius of the payload sphere at zero payload [m].
PAYLOAD_MIN_RADIUS = 0.02
#: Largest payload sphere, as a fraction of the arm's reach [1].
PAYLOAD_MAX_FRACTION = 0.1
#: Colour of the payload sphere (magenta; no bundled robot uses it) [0xRRGGBB].
PAYLOAD_COLOR = 0xD01CB4
#: Colour of the tool-path line [0xRRGGBB].
TRACE_COLOR = 0x17A2B8
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0
#: Elevation of the initial view above the horizontal [deg].
CAMERA_ELEVATION_DEG = 40.0
#: Smallest camera distance from the scene centre [m].
CAMERA_MIN_DISTANCE = 0.5
#: Root of maxload's objects in the meshcat scene tree.
SCENE_ROOT = "maxload"


def payload_radius(mass: float, reach: float = math.inf) -> float:
    """Radius of the drawn payload sphere [m].

    Parameters
    ----------
    mass
        Payload [kg] (negative counts as 0).
    reach
        The arm's reach [m] (see the module docstring); the radius is at most
        :data:`PAYLOAD_MAX_FRACTION` of it.  Default: no cap.

    Returns
    -------
    float
        Radius [m] of a ball holding the volume of a :data:`PAYLOAD_MIN_RADIUS`
        ball plus that mass of steel (:data:`PAYLOAD_DENSITY`), capped at
        ``PAYLOAD_MAX_FRACTION * reach``.
    """
    volume = 4.0 / 3.0 * math.pi * PAYLOAD_MIN_RADIUS**3 + max(float(mass), 0.0) / PAYLOAD_DENSITY
    ball = (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
    if reach > 0.0:
        ball = min(ball, PAYLOAD_MAX_FRACTION * float(reach))
    return ball


def _reach(data: Any, arm_ids: list[int], payload_point: np.ndarray) -> float:
    """Largest distance from the first arm joint to the others and the payload frame [m]."""
    if not arm_ids:
        return 0.0
    origin = data.oMi[arm_ids[0]].translation
    points = [data.oMi[i].translation for i in arm_ids[1:]] + [payload_point]
    return max(float(np.linalg.norm(p - origin)) for p in points)


@dataclass
class SceneInfo:
    """What :func:`build_scene` drew (for logs and tests)."""

    frames: int
    duration: float
    nodes: list[str]
    tool_path: np.ndarray
    payload_radius: float
    reach: float
    geometry: str = "visual"


def build_scene(
    vis: Any,
    task: Task,
    traj: Trajectory,
    times: np.ndarray,
    Q: np.ndarray,
    *,
    speed: float = 1.0,
    loop: bool = False,
    geometry: str = "visual",
) -> SceneInfo:
    """Draw robot, payload and tool path into ``vis`` and set the animation.

    Parameters
    ----------
    vis
        A meshcat ``Visualizer`` (on a server, or on a recording window).
    task
        The task solved: its robot is drawn.
    traj
        The trajectory shown (its payload sizes the sphere).
    times, Q
        Frame times (N,) [s] and configurations (N, nq) from
        :func:`~maxload.show.motion.trajectory_configurations`.
    speed
        Playback speed, 1 = real time [1].
    loop
        Repeat the animation without end.
    geometry
        The robot's geometry drawn, ``"visual"`` or ``"collision"``
        (:func:`maxload.show.geometry.robot_geometry`).

    Raises
    ------
    InvalidValueError
        ``geometry`` is not one of :data:`~maxload.show.geometry.GEOMETRIES`.
    """
    geometry = check_geometry(geometry)
    import_meshcat()
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    import pinocchio as pin
    from meshcat.animation import Animation

    robot = task.robot
    model = robot.model
    try:
        gmodel = robot_geometry(robot, geometry)
    except (RuntimeError, ValueError) as exc:  # e.g. a mesh file that cannot be found
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        log.warning(
            "robot %s: no %s geometry (%s); drawing payload and tool path only",
            robot.name,
            geometry,
            first,
        )
        gmodel = pin.GeometryModel()

    root = f"{SCENE_ROOT}/{node_name(task.name)}"
    vis[SCENE_ROOT].delete()
    viewer = viewer_class(geometry)(model, None, gmodel)
    with warnings_as_log():
        viewer.initViewer(viewer=vis)
        viewer.loadViewerModel(rootNodeName=f"{root}/robot")
    data = viewer.data
    gdata = viewer.visual_data
    names = [viewer.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in gmodel.geometryObjects]

    # payload sphere and tool path
    payload_node = f"{root}/payload"
    fid = robot.payload_frame_id
    arm_ids = [model.getJointId(j) for j in robot.arm_joints]
    n = len(times)
    poses = np.empty((n, len(names) + 1, 4, 4))
    reach = 0.0
    for k in range(n):
        pin.forwardKinematics(model, data, Q[k])
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for i in range(len(names)):
            poses[k, i] = gdata.oMg[i].homogeneous
        poses[k, -1] = pin.updateFramePlacement(model, data, fid).homogeneous
        reach = max(reach, _reach(data, arm_ids, poses[k, -1, :3, 3]))
    tool = poses[:, -1, :3, 3].copy()
    radius = payload_radius(traj.payload, reach)
    vis[payload_node].set_object(
        mg.Sphere(radius), mg.MeshPhongMaterial(color=PAYLOAD_COLOR, shininess=60)
    )
    vis[f"{root}/tool_path"].set_object(
        mg.Line(
            mg.PointsGeometry(tool.T.astype(np.float32)),
            mg.LineBasicMaterial(color=TRACE_COLOR, linewidth=3),
        )
    )
    nodes = [*names, payload_node]

    # the first frame as the still scene (carrying the mesh scales, which the
    # keyframes of position and orientation leave alone), then the keyframes
    scales = [np.asarray(g.meshScale, dtype=float) for g in gmodel.geometryObjects]
    scales.append(np.ones(3))
    for i, node in enumerate(nodes):
        still = poses[0, i].copy()
        still[:3, :3] = still[:3, :3] * scales[i]
        vis[node].set_transform(still)
    duration = float(times[-1] - times[0])
    clip_fps = (n - 1) / duration * speed if duration > 0 else PLAY_FPS
    anim = Animation(default_framerate=clip_fps)
    for k in range(n):
        frame = anim.at_frame(vis, k)
        for i, node in enumerate(nodes):
            frame[node].set_transform(poses[k, i])
    vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)

    aim_camera(vis, poses[:, :, :3, 3].reshape(-1, 3), mtf)
    log.debug("meshcat scene: %d nodes, %d frames over %.3g s", len(nodes), n, duration)
    return SceneInfo(
        frames=n,
        duration=duration,
        nodes=nodes,
        tool_path=tool,
        payload_radius=radius,
        reach=reach,
        geometry=geometry,
    )


def node_name(name: str) -> str:
    """A scene-tree node name (meshcat splits paths on '/')."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "task"


def aim_camera(vis: Any, points: np.ndarray, mtf: Any) -> None:
    """Frame ``points``: look at their centre from above, across their longer horizontal side.

    meshcat 0.3.2's orbit camera always looks at the world origin (its Python
    API cannot move the target), so the scene is displayed shifted by minus the
    centre of ``points``: maxload's objects, meshcat's grid and its axes alike,
    which keeps them consistent with each other.  The camera stands far enough
    for the points' bounding sphere to fit in meshcat's vertical field of view.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    shift = mtf.translation_matrix(-centre)
    for node in (SCENE_ROOT, "/Grid", "/Axes"):
        vis[node].set_transform(shift)
    distance = max(CAMERA_MIN_DISTANCE, radius / math.sin(math.radians(CAMERA_FOV_DEG) / 2))
    ex, ey = hi[:2] - lo[:2]
    across = np.array([0.35, -1.0]) if ex >= ey else np.array([1.0, 0.35])
    elevation = math.radians(CAMERA_ELEVATION_DEG)
    direction = np.append(
        math.cos(elevation) * across / np.linalg.norm(across), math.sin(elevation)
    )
    offset = distance * direction
    # the camera sits in meshcat's y-up "rotated" frame: (x, y, z)_world = (x, -z, y)_rotated
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def import_meshcat() -> Any:
    """Import meshcat, silencing the pyzmq deprecation warning its server module triggers."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning
        )
        import meshcat
    return meshcat


@contextlib.contextmanager
def warnings_as_log():
    """Route warnings (e.g. unsupported geometry in the Pinocchio visualizer) to the log."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        log.warning("%s", w.message)


__all__ = [
    "PAYLOAD_COLOR",
    "PAYLOAD_DENSITY",
    "PAYLOAD_MAX_FRACTION",
    "PAYLOAD_MIN_RADIUS",
    "SCENE_ROOT",
    "SceneInfo",
    "build_scene",
    "import_meshcat",
    "payload_radius",
]
