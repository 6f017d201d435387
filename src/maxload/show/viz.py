"""meshcat playback of a solution, and a self-contained HTML export.

:func:`trajectory_configurations` turns a solution (a
:class:`~maxload.indirect.bvp.TPBVPResult`, or a :class:`~maxload.search.payload.PayloadResult`
whose ``.solution`` is one) into full robot configurations sampled at a frame
rate: the base coordinates from the task's prescribed base motion, the arm
angles from the solver's interpolant.

:func:`play` shows the motion in a meshcat server on 127.0.0.1 (started on
first use, or an existing one given by its ZeroMQ address): the robot's visual
primitives from its URDF (through :class:`pinocchio.visualize.MeshcatVisualizer`),
the payload as a sphere at the payload frame whose radius grows with its mass,
and the tool path as a line.  The motion is a meshcat *animation* (keyframes
sent once), so the browser replays, scrubs and loops it without Python.

:func:`export_html` writes the same scene into one HTML file that plays with no
server at all.  It needs no server to be written either: the scene is recorded
by a stand-in for meshcat's viewer window that keeps the scene tree exactly as
meshcat's server does (:mod:`meshcat.servers.tree`), and the page embeds
meshcat's viewer script and the recorded commands, decoded synchronously in
order with the animation last.  (meshcat's own ``Visualizer.static_html`` asks
a running server for the same page; it does include the animation, but loads
each command from a ``data:`` URL through asynchronous ``fetch`` calls and puts
the animation, which the server stores at the root of its tree, first.)

:func:`play` starts its server with meshcat's own ``main()``, but with the
web server bound to 127.0.0.1: meshcat's launcher advertises 127.0.0.1 yet lets
tornado listen on every interface.

Every meshcat and Pinocchio-visualizer import happens inside these functions:
importing this module starts nothing and needs no display.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import html
import io
import logging
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.errors import InvalidValueError, MaxloadError

if TYPE_CHECKING:
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import PayloadResult
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Frame rate of :func:`play` animations [1/s].
PLAY_FPS = 50.0
#: Frame rate of :func:`export_html` animations [1/s].
HTML_FPS = 30.0
#: Density of the drawn payload sphere [kg/m³] (steel): its radius grows as ∛mass.
PAYLOAD_DENSITY = 7850.0
#: Radius of the payload sphere at zero payload [m].
PAYLOAD_MIN_RADIUS = 0.02
#: Colour of the payload sphere (magenta; no bundled robot uses it) [0xRRGGBB].
PAYLOAD_COLOR = 0xD01CB4
#: Colour of the tool-path line [0xRRGGBB].
TRACE_COLOR = 0x17A2B8
#: Seconds to wait for a meshcat server to start or to answer [s].
SERVER_TIMEOUT = 20.0
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0
#: Elevation of the initial view above the horizontal [deg].
CAMERA_ELEVATION_DEG = 40.0
#: Smallest camera distance from the scene centre [m].
CAMERA_MIN_DISTANCE = 0.5
#: Root of maxload's objects in the meshcat scene tree.
SCENE_ROOT = "maxload"

# A meshcat server whose web server listens on the loopback interface only
# (meshcat's own launcher passes no address to tornado, which then listens on
# every interface although it advertises 127.0.0.1).
_SERVER_LAUNCHER = """
import sys
import tornado.web
_listen = tornado.web.Application.listen
def _loopback_listen(self, port, address="127.0.0.1", **kwargs):
    return _listen(self, port, address=address, **kwargs)
tornado.web.Application.listen = _loopback_listen
from meshcat.servers.zmqserver import main
sys.argv = ["meshcat-server"]
main()
"""


class VisualizationError(MaxloadError, RuntimeError):
    """The meshcat server could not be started or reached."""


# ----------------------------------------------------------------- trajectory
def _solution(result: Any) -> TPBVPResult:
    """The TPBVPResult inside a result (itself, or ``result.solution``)."""
    if hasattr(result, "solution") and not hasattr(result, "q"):
        sol = result.solution
        if sol is None:
            raise InvalidValueError(
                "result.solution", None, "a solution to show (the search found no feasible one)"
            )
        result = sol
    for attr in ("t", "q", "final_time", "payload"):
        if not hasattr(result, attr):
            raise InvalidValueError(
                "result",
                type(result).__name__,
                "a TPBVPResult or a PayloadResult/MinTimeResult with a .solution",
            )
    return result


def _task_for(sol: TPBVPResult, task: Task | None) -> Task:
    if task is None:
        if not getattr(sol, "task_name", ""):
            raise InvalidValueError("task", None, "a Task (the result names no task)")
        from maxload.task import load_task

        task = load_task(sol.task_name)
    m = np.shape(sol.q)[0]
    if m != task.robot.n_arm:
        raise InvalidValueError(
            "task",
            task.name,
            f"a task whose arm has {m} joints like the result (it has {task.robot.n_arm})",
        )
    return task


def _positive(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidValueError(name, value, "a finite number > 0") from None
    if not math.isfinite(x) or x <= 0.0:
        raise InvalidValueError(name, value, "a finite number > 0")
    return x


def _arm_angles(sol: TPBVPResult, times: np.ndarray) -> np.ndarray:
    """Arm angles (m, N) [rad] at ``times``: the solver's interpolant, else linear."""
    m = np.shape(sol.q)[0]
    raw = getattr(sol, "raw", None)
    if raw is not None and callable(getattr(raw, "sol", None)):
        return np.asarray(sol(times), dtype=float)[:m]
    t = np.asarray(sol.t, dtype=float)
    q = np.asarray(sol.q, dtype=float)
    return np.vstack([np.interp(times, t, q[i]) for i in range(m)])


def trajectory_configurations(
    result: TPBVPResult | PayloadResult, task: Task | None = None, fps: float = PLAY_FPS
) -> tuple[np.ndarray, np.ndarray]:
    """Full robot configurations along a solution, resampled at a frame rate.

    Parameters
    ----------
    result
        A :class:`~maxload.indirect.bvp.TPBVPResult`, or a result with a ``.solution``
        (:class:`~maxload.search.payload.PayloadResult`, ``MinTimeResult``).
    task
        The task solved; defaults to ``load_task(result.task_name)``.  Its base
        motion is re-timed to the result's final time when they differ.
    fps
        Frames per second [1/s]; the frames are evenly spaced from 0 to t_f
        inclusive, at most ``1/fps`` apart.

    Returns
    -------
    times : (N,) array [s]
    Q : (N, nq) array [rad or m]
        Configurations in Pinocchio's order: base coordinates from the base
        motion, arm angles from the solution.

    Raises
    ------
    InvalidValueError
        Not a solution, a search result without one, a task whose arm does
        not match, or a bad ``fps``.
    """
    sol = _solution(result)
    task = _task_for(sol, task)
    fps = _positive("fps", fps)
    tf = _positive("result.final_time", sol.final_time)
    n = max(2, math.ceil(tf * fps - 1e-9) + 1)
    times = np.linspace(0.0, tf, n)
    motion = task.base_motion
    if abs(motion.duration - tf) > 1e-12:
        motion = motion.with_duration(tf)
    robot = task.robot
    Q = np.zeros((n, robot.nq))
    if robot.n_base:
        Q[:, robot.base_q] = np.asarray(motion(times)[0], dtype=float).reshape(robot.n_base, n).T
    Q[:, robot.arm_q] = _arm_angles(sol, times).T
    return times, Q


# ---------------------------------------------------------------------- scene
def payload_radius(mass: float) -> float:
    """Radius of the drawn payload sphere; it grows with the mass as a steel ball does.

    Parameters
    ----------
    mass
        Payload [kg] (negative counts as 0).

    Returns
    -------
    float
        Radius [m] of a ball holding the volume of a :data:`PAYLOAD_MIN_RADIUS`
        ball plus that mass of steel (:data:`PAYLOAD_DENSITY`).
    """
    volume = 4.0 / 3.0 * math.pi * PAYLOAD_MIN_RADIUS**3 + max(float(mass), 0.0) / PAYLOAD_DENSITY
    return (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)


@dataclass
class _SceneInfo:
    """What :func:`_build_scene` drew (for logs and tests)."""

    frames: int
    duration: float
    nodes: list[str]
    tool_path: np.ndarray


def _build_scene(
    vis: Any,
    task: Task,
    sol: TPBVPResult,
    times: np.ndarray,
    Q: np.ndarray,
    *,
    speed: float = 1.0,
    loop: bool = False,
) -> _SceneInfo:
    """Draw robot, payload and tool path into ``vis`` and set the animation."""
    _import_meshcat()
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    import pinocchio as pin
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    robot = task.robot
    model = robot.model
    gmodel = pin.GeometryModel()
    try:
        if robot.urdf_xml:
            gmodel = pin.buildGeomFromUrdfString(model, robot.urdf_xml, pin.GeometryType.VISUAL)
        elif robot.urdf_path is not None:
            gmodel = pin.buildGeomFromUrdf(model, str(robot.urdf_path), pin.GeometryType.VISUAL)
        else:
            log.warning("robot %s has no URDF: drawing the payload and tool path only", robot.name)
    except (RuntimeError, ValueError) as exc:  # e.g. a mesh file that cannot be found
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        log.warning(
            "robot %s: no visuals (%s); drawing payload and tool path only", robot.name, first
        )

    root = f"{SCENE_ROOT}/{_node_name(task.name)}"
    vis[SCENE_ROOT].delete()
    viewer = MeshcatVisualizer(model, None, gmodel)
    with _warnings_as_log():
        viewer.initViewer(viewer=vis)
        viewer.loadViewerModel(rootNodeName=f"{root}/robot")
    data = viewer.data
    gdata = viewer.visual_data
    names = [viewer.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in gmodel.geometryObjects]

    # payload sphere and tool path
    payload_node = f"{root}/payload"
    radius = payload_radius(sol.payload)
    vis[payload_node].set_object(
        mg.Sphere(radius), mg.MeshPhongMaterial(color=PAYLOAD_COLOR, shininess=60)
    )
    fid = robot.payload_frame_id
    n = len(times)
    poses = np.empty((n, len(names) + 1, 4, 4))
    for k in range(n):
        pin.forwardKinematics(model, data, Q[k])
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for i in range(len(names)):
            poses[k, i] = gdata.oMg[i].homogeneous
        poses[k, -1] = pin.updateFramePlacement(model, data, fid).homogeneous
    tool = poses[:, -1, :3, 3].copy()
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

    _aim_camera(vis, poses[:, :, :3, 3].reshape(-1, 3), mtf)
    log.debug("meshcat scene: %d nodes, %d frames over %.3g s", len(nodes), n, duration)
    return _SceneInfo(frames=n, duration=duration, nodes=nodes, tool_path=tool)


def _node_name(name: str) -> str:
    """A scene-tree node name (meshcat splits paths on '/')."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "task"


def _aim_camera(vis: Any, points: np.ndarray, mtf: Any) -> None:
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


def _import_meshcat() -> Any:
    """Import meshcat, silencing the pyzmq deprecation warning its server module triggers."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="zmq.eventloop.ioloop is deprecated", category=DeprecationWarning
        )
        import meshcat
    return meshcat


@contextlib.contextmanager
def _warnings_as_log():
    """Route warnings (e.g. unsupported geometry in the Pinocchio visualizer) to the log."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        log.warning("%s", w.message)


# --------------------------------------------------------------------- server
class _Server:
    """A meshcat server process this module started."""

    def __init__(self, proc: subprocess.Popen, zmq_url: str, web_url: str) -> None:
        self.proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover
                self.proc.kill()
                self.proc.wait(timeout=5)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


_servers: list[_Server] = []
_visualizers: dict[str, Any] = {}
_lock = threading.Lock()


def _start_server(timeout: float | None = None) -> _Server:
    """Start a meshcat server bound to 127.0.0.1 and read its two addresses."""
    timeout = SERVER_TIMEOUT if timeout is None else timeout
    env = dict(os.environ)
    meshcat = _import_meshcat()
    meshcat_parent = str(Path(meshcat.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_parent, env.get("PYTHONPATH")) if p)
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_LAUNCHER],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    urls: dict[str, str] = {}

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            line = raw.decode("utf-8", "replace").strip()
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            if len(urls) == 2:
                return

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout)
    if len(urls) < 2:
        server = _Server(proc, "", "")
        server.stop()
        raise VisualizationError(
            f"the meshcat server did not report its addresses within {timeout:g} s "
            f"(exit code {proc.poll()})"
        )
    server = _Server(proc, urls["zmq_url"], urls["web_url"])
    # keep draining stdout so the server never blocks on a full pipe
    threading.Thread(target=lambda: proc.stdout and proc.stdout.read(), daemon=True).start()
    _servers.append(server)
    log.info("started meshcat server (pid %d) at %s", proc.pid, server.web_url)
    return server


def _check_reachable(zmq_url: str, timeout: float | None = None) -> str:
    """Ask a meshcat server for its web URL, with a timeout (meshcat's client has none)."""
    import zmq

    timeout = SERVER_TIMEOUT if timeout is None else timeout
    ctx = zmq.Context.instance()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        return sock.recv().decode("utf-8")
    except zmq.ZMQError as exc:
        raise VisualizationError(
            f"no meshcat server answered at {zmq_url} within {timeout:g} s ({exc})"
        ) from None
    finally:
        sock.close()


def _visualizer(zmq_url: str | None) -> Any:
    """A meshcat Visualizer on a server: ``zmq_url``'s, or one this module runs."""
    meshcat = _import_meshcat()
    import zmq

    with _lock:
        if zmq_url is None:
            live = [s for s in _servers if s.alive()]
            server = live[-1] if live else _start_server()
            zmq_url = server.zmq_url
        vis = _visualizers.get(zmq_url)
        if vis is None:
            _check_reachable(zmq_url)
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                vis = meshcat.Visualizer(zmq_url=zmq_url)
            _visualizers[zmq_url] = vis
        # meshcat's client waits for each reply without end; a dead server must not hang us
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(SERVER_TIMEOUT * 1000))
        vis.window.zmq_socket.setsockopt(zmq.LINGER, 0)
        return vis


def _forget(zmq_url: str) -> None:
    """Drop the client of a server that stopped answering (its REQ socket is stuck)."""
    with _lock:
        vis = _visualizers.pop(zmq_url, None)
    if vis is not None:
        with contextlib.suppress(Exception):
            vis.window.zmq_socket.close(linger=0)


def stop_servers() -> int:
    """Stop the meshcat servers :func:`play` started (also run at interpreter exit).

    Only processes this module started are stopped, by their handles; servers
    reached through ``zmq_url`` are left running (their clients are closed).

    Returns
    -------
    int
        How many of them were still running.
    """
    with _lock:
        running = sum(s.alive() for s in _servers)
        for server in _servers:
            server.stop()
            _visualizers.pop(server.zmq_url, None)
        for vis in _visualizers.values():
            with contextlib.suppress(Exception):
                vis.window.zmq_socket.close(linger=0)
        _visualizers.clear()
        _servers.clear()
    return running


atexit.register(stop_servers)


def play(
    result: TPBVPResult | PayloadResult,
    task: Task | None = None,
    *,
    zmq_url: str | None = None,
    open_browser: bool = False,
    loop: bool = False,
    speed: float = 1.0,
    fps: float = PLAY_FPS,
) -> str:
    """Show a solution in meshcat and animate it.

    Parameters
    ----------
    result
        A :class:`~maxload.indirect.bvp.TPBVPResult` or a result with a ``.solution``.
    task
        The task solved; defaults to ``load_task(result.task_name)``.
    zmq_url
        ZeroMQ address of a running meshcat server (``tcp://127.0.0.1:6000``);
        by default a server on 127.0.0.1 is started on first use and reused.
    open_browser
        Open the viewer in the default web browser.
    loop
        Repeat the animation without end (else it plays once and holds).
    speed
        Playback speed, 1 = real time [1].
    fps
        Keyframes per second of motion [1/s].

    Returns
    -------
    str
        The viewer's URL, e.g. ``http://127.0.0.1:7000/static/``.

    Raises
    ------
    InvalidValueError
        Bad result, task, speed or fps.
    VisualizationError
        The server could not be started or did not answer.
    """
    sol = _solution(result)
    task = _task_for(sol, task)
    speed = _positive("speed", speed)
    times, Q = trajectory_configurations(sol, task, fps=fps)
    import zmq

    vis = _visualizer(zmq_url)
    try:
        info = _build_scene(vis, task, sol, times, Q, speed=speed, loop=loop)
    except zmq.ZMQError as exc:
        _forget(vis.window.zmq_url)
        raise VisualizationError(
            f"the meshcat server at {vis.window.zmq_url} stopped answering ({exc})"
        ) from None
    url = vis.url()
    log.info(
        "meshcat: %s (%s, payload %.4g kg, %d frames over %.3g s)",
        url,
        task.name,
        sol.payload,
        info.frames,
        info.duration,
    )
    if open_browser:
        import webbrowser

        webbrowser.open(url, new=2)
    return url


# ----------------------------------------------------------------- HTML export
class _SceneRecorder:
    """A meshcat viewer window that records the scene tree instead of sending it.

    It keeps the tree the way meshcat's server does (``handle_zmq``): the
    last object, transform and animation of each node and its properties.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if not path:
                self.tree = SceneTree()
                return
            parent = find_node(self.tree, path[:-1])
            parent.pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:  # pragma: no cover - meshcat commands the scene never uses
            log.debug("scene recorder ignores %r", kind)

    def commands(self) -> list[bytes]:
        """The scene as meshcat command messages, animations last."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations


_HTML_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #maxload-caption {{ position: absolute; left: 8px; bottom: 6px; font: 13px sans-serif;
    color: #222; background: rgba(255, 255, 255, 0.7); padding: 2px 6px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="maxload-caption">{caption}</div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var maxloadScene = [
{commands}
];
maxloadScene.forEach(function (b64) {{
  var bin = atob(b64);
  var bytes = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) {{ bytes[i] = bin.charCodeAt(i); }}
  viewer.handle_command_bytearray(bytes);
}});
</script>
</body>
</html>
"""


def _viewer_js() -> str:
    """meshcat's viewer script (three.js and all), safe to inline in a <script> element."""
    meshcat = _import_meshcat()

    # the file meshcat's server serves (meshcat.servers.zmqserver.VIEWER_ROOT), found
    # without importing the server (tornado, and a pyzmq deprecation warning)
    script = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    return script.read_text(encoding="utf-8").replace("</script", "<\\/script")


def scene_html(
    result: TPBVPResult | PayloadResult,
    task: Task | None = None,
    fps: float = HTML_FPS,
    *,
    loop: bool = True,
    speed: float = 1.0,
) -> str:
    """The self-contained HTML page of :func:`export_html`, as text.

    Parameters
    ----------
    result, task, fps, loop, speed
        As for :func:`export_html`.

    Returns
    -------
    str
        The page: meshcat's viewer script and the scene's commands inline.
    """
    meshcat = _import_meshcat()

    sol = _solution(result)
    task = _task_for(sol, task)
    speed = _positive("speed", speed)
    times, Q = trajectory_configurations(sol, task, fps=fps)
    recorder = _SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    info = _build_scene(vis, task, sol, times, Q, speed=speed, loop=loop)
    commands = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in recorder.commands())
    status = "" if sol.success else " (not converged)"
    caption = (
        f"{html.escape(task.name)}: payload {sol.payload:.4g} kg, "
        f"t<sub>f</sub> = {info.duration:.3g} s{status}"
    )
    return _HTML_TEMPLATE.format(
        title=html.escape(f"maxload — {task.name}, payload {sol.payload:.4g} kg"),
        caption=caption,
        viewer_js=_viewer_js(),
        commands=commands,
    )


def export_html(
    result: TPBVPResult | PayloadResult,
    path: str | os.PathLike[str],
    task: Task | None = None,
    fps: float = HTML_FPS,
    *,
    loop: bool = True,
    speed: float = 1.0,
) -> Path:
    """Write the animated scene as one self-contained HTML file.

    The page holds meshcat's viewer script and the scene (robot, payload
    sphere, tool path, keyframes); it opens from disk and plays with no server
    and no network.  The file is written atomically: a temporary file in the
    same directory, then :func:`os.replace`; on failure the old file is left
    as it was.

    Parameters
    ----------
    result
        A :class:`~maxload.indirect.bvp.TPBVPResult` or a result with a ``.solution``.
    path
        The HTML file to write (its directory must exist).
    task
        The task solved; defaults to ``load_task(result.task_name)``.
    fps
        Keyframes per second of motion [1/s].
    loop
        Repeat the animation without end.
    speed
        Playback speed, 1 = real time [1].

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidValueError
        Bad result, task, fps or speed, or a directory that does not exist.
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise InvalidValueError("path", str(path), "a file in an existing directory")
    t0 = time.perf_counter()
    text = scene_html(result, task, fps, loop=loop, speed=speed)
    _write_atomic(target, text.encode("utf-8"))
    log.info("wrote %s (%.1f kB, %.2f s)", target, len(text) / 1e3, time.perf_counter() - t0)
    return target


def _write_atomic(target: Path, payload: bytes) -> None:
    """Write bytes to ``target`` through a temporary file in its directory and os.replace."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        mode = target.stat().st_mode & 0o777 if target.exists() else 0o644
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


__all__ = [
    "HTML_FPS",
    "PAYLOAD_COLOR",
    "PLAY_FPS",
    "VisualizationError",
    "export_html",
    "payload_radius",
    "play",
    "scene_html",
    "stop_servers",
    "trajectory_configurations",
]
