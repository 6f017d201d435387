"""Mobile manipulators that bring their own base (TIAGo, TIAGo Pro, PR2, ...).

:func:`maxload.mount` puts an arm on one of our bases.  A robot such as TIAGo
already has a wheeled base, a torso, a head and a hand: 48 moving joints, of
which the task needs the 7 of one arm.  For such a robot :func:`select_arm`
chooses

* the payload frame: the arm's tool frame (``arm_tool_link`` on TIAGo; per
  side on two-armed robots, where the side must be chosen: PR2, TIAGo Pro and
  TIAGo dual refuse to guess and name the choices ``side="left" | "right"``);
* the arm joints: the moving joints on the kinematic path from the root link
  to the payload frame, less the torso, head and wheels;
* everything else is locked (welded) at its neutral value: wheels, casters,
  suspension, torso, head, laser tilt, fingers and the other arm.

The robot's own base links keep their masses; our virtual base joints
(planar or track) replace its wheels as the prescribed base motion (§2.1).

Real wrists can be very light (TIAGo's ``arm_7_link`` has izz = 4e-6 kg·m²):
the arm's mass matrix is then nearly singular and so is the TPBVP.  A motor's
rotor seen through its gearbox adds a reflected inertia J_r N² on the joint
axis, which URDFs do not state; :data:`MIN_REFLECTED_INERTIA` is given to every
arm joint of such a robot as Pinocchio *armature*, written into the mounted
URDF as ``<dynamics armature="...">`` so that it travels with the file.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from maxload.errors import InvalidValueError, UnknownNameError

if TYPE_CHECKING:
    import yourdfpy

#: Reflected rotor inertia given to each arm joint of a robot with its own base
#: [kg·m² for revolute, kg for prismatic joints]: a small gearmotor's rotor
#: (~1e-7 kg·m²) through a 100:1 reduction.
MIN_REFLECTED_INERTIA = 1e-3

#: Joints never part of "the arm" (matched against joint names).
NOT_ARM = re.compile(r"wheel|caster|suspension|torso|head|laser|tilt", re.IGNORECASE)
#: Joint names that mark a robot as having its own wheeled base.
WHEELED = re.compile(r"wheel|caster", re.IGNORECASE)


@dataclass(frozen=True)
class MobileDefaults:
    """Tool frames of a known mobile manipulator's arms (matched by name)."""

    pattern: str
    #: side -> tool frame; one entry with key "" for a one-armed robot
    tools: dict[str, str] = field(default_factory=dict)


#: The mobile manipulators of example-robot-data and their arms' tool frames.
MOBILE_DEFAULTS: tuple[MobileDefaults, ...] = (
    MobileDefaults(r"tiago(_no_hand)?", {"": "arm_tool_link"}),
    MobileDefaults(
        r"tiago_dual|tiago_pro", {"left": "arm_left_tool_link", "right": "arm_right_tool_link"}
    ),
    MobileDefaults(r"pr2", {"left": "l_gripper_tool_frame", "right": "r_gripper_tool_frame"}),
)


def mobile_defaults(erd_name: str | None) -> MobileDefaults | None:
    """The table entry of an example-robot-data robot, if it is a known mobile manipulator."""
    if erd_name is None:
        return None
    for d in MOBILE_DEFAULTS:
        if re.fullmatch(d.pattern, erd_name):
            return d
    return None


def has_own_base(robot: yourdfpy.Robot, erd_name: str | None) -> bool:
    """Whether the robot is a known mobile manipulator or has wheel or caster joints."""
    if mobile_defaults(erd_name) is not None:
        return True
    return any(j.type != "fixed" and WHEELED.search(j.name) for j in robot.joints)


@dataclass(frozen=True)
class ArmChoice:
    """What :func:`select_arm` chose: payload frame, arm joints, locked joints."""

    payload_frame: str
    arm_joints: tuple[str, ...]
    locked: frozenset[str]
    side: str | None


def _path_joints(robot: yourdfpy.Robot, root: str, frame: str) -> list[yourdfpy.Joint]:
    """The joints from ``root`` down to the link ``frame``, in order."""
    by_child = {j.child: j for j in robot.joints}
    path = []
    link = frame
    while link != root:
        joint = by_child.get(link)
        if joint is None:
            break
        path.append(joint)
        link = joint.parent
    return path[::-1]


#: Fewest arm joints above a link for it to be offered as a tool frame.
MIN_ARM_JOINTS = 3


def tool_candidates(robot: yourdfpy.Robot, root: str) -> list[str]:
    """Leaf links with at least :data:`MIN_ARM_JOINTS` arm joints above them, in file order."""
    parents = {j.parent for j in robot.joints}
    out = []
    for link in (lk.name for lk in robot.links):
        if link in parents or link == root:
            continue
        path = _path_joints(robot, root, link)
        arm = [j for j in path if j.type != "fixed" and not NOT_ARM.search(j.name)]
        if len(arm) >= MIN_ARM_JOINTS:
            out.append(link)
    return out


def select_arm(
    robot: yourdfpy.Robot,
    root: str,
    erd_name: str | None,
    label: str,
    *,
    side: str | None = None,
    payload_frame: str | None = None,
    lock_joints: Sequence[str] | None = None,
) -> ArmChoice:
    """Choose the arm of a robot with its own base (see the module docstring).

    Raises
    ------
    InvalidValueError
        A two-armed robot without ``side`` (the message lists the sides), an
        unknown side, or a payload frame with no arm joint above it.
    UnknownNameError
        ``payload_frame`` is not a link of the robot.
    """
    defaults = mobile_defaults(erd_name)
    links = [lk.name for lk in robot.links]
    tools = defaults.tools if defaults is not None else {}
    if payload_frame is None:
        if len(tools) > 1:
            if side is None:
                choices = " | ".join(f'"{s}"' for s in tools)
                raise InvalidValueError(
                    "side", None, f"side={choices}: {label} has {len(tools)} arms"
                )
            if side not in tools:
                raise InvalidValueError("side", side, f"one of {sorted(tools)}")
            payload_frame = tools[side]
        elif tools:
            payload_frame = next(iter(tools.values()))
        else:
            cands = tool_candidates(robot, root)
            shown = ", ".join(repr(c) for c in cands[:8]) + (", ..." if len(cands) > 8 else "")
            raise InvalidValueError(
                "payload_frame",
                None,
                f"the arm's tool frame ({label} has its own base; arm tips: {shown})",
            )
    elif side is not None and tools and tools.get(side) != payload_frame:
        raise InvalidValueError("side", side, f"the side of payload frame {payload_frame!r}")
    if payload_frame not in links:
        raise UnknownNameError("frame", payload_frame, links)
    path = _path_joints(robot, root, payload_frame)
    arm = tuple(
        j.name
        for j in path
        if j.type not in ("fixed", "floating", "planar") and not NOT_ARM.search(j.name)
    )
    if not arm:
        raise InvalidValueError(
            "payload_frame", payload_frame, "a frame with at least one arm joint above it"
        )
    moving = {j.name for j in robot.joints if j.type != "fixed"}
    if lock_joints is None:
        locked = frozenset(moving - set(arm))
    else:
        locked = frozenset(lock_joints)
    return ArmChoice(payload_frame, arm, locked, side)


__all__ = [
    "MIN_REFLECTED_INERTIA",
    "MOBILE_DEFAULTS",
    "ArmChoice",
    "MobileDefaults",
    "has_own_base",
    "mobile_defaults",
    "select_arm",
    "tool_candidates",
]
