"""Results that travel: a result directory copied elsewhere verifies, plots and plays back
after the URDF its task named is gone, from the copy of the robot it keeps (robot.urdf).

The task is a user task whose URDF is a copy in a temporary directory (of a bundled
robot, or of example-robot-data's UR5 mounted on the track); the result is copied to
another temporary directory, the URDF deleted, and ``maxload verify``, ``plot`` and
``html`` run on the copy through the CLI's ``main``.  The UR5 case (meshes named
``package://example-robot-data/...``) solves a 6-joint TPBVP: behind
``MAXLOAD_SLOW_TESTS=1``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from importlib import resources
from pathlib import Path

import pytest

from maxload.cli.main import main
from maxload.model.robot import urdf_directory
from maxload.results import load_result
from maxload.results.names import ROBOT_FILE

SLOW_ENV = "MAXLOAD_SLOW_TESTS"


def bundled_text(name: str) -> str:
    return resources.files("maxload.tasks").joinpath(f"{name}.toml").read_text("utf-8")


def user_task(tmp: Path, name: str, robot_table: str, urdf: Path, replace: str) -> Path:
    """A copy of bundled task ``name`` whose ``[robot]`` table is ``robot_table``,
    with ``urdf`` copied beside it; ``replace`` is the bundled table's first lines."""
    tmp.mkdir(parents=True, exist_ok=True)
    shutil.copy(urdf, tmp / urdf.name)
    text = bundled_text(name)
    assert replace in text
    text = text.replace(replace, robot_table, 1)
    text = re.sub(r'^name = ".*"$', f'name = "{name}-user"', text, count=1, flags=re.M)
    path = tmp / "task.toml"
    path.write_text(text, encoding="utf-8")
    return path


def bundled_robot_lines(name: str, last: str) -> str:
    """The bundled task's ``[robot]`` table from its header through the line ``last``."""
    text = bundled_text(name)
    start = text.index("[robot]\n")
    return text[start : text.index(last, start) + len(last)]


def travel(result: Path, urdf: Path, elsewhere: Path) -> Path:
    """Copy the result elsewhere and delete the URDF its task names."""
    shutil.copytree(result, elsewhere, ignore=shutil.ignore_patterns(".maxload.lock"))
    urdf.unlink()
    shutil.rmtree(result)
    return elsewhere


def check_travelled(moved: Path, capsys) -> dict:
    """verify, plot and html on the moved result; return verify's JSON."""
    capsys.readouterr()
    assert main(["verify", str(moved), "--json"]) == 0
    verified = json.loads(capsys.readouterr().out)
    assert verified["passed"] is True
    assert main(["plot", str(moved)]) == 0
    assert (moved / "angles.png").read_bytes().startswith(b"\x89PNG")
    html = moved / "playback.html"
    assert main(["html", str(moved), "-o", str(html)]) == 0
    assert html.stat().st_size > 10_000
    return verified


def test_stored_urdf_is_used_when_the_original_is_gone(tmp_path, capsys):
    urdf = urdf_directory() / "single_link.urdf"
    task = user_task(
        tmp_path / "src",
        "single-link",
        '[robot]\nurdf = "single_link.urdf"\npayload_frame = "tool"\n',
        urdf,
        '[robot]\nname = "single-link"\n',
    )
    out = tmp_path / "src" / "res"
    assert main(["tpbvp", str(task), "--payload", "0.5", "--out", str(out)]) == 0
    record = json.loads((out / "summary.json").read_text())
    assert record["task_robot"]["urdf"] == ROBOT_FILE
    assert (out / ROBOT_FILE).read_text() == (tmp_path / "src" / urdf.name).read_text()
    moved = travel(out, tmp_path / "src" / urdf.name, tmp_path / "elsewhere" / "res")
    verified = check_travelled(moved, capsys)
    saved = load_result(moved)
    assert saved.task().robot.urdf_path == moved / ROBOT_FILE
    assert verified["payload"] == pytest.approx(0.5)


def test_without_the_copy_the_document_is_loaded(tmp_path):
    """An older result (no robot.urdf) still rebuilds from its document; a moved one
    whose URDF is gone then fails with the TaskError naming the robot."""
    from maxload.errors import TaskError

    urdf = urdf_directory() / "single_link.urdf"
    task = user_task(
        tmp_path / "src",
        "single-link",
        '[robot]\nurdf = "single_link.urdf"\npayload_frame = "tool"\n',
        urdf,
        '[robot]\nname = "single-link"\n',
    )
    out = tmp_path / "res"
    assert main(["tpbvp", str(task), "--payload", "0.5", "--out", str(out)]) == 0
    (out / ROBOT_FILE).unlink()
    assert load_result(out).task().robot.urdf_path == tmp_path / "src" / urdf.name
    (tmp_path / "src" / urdf.name).unlink()
    with pytest.raises(TaskError, match="robot"):
        load_result(out).task()


@pytest.mark.skipif(
    os.environ.get(SLOW_ENV) != "1",
    reason=f"a 6-joint TPBVP (minutes: 3 on a loaded machine): set {SLOW_ENV}=1 to run it",
)
def test_mounted_ur5_with_package_meshes_travels(tmp_path, capsys):
    from example_robot_data import robots_loader

    cls = robots_loader.UR5Loader
    sub = os.path.join(cls.path, cls.urdf_subpath, cls.urdf_filename)
    urdf = Path(robots_loader.getModelPath(sub)) / sub
    task = user_task(
        tmp_path / "src",
        "ur5-track-gravity",
        f'[robot]\nmount = "{urdf.name}"\nbase = "track"\npayload_frame = "tool0"\n'
        "armature = 0.1\n",
        urdf,
        bundled_robot_lines("ur5-track-gravity", 'base = "track"\n'),
    )
    out = tmp_path / "src" / "res"
    assert main(["tpbvp", str(task), "--payload", "1", "--out", str(out)]) == 0
    stored = (out / ROBOT_FILE).read_text()
    meshes = set(re.findall(r'filename="([^"]+)"', stored))
    assert meshes and all(m.startswith("package://example-robot-data/") for m in meshes)
    assert 'armature="0.1"' in stored  # the rotor inertia travels with the robot
    moved = travel(out, tmp_path / "src" / urdf.name, tmp_path / "elsewhere" / "res")
    check_travelled(moved, capsys)
    page = (moved / "playback.html").read_text()
    assert page.count("maxload") > 0 and (moved / "playback.html").stat().st_size > 100_000


def test_html_plays_a_direct_result(tmp_path, capsys):
    """``maxload html`` draws any saved solution: a direct one too (verify needs a TPBVP)."""
    out = tmp_path / "direct"
    main(["solve", "single-link", "--method", "direct", "--nodes", "20", "--out", str(out)])
    assert load_result(out).kind == "direct" and load_result(out).has_trajectory
    page = tmp_path / "direct.html"
    capsys.readouterr()
    assert main(["html", str(out), "-o", str(page)]) == 0
    assert page.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert main(["verify", str(out)]) == 2  # a direct result has no TPBVP mesh
