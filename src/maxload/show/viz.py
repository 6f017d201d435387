"""meshcat playback of a solution: a server on 127.0.0.1 and :func:`play`.

:func:`play` shows the motion in a meshcat server on 127.0.0.1 (started on
first use, or an existing one given by its ZeroMQ address): the scene of
:func:`maxload.show.scene.build_scene` (robot, payload sphere, tool path), as
a meshcat *animation* the browser replays, scrubs and loops without Python.
It starts its server with meshcat's own ``main()``, but with the web server
bound to 127.0.0.1: meshcat's launcher advertises 127.0.0.1 yet lets tornado
listen on every interface.

This module is also the viewer's front door: it re-exports
:func:`~maxload.show.motion.trajectory_configurations`,
:func:`~maxload.show.scene.payload_radius` and the HTML export
(:func:`~maxload.show.html_export.export_html`, :func:`~maxload.show.html_export.scene_html`).
Every function takes the task solved explicitly.

Every meshcat and Pinocchio-visualizer import happens inside these functions:
importing this module starts nothing and needs no display.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import logging
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload.errors import MaxloadError
from maxload.show.geometry import check_geometry
from maxload.show.html_export import HTML_FPS, export_html, scene_html
from maxload.show.motion import (
    PLAY_FPS,
    as_trajectory,
    check_task,
    positive,
    trajectory_configurations,
)
from maxload.show.scene import (
    PAYLOAD_COLOR,
    PAYLOAD_DENSITY,
    PAYLOAD_MAX_FRACTION,
    PAYLOAD_MIN_RADIUS,
    build_scene,
    import_meshcat,
    payload_radius,
)

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Seconds to wait for a meshcat server to answer a request [s].
SERVER_TIMEOUT = 20.0
#: Seconds to wait for a meshcat server this module starts to report its addresses [s].
SERVER_START_TIMEOUT = 20.0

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
    timeout = SERVER_START_TIMEOUT if timeout is None else timeout
    env = dict(os.environ)
    meshcat = import_meshcat()
    meshcat_parent = str(Path(meshcat.__file__).resolve().parents[1])
    # no empty entry (the working directory) on the server's path, and -P: nothing
    # from the working directory is imported in place of tornado or meshcat
    paths = [meshcat_parent, *env.get("PYTHONPATH", "").split(os.pathsep)]
    env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
    proc = subprocess.Popen(
        [sys.executable, "-P", "-u", "-c", _SERVER_LAUNCHER],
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
    _stop_on_sigterm()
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
    meshcat = import_meshcat()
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


def _on_sigterm(signum: int, frame: Any) -> None:
    """SIGTERM: stop the servers this module started, then die of the signal as usual."""
    stop_servers()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)


def _stop_on_sigterm() -> None:
    """Stop the servers on SIGTERM too (``atexit`` does not run then), unless SIGTERM is handled.

    Only the default disposition is replaced, and only in the main thread.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigterm)


def play(
    result: Any,
    task: Task,
    *,
    zmq_url: str | None = None,
    open_browser: bool = False,
    loop: bool = False,
    speed: float = 1.0,
    fps: float = PLAY_FPS,
    geometry: str = "visual",
) -> str:
    """Show a solution in meshcat and animate it.

    Parameters
    ----------
    result
        A :class:`~maxload.trajectory.Trajectory`, or a search result with a
        ``.solution``.
    task
        The task solved (required: its robot is drawn).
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
    geometry
        The robot's geometry drawn, ``"visual"`` or ``"collision"``
        (:func:`maxload.show.geometry.robot_geometry`).

    Returns
    -------
    str
        The viewer's URL, e.g. ``http://127.0.0.1:7000/static/``.

    Raises
    ------
    InvalidValueError
        Bad result, task, speed, fps or geometry.
    VisualizationError
        The server could not be started or did not answer.
    """
    traj = as_trajectory(result)
    task = check_task(traj, task)
    speed = positive("speed", speed)
    geometry = check_geometry(geometry)
    times, Q = trajectory_configurations(traj, task, fps=fps)
    import zmq

    vis = _visualizer(zmq_url)
    try:
        info = build_scene(vis, task, traj, times, Q, speed=speed, loop=loop, geometry=geometry)
    except zmq.ZMQError as exc:
        _forget(vis.window.zmq_url)
        raise VisualizationError(
            f"the meshcat server at {vis.window.zmq_url} stopped answering ({exc})"
        ) from None
    url = vis.url()
    log.info(
        "meshcat: %s (%s, payload m_p = %.4g kg, %d frames over %.3g s)",
        url,
        task.name,
        traj.payload,
        info.frames,
        info.duration,
    )
    if open_browser:
        import webbrowser

        webbrowser.open(url, new=2)
    return url


__all__ = [
    "HTML_FPS",
    "PAYLOAD_COLOR",
    "PAYLOAD_DENSITY",
    "PAYLOAD_MAX_FRACTION",
    "PAYLOAD_MIN_RADIUS",
    "PLAY_FPS",
    "SERVER_START_TIMEOUT",
    "SERVER_TIMEOUT",
    "VisualizationError",
    "export_html",
    "payload_radius",
    "play",
    "scene_html",
    "stop_servers",
    "trajectory_configurations",
]
