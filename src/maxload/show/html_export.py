"""A self-contained HTML page that plays a solution with no server at all.

:func:`export_html` writes the scene of :func:`maxload.show.scene.build_scene`
into one HTML file.  It needs no server to be written either: the scene is
recorded by a stand-in for meshcat's viewer window that keeps the scene tree
exactly as meshcat's server does (:mod:`meshcat.servers.tree`), and the page
embeds meshcat's viewer script and the recorded commands, decoded
synchronously in order with the animation last.  (meshcat's own
``Visualizer.static_html`` asks a running server for the same page; it does
include the animation, but loads each command from a ``data:`` URL through
asynchronous ``fetch`` calls and puts the animation, which the server stores
at the root of its tree, first.)
"""

from __future__ import annotations

import base64
import html
import logging
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload._files import write_text
from maxload.errors import InvalidValueError
from maxload.show.geometry import check_geometry
from maxload.show.motion import as_trajectory, check_task, positive, trajectory_configurations
from maxload.show.scene import build_scene, import_meshcat

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Frame rate of :func:`export_html` animations [1/s].
HTML_FPS = 30.0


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
    meshcat = import_meshcat()

    # the file meshcat's server serves (meshcat.servers.zmqserver.VIEWER_ROOT), found
    # without importing the server (tornado, and a pyzmq deprecation warning)
    script = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"
    return script.read_text(encoding="utf-8").replace("</script", "<\\/script")


def scene_html(
    result: Any,
    task: Task,
    fps: float = HTML_FPS,
    *,
    loop: bool = True,
    speed: float = 1.0,
    geometry: str = "visual",
) -> str:
    """The self-contained HTML page of :func:`export_html`, as text.

    Parameters
    ----------
    result, task, fps, loop, speed, geometry
        As for :func:`export_html`.

    Returns
    -------
    str
        The page: meshcat's viewer script and the scene's commands inline; the
        title and the caption give the task, the payload m_p [kg] and t_f [s],
        and say when the robot is drawn with its collision geometry.
    """
    meshcat = import_meshcat()

    traj = as_trajectory(result)
    task = check_task(traj, task)
    speed = positive("speed", speed)
    geometry = check_geometry(geometry)
    times, Q = trajectory_configurations(traj, task, fps=fps)
    recorder = _SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    info = build_scene(vis, task, traj, times, Q, speed=speed, loop=loop, geometry=geometry)
    commands = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in recorder.commands())
    status = " (not converged)" if getattr(traj, "success", None) is False else ""
    drawn = "; collision geometry" if geometry == "collision" else ""
    caption = (
        f"{html.escape(task.name)}: payload <i>m</i><sub>p</sub> = {traj.payload:.4g} kg, "
        f"<i>t</i><sub>f</sub> = {info.duration:.3g} s{status}{drawn}"
    )
    return _HTML_TEMPLATE.format(
        title=html.escape(f"maxload — {task.name}, payload {traj.payload:.4g} kg"),
        caption=caption,
        viewer_js=_viewer_js(),
        commands=commands,
    )


def export_html(
    result: Any,
    path: str | os.PathLike[str],
    task: Task,
    fps: float = HTML_FPS,
    *,
    loop: bool = True,
    speed: float = 1.0,
    geometry: str = "visual",
) -> Path:
    """Write the animated scene as one self-contained HTML file.

    The page holds meshcat's viewer script and the scene (robot, payload
    sphere, tool path, keyframes); it opens from disk and plays with no server
    and no network.  It embeds every mesh the robot is drawn with: with the
    example-robot-data arms' visual meshes a page is about 9-15 MB, with their
    collision meshes (``geometry="collision"``) about 1-2 MB, most of it
    meshcat's viewer script (~0.85 MB).  The file is written atomically
    (:func:`maxload._files.write_text`: a temporary file in the same directory,
    then :func:`os.replace`); on failure the old file is left as it was and the
    ``OSError`` is raised.

    Parameters
    ----------
    result
        A :class:`~maxload.trajectory.Trajectory`, or a search result with a
        ``.solution``.
    path
        The HTML file to write (its directory must exist).
    task
        The task solved (required: its robot is drawn).
    fps
        Keyframes per second of motion [1/s].
    loop
        Repeat the animation without end.
    speed
        Playback speed, 1 = real time [1].
    geometry
        The robot's geometry drawn: ``"visual"`` (the URDF's visual elements) or
        ``"collision"`` (its collision elements, in one colour;
        :func:`maxload.show.geometry.robot_geometry`).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidValueError
        Bad result, task, fps, speed or geometry, or a directory that does not exist.
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise InvalidValueError("path", str(path), "a file in an existing directory")
    t0 = time.perf_counter()
    text = scene_html(result, task, fps, loop=loop, speed=speed, geometry=geometry)
    write_text(target, text)
    log.info("wrote %s (%.1f kB, %.2f s)", target, len(text) / 1e3, time.perf_counter() - t0)
    return target


__all__ = ["HTML_FPS", "export_html", "scene_html"]
