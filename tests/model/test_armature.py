"""Reflected motor inertia (Pinocchio's armature) on a robot's arm joints.

``Robot.with_armature`` and the task key ``[robot] armature``: the values reach the
mass matrix and RNEA (checked against M·a + ... computed with the armature added by
hand), the URDF text carries them (so a stored copy reloads with them), and bad values
are errors naming the field.
"""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest

from maxload.errors import InvalidValueError, TaskError
from maxload.model.robot import Robot, load_robot
from maxload.task import task_from_dict


def bundled_document(name: str) -> dict:
    text = resources.files("maxload.tasks").joinpath(f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)


def test_armature_adds_to_the_mass_matrix_diagonal_of_the_arm_only():
    robot = load_robot("wheeled-2link")
    heavy = robot.with_armature([0.3, 0.05])
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5])[: robot.nq]
    extra = np.zeros(robot.nv)
    extra[robot.arm_v] = [0.3, 0.05]
    np.testing.assert_allclose(heavy.mass_matrix(q), robot.mass_matrix(q) + np.diag(extra))
    # RNEA: τ(q, v, a) grows by armature · a (the same Pinocchio model feeds the TPBVP)
    v = np.linspace(-0.3, 0.4, robot.nv)
    a = np.linspace(1.0, -2.0, robot.nv)
    np.testing.assert_allclose(heavy.rnea(q, v, a), robot.rnea(q, v, a) + extra * a, atol=1e-12)
    # the original is untouched, and the URDF text carries the values for the arm joints
    np.testing.assert_array_equal(robot.model.armature, 0.0)
    again = Robot.from_urdf_string(
        heavy.urdf_xml, payload_frame=robot.payload_frame, base_joints=robot.base_joints
    )
    np.testing.assert_allclose(again.model.armature, heavy.model.armature)
    assert heavy.metadata["armature"] == dict(zip(robot.arm_joints, [0.3, 0.05], strict=True))


def test_one_value_for_every_arm_joint_and_payload_kept():
    robot = load_robot("wheeled-2link").at_payload(3.0)
    heavy = robot.with_armature(0.2)
    assert heavy.payload == 3.0
    np.testing.assert_allclose(heavy.model.armature[robot.arm_v], 0.2)
    np.testing.assert_allclose(heavy.model.armature[robot.base_v], 0.0)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), [0.1], [0.1, 0.2, 0.3], "a", True, [0.1, -1]])
def test_bad_armature_is_an_error_naming_the_field(bad):
    robot = load_robot("wheeled-2link")
    with pytest.raises(InvalidValueError, match="armature"):
        robot.with_armature(bad)


def test_task_key_sets_the_armature_and_travels_in_the_urdf():
    doc = bundled_document("wheeled-2link")
    doc["robot"]["armature"] = [0.02, 0.01]
    task = task_from_dict(doc)
    np.testing.assert_allclose(task.robot.model.armature[task.robot.arm_v], [0.02, 0.01])
    assert task.robot.urdf_xml and 'armature="0.02"' in task.robot.urdf_xml
    # the task's gravity is still applied to the new robot
    np.testing.assert_allclose(task.robot.gravity_vector, [0.0, 0.0, -9.81])
    # without the key the robot is as its URDF says
    plain = task_from_dict(bundled_document("wheeled-2link"))
    np.testing.assert_array_equal(plain.robot.model.armature, 0.0)


def test_task_key_with_a_wrong_length_names_robot_armature():
    doc = bundled_document("wheeled-2link")
    doc["robot"]["armature"] = [0.1, 0.1, 0.1]
    with pytest.raises(TaskError, match=r"robot\.armature: .*a list of 2"):
        task_from_dict(doc)
