"""Hostile URDF and task inputs: each is refused with one line naming the file or field.

Each case below was found to give a silent wrong answer, a crash or a multi-line error before
the URDF was checked ahead of Pinocchio's parser (``maxload.model.urdf_checks``).  Every case
runs through the command line (exit code 2, exactly one line on stderr, no traceback) and
through the library (a :class:`~maxload.errors.MaxloadError` subclass).

- ``<mass value="abc"/>``, ``"nan"``, ``izz="inf"``: before, urdfdom dropped the value:
  massless link, 1.5894 kg, exit 0; now, exit 2, names the attribute.
- ``izz="-0.2"``: before, accepted, 1.5375 kg, exit 0; now, exit 2, "negative moment".
- ``<mass value="-1"/>``: before, "not converged", exit 1; now, exit 2, names ``<mass value>``.
- inertia breaking the triangle inequality: before, accepted; now, exit 2, "triangle
  inequality".
- inertia not positive semidefinite: before, accepted; now, exit 2, "positive semidefinite".
- a link with two parents (kinematic loop): before, segfault in Pinocchio (rc 139); now, exit
  2, names the link.
- a joint cycle with no root: before, segfault; now, exit 2, "loop".
- ``<axis xyz="0 0 0"/>``: before, LinAlgError, "internal error", exit 1; now, exit 2, names
  ``<axis xyz>``.
- ``lower > upper`` in ``<limit>``: before, accepted; now, exit 2, names ``<limit>``.
- ``q0`` beyond the joint's URDF limit: before, solved; now, exit 2, names the joint.
- ``search.step < search.accuracy``, ``time_step < time_accuracy``: before, bracket width inf,
  exit 0; now, exit 2, names the field.
- ``search.accuracy = 1e-11``: before, never moved (payloads kept to 10 decimals); now, exit 2,
  names the field.
- a 5001-digit integer in the TOML: before, ValueError, "internal error", exit 1; now, exit 2,
  one line.
- tool points on a one-joint arm: before, IndexError, "internal error"; now, solved (the
  Jacobian's column shape).
- duplicate joint, unreadable inertial: before, 2–4 extra urdfdom lines on stderr; now, one
  line.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import maxload
from maxload.errors import MaxloadError, RobotFileError, TaskError
from maxload.model.robot import urdf_directory
from maxload.model.urdf_checks import check_urdf_xml
from maxload.task import bundled_tasks, task_from_dict

TIMEOUT = 120  # [s] per command
URDF = (urdf_directory() / "single_link.urdf").read_text(encoding="utf-8")
TASK_TOML = (Path(maxload.task.__file__).parent / "tasks" / "single-link.toml").read_text(
    encoding="utf-8"
)
INERTIA = (
    '<inertia ixx="0" ixy="0" ixz="0" iyy="0.0833333333333333" iyz="0" izz="0.0833333333333333"/>'
)


def _urdf(old: str, new: str) -> str:
    assert old in URDF, old
    return URDF.replace(old, new, 1)


def _write_case(tmp_path: Path, urdf_text: str | None = None, task_edit=None) -> Path:
    """A copy of the single-link task (its URDF changed) in tmp_path; returns the TOML path."""
    (tmp_path / "robot.urdf").write_text(urdf_text or URDF, encoding="utf-8")
    text = TASK_TOML.replace('[robot]\nname = "single-link"', '[robot]\nurdf = "robot.urdf"')
    text = text.replace('name = "single-link"', 'name = "hostile"', 1)
    if task_edit is not None:
        text = task_edit(text)
    path = tmp_path / "task.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("MAXLOAD_STOP_AFTER_PROBES", None)
    return subprocess.run(
        [sys.executable, "-m", "maxload.cli", *args],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=env,
    )


def _refused(proc: subprocess.CompletedProcess, *words: str) -> str:
    """Exit 2, one line on stderr naming ``words``; returns that line."""
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# URDF cases: (label, urdf text, words the one-line error must contain)
URDF_CASES = [
    ("mass abc", _urdf('<mass value="1.0"/>', '<mass value="abc"/>'), ["mass value", "abc"]),
    ("mass nan", _urdf('<mass value="1.0"/>', '<mass value="nan"/>'), ["mass value", "nan"]),
    ("izz inf", _urdf('izz="0.0833333333333333"', 'izz="inf"'), ["inertia izz", "inf"]),
    ("negative izz", _urdf('izz="0.0833333333333333"', 'izz="-0.2"'), ["negative moment"]),
    ("negative mass", _urdf('<mass value="1.0"/>', '<mass value="-1"/>'), ["mass value"]),
    (
        "triangle",
        _urdf(INERTIA, '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"/>'),
        ["triangle inequality", "link1"],
    ),
    (
        "not PSD",
        _urdf(INERTIA, '<inertia ixx="0.1" ixy="0.3" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'),
        ["positive semidefinite", "link1"],
    ),
    (
        "two parents",
        _urdf(
            "</robot>",
            '<joint name="loop" type="fixed"><parent link="world"/><child link="tool"/>'
            "</joint></robot>",
        ),
        ["tool", "already the child"],
    ),
    ("zero axis", _urdf('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'), ["axis xyz", "joint1"]),
    (
        "lower > upper",
        _urdf('lower="-12.5664" upper="12.5664"', 'lower="1" upper="-1"'),
        ["limit", "lower"],
    ),
    (
        "duplicate joint",
        _urdf(
            "</robot>",
            '<link name="extra"/><joint name="joint1" type="fixed"><parent link="tool"/>'
            '<child link="extra"/></joint></robot>',
        ),
        ["joint1", "twice"],
    ),
    (
        "unreadable inertial origin",
        _urdf(
            '<origin xyz="0.5 0 0" rpy="0 0 0"/>\n      <mass',
            '<origin xyz="0.5 x 0"/>\n      <mass',
        ),
        ["origin xyz"],
    ),
]


@pytest.mark.parametrize(("label", "text", "words"), URDF_CASES, ids=[c[0] for c in URDF_CASES])
def test_bad_urdf_is_refused_by_the_library(label, text, words):
    with pytest.raises(RobotFileError) as err:
        maxload.Robot.from_urdf_string(text, source="robot.urdf")
    message = str(err.value)
    assert len(message.splitlines()) == 1
    for w in words:
        assert w in message, (w, message)


@pytest.mark.parametrize(("label", "text", "words"), URDF_CASES, ids=[c[0] for c in URDF_CASES])
def test_bad_urdf_is_one_line_and_exit_2_in_the_cli(tmp_path, label, text, words):
    path = _write_case(tmp_path, text)
    _refused(_cli("solve", str(path), "--no-certify"), "robot.urdf", *words)


def test_joint_cycle_without_root_is_refused():
    text = _urdf(
        "</robot>",
        '<link name="a"/><link name="b"/>'
        '<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'
        '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>',
    )
    with pytest.raises(RobotFileError, match="loop"):
        check_urdf_xml(text)


def test_the_bundled_robots_pass_the_checks():
    for path in sorted(urdf_directory().glob("*.urdf")):
        check_urdf_xml(path.read_bytes(), str(path))


def test_real_robot_inertias_warn_when_asked(caplog):
    """Curated models with impossible decorative inertias load with inertia_check='warn'."""
    bad = _urdf(INERTIA, '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"/>')
    with pytest.raises(RobotFileError):
        maxload.Robot.from_urdf_string(bad)
    robot = maxload.Robot.from_urdf_string(bad, inertia_check="warn")
    assert robot.n_arm == 1
    assert "triangle inequality" in caplog.text
    # negative masses stay errors whatever the setting
    with pytest.raises(RobotFileError, match="mass"):
        maxload.Robot.from_urdf_string(
            _urdf('<mass value="1.0"/>', '<mass value="-1"/>'), inertia_check="warn"
        )


# ------------------------------------------------------------------ task fields
def _doc(edit=None) -> dict:
    doc = tomllib.loads(TASK_TOML)
    if edit is not None:
        edit(doc)
    return doc


TASK_CASES = [
    ("q0 beyond the limit", lambda d: d["boundary"].update(q0=[13.0]), "boundary.q0", "joint1"),
    ("step < accuracy", lambda d: d["search"].update(step=0.001), "search.step", "accuracy"),
    (
        "time_step < time_accuracy",
        lambda d: d["search"].update(time_step=0.001),
        "search.time_step",
        "time_accuracy",
    ),
    ("accuracy 1e-11", lambda d: d["search"].update(accuracy=1e-11, step=1e-11), "accuracy", "≥"),
]


@pytest.mark.parametrize(
    ("label", "edit", "field", "word"), TASK_CASES, ids=[c[0] for c in TASK_CASES]
)
def test_bad_task_field_is_refused(label, edit, field, word):
    with pytest.raises(TaskError) as err:
        task_from_dict(_doc(edit))
    assert field in str(err.value) and word in str(err.value)


def test_step_smaller_than_accuracy_is_exit_2_in_the_cli(tmp_path):
    path = _write_case(tmp_path, task_edit=lambda t: t.replace("step = 0.5", "step = 0.001"))
    _refused(_cli("solve", str(path), "--no-certify"), "search.step")


def test_q0_beyond_the_joint_limit_is_exit_2_in_the_cli(tmp_path):
    path = _write_case(tmp_path, task_edit=lambda t: t.replace("q0 = [0.0]", "q0 = [13.0]"))
    _refused(_cli("solve", str(path), "--no-certify"), "joint1", "limits")


def test_huge_integer_in_the_toml_is_exit_2(tmp_path):
    digits = "9" * 5001
    path = _write_case(
        tmp_path, task_edit=lambda t: t.replace("final_time = 1.0", f"final_time = {digits}")
    )
    line = _refused(_cli("solve", str(path)), "toml")
    assert len(line) < 400


def test_tool_points_on_a_one_joint_arm():
    doc = _doc(lambda d: d.update(boundary={"tool0": [0.5], "toolf": [-0.5], "axes": ["x"]}))
    task = task_from_dict(doc)
    np.testing.assert_allclose(np.cos(task.x0[0]), 0.5, atol=1e-9)
    np.testing.assert_allclose(np.cos(task.xf[0]), -0.5, atol=1e-9)
    assert task.robot.frame_jacobian(np.zeros(1)).shape == (3, 1)


def test_no_parser_chatter_on_stderr(tmp_path):
    """A URDF the parser complains about leaves stderr to maxload's one line."""
    text = _urdf("<robot name", "<robot><robot name").replace("</robot>", "</robot></robot>")
    path = _write_case(tmp_path, text)
    proc = _cli("solve", str(path))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not re.search(r"^Error", proc.stderr, flags=re.M)


def test_bundled_task_names_are_unchanged():
    assert "single-link" in bundled_tasks()
    assert issubclass(RobotFileError, MaxloadError)
