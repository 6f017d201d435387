"""Tests of :mod:`maxload.show.viz`: configurations, HTML export, meshcat server, a real browser.

One real solution (Case 1, ``wheeled-2link`` at 6 kg, about a second) feeds
every test.  The HTML export is read back command by command (meshcat's
msgpack messages) to check that the scene and its animation are in it; the
exported page is then opened in headless Chromium and its screenshot is
checked for the robot's colours, so the page is known to draw with WebGL.
"""

from __future__ import annotations

import base64
import itertools
import json
import logging
import math
import os
import re
import subprocess
import sys
import urllib.request
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import maxload.show.viz as viz
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.search.payload import PayloadResult
from maxload.task import Task, load_task

log = logging.getLogger(__name__)

PAYLOAD = 6.0  # [kg]
#: Arm boundary conditions hold on the solver's mesh to BC_TOLERANCE; its interpolant
#: reproduces them at the end points [rad].
BC_ATOL = 1e-8
#: Case 1 tool points (§5.1): the task gives Eq. 40's angles rounded to 1 mrad, which
#: puts the final tool point 8 mm off (2.455, 0.492) [m].
TOOL_ATOL = 1e-2
#: Screenshot thresholds: a page without WebGL gives ~200 colours and no orange pixels;
#: the rendered scene ~2900 colours, ~1000 orange and ~400 magenta pixels at 800×600.
MIN_COLOURS = 500
MIN_ORANGE_PIXELS = 200
MIN_PAYLOAD_PIXELS = 20
#: Page time before the screenshots [ms]: (virtually) at once, and after the motion.
START_VIRTUAL_MS = 1
END_VIRTUAL_MS = 8000
#: The payload's screen shift from the first to the last pose: ~340 px measured [px].
MIN_PAYLOAD_SHIFT = 150


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def task() -> Task:
    return load_task("wheeled-2link")


@pytest.fixture(scope="module")
def solution(task: Task) -> TPBVPResult:
    sol = solve_tpbvp(task, PAYLOAD)
    assert sol.success, sol.message
    return sol


@pytest.fixture(scope="module")
def payload_result(solution: TPBVPResult) -> PayloadResult:
    return PayloadResult(
        success=True,
        status=0,
        message="bracket found",
        payload=solution.payload,
        solution=solution,
        verification=None,
        bracket=(solution.payload, solution.payload + 0.1),
        task_name=solution.task_name,
    )


@pytest.fixture(scope="module")
def exported(
    tmp_path_factory: pytest.TempPathFactory, payload_result: PayloadResult, task: Task
) -> Path:
    """The scene exported from a PayloadResult, playing once (it ends on the final pose)."""
    path = tmp_path_factory.mktemp("html") / "scene.html"
    out = viz.export_html(payload_result, path, task, loop=False)
    assert out == path
    return path


def scene_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in an exported page, decoded."""
    body = page.split("var maxloadScene = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', body)]


def visual_count(task: Task) -> int:
    import pinocchio as pin

    robot = task.robot
    return pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, pin.GeometryType.VISUAL).ngeoms


# -------------------------------------------------------------------- import
def test_import_starts_nothing() -> None:
    code = (
        "import json, sys, threading\n"
        "import maxload.show.viz\n"
        "heavy = [m for m in sys.modules if m.split('.')[0] in ('meshcat', 'zmq', 'tornado')]\n"
        "seen = [heavy, 'pinocchio.visualize' in sys.modules, threading.active_count()]\n"
        "print(json.dumps(seen))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    heavy, pin_visualize, threads = json.loads(out.stdout.strip().splitlines()[-1])
    assert heavy == []
    assert not pin_visualize
    assert threads == 1


# ------------------------------------------------------------ configurations
def test_trajectory_configurations_shapes_and_boundary_conditions(
    task: Task, solution: TPBVPResult
) -> None:
    fps = 50.0
    times, Q = viz.trajectory_configurations(solution, task, fps=fps)
    robot = task.robot
    tf = solution.final_time
    n = math.ceil(tf * fps) + 1
    assert times.shape == (n,)
    assert Q.shape == (n, robot.nq)
    assert times[0] == 0.0
    assert times[-1] == pytest.approx(tf, abs=1e-12)
    assert np.all(np.diff(times) <= 1.0 / fps + 1e-12)
    m = robot.n_arm
    # arm: the task's boundary conditions x0, xf
    np.testing.assert_allclose(Q[0, robot.arm_q], task.x0[:m], atol=BC_ATOL)
    np.testing.assert_allclose(Q[-1, robot.arm_q], task.xf[:m], atol=BC_ATOL)
    # base: the prescribed motion's end points, (0.75, 0.2) -> (1.6, 0.5), θ₀(t_f) ≈ 0.304
    np.testing.assert_allclose(Q[0, robot.base_q], task.base_motion(0.0)[0], atol=1e-12)
    np.testing.assert_allclose(Q[-1, robot.base_q], task.base_motion(tf)[0], atol=1e-12)
    np.testing.assert_allclose(Q[0, robot.base_q], [0.75, 0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(Q[-1, robot.base_q[:2]], [1.6, 0.5], atol=1e-12)
    assert Q[-1, robot.base_q[2]] == pytest.approx(0.304, abs=2e-3)
    # whole configurations in Pinocchio's order: the tool runs (0.3, 0.5) -> (2.45, 0.5)
    np.testing.assert_allclose(robot.frame_position(Q[0])[:2], [0.3, 0.5], atol=TOOL_ATOL)
    np.testing.assert_allclose(robot.frame_position(Q[-1])[:2], [2.45, 0.5], atol=TOOL_ATOL)
    # in between: the arm follows the solution
    k = n // 2
    np.testing.assert_allclose(Q[k, robot.arm_q], solution(times[k])[:m], atol=1e-12)


def test_trajectory_configurations_accepts_payload_result(
    task: Task, solution: TPBVPResult, payload_result: PayloadResult
) -> None:
    t1, Q1 = viz.trajectory_configurations(solution, task, fps=20)
    t2, Q2 = viz.trajectory_configurations(payload_result, task, fps=20)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(Q1, Q2)


def test_trajectory_configurations_without_interpolant(task: Task, solution: TPBVPResult) -> None:
    _, Q = viz.trajectory_configurations(solution, task)
    _, Q_lin = viz.trajectory_configurations(replace(solution, raw=None), task)
    np.testing.assert_allclose(Q_lin, Q, atol=1e-2)
    np.testing.assert_allclose(Q_lin[-1], Q[-1], atol=1e-9)


def test_trajectory_configurations_retimes_the_base_motion(
    task: Task, solution: TPBVPResult
) -> None:
    longer = replace(solution, final_time=2 * solution.final_time, raw=None)
    times, Q = viz.trajectory_configurations(longer, task, fps=10)
    assert times[-1] == pytest.approx(2 * solution.final_time)
    np.testing.assert_allclose(
        Q[-1, task.robot.base_q], task.base_motion(solution.final_time)[0], atol=1e-12
    )


@pytest.mark.parametrize("fps", [0, -1, math.nan, math.inf, "fast"])
def test_trajectory_configurations_rejects_bad_fps(task: Task, solution: TPBVPResult, fps) -> None:
    with pytest.raises(InvalidValueError, match="fps"):
        viz.trajectory_configurations(solution, task, fps=fps)


def test_bad_results_and_tasks_are_rejected(
    task: Task, solution: TPBVPResult, payload_result: PayloadResult, tmp_path: Path
) -> None:
    with pytest.raises(InvalidValueError, match=r"result\.solution"):
        viz.trajectory_configurations(replace(payload_result, solution=None), task)
    with pytest.raises(InvalidValueError, match="TPBVPResult"):
        viz.trajectory_configurations(object(), task)
    with pytest.raises(InvalidValueError, match="2 joints"):
        viz.trajectory_configurations(solution, load_task("puma-track"))
    # the task is required: a result's task name is never looked up
    with pytest.raises(InvalidValueError, match="task name is not looked up"):
        viz.trajectory_configurations(solution, None)
    with pytest.raises(TypeError):
        viz.trajectory_configurations(solution)  # type: ignore[call-arg]
    with pytest.raises(InvalidValueError, match="speed"):
        viz.export_html(solution, tmp_path / "x.html", task, speed=0)
    with pytest.raises(InvalidValueError, match="existing directory"):
        viz.export_html(solution, tmp_path / "missing" / "x.html", task)
    assert list(tmp_path.iterdir()) == []


def test_payload_radius_grows_with_mass() -> None:
    masses = [0.0, 0.1, 1.0, 6.0, 50.0]
    radii = [viz.payload_radius(m) for m in masses]
    assert radii[0] == pytest.approx(viz.PAYLOAD_MIN_RADIUS)
    assert all(a < b for a, b in itertools.pairwise(radii))
    # a steel ball of 50 kg: (3·50 / (4π·7850))^(1/3) ≈ 0.115 m
    assert radii[-1] == pytest.approx(0.1151, abs=1e-3)


#: A payload that hides a UR5 when drawn as a steel ball: ~0.2 m of radius [kg].
HEAVY_PAYLOAD = 277.0


def test_payload_radius_is_capped_by_the_arms_reach() -> None:
    reach = 0.85  # about a UR5's [m]
    steel = viz.payload_radius(HEAVY_PAYLOAD)
    assert steel == pytest.approx(0.2034, abs=1e-3)  # uncapped: (3·277 / (4π·7850))^(1/3)
    capped = viz.payload_radius(HEAVY_PAYLOAD, reach)
    assert capped == pytest.approx(viz.PAYLOAD_MAX_FRACTION * reach)
    assert viz.payload_radius(1e6, reach) == capped  # the cap holds for any mass
    # light payloads keep growing with the mass under the cap
    assert viz.payload_radius(0.0, reach) < viz.payload_radius(1.0, reach) < capped


def test_heavy_payload_sphere_in_the_scene_is_capped(task: Task, solution: TPBVPResult) -> None:
    heavy = replace(solution, payload=HEAVY_PAYLOAD, raw=None)
    page = viz.scene_html(heavy, task, fps=5)
    objects = {c["path"]: c for c in scene_commands(page) if c["type"] == "set_object"}
    radius = objects["/meshcat/maxload/wheeled-2link/payload"]["object"]["geometries"][0]["radius"]
    # the two-link arm reaches 0.5 + 0.5 m at most (0.86 m along Case 1's motion)
    assert radius <= viz.PAYLOAD_MAX_FRACTION * 1.0
    assert radius < 0.5 * viz.payload_radius(HEAVY_PAYLOAD)
    # the mass is written in the page's title and caption (meshcat has no text geometry)
    assert "payload 277 kg</title>" in page
    assert "<i>m</i><sub>p</sub> = 277 kg" in page


# --------------------------------------------------------------- HTML export
def test_export_html_holds_scene_and_animation(
    exported: Path, task: Task, solution: TPBVPResult
) -> None:
    page = exported.read_text(encoding="utf-8")
    assert "MeshCat.Viewer" in page
    assert "handle_command_bytearray" in page
    cmds = scene_commands(page)
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    root = "/meshcat/maxload/wheeled-2link"
    visuals = [p for p in objects if p.startswith(f"{root}/robot/visuals/")]
    assert len(visuals) == visual_count(task) == 7
    # URDF colours reach the scene: link orange 0.95 0.45 0.10
    colours = {o["object"]["materials"][0]["color"] for o in objects.values()}
    assert int(0.95 * 255) * 65536 + int(0.45 * 255) * 256 + int(0.10 * 255) in colours
    # the payload sphere, its radius from the mass, in its own colour
    sphere = objects[f"{root}/payload"]["object"]
    assert sphere["geometries"][0]["type"] == "SphereGeometry"
    assert sphere["geometries"][0]["radius"] == pytest.approx(viz.payload_radius(PAYLOAD))
    assert sphere["materials"][0]["color"] == viz.PAYLOAD_COLOR
    # the tool path: a line through every frame's tool point, from (0.3, 0.5) to (2.45, 0.5)
    line = objects[f"{root}/tool_path"]["object"]
    assert line["object"]["type"] == "Line"
    pos = line["geometries"][0]["data"]["attributes"]["position"]
    points = np.frombuffer(pos["array"].data, dtype=np.float32).reshape(-1, 3)
    times, _ = viz.trajectory_configurations(solution, task, fps=viz.HTML_FPS)
    assert points.shape == (times.size, 3)
    np.testing.assert_allclose(points[0, :2], [0.3, 0.5], atol=TOOL_ATOL)
    np.testing.assert_allclose(points[-1, :2], [2.45, 0.5], atol=TOOL_ATOL)
    # the animation: last command, one clip per moving node, one key per frame
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert cmds[-1] is anim
    assert anim["options"] == {"play": True, "repetitions": 1}
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert set(clips) == {*visuals, f"{root}/payload"}
    for clip in clips.values():
        tracks = {t["name"]: t for t in clip["tracks"]}
        assert set(tracks) == {".position", ".quaternion"}
        assert len(tracks[".position"]["keys"]) == times.size
        # keys are frame numbers; fps converts them to the solution's time [s]
        last = tracks[".position"]["keys"][-1]["time"]
        assert last / clip["fps"] == pytest.approx(solution.final_time)
    payload_keys = clips[f"{root}/payload"]["tracks"][0]["keys"]
    key_points = np.array([k["value"] for k in payload_keys])
    np.testing.assert_allclose(key_points, points, atol=1e-6)


def test_export_html_is_self_contained(exported: Path) -> None:
    page = exported.read_text(encoding="utf-8")
    assert re.search(r"<script[^>]*\bsrc\s*=", page, re.IGNORECASE) is None
    assert re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page, re.IGNORECASE) is None
    assert re.search(r"""@import|url\(\s*["']?(https?:)?//""", page, re.IGNORECASE) is None
    assert page.count("<script>") == 2


def test_export_html_speed_and_loop(task: Task, solution: TPBVPResult, tmp_path: Path) -> None:
    path = viz.export_html(solution, tmp_path / "fast.html", task, fps=10, loop=True, speed=2.0)
    (anim,) = [c for c in scene_commands(path.read_text()) if c["type"] == "set_animation"]
    assert anim["options"]["repetitions"] == math.inf
    clip = anim["animations"][0]["clip"]
    last = clip["tracks"][0]["keys"][-1]["time"]
    assert last / clip["fps"] == pytest.approx(solution.final_time / 2)


def test_export_html_is_atomic(
    task: Task, solution: TPBVPResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "scene.html"
    old_umask = os.umask(0o022)
    try:
        viz.export_html(solution, path, task, fps=5)
    finally:
        os.umask(old_umask)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.html"]
    assert path.stat().st_mode & 0o777 == 0o644
    path.write_text("old page", encoding="utf-8")

    def fail(src, dst):
        assert Path(src).parent == path.parent  # the temporary file sits beside the target
        assert Path(src).stat().st_size > 100_000  # ... and was written in full
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="No space left"):
        viz.export_html(solution, path, task, fps=5)
    assert path.read_text(encoding="utf-8") == "old page"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.html"]


# -------------------------------------------------------------- meshcat play
def listening_addresses(port: int) -> list[str] | None:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``; None off Linux."""
    found: list[str] = []
    tables = [Path("/proc/net/tcp"), Path("/proc/net/tcp6")]
    if not tables[0].exists():
        return None
    for table in tables:
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, _, hexport = local.partition(":")
            if state == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                found.append(address)
    return found


def test_play_serves_scene_on_loopback(
    task: Task, solution: TPBVPResult, payload_result: PayloadResult
) -> None:
    try:
        url = viz.play(solution, task, loop=True, speed=0.5)
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", url)
        with urllib.request.urlopen(url, timeout=5) as reply:
            assert reply.status == 200
            assert b"meshcat" in reply.read().lower()
        (server,) = viz._servers
        assert server.alive()
        # the web server listens on the loopback interface only (not 0.0.0.0 or ::)
        listening = listening_addresses(int(url.split(":")[2].split("/")[0]))
        if listening is not None:
            assert listening == ["0100007F"], listening  # 127.0.0.1, little-endian hex
        # the server holds the scene and its animation
        scene = viz._visualizer(None).static_html()
        blobs = re.findall(r"octet-binary;base64,([A-Za-z0-9+/=]+)", scene)
        kinds = [umsgpack.unpackb(base64.b64decode(b))["type"] for b in blobs]
        assert "set_animation" in kinds
        assert kinds.count("set_object") >= 9  # 7 visuals, payload, tool path
        # a second call reuses the server; an explicit address connects to it
        assert viz.play(payload_result, task) == url
        assert viz.play(payload_result, task, zmq_url=server.zmq_url) == url
        assert len(viz._servers) == 1
    finally:
        viz.stop_servers()
    assert viz._servers == []
    assert server.proc.poll() is not None


def test_play_reports_a_server_that_died(
    task: Task, solution: TPBVPResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    try:
        viz.play(solution, task, fps=5)
        (server,) = viz._servers
        server.stop()  # the process this test started
        monkeypatch.setattr(viz, "SERVER_TIMEOUT", 0.5)
        with pytest.raises(viz.VisualizationError, match="stopped answering"):
            viz.play(solution, task, zmq_url=server.zmq_url, fps=5)
        assert server.zmq_url not in viz._visualizers
        # without an address, a fresh server replaces the dead one
        assert viz.play(solution, task, fps=5).startswith("http://127.0.0.1:")
        assert sum(s.alive() for s in viz._servers) == 1
    finally:
        viz.stop_servers()


def test_play_reports_unreachable_server(
    task: Task, solution: TPBVPResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(viz, "SERVER_TIMEOUT", 0.5)
    with pytest.raises(viz.VisualizationError, match="no meshcat server"):
        viz.play(solution, task, zmq_url=f"tcp://127.0.0.1:{port}")


# ------------------------------------------------------------------- browser
def test_exported_page_draws_and_plays_in_headless_chromium(
    exported: Path, tmp_path: Path, screenshot
) -> None:
    # the animation (1.9 s, played once) has ended after 8 s of virtual time
    px = screenshot(exported, tmp_path / "end.png", END_VIRTUAL_MS)
    assert px.shape == (600, 800, 3)
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    payload = (r > 150) & (g < 90) & (b > 120)  # payload magenta (208, 28, 180)
    stats = {
        "colours": len(np.unique(px.reshape(-1, 3), axis=0)),
        # link orange (242, 115, 26) under Phong shading
        "orange": int(np.sum((r > 150) & (g > 60) & (g < 160) & (b < 90))),
        "payload": int(np.sum(payload)),
    }
    # just after loading (some page time has passed: ~0.3 s of the motion), the payload
    # is near the start of its path
    early = screenshot(exported, tmp_path / "start.png", START_VIRTUAL_MS)
    e_payload = (early[..., 0] > 150) & (early[..., 1] < 90) & (early[..., 2] > 120)
    stats["start_payload"] = int(np.sum(e_payload))
    # the tool runs +x, left to right as the camera looks from -y
    stats["payload_dx"] = float(np.nonzero(payload)[1].mean() - np.nonzero(e_payload)[1].mean())
    log.info("screenshot statistics: %s", json.dumps(stats))
    assert stats["colours"] > MIN_COLOURS, stats
    assert stats["orange"] > MIN_ORANGE_PIXELS, stats
    assert stats["payload"] > MIN_PAYLOAD_PIXELS, stats
    assert stats["start_payload"] > MIN_PAYLOAD_PIXELS, stats
    assert stats["payload_dx"] > MIN_PAYLOAD_SHIFT, stats
