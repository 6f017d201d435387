"""Boundary conditions from full tool poses, and the URDF limits on boundary states."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import maxload
from maxload.base_motion import full_configuration
from maxload.errors import TaskError
from maxload.task import task_from_dict

#: A pose reached by the UR5 (on the track, carriage at 0 and at 0.5 m) [rad].
Q_START = np.array([0.3, -1.2, 1.4, -0.8, 1.1, 0.2])
Q_END = np.array([1.0, -0.9, 1.1, -1.5, 0.9, -0.4])


@pytest.fixture(scope="module")
def ur5_urdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("ur5") / "ur5_track.urdf"
    maxload.mount("ur5", base="track", save_to=path)
    return path


def _pose(robot: maxload.Robot, q_base: float, q_arm: np.ndarray) -> pin.SE3:
    q = full_configuration(robot, np.array([q_base]), q_arm)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    return robot.data.oMf[robot.payload_frame_id].copy()


def _doc(urdf, boundary: dict) -> dict:
    return {
        "name": "ur5-poses",
        "final_time": 2.0,
        "robot": {"urdf": str(urdf), "payload_frame": "tool0", "base_joints": ["track"]},
        "base_motion": {"type": "track", "start": [0.0], "end": [0.5]},
        "boundary": boundary,
        "cost": {"W1": 0.0, "W2": 0.01, "R": 1e-4},
    }


def _table(pose: pin.SE3, use_quaternion: bool = False) -> dict:
    if use_quaternion:
        quat = pin.Quaternion(pose.rotation)
        return {"position": pose.translation.tolist(), "quaternion": quat.coeffs().tolist()}
    return {
        "position": pose.translation.tolist(),
        "rpy": pin.rpy.matrixToRpy(pose.rotation).tolist(),
    }


@pytest.mark.parametrize("use_quaternion", [False, True])
def test_full_pose_boundary_is_solved_by_ik(ur5_urdf, use_quaternion):
    robot = maxload.Robot.from_urdf(ur5_urdf, payload_frame="tool0", base_joints=["track"])
    start, end = _pose(robot, 0.0, Q_START), _pose(robot, 0.5, Q_END)
    task = task_from_dict(
        _doc(
            ur5_urdf,
            {
                "tool0": _table(start, use_quaternion),
                "toolf": _table(end, use_quaternion),
                "q_seed": (Q_START + 0.1).tolist(),
            },
        )
    )
    m = task.m
    for q_base, x, want in ((0.0, task.x0, start), (0.5, task.xf, end)):
        got = _pose(robot, q_base, x[:m])
        np.testing.assert_allclose(got.translation, want.translation, atol=1e-8)
        np.testing.assert_allclose(got.rotation, want.rotation, atol=1e-8)
        np.testing.assert_array_equal(x[m:], 0.0)
    # the seed picks the branch: the initial solution is the one the seed is near
    np.testing.assert_allclose(task.x0[:m], Q_START, atol=1e-6)
    # no actuator table: the URDF's effort and velocity limits
    assert task.actuator_sources == ("urdf",) * m
    np.testing.assert_array_equal(task.actuators.k1, robot.model.effortLimit[robot.arm_v])


def test_unreachable_pose_names_the_field_and_the_residual(ur5_urdf):
    robot = maxload.Robot.from_urdf(ur5_urdf, payload_frame="tool0", base_joints=["track"])
    start = _table(_pose(robot, 0.0, Q_START))
    far = {"position": [5.0, 0.0, 0.3], "rpy": [0.0, 0.0, 0.0]}
    with pytest.raises(TaskError) as err:
        task_from_dict(_doc(ur5_urdf, {"tool0": start, "toolf": far}))
    text = str(err.value)
    assert "boundary.toolf" in text and "closest" in text and " m, " in text
    assert len(text.splitlines()) == 1


@pytest.mark.parametrize(
    ("pose", "field"),
    [
        ({"position": [0.3, 0.2]}, "position"),
        ({"position": [0.3, 0.2, 0.4], "rpy": [0, 0, 0], "quaternion": [0, 0, 0, 1]}, "rpy"),
        ({"position": [0.3, 0.2, 0.4], "quaternion": [0, 0, 0, 2]}, "quaternion"),
        ({"position": [0.3, 0.2, 0.4], "rpy": [0, 0, 0], "speed": 1}, "speed"),
    ],
)
def test_bad_pose_tables(ur5_urdf, pose, field):
    with pytest.raises(TaskError, match=field):
        task_from_dict(_doc(ur5_urdf, {"tool0": pose, "toolf": pose}))


def test_boundary_speed_beyond_the_urdf_velocity_limit(ur5_urdf):
    boundary = {"q0": Q_START.tolist(), "qf": Q_END.tolist(), "v0": [0.0, 0.0, 50.0, 0, 0, 0]}
    with pytest.raises(TaskError) as err:
        task_from_dict(_doc(ur5_urdf, boundary))
    assert "boundary.v0" in str(err.value) and "elbow_joint" in str(err.value)
