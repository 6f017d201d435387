"""The figures and the viewer draw the task they are given, never a bundled one of the same name.

A user task is named ``wheeled-2link`` like the bundled Case 1, but its robot
(a modified copy of the bundled URDF: longer second link, shorter tool,
heavier links) and its boundary angles differ.  Every drawing of a trajectory
with that task must use its robot and boundary values.
"""

from __future__ import annotations

import base64
import re
from importlib import resources
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import umsgpack

from maxload.model.robot import urdf_directory
from maxload.show import plots, viz
from maxload.task import Task, configuration, load_task

#: The user's robot: link 2 of 0.7 m (bundled 0.5), tool 0.4 m beyond joint 2 (0.5) [m].
USER_LINK2 = 0.7
USER_TOOL = 0.4
#: The user's link masses [kg] (bundled 5 and 3).
USER_MASSES = (8.0, 4.5)
#: The user's boundary angles [rad] (bundled [1.554, 1.998] -> [-0.858, 1.09]).
USER_Q0 = (1.2, 1.5)
USER_QF = (-0.5, 1.2)
#: Frame positions agree with forward kinematics to [m].
POS_TOL = 1e-6
#: The two robots' tool points at t = 0 are at least this far apart [m].
MIN_DIFFERENCE = 0.05
#: Frames per second of the exported scene [1/s].
FPS = 10.0


def user_urdf(directory: Path) -> Path:
    """The bundled two-link URDF with other link lengths and masses."""
    text = (urdf_directory() / "wheeled_2link.urdf").read_text(encoding="utf-8")
    joint_origin = '<origin xyz="0.5 0 0" rpy="0 0 0"/>'
    assert text.count(joint_origin) == 2  # joint2, then tool_joint
    text = text.replace(joint_origin, f'<origin xyz="{USER_LINK2} 0 0" rpy="0 0 0"/>', 1)
    text = text.replace(joint_origin, f'<origin xyz="{USER_TOOL} 0 0" rpy="0 0 0"/>', 1)
    text = text.replace('<mass value="5.0"/>', f'<mass value="{USER_MASSES[0]}"/>')
    text = text.replace('<mass value="3.0"/>', f'<mass value="{USER_MASSES[1]}"/>')
    path = directory / "my_2link.urdf"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def bundled() -> Task:
    return load_task("wheeled-2link")


@pytest.fixture(scope="module")
def user_task(tmp_path_factory: pytest.TempPathFactory) -> Task:
    directory = tmp_path_factory.mktemp("user_task")
    urdf = user_urdf(directory)
    doc = resources.files("maxload.tasks").joinpath("wheeled-2link.toml").read_text("utf-8")
    for old, new in [
        (
            '[robot]\nname = "wheeled-2link"',
            f'[robot]\nurdf = "{urdf.name}"\nbase_joints = ["base_x", "base_y", "base_yaw"]',
        ),
        ("q0 = [1.554, 1.998]", f"q0 = [{USER_Q0[0]}, {USER_Q0[1]}]"),
        ("qf = [-0.858, 1.09]", f"qf = [{USER_QF[0]}, {USER_QF[1]}]"),
    ]:
        assert old in doc
        doc = doc.replace(old, new)
    path = directory / "my_task.toml"
    path.write_text(doc, encoding="utf-8")
    return load_task(path)


def straight_line(task: Task, nodes: int = 41) -> SimpleNamespace:
    """A made-up trajectory between the task's boundary states, named like the bundled task."""
    m = task.m
    t = np.linspace(0.0, task.final_time, nodes)
    s = t / task.final_time
    q = task.x0[:m, None] + (task.xf[:m] - task.x0[:m])[:, None] * s
    v = np.gradient(q, t, axis=1)
    u = np.zeros_like(q)
    nb = task.robot.n_base
    return SimpleNamespace(
        t=t,
        q=q,
        v=v,
        u=u,
        upper=task.actuators.upper(v),
        lower=task.actuators.lower(v),
        base_force=np.zeros((nb, nodes)),
        base_upper=None,
        base_lower=None,
        payload=2.0,
        final_time=task.final_time,
        task_name="wheeled-2link",
    )


def test_the_two_tasks_share_a_name_but_not_a_robot(bundled: Task, user_task: Task) -> None:
    assert user_task.name == bundled.name == "wheeled-2link"
    masses = [
        user_task.robot.model.inertias[i].mass for i in range(1, user_task.robot.model.njoints)
    ]
    assert USER_MASSES[0] in masses and USER_MASSES[1] in masses
    np.testing.assert_allclose(user_task.x0[:2], USER_Q0)
    q0 = configuration(user_task, 0.0, user_task.x0[:2])
    gap = user_task.robot.frame_position(q0) - bundled.robot.frame_position(q0)
    assert np.linalg.norm(gap) > MIN_DIFFERENCE


def test_configurations_come_from_the_given_task(user_task: Task) -> None:
    traj = straight_line(user_task)
    times, Q = viz.trajectory_configurations(traj, user_task, fps=FPS)
    robot = user_task.robot
    np.testing.assert_allclose(Q[0, robot.arm_q], USER_Q0, atol=1e-12)
    np.testing.assert_allclose(Q[-1, robot.arm_q], USER_QF, atol=1e-12)
    np.testing.assert_allclose(Q[:, robot.base_q], user_task.base_motion(times)[0].T, atol=1e-12)


def test_exported_scene_draws_the_given_robot(
    bundled: Task, user_task: Task, tmp_path: Path
) -> None:
    traj = straight_line(user_task)
    page = viz.export_html(traj, tmp_path / "user.html", user_task, fps=FPS).read_text()
    body = page.split("var maxloadScene = [", 1)[1].split("];", 1)[0]
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', body)]
    (line,) = [
        c["object"] for c in cmds if c["type"] == "set_object" and c["path"].endswith("/tool_path")
    ]
    pos = line["geometries"][0]["data"]["attributes"]["position"]
    points = np.frombuffer(pos["array"].data, dtype=np.float32).reshape(-1, 3)
    _, Q = viz.trajectory_configurations(traj, user_task, fps=FPS)
    user_tool = np.array([user_task.robot.frame_position(q) for q in Q])
    bundled_tool = np.array([bundled.robot.frame_position(q) for q in Q])
    np.testing.assert_allclose(points, user_tool, atol=POS_TOL)
    assert np.abs(points - bundled_tool).max() > MIN_DIFFERENCE


def test_figures_use_the_given_task(bundled: Task, user_task: Task) -> None:
    traj = straight_line(user_task)
    fig = plots.angles_figure(traj, user_task)
    for i, ax in enumerate(fig.axes):
        (start,) = [ln for ln in ax.get_lines() if ln.get_label() == "boundary values"]
        assert start.get_ydata()[0] == pytest.approx(USER_Q0[i])
    fig = plots.path_figure(traj, user_task)
    snap0 = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "t = 0 s")
    x, y = snap0.get_data()
    q0 = configuration(user_task, 0.0, np.asarray(USER_Q0))
    np.testing.assert_allclose([x[-1], y[-1]], user_task.robot.frame_position(q0)[:2], atol=POS_TOL)
    bundled_tip = bundled.robot.frame_position(q0)[:2]
    assert np.linalg.norm(np.array([x[-1], y[-1]]) - bundled_tip) > MIN_DIFFERENCE


def test_no_task_is_looked_up_by_name(user_task: Task, tmp_path: Path) -> None:
    traj = straight_line(user_task)
    with pytest.raises(TypeError):
        plots.write_figures(traj, directory=tmp_path)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        viz.export_html(traj, tmp_path / "x.html")  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="task name is not looked up"):
        plots.angles_figure(traj, None)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []
