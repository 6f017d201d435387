"""Mobile manipulators on their own base: mount picks the arm, locks the rest, refuses to guess."""

from __future__ import annotations

import re

import numpy as np
import pytest

import maxload
from maxload.errors import InvalidValueError, MaxloadError
from maxload.model.arm_source import parse_urdf, resolve_arm
from maxload.model.mobile import MIN_REFLECTED_INERTIA, has_own_base, tool_candidates
from maxload.model.mount import example_robot_names


def _own_base_robots() -> list[str]:
    out = []
    for name in example_robot_names():
        try:
            source = resolve_arm(name)
            if has_own_base(parse_urdf(source), source.erd_name):
                out.append(name)
        except MaxloadError:
            continue
    return out


OWN_BASE = _own_base_robots()


def test_the_known_mobile_manipulators_are_recognised():
    assert {"tiago", "tiago_no_hand", "tiago_pro", "pr2"} <= set(OWN_BASE)
    assert "ur5" not in OWN_BASE and "panda" not in OWN_BASE


@pytest.mark.parametrize("name", OWN_BASE)
def test_mount_gives_a_default_or_names_the_choice(name):
    """Every example-robot-data robot with an arm and a wheeled base: a sensible default,
    or a one-line error naming the choice to make."""
    try:
        robot = maxload.mount(name, base="planar")
    except InvalidValueError as exc:
        message = str(exc)
        assert len(message.splitlines()) == 1
        assert exc.field in ("side", "payload_frame"), message
        if exc.field == "side":
            assert '"left"' in message and '"right"' in message
            robot = maxload.mount(name, base="planar", side="left")
        else:  # an unknown robot: the message lists the arm tips to choose from
            source = resolve_arm(name)
            urdf = parse_urdf(source)
            root = next(
                lk.name for lk in urdf.links if lk.name not in {j.child for j in urdf.joints}
            )
            tips = tool_candidates(urdf, root)
            assert tips and repr(tips[0]) in message
            robot = maxload.mount(name, base="planar", payload_frame=tips[0])
    assert robot.n_base == 3
    assert 3 <= robot.n_arm <= 7, robot.arm_joints
    assert not any(re.search(r"wheel|caster|torso|head|finger", j) for j in robot.arm_joints)
    meta = robot.metadata
    assert meta["own_base"] and meta["locked"] and meta["arm_joints"] == list(robot.arm_joints)
    # the arm's mass matrix is well conditioned with the reflected inertia
    M = robot.mass_matrix(robot.neutral())[np.ix_(robot.arm_v, robot.arm_v)]
    assert np.linalg.eigvalsh(M).min() >= 0.9 * MIN_REFLECTED_INERTIA


def test_tiago_arm_and_what_was_locked(tmp_path):
    path = tmp_path / "tiago.urdf"
    robot = maxload.mount("tiago", base="planar", save_to=path)
    assert robot.arm_joints == tuple(f"arm_{i}_joint" for i in range(1, 8))
    assert robot.payload_frame == "arm_tool_link"
    locked = set(robot.metadata["locked"])
    assert {"wheel_left_joint", "wheel_right_joint", "torso_lift_joint", "head_1_joint"} <= locked
    assert any(j.startswith("hand_") for j in locked)
    np.testing.assert_allclose(robot.model.armature[robot.arm_v], MIN_REFLECTED_INERTIA)
    np.testing.assert_allclose(robot.model.armature[robot.base_v], 0.0)
    text = path.read_text()
    assert "locked joints" in text and "armature" in text
    # the written file loads by itself, strictly checked, with the same armature and arm
    again = maxload.Robot.from_urdf(
        path, payload_frame="arm_tool_link", base_joints=["base_x", "base_y", "base_yaw"]
    )
    assert again.arm_joints == robot.arm_joints
    np.testing.assert_array_equal(again.model.armature, robot.model.armature)
    q = robot.neutral()
    np.testing.assert_allclose(again.mass_matrix(q), robot.mass_matrix(q), rtol=1e-12)


def test_two_armed_robot_needs_a_side():
    with pytest.raises(InvalidValueError) as err:
        maxload.mount("pr2", base="planar")
    assert err.value.field == "side" and "pr2" in str(err.value)
    left = maxload.mount("pr2", base="planar", side="left")
    right = maxload.mount("pr2", base="planar", side="right")
    assert all(j.startswith("l_") for j in left.arm_joints)
    assert all(j.startswith("r_") for j in right.arm_joints)
    with pytest.raises(InvalidValueError, match="side"):
        maxload.mount("pr2", base="planar", side="middle")
    with pytest.raises(InvalidValueError, match="side"):
        maxload.mount("ur5", base="track", side="left")


def test_arms_without_a_base_are_unchanged():
    robot = maxload.mount("ur5", base="track")
    assert not robot.metadata["own_base"]
    np.testing.assert_array_equal(robot.model.armature, 0.0)
