"""Tests of :mod:`maxload.show.geometry`: playback pages with the URDF's visual or collision meshes.

The UR5 on the track (``ur5-track-gravity``) has meshes in both geometries:
COLLADA visual meshes (6.7 MB) and STL collision meshes (0.27 MB).  A made-up
straight-line motion between its boundary states (no solve) is exported both
ways; the pages are read back command by command, and the meshes they embed
are compared with the files Pinocchio names for each geometry.  TIAGo's
collision model holds the primitive shapes (cylinders, spheres, boxes).
"""

from __future__ import annotations

import base64
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from maxload.errors import InvalidValueError
from maxload.model.mount_base import BASE_RGBA
from maxload.show import viz
from maxload.show.geometry import (
    COLLISION_RGBA,
    GEOMETRIES,
    check_geometry,
    robot_geometry,
    stl_with_normals,
)
from maxload.task import Task, load_task

#: Keyframes per second of the test pages (few: the meshes are what is compared) [1/s].
FPS = 5.0
#: The gallery's bound on a page meant for the repository [bytes].
MAX_PAGE_BYTES = 2_500_000
#: Unit normals [1].
NORMAL_ATOL = 1e-5


def rgb(rgba) -> int:
    """An RGBA colour in [0, 1] as meshcat's 0xRRGGBB (Pinocchio's rounding down)."""
    return int(rgba[0] * 255) * 65536 + int(rgba[1] * 255) * 256 + int(rgba[2] * 255)


def straight_line(task: Task, nodes: int = 21) -> SimpleNamespace:
    """A made-up trajectory between the task's boundary states (nothing is solved)."""
    t = np.linspace(0.0, task.final_time, nodes)
    q = task.x0[: task.m, None] + (task.xf[: task.m] - task.x0[: task.m])[:, None] * (
        t / task.final_time
    )
    v = np.gradient(q, t, axis=1)
    return SimpleNamespace(
        t=t,
        q=q,
        v=v,
        u=np.zeros_like(q),
        upper=task.actuators.upper(v),
        lower=task.actuators.lower(v),
        base_force=np.zeros((task.robot.n_base, nodes)),
        base_upper=None,
        base_lower=None,
        payload=3.0,
        final_time=task.final_time,
        task_name=task.name,
    )


def scene_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in an exported page, decoded."""
    body = page.split("var maxloadScene = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', body)]


def scene_objects(page: str) -> dict[str, dict]:
    """The ``set_object`` commands of an exported page, by node path."""
    return {c["path"]: c["object"] for c in scene_commands(page) if c["type"] == "set_object"}


def embedded_meshes(objects: dict[str, dict]) -> dict[str, bytes]:
    """The mesh file contents a page embeds, by node path (STL bytes or COLLADA text)."""
    out = {}
    for path, obj in objects.items():
        parts = [*obj.get("geometries", []), obj["object"]]
        for part in parts:
            if part.get("type") in ("_meshfile", "_meshfile_geometry", "_meshfile_object"):
                data = part["data"]
                out[path] = data.data if isinstance(data, umsgpack.Ext) else data.encode()
    return out


def mesh_files(task: Task, kind) -> set[Path]:
    """The mesh files of the task's URDF for one Pinocchio geometry type."""
    from maxload.model.arm_source import mesh_package_dirs

    robot = task.robot
    dirs = [str(d) for d in mesh_package_dirs()]
    gmodel = pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, kind, package_dirs=dirs)
    return {Path(g.meshPath) for g in gmodel.geometryObjects if Path(g.meshPath).suffix}


@pytest.fixture(scope="module")
def ur5() -> Task:
    return load_task("ur5-track-gravity")


@pytest.fixture(scope="module")
def pages(ur5: Task, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The UR5's straight-line motion exported with each geometry."""
    directory = tmp_path_factory.mktemp("geometry")
    traj = straight_line(ur5)
    return {
        g: viz.export_html(traj, directory / f"{g}.html", ur5, fps=FPS, geometry=g)
        for g in GEOMETRIES
    }


# ----------------------------------------------------------------- the pages
def test_collision_page_embeds_the_collision_meshes_only(ur5: Task, pages: dict[str, Path]) -> None:
    page = pages["collision"].read_text(encoding="utf-8")
    objects = scene_objects(page)
    meshes = embedded_meshes(objects)
    collision = mesh_files(ur5, pin.GeometryType.COLLISION)
    visual = mesh_files(ur5, pin.GeometryType.VISUAL)
    assert {p.suffix for p in collision} == {".stl"} and {p.suffix for p in visual} == {".dae"}
    # every collision mesh, as its file (normals filled in), and nothing else
    assert set(meshes.values()) == {stl_with_normals(p.read_bytes()) for p in collision}
    assert not any(p.read_bytes() in meshes.values() for p in visual)
    assert not any(p.name in page for p in visual)
    root = "/meshcat/maxload/ur5-track-gravity/robot"
    assert all(path.startswith(f"{root}/visuals/") for path in meshes)
    # nothing drawn is hidden (Pinocchio's visualizer hides its collision group)
    hidden = [
        c["path"]
        for c in scene_commands(page)
        if c["type"] == "set_property" and c["property"] == "visible" and not c["value"]
    ]
    assert hidden and not [n for n in objects for h in hidden if f"{n}/".startswith(f"{h}/")]
    # collision in one colour; the track's carriage (a visual box, no collision) keeps its own
    robot_nodes = {p: o for p, o in objects.items() if p.startswith(f"{root}/")}
    assert len(robot_nodes) == robot_geometry(ur5.robot, "collision").ngeoms
    colours = {p.rsplit("/", 1)[1]: o["materials"][0]["color"] for p, o in robot_nodes.items()}
    assert colours.pop("carriage_0") == rgb(BASE_RGBA)
    assert set(colours.values()) == {rgb(COLLISION_RGBA)}
    assert objects["/meshcat/maxload/ur5-track-gravity/payload"]["materials"][0]["color"] == (
        viz.PAYLOAD_COLOR
    )
    assert "collision geometry" in page.split("<body>", 1)[1].split("<script>", 1)[0]


def test_visual_page_embeds_the_visual_meshes_only(ur5: Task, pages: dict[str, Path]) -> None:
    page = pages["visual"].read_text(encoding="utf-8")
    meshes = embedded_meshes(scene_objects(page))
    visual = mesh_files(ur5, pin.GeometryType.VISUAL)
    collision = mesh_files(ur5, pin.GeometryType.COLLISION)
    assert set(meshes.values()) == {p.read_bytes() for p in visual}
    assert not any(stl_with_normals(p.read_bytes()) in meshes.values() for p in collision)
    assert all("/robot/visuals/" in path for path in meshes)
    assert "collision geometry" not in page


def test_collision_page_is_small_enough_for_the_repository(pages: dict[str, Path]) -> None:
    small, large = pages["collision"].stat().st_size, pages["visual"].stat().st_size
    # measured: 1.25 MB (0.85 MB of it meshcat's viewer script) and 9.8 MB
    assert small < MAX_PAGE_BYTES
    assert large > 4 * small


def test_primitive_collision_shapes_are_drawn(tmp_path: Path) -> None:
    task = load_task("tiago-planar-gravity")
    gmodel = robot_geometry(task.robot, "collision")
    kinds = {type(g.geometry).__name__ for g in gmodel.geometryObjects}
    assert {"Cylinder", "Sphere", "Box", "BVHModelOBBRSS"} <= kinds
    page = viz.export_html(
        straight_line(task), tmp_path / "t.html", task, fps=FPS, geometry="collision"
    )
    objects = scene_objects(page.read_text(encoding="utf-8"))
    drawn = {p.rsplit("/", 1)[1]: o for p, o in objects.items() if "/robot/visuals/" in p}
    assert set(drawn) == {g.name for g in gmodel.geometryObjects}
    three = {"Cylinder": "CylinderGeometry", "Sphere": "SphereGeometry", "Box": "BoxGeometry"}
    for g in gmodel.geometryObjects:
        kind = type(g.geometry).__name__
        if kind in three:
            assert drawn[g.name]["geometries"][0]["type"] == three[kind], g.name
    # TIAGo's collision COLLADA meshes take the collision colour too
    assert {o["materials"][0]["color"] for o in drawn.values()} == {rgb(COLLISION_RGBA)}


def test_a_robot_without_collision_elements_keeps_its_visual_primitives() -> None:
    robot = load_task("wheeled-2link").robot
    visual = robot_geometry(robot, "visual")
    collision = robot_geometry(robot, "collision")
    assert visual.ngeoms == collision.ngeoms == 7
    assert [g.name for g in collision.geometryObjects] == [g.name for g in visual.geometryObjects]


# ---------------------------------------------------------------- bad values
@pytest.mark.parametrize("bad", ["mesh", "Visual", "", None, 1])
def test_bad_geometry_is_rejected(ur5: Task, tmp_path: Path, bad: object) -> None:
    traj = straight_line(ur5, nodes=3)
    with pytest.raises(InvalidValueError, match="geometry: expected 'visual' or 'collision'"):
        viz.export_html(traj, tmp_path / "x.html", ur5, geometry=bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="geometry"):
        viz.play(traj, ur5, geometry=bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="geometry"):
        check_geometry(bad)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ STL normals
def stl(facets: list[tuple[list[float], list[list[float]]]]) -> bytes:
    """A binary STL file of (normal, three vertices) facets."""
    out = bytearray(b"test".ljust(80, b"\0") + len(facets).to_bytes(4, "little"))
    for normal, vertices in facets:
        out += np.array([normal, *vertices], dtype="<f4").tobytes() + b"\0\0"
    return bytes(out)


def test_stl_with_normals_fills_in_zero_normals_only() -> None:
    given = [0.0, 0.0, -1.0]  # kept as written, even though the triangle says +z
    data = stl(
        [
            ([0, 0, 0], [[0, 0, 0], [2, 0, 0], [0, 3, 0]]),  # counter-clockwise seen from +z
            (given, [[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
            ([0, 0, 0], [[0, 0, 0], [1, 1, 1], [2, 2, 2]]),  # degenerate: stays zero
        ]
    )
    fixed = stl_with_normals(data)
    assert len(fixed) == len(data) and fixed[:84] == data[:84]
    normals = [np.frombuffer(fixed, "<f4", 3, 84 + 50 * i) for i in range(3)]
    np.testing.assert_allclose(normals[0], [0, 0, 1])
    np.testing.assert_array_equal(normals[1], given)
    np.testing.assert_array_equal(normals[2], [0, 0, 0])
    assert stl_with_normals(fixed) == fixed
    ascii_stl = b"solid x\nfacet normal 0 0 0\nendsolid x\n"
    assert stl_with_normals(ascii_stl) == ascii_stl
    assert stl_with_normals(data[:-10]) == data[:-10]  # truncated: left alone


def test_ur5_collision_meshes_get_unit_normals(ur5: Task) -> None:
    dtype = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    for path in mesh_files(ur5, pin.GeometryType.COLLISION):
        raw = np.frombuffer(path.read_bytes(), dtype, offset=84)
        facets = np.frombuffer(stl_with_normals(path.read_bytes()), dtype, offset=84)
        assert np.all(raw["n"] == 0), path  # the UR5's files write no normals
        v = facets["v"].astype(float)
        cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        area = np.linalg.norm(cross, axis=1)
        ok = area > 0
        np.testing.assert_allclose(np.linalg.norm(facets["n"][ok], axis=1), 1.0, atol=NORMAL_ATOL)
        np.testing.assert_allclose(
            facets["n"][ok], cross[ok] / area[ok, None], atol=NORMAL_ATOL, err_msg=str(path)
        )
        np.testing.assert_array_equal(facets["v"], raw["v"])


# -------------------------------------------------------------------- browser
#: Screen rows of meshcat's "Open Controls" bar (black) and of the caption [px].
TOP_BAR_ROWS = 25
CAPTION_ROWS = 40
#: Pixels in the collision colour's hue, shaded: ~30 000 measured with the normals filled
#: in, ~17 000 (meshcat's grid and the caption alone) with the UR5's zero normals.
MIN_COLLISION_PIXELS = 23_000
#: Near-black pixels between bar and caption: ~260 measured, ~13 400 with zero normals.
MAX_DARK_PIXELS = 2_000


def test_collision_page_is_shaded_in_headless_chromium(
    pages: dict[str, Path], tmp_path: Path, screenshot
) -> None:
    px = screenshot(pages["collision"], tmp_path / "collision.png", 1000).astype(float)
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    ratio_r, ratio_g = r / np.maximum(b, 1.0), g / np.maximum(b, 1.0)
    # COLLISION_RGBA has r/b = 0.79, g/b = 0.90; meshcat's sky is bluer, the grid greyer
    steel = (ratio_r > 0.7) & (ratio_r < 0.9) & (ratio_g > 0.82) & (ratio_g < 0.97) & (b > 60)
    dark = (px.max(axis=2) < 50)[TOP_BAR_ROWS:-CAPTION_ROWS]
    stats = {"collision_colour": int(steel.sum()), "dark": int(dark.sum())}
    assert stats["collision_colour"] > MIN_COLLISION_PIXELS, stats
    assert stats["dark"] < MAX_DARK_PIXELS, stats
