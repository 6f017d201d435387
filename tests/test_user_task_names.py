"""A user task named like a bundled one is verified against itself, never the bundled task.

The user's task is called ``wheeled-2link`` like the bundled Case 1, but its second
link is heavier, so the torques that solve it do not solve Case 1.  ``verify`` and
``verify_direct`` take the task explicitly; a result directory carries the task it
solved, and ``maxload verify DIR`` replays against that stored task.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest

import maxload
from maxload.model.robot import urdf_directory
from maxload.task import task_from_dict

#: Link 2's mass in the user's robot [kg] (Case 1: 3 kg).
USER_LINK2_MASS = 6.0
#: Payload of the TPBVP solved [kg].
PAYLOAD = 6.0
#: Direct collocation nodes (coarse: the replay is compared, not the optimum).
NODES = 40


@pytest.fixture(scope="module")
def user_task(tmp_path_factory) -> maxload.Task:
    tmp = tmp_path_factory.mktemp("user")
    urdf = (urdf_directory() / "wheeled_2link.urdf").read_text(encoding="utf-8")
    assert urdf.count('<mass value="3.0"/>') == 1
    (tmp / "heavy.urdf").write_text(
        urdf.replace('<mass value="3.0"/>', f'<mass value="{USER_LINK2_MASS}"/>'),
        encoding="utf-8",
    )
    text = resources.files("maxload.tasks").joinpath("wheeled-2link.toml").read_text("utf-8")
    doc = tomllib.loads(text)
    doc["robot"] = {
        "urdf": str(tmp / "heavy.urdf"),
        "payload_frame": "tool",
        "base_joints": ["base_x", "base_y", "base_yaw"],
    }
    task = task_from_dict(doc, source=str(tmp / "user.toml"), base_dir=tmp)
    assert task.name == "wheeled-2link"
    return task


@pytest.fixture(scope="module")
def user_solution(user_task):
    sol = maxload.solve_tpbvp(user_task, PAYLOAD)
    assert sol.success
    return sol


def test_verify_uses_the_task_it_is_given(user_task, user_solution):
    assert maxload.verify(user_solution, user_task).passed
    # the same torques on the bundled robot of the same name miss the target
    bundled = maxload.load_task("wheeled-2link")
    assert not maxload.verify(user_solution, bundled).passed


def test_verify_needs_the_task():
    with pytest.raises(TypeError):
        maxload.verify(None)  # type: ignore[call-arg]


def test_verify_direct_uses_the_task_it_is_given(user_task):
    res = maxload.max_payload_direct(user_task, nodes=NODES)
    assert res.success
    own = maxload.verify_direct(res, user_task)
    other = maxload.verify_direct(res, maxload.load_task("wheeled-2link"))
    assert other.final_error > 10 * own.final_error


def test_saved_result_carries_its_own_task(tmp_path, user_task, user_solution):
    from maxload.results.directory import write_result

    out = tmp_path / "res"
    write_result(out, user_solution, user_task)
    saved = maxload.load_result(out)
    task = saved.task()
    assert task.name == "wheeled-2link"
    link2 = task.robot.model.inertias[task.robot.model.getJointId("joint2")]
    assert link2.mass == pytest.approx(USER_LINK2_MASS)
    assert maxload.verify(saved.solution(), task).passed
    env = dict(os.environ)
    env.pop("MAXLOAD_STOP_AFTER_PROBES", None)
    proc = subprocess.run(
        [sys.executable, "-m", "maxload.cli", "verify", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert Path(out / "summary.json").exists()
