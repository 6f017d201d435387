"""Tests of :mod:`maxload.search.grid`: TOML paths, scale factors, the product, validation.

Nothing is solved: a grid point is a task document validated like a task file.
"""

from __future__ import annotations

import numpy as np
import pytest

from maxload.errors import InvalidValueError, TaskError
from maxload.search.grid import MAX_KEY_LENGTH, check_grid, expand_grid, point_key
from maxload.task import load_task, task_from_dict


@pytest.fixture(scope="module")
def single():
    return load_task("single-link")


@pytest.fixture(scope="module")
def wheeled():
    return load_task("wheeled-2link")


def test_points_are_the_product_final_time_slowest(wheeled):
    grid = {"cost.W2": [[0.2, 0.2], [0.05, 0.05]], "actuators.scale": [0.8, 1.0, 1.2]}
    points = expand_grid(wheeled, [1.7, 1.9], grid)
    assert len(points) == 2 * 2 * 3
    assert [p.parameters["final_time"] for p in points] == [1.7] * 6 + [1.9] * 6
    assert [p.parameters["actuators.scale"] for p in points[:3]] == [0.8, 1.0, 1.2]
    assert points[3].parameters["cost.W2"] == [0.05, 0.05]
    assert len({p.key for p in points}) == len(points)
    for p in points:  # each document is a valid task with the point's values
        t = task_from_dict(p.document)
        assert t.final_time == p.final_time == p.parameters["final_time"]
        assert np.diag(t.W2).tolist() == p.parameters["cost.W2"]
    # the study's task itself is not touched
    assert wheeled.document["cost"]["W2"] == [0.01, 0.01]


def test_scale_multiplies_both_motor_constants(wheeled, single):
    (p,) = expand_grid(wheeled, None, {"actuators.scale": [1.5]})
    t = task_from_dict(p.document)
    np.testing.assert_allclose(t.actuators.k1, 1.5 * wheeled.actuators.k1)
    np.testing.assert_allclose(t.actuators.k2, 1.5 * wheeled.actuators.k2)
    # a constant bound (k2 = 0) scales as a constant bound; the no-load speed stays infinite
    (q,) = expand_grid(single, None, {"actuators.scale": [0.8]})
    t = task_from_dict(q.document)
    np.testing.assert_allclose(t.actuators.k1, 0.8 * single.actuators.k1)
    assert np.all(t.actuators.k2 == 0)


def test_scale_applies_after_the_fields_it_scales(wheeled):
    grid = {"actuators.k1": [[20.0, 10.0]], "actuators.scale": [2.0]}
    (p,) = expand_grid(wheeled, None, grid)
    np.testing.assert_allclose(task_from_dict(p.document).actuators.k1, [40.0, 20.0])


def test_a_bad_point_fails_before_any_work_naming_the_field_and_the_point(single):
    with pytest.raises(TaskError, match=r"R.*positive definite") as err:
        expand_grid(single, [1.0], {"cost.R": [[1e-4], [-1.0]]})
    assert "cost.R = [-1.0]" in str(err.value) and "sweep point" in str(err.value)
    with pytest.raises(TaskError, match="W3"):
        expand_grid(single, None, {"cost.W3": [[1.0]]})
    with pytest.raises(TaskError, match="final_time"):
        expand_grid(single, [1e9])
    with pytest.raises(TaskError, match="base_actuators"):
        expand_grid(single, None, {"base_actuators.scale": [2.0]})
    with pytest.raises(TaskError, match="not a table"):
        expand_grid(single, None, {"final_time.x": [1.0]})


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        ([1, 2], "mapping"),
        ({"cost..W2": [1]}, "TOML paths"),
        ({"cost.W2": []}, "at least one value"),
        ({"cost.W2": "abc"}, "list of the values"),
        ({"cost.W2": 3.0}, "list of the values"),
        ({"actuators.scale": [1.0, 1.0]}, "distinct"),
        ({"actuators.scale": [0.0]}, "positive finite"),
        ({"actuators.scale": [float("nan")]}, "positive finite"),
        ({"actuators.scale": ["big"]}, "positive finite"),
    ],
)
def test_malformed_grids_are_named(grid, match):
    with pytest.raises(InvalidValueError, match=match):
        check_grid(grid)


def test_final_times_given_twice_or_repeated(single):
    with pytest.raises(InvalidValueError, match="final_times= or the grid"):
        expand_grid(single, [1.0], {"final_time": [0.9]})
    with pytest.raises(InvalidValueError, match="distinct final times"):
        expand_grid(single, [1.0, 1.0])


def test_numpy_values_become_plain_lists(single):
    (p,) = expand_grid(single, np.array([1.0]), {"cost.R": np.array([[2e-4]])})
    assert p.parameters == {"final_time": 1.0, "cost.R": [2e-4]}
    assert type(p.parameters["cost.R"]) is list


def test_keys_are_readable_unique_and_bounded(single):
    assert point_key({"final_time": 0.8}) == "tf-0.8"  # the old sweep directories' names
    assert point_key({}) == "task"
    close = expand_grid(single, [1.0000001, 1.0000002])
    assert close[0].key != close[1].key
    long = point_key({f"search.{k}": 0.1 for k in ("accuracy", "step", "time_step", "x" * 60)})
    assert len(long) <= MAX_KEY_LENGTH
    vec = point_key({"cost.W2": [0.2, 0.2]})
    assert vec.startswith("cost.W2-") and "[" not in vec


def test_a_task_file_keeps_its_relative_urdf_from_any_working_directory(tmp_path, monkeypatch):
    import shutil
    from importlib import resources

    from maxload.model.robot import urdf_directory

    shutil.copy(urdf_directory() / "single_link.urdf", tmp_path / "arm.urdf")
    text = resources.files("maxload.tasks").joinpath("single-link.toml").read_text("utf-8")
    text = text.replace('[robot]\nname = "single-link"', '[robot]\nurdf = "arm.urdf"')
    assert 'urdf = "arm.urdf"' in text
    (tmp_path / "my.toml").write_text(text)
    task = load_task(tmp_path / "my.toml")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    (p,) = expand_grid(task, [1.0], {"actuators.scale": [2.0]})
    from maxload.search.points import points_of_grid

    (point,) = points_of_grid(task, [p], robust=True, certify=False, bracketing="fig1")
    built = point.task()  # as a worker rebuilds it
    assert built.robot.urdf_path == tmp_path / "arm.urdf"
    from maxload.results.sections import TaskRecord

    assert TaskRecord.of(built).base_dir == str(tmp_path)  # its result directory can rebuild it
    np.testing.assert_allclose(built.actuators.k1, 2 * task.actuators.k1)
