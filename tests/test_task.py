"""Tests of :mod:`maxload.task`: bundled tasks, the TOML format and its error paths.

Every error path is one test that checks the exception class and that the
message names the field.  Two property-based tests feed mutated task documents
(as TOML text and as dictionaries) to the loader: each must load or raise a
:class:`~maxload.errors.MaxloadError`, never anything else and never hang.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import re
import shutil
import signal
import tomllib
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import maxload
from maxload.base_motion import DifferentialDrive, NoBaseMotion, QuinticTrack
from maxload.errors import MaxloadError, TaskError, UnknownNameError
from maxload.model.robot import urdf_directory
from maxload.task import Task, bundled_tasks, load_task, task_from_dict, task_from_toml

BUNDLED = ("wheeled-2link", "puma-track", "puma-track-w005", "puma-track-gravity", "single-link")
EQ40_TOL = 0.02  # [rad]
EQ40_X0 = (1.554, 1.998)
EQ40_XF = (-0.858, 1.09)
HANG_S = 5  # a single load that takes longer than this counts as a hang [s]


def bundled_text(name: str) -> str:
    return resources.files("maxload.tasks").joinpath(f"{name}.toml").read_text("utf-8")


def bundled_doc(name: str) -> dict:
    return tomllib.loads(bundled_text(name))


CASE1_TEXT = bundled_text("wheeled-2link")


def replace_line(text: str, key: str, new: str | None) -> str:
    """Replace (or with None delete) the first line assigning ``key`` in TOML text."""
    pattern = re.compile(rf"^{re.escape(key)}\s*=.*$", re.MULTILINE)
    assert pattern.search(text), key
    return pattern.sub("" if new is None else new, text, count=1)


def drop_table(text: str, table: str) -> str:
    """Delete a ``[table]`` header and its lines."""
    pattern = re.compile(rf"^\[{re.escape(table)}\][^\n]*\n(?:(?!\[)[^\n]*\n?)*", re.MULTILINE)
    assert pattern.search(text), table
    return pattern.sub("", text, count=1)


@contextlib.contextmanager
def time_limit(seconds: int) -> Iterator[None]:
    """Turn a hang into a TimeoutError (SIGALRM; the tests run in the main thread).

    If another alarm is pending (pytest-timeout's signal method), leave it alone.
    """
    if signal.getitimer(signal.ITIMER_REAL)[0] > 0:
        yield
        return

    def on_alarm(signum, frame):
        raise TimeoutError(f"task loading did not finish in {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# ------------------------------------------------------------- bundled tasks
def test_bundled_tasks_are_listed_with_descriptions() -> None:
    tasks = bundled_tasks()
    assert set(BUNDLED) <= set(tasks)
    for name in BUNDLED:
        assert isinstance(tasks[name], str) and len(tasks[name]) > 10, name
    assert "Case 1" in tasks["wheeled-2link"]
    assert maxload.bundled_tasks() == tasks


@pytest.mark.parametrize("name", BUNDLED)
def test_every_bundled_task_loads(name: str) -> None:
    task = load_task(name)
    assert isinstance(task, Task)
    assert task.name == name
    assert task.description == bundled_tasks()[name]
    m = task.m
    assert task.x0.shape == task.xf.shape == (2 * m,)
    assert task.actuators.n == m
    assert task.W1.shape == task.W2.shape == task.R.shape == (m, m)
    assert task.final_time > 0
    assert task.base_motion.n == task.robot.n_base
    assert task.base_motion.duration == pytest.approx(task.final_time)
    assert maxload.load_task(name).final_time == task.final_time
    desc = task.describe()
    assert desc["name"] == name and desc["final_time"] == task.final_time


def test_case1_task_values() -> None:
    task = load_task("wheeled-2link")
    assert task.robot.name == "wheeled-2link"
    assert task.m == 2
    assert task.final_time == 1.9
    np.testing.assert_array_equal(task.actuators.k1, [34.67, 12.21])  # Eq. 51
    np.testing.assert_array_equal(task.actuators.k2, [6.45, 2.4])
    np.testing.assert_array_equal(task.W1, np.zeros((2, 2)))
    np.testing.assert_array_equal(task.W2, np.diag([0.01, 0.01]))
    np.testing.assert_array_equal(task.R, np.diag([1e-5, 1e-5]))
    np.testing.assert_array_equal(task.accuracy.Wp, [1.0, 1.0])
    np.testing.assert_array_equal(task.accuracy.Wv, [1.0, 1.0])
    assert task.accuracy.epsilon == 1e-4  # ε
    assert task.search.payload_min == 2.0  # m_p,min
    assert task.search.accuracy == 0.1  # e
    np.testing.assert_allclose(task.x0, [1.554, 1.998, 0.0, 0.0])  # Eq. 40
    np.testing.assert_allclose(task.xf, [-0.858, 1.09, 0.0, 0.0])
    motion = task.base_motion
    assert isinstance(motion, DifferentialDrive)
    np.testing.assert_array_equal(motion.start, [0.75, 0.2])
    np.testing.assert_array_equal(motion.end, [1.6, 0.5])
    assert motion.offset == 0.4 and motion.heading == 0.0
    assert motion.final_heading == pytest.approx(0.3033, abs=1e-3)


def test_case2_tasks() -> None:
    plain = load_task("puma-track")
    gravity = load_task("puma-track-gravity")
    w005 = load_task("puma-track-w005")
    np.testing.assert_array_equal(plain.robot.gravity_vector, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(w005.robot.gravity_vector, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(gravity.robot.gravity_vector, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(np.diag(plain.W2), [0.2, 0.2, 0.2])
    np.testing.assert_array_equal(np.diag(w005.W2), [0.05, 0.05, 0.05])
    for task in (plain, gravity, w005):
        assert isinstance(task.base_motion, QuinticTrack)
        np.testing.assert_array_equal(task.base_motion.end, [0.437])
        assert task.final_time == 2.4
        np.testing.assert_array_equal(task.actuators.k1, [10.0, 30.0, 6.67])  # Table III
        np.testing.assert_array_equal(task.actuators.k2, [1.75, 4.68, 1.45])
        np.testing.assert_array_equal(task.base_actuators.k1, [40.62])
        np.testing.assert_array_equal(task.base_actuators.k2, [6.15])
        np.testing.assert_allclose(task.x0, [0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(
            task.xf, [math.pi / 2, math.pi / 4, math.radians(-10.0), 0.0, 0.0, 0.0]
        )
    # the gravity of one task does not leak into another's robot
    assert plain.robot is not gravity.robot
    np.testing.assert_array_equal(plain.robot.gravity_vector, [0.0, 0.0, 0.0])


def test_single_link_task() -> None:
    task = load_task("single-link")
    assert isinstance(task.base_motion, NoBaseMotion)
    np.testing.assert_array_equal(task.actuators.k2, [0.0])
    np.testing.assert_array_equal(task.actuators.k1, [10.0])
    assert task.xf[0] == pytest.approx(math.pi / 2)


# ------------------------------------------------------- tool boundary points
TOOL_BOUNDARY = """[boundary]
tool0 = [0.3, 0.5]
toolf = [2.45, 0.5]
axes = ["x", "y"]
branch = { joint2 = 1 }
"""


def case1_with_tool_points(boundary: str = TOOL_BOUNDARY) -> str:
    return drop_table(CASE1_TEXT, "boundary") + "\n" + boundary


def test_tool_points_reproduce_eq40() -> None:
    task = task_from_toml(case1_with_tool_points())
    np.testing.assert_allclose(task.x0[:2], EQ40_X0, rtol=0, atol=EQ40_TOL)
    np.testing.assert_allclose(task.xf[:2], EQ40_XF, rtol=0, atol=EQ40_TOL)
    np.testing.assert_array_equal(task.x0[2:], 0.0)
    np.testing.assert_array_equal(task.xf[2:], 0.0)
    assert task.tool_points is not None
    np.testing.assert_array_equal(task.tool_points[0], [0.3, 0.5])
    # the angles put the tool on the points with the base where the motion puts it
    for t, x, point in ((0.0, task.x0, (0.3, 0.5)), (1.9, task.xf, (2.45, 0.5))):
        q = np.concatenate([task.base_motion(t)[0], x[:2]])
        np.testing.assert_allclose(task.robot.frame_position(q)[:2], point, atol=1e-9)


def test_tool_points_other_branch() -> None:
    task = task_from_toml(
        case1_with_tool_points(TOOL_BOUNDARY.replace("joint2 = 1", "joint2 = -1"))
    )
    assert task.x0[1] < 0 and task.xf[1] < 0
    assert task.x0[1] == pytest.approx(-EQ40_X0[1], abs=EQ40_TOL)


def test_task_file_with_relative_urdf(tmp_path: Path) -> None:
    shutil.copy(urdf_directory() / "single_link.urdf", tmp_path / "arm.urdf")
    text = replace_line(bundled_text("single-link"), "name", 'name = "my-link"')
    text = text.replace('[robot]\nname = "single-link"', '[robot]\nurdf = "arm.urdf"')
    assert 'urdf = "arm.urdf"' in text
    path = tmp_path / "my.toml"
    path.write_text(text)
    task = load_task(path)
    assert task.name == "my-link"
    assert task.source == str(path)
    assert task.robot.urdf_path == tmp_path / "arm.urdf"
    assert task.m == 1


# ------------------------------------------------------------------ error paths
def expect_task_error(field: str, text: str | None = None, doc: dict | None = None) -> TaskError:
    with pytest.raises(TaskError) as info:
        if text is not None:
            task_from_toml(text)
        else:
            task_from_dict(doc)
    err = info.value
    assert isinstance(err, MaxloadError)
    assert err.field == field, (err.field, str(err))
    assert f"{field}:" in str(err)
    return err


def test_unknown_task_name() -> None:
    with pytest.raises(UnknownNameError) as info:
        load_task("wheeled-9link")
    msg = str(info.value)
    assert "wheeled-9link" in msg
    for name in BUNDLED:
        assert name in msg


def test_missing_task_file(tmp_path: Path) -> None:
    with pytest.raises(TaskError) as info:
        load_task(tmp_path / "nope.toml")
    assert "not found" in str(info.value) and "nope.toml" in str(info.value)


def test_unreadable_toml() -> None:
    err = expect_task_error("toml", CASE1_TEXT.replace("[cost]", "[cost"))
    assert "not valid TOML" in str(err)
    expect_task_error("toml", "final_time = = 1\n")


def test_unreadable_toml_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("final_time = 2.0\n" + CASE1_TEXT)  # a duplicate key
    with pytest.raises(TaskError) as info:
        load_task(path)
    assert info.value.field == "toml"
    assert str(path) in str(info.value)


def test_missing_actuators_table_takes_the_urdf_limits() -> None:
    """No [actuators]: each arm joint's DC-motor line runs through its URDF effort/velocity."""
    task = task_from_toml(drop_table(CASE1_TEXT, "actuators"))
    model, arm = task.robot.model, task.robot.arm_v
    np.testing.assert_array_equal(task.actuators.k1, model.effortLimit[arm])
    np.testing.assert_allclose(task.actuators.no_load_speed, model.velocityLimit[arm], rtol=1e-15)
    assert task.actuator_sources == ("urdf", "urdf")
    assert task.describe()["actuator_sources"] == {"joint1": "urdf", "joint2": "urdf"}
    # Case 1's URDF limits are Table I's motors: the same bounds as the bundled task's table
    bundled = load_task("wheeled-2link")
    np.testing.assert_allclose(task.actuators.k1, bundled.actuators.k1, rtol=1e-12)
    np.testing.assert_allclose(task.actuators.k2, bundled.actuators.k2, rtol=1e-3)
    assert bundled.actuator_sources == ("task", "task")


def test_missing_actuators_table_without_urdf_limits(tmp_path) -> None:
    urdf = (urdf_directory() / "wheeled_2link.urdf").read_text()
    (tmp_path / "r.urdf").write_text(urdf.replace('effort="12.21"', 'effort="0"'))
    text = drop_table(CASE1_TEXT, "actuators").replace(
        '[robot]\nname = "wheeled-2link"',
        '[robot]\nurdf = "r.urdf"\nbase_joints = ["base_x", "base_y", "base_yaw"]',
    )
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(TaskError) as info:
        load_task(path)
    assert "actuators" in str(info.value) and "joint2" in str(info.value)


def test_per_joint_actuator_override() -> None:
    text = drop_table(CASE1_TEXT, "actuators") + "\n[actuators.joint2]\nbound = 5.0\n"
    task = task_from_toml(text)
    assert task.actuator_sources == ("urdf", "task (per joint)")
    assert task.actuators.k1[1] == 5.0 and task.actuators.k2[1] == 0.0
    with pytest.raises(TaskError, match="actuators"):
        task_from_toml(drop_table(CASE1_TEXT, "actuators") + "\n[actuators.elbow]\nbound = 5\n")


def test_missing_final_time() -> None:
    err = expect_task_error("final_time", replace_line(CASE1_TEXT, "final_time", None))
    assert "missing" in str(err)


@pytest.mark.parametrize(
    ("key", "line", "field"),
    [
        ("final_time", 'final_time = "abc"', "final_time"),
        ("k1", 'k1 = "x"', "actuators.k1"),
        ("W2", 'W2 = [1, "a"]', "cost.W2"),
        ("offset", "offset = [0.4]", "base_motion.offset"),
        ("type", 'type = "tank"', "base_motion.type"),
        ("gravity", "gravity = [0, 0]", "robot.gravity"),
        ("q0", "q0 = [true, false]", "boundary.q0"),
        ("epsilon", "epsilon = 0", "accuracy.epsilon"),
        ("payload_min", "payload_min = -2.0", "search.payload_min"),
        ("R", "R = [0.0, 1e-5]", "cost.R"),
        ("W2", "W2 = [[0.01, 1.0], [0.0, 0.01]]", "cost.W2"),
    ],
)
def test_wrong_type_or_value(key: str, line: str, field: str) -> None:
    err = expect_task_error(field, replace_line(CASE1_TEXT, key, line))
    assert "expected" in str(err)


def test_wrong_length() -> None:
    err = expect_task_error("actuators.k1", replace_line(CASE1_TEXT, "k1", "k1 = [1.0, 2.0, 3.0]"))
    assert "expected 2 numbers, got 3" in str(err)
    expect_task_error("boundary.qf", replace_line(CASE1_TEXT, "qf", "qf = [0.1]"))


@pytest.mark.parametrize("value", ["-1.9", "0", "0.0", "nan", "inf"])
def test_bad_final_time(value: str) -> None:
    err = expect_task_error(
        "final_time", replace_line(CASE1_TEXT, "final_time", f"final_time = {value}")
    )
    assert "expected" in str(err)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("foo = 1\n" + CASE1_TEXT, "foo"),
        (CASE1_TEXT + "\nfoo = 1\n", "search.foo"),
        (CASE1_TEXT.replace("[cost]", "[cost]\nW3 = [1, 1]"), "cost.W3"),
        (CASE1_TEXT.replace("[robot]", "[robot]\ncolour = 'red'"), "robot.colour"),
        (CASE1_TEXT.replace("[search]", "[search]\nstep_size = 1.0"), "search.step_size"),
    ],
)
def test_unknown_field(text: str, field: str) -> None:
    err = expect_task_error(field, text)
    assert "unknown field" in str(err)


def test_both_joint_values_and_tool_points() -> None:
    text = CASE1_TEXT.replace("[boundary]", "[boundary]\ntool0 = [0.3, 0.5]")
    err = expect_task_error("boundary.q0", text)
    assert "not both" in str(err)


def test_unknown_robot_name() -> None:
    text = CASE1_TEXT.replace('name = "wheeled-2link"\ngravity', 'name = "wheeled-9link"\ngravity')
    assert "wheeled-9link" in text
    err = expect_task_error("robot", text)
    msg = str(err)
    assert "wheeled-9link" in msg and "puma-track" in msg  # names what exists


def test_robot_name_and_urdf_together() -> None:
    doc = bundled_doc("single-link")
    doc["robot"]["urdf"] = "x.urdf"
    expect_task_error("robot.name", doc=doc)


def test_unreachable_tool_point() -> None:
    err = expect_task_error(
        "boundary", case1_with_tool_points(TOOL_BOUNDARY.replace("0.3, 0.5", "5.0, 5.0"))
    )
    assert "reach" in str(err)


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('axes = ["x", "y"]', 'axes = ["x", "w"]', "boundary.axes"),
        ('axes = ["x", "y"]', 'axes = ["x"]', "boundary.axes"),
        ("branch = { joint2 = 1 }", "branch = { joint3 = 1 }", "boundary.branch"),
        ("branch = { joint2 = 1 }", "branch = { joint2 = 2 }", "boundary.branch"),
    ],
)
def test_bad_tool_boundary(old: str, new: str, field: str) -> None:
    expect_task_error(field, case1_with_tool_points(TOOL_BOUNDARY.replace(old, new)))


def test_differential_drive_needs_three_base_joints() -> None:
    doc = bundled_doc("puma-track")
    doc["base_motion"] = {
        "type": "differential-drive",
        "start": [0, 0],
        "end": [1, 0],
        "offset": 0.4,
    }
    expect_task_error("base_motion.type", doc=doc)


def test_missing_base_motion_for_a_mobile_robot() -> None:
    doc = bundled_doc("wheeled-2link")
    del doc["base_motion"]
    expect_task_error("base_motion", doc=doc)


def test_payload_max_not_above_payload_min() -> None:
    doc = bundled_doc("wheeled-2link")
    doc["search"]["payload_max"] = 1.0
    expect_task_error("search.payload_max", doc=doc)


def test_table_of_the_wrong_kind() -> None:
    doc = bundled_doc("wheeled-2link")
    doc["cost"] = [1, 2]
    expect_task_error("cost", doc=doc)


# ------------------------------------------------- crashes found (regressions)
def _case1(**changes: Any) -> dict:
    doc = bundled_doc("wheeled-2link")
    for dotted, value in changes.items():
        *tables, key = dotted.split("__")
        target = doc
        for t in tables:
            target = target[t]
        target[key] = value
    return doc


BIG_INT = 10**400  # a TOML integer tomllib accepts but float() cannot convert

CRASHES = {
    # field given as an integer too large for a float: OverflowError from float()/np.asarray
    "huge integer final_time": _case1(final_time=BIG_INT),
    "huge integer in a vector": _case1(actuators__k1=[BIG_INT, 1]),
    "huge integer weight": _case1(cost__W2=BIG_INT),
    "huge integer in a matrix": _case1(cost__W2=[[BIG_INT, 0], [0, 1]]),
    # final times whose quintic overflows: OverflowError from duration**2, RuntimeError from
    # the heading integration
    "final_time 1e308": _case1(final_time=1e308),
    "final_time 1e-300": _case1(final_time=1e-300),
    # a base path too long for the heading integration: RuntimeError
    "base path of 1e300 m": _case1(base_motion__start=[1e300, 0.0]),
    # axes entries that are not strings: TypeError (unhashable) from `a in _AXES`
    "list inside axes": _case1(
        boundary={"tool0": [0.3, 0.5], "toolf": [2.45, 0.5], "axes": [["x"], "y"]}
    ),
    # a URDF path longer than the OS allows: OSError from Path.exists()
    "URDF path too long": {**bundled_doc("single-link"), "robot": {"urdf": "a" * 5000}},
    # an offset L0 of 1 µm or less: solve_ivp (explicit DOP853) on the stiff heading ODE hangs
    "offset 1e-9 (hang)": _case1(base_motion__offset=1e-9),
}


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("case", list(CRASHES))
def test_found_crashes_raise_task_errors(case: str) -> None:
    with time_limit(HANG_S):
        with pytest.raises(MaxloadError):
            task_from_dict(copy.deepcopy(CRASHES[case]))


def test_deeply_nested_toml_is_a_task_error() -> None:
    with pytest.raises(TaskError):
        task_from_toml("x = " + "[" * 5000 + "]" * 5000)


def test_overlong_task_name_is_a_maxload_error() -> None:
    with pytest.raises(MaxloadError):
        load_task("x" * 5000)


CRASH_FIELDS = {
    "huge integer final_time": "final_time",
    "huge integer in a vector": "actuators.k1",
    "huge integer weight": "cost.W2",
    "huge integer in a matrix": "cost.W2",
    "final_time 1e308": "final_time",
    "final_time 1e-300": "final_time",
    "base path of 1e300 m": "base_motion.start",
    "list inside axes": "boundary.axes",
    "URDF path too long": "robot",
    "offset 1e-9 (hang)": "base_motion.offset",
}


@pytest.mark.parametrize("case", list(CRASHES))
def test_found_crashes_name_the_field(case: str) -> None:
    with time_limit(HANG_S):
        err = expect_task_error(CRASH_FIELDS[case], doc=copy.deepcopy(CRASHES[case]))
    assert len(str(err)) < 400  # huge integers and long paths are cut in the message


@pytest.mark.parametrize(
    ("dotted", "value", "field"),
    [
        ("final_time", 1e-4, "final_time"),
        ("final_time", 2e4, "final_time"),
        ("base_motion__end", [2e4, 0.0], "base_motion.end"),
        ("base_motion__offset", 5e-4, "base_motion.offset"),
        ("base_motion__heading", 1e5, "base_motion.heading"),
        ("actuators__k1", [1e13, 1.0], "actuators.k1"),
        ("cost__W2", [[1e13, 0.0], [0.0, 1.0]], "cost.W2"),
        ("search__final_time_max", 1e5, "search.final_time_max"),
    ],
)
def test_physical_ranges(dotted: str, value: Any, field: str) -> None:
    expect_task_error(field, doc=_case1(**{dotted: value}))


def test_range_ends_are_accepted() -> None:
    task = task_from_dict(_case1(final_time=1e-3, base_motion__offset=1e-3))
    assert task.final_time == 1e-3 and task.base_motion.offset == 1e-3


def test_non_diagonal_r_is_a_task_error() -> None:
    """Eq. 32's per-joint clip minimises H over the torque box only for a diagonal R."""
    err = expect_task_error("cost.R", doc=_case1(cost__R=[[1e-5, 4e-6], [4e-6, 1e-5]]))
    assert "diagonal" in str(err)
    task = task_from_dict(_case1(cost__R=[[1e-5, 0.0], [0.0, 2e-5]]))
    np.testing.assert_array_equal(task.R, np.diag([1e-5, 2e-5]))


def test_branch_sign_must_not_be_a_boolean() -> None:
    expect_task_error(
        "boundary.branch",
        case1_with_tool_points(
            TOOL_BOUNDARY.replace("branch = { joint2 = 1 }", "branch = { joint2 = true }")
        ),
    )


# --------------------------------------------------------- property-based tests
FIELDS: dict[str | None, list[str]] = {
    None: ["name", "description", "final_time", "robot", "base_motion", "boundary", "cost"],
    "robot": ["name", "urdf", "payload_frame", "base_joints", "gravity"],
    "base_motion": ["type", "start", "end", "offset", "heading"],
    "boundary": ["q0", "qf", "v0", "vf", "tool0", "toolf", "axes", "branch", "seed"],
    "actuators": ["k1", "k2", "stall_torque", "no_load_speed", "bound"],
    "base_actuators": ["k1", "k2", "bound"],
    "cost": ["W1", "W2", "R"],
    "accuracy": ["Wp", "Wv", "epsilon"],
    "search": ["payload_min", "accuracy", "step", "payload_max", "final_time_max"],
    "solver": ["tol", "max_nodes", "bound_sensitivity", "warm_nodes"],
}
NAMES = [
    "wheeled-2link",
    "puma-track",
    "single-link",
    "differential-drive",
    "track",
    "none",
    "x",
    "y",
    "z",
    "joint1",
    "joint2",
    "joint3",
    "base_x",
    "track",
    "tool",
    "world",
]
BASES = {name: bundled_doc(name) for name in ("wheeled-2link", "puma-track", "single-link")}


def toml_value(v: Any) -> str:
    """Inline TOML for a JSON-like value (enough for the strategies below)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    return "\n".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items()) + "\n"


def test_toml_writer_round_trips() -> None:
    for doc in BASES.values():
        assert tomllib.loads(to_toml(doc)) == doc
    odd = {"a": [1, -2.5e-300, math.inf], "b": {"c": 'q"\\\n\u00e9'}, "d": [[1], []]}
    back = tomllib.loads(to_toml(odd))
    assert back["b"] == odd["b"] and back["a"][:2] == odd["a"][:2] and back["d"] == odd["d"]


def wild_values() -> st.SearchStrategy:
    numbers = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**6), max_value=10**6),
        st.integers(min_value=2**1024, max_value=2**1100),
        st.sampled_from([0, 1, -1, 0.4, 1e-12, 1e300, 2.0]),
    )
    scalars = st.one_of(numbers, st.booleans(), st.text(max_size=40), st.sampled_from(NAMES))
    return st.one_of(
        scalars,
        st.lists(numbers, max_size=5),
        st.lists(st.lists(numbers, max_size=4), max_size=4),
        st.lists(scalars | st.lists(scalars, max_size=2), max_size=4),
        st.dictionaries(st.sampled_from(NAMES), scalars, max_size=3),
    )


def sane_values() -> st.SearchStrategy:
    """Like wild_values, without the crash classes of CRASHES (modest magnitudes, flat lists
    of hashable items, short strings)."""
    numbers = st.one_of(
        st.floats(min_value=-10.0, max_value=10.0).filter(lambda x: x == 0 or abs(x) >= 0.05),
        st.integers(min_value=-10, max_value=10),
        st.sampled_from([math.nan, math.inf, -math.inf]),
    )
    scalars = st.one_of(numbers, st.booleans(), st.text(max_size=20), st.sampled_from(NAMES))
    return st.one_of(
        scalars,
        st.lists(numbers, max_size=5),
        st.lists(st.lists(numbers, max_size=4), max_size=4),
        st.lists(scalars, max_size=4),
        st.dictionaries(st.sampled_from(NAMES), scalars, max_size=3),
    )


@st.composite
def task_documents(draw, values: st.SearchStrategy) -> dict:
    doc = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        table = draw(st.sampled_from(list(FIELDS)))
        if table is None:
            target = doc
        else:
            if not isinstance(doc.get(table, {}), dict):
                continue
            target = doc.setdefault(table, {})
        key = draw(st.sampled_from([*FIELDS[table], "bogus"]))
        if draw(st.integers(min_value=0, max_value=4)) == 0:
            target.pop(key, None)
        else:
            target[key] = draw(values)
    return doc


def loads_or_raises_maxload_error(load, arg) -> None:
    with time_limit(HANG_S):
        try:
            task = load(arg)
        except MaxloadError as exc:
            assert str(exc)  # a message, naming the field
        else:
            assert isinstance(task, Task)
            assert task.x0.shape == (2 * task.m,)


PROPERTY_SETTINGS = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@PROPERTY_SETTINGS
@given(doc=task_documents(wild_values()), as_toml=st.booleans())
@example(doc={**BASES["single-link"], "final_time": 2**1024}, as_toml=True)
def test_property_wild_documents_load_or_raise_maxload_error(doc: dict, as_toml: bool) -> None:
    if as_toml:
        loads_or_raises_maxload_error(task_from_toml, to_toml(doc))
    else:
        loads_or_raises_maxload_error(task_from_dict, doc)


@PROPERTY_SETTINGS
@given(doc=task_documents(sane_values()), as_toml=st.booleans())
def test_property_documents_load_or_raise_maxload_error(doc: dict, as_toml: bool) -> None:
    if as_toml:
        loads_or_raises_maxload_error(task_from_toml, to_toml(doc))
    else:
        loads_or_raises_maxload_error(task_from_dict, doc)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(text=st.text(max_size=200))
def test_property_random_text_is_a_task_error(text: str) -> None:
    with pytest.raises(TaskError):
        task_from_toml(text)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("name", "evil\x1b[31merror: forged"),
        ("name", "two\nlines"),
        ("name", "   "),
        ("name", "n" * 101),
        ("description", "a\nmaxload: error: forged line"),
        ("description", "bell\x07"),
    ],
)
def test_names_and_descriptions_are_printable_one_liners(field, value) -> None:
    doc = tomllib.loads(CASE1_TEXT)
    doc[field] = value
    err = expect_task_error(field, doc=doc)
    assert len(str(err).splitlines()) == 1
    assert "\x1b" not in str(err) and "\x07" not in str(err)


@pytest.mark.parametrize(
    ("name", "path_name"),
    [
        ("wheeled-2link", "wheeled-2link"),
        ("../x", "x"),
        ("/etc/passwd", "etc-passwd"),
        ("..", "task"),
        ("my task: v2", "my-task-v2"),
    ],
)
def test_task_names_used_as_paths_stay_inside(name, path_name) -> None:
    doc = tomllib.loads(CASE1_TEXT)
    doc["name"] = name
    task = task_from_dict(doc)
    assert task.name == name
    assert task.path_name == path_name
    assert "/" not in task.path_name and task.path_name not in (".", "..")


@pytest.mark.parametrize(
    ("name", "arm", "n_base"),
    [("ur5-track-gravity", 6, 1), ("panda-planar-gravity", 7, 3), ("tiago-planar-gravity", 7, 3)],
)
def test_real_robot_tasks_mount_their_robot(name, arm, n_base) -> None:
    """The real-robot tasks: a robot mounted at load time, motors from its URDF, gravity."""
    task = load_task(name)
    robot = task.robot
    assert (robot.n_arm, robot.n_base) == (arm, n_base)
    assert task.actuator_sources == ("urdf",) * arm
    np.testing.assert_array_equal(task.actuators.k1, robot.model.effortLimit[robot.arm_v])
    np.testing.assert_allclose(robot.gravity_vector, [0.0, 0.0, -9.81])
    lo = robot.model.lowerPositionLimit[robot.arm_q]
    up = robot.model.upperPositionLimit[robot.arm_q]
    for x in (task.x0, task.xf):
        assert np.all(lo <= x[:arm]) and np.all(x[:arm] <= up)
    # the motors' reflected inertia, which the URDF cannot state, and its limits kept by the TPBVP
    np.testing.assert_allclose(robot.model.armature[robot.arm_v], 0.1)
    np.testing.assert_allclose(robot.model.armature[robot.base_v], 0.0)
    assert task.limits.mode == "penalty"


def test_robot_mount_table_errors() -> None:
    doc = tomllib.loads(CASE1_TEXT)
    doc["robot"] = {"mount": "ur5", "base": "track", "base_joints": ["track"]}
    expect_task_error("robot.base_joints", doc=doc)
    doc["robot"] = {"name": "wheeled-2link", "base": "track"}
    expect_task_error("robot.base", doc=doc)
    doc["robot"] = {"mount": "ur5", "name": "wheeled-2link"}
    expect_task_error("robot.name", doc=doc)
