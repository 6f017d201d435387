"""The ``[robot]`` table of a task: a bundled robot, a URDF, or a robot mounted on our base.

``name = "wheeled-2link"``
    a bundled robot (optionally another ``payload_frame`` / ``base_joints``);
``urdf = "path"``
    a URDF file (relative paths from the task file's directory), with its
    ``payload_frame`` and ``base_joints``;
``mount = "ur5"``
    an example-robot-data robot or an arm URDF put on one of maxload's bases by
    :func:`maxload.mount` (``base = "planar" | "track"``; ``side`` for a
    two-armed mobile manipulator; ``payload_frame`` to override the default).

``gravity`` is the world's gravity [m/s²] (default 9.81 m/s² along −z).

``armature`` gives the arm joints a reflected motor inertia J_r N² [kg·m², kg for a
prismatic joint]: one number for every arm joint or a list with one per arm joint
(:meth:`maxload.model.robot.Robot.with_armature`).  URDF cannot state it; without the
key the robot is as its URDF says (a mobile manipulator mounted with its own base gets
:data:`~maxload.model.mobile.MIN_REFLECTED_INERTIA`).  A light wrist with no
reflected inertia makes the TPBVP stiff (see the README, "Real arms").
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from maxload._checks import TableReader
from maxload.errors import MaxloadError, TaskError, UnknownNameError
from maxload.model.robot import BUNDLED_ROBOTS, Robot, load_robot

#: Largest gravity component [m/s²].
MAX_GRAVITY = 1e4


def read_robot(
    rt: TableReader, source: str | None, base_dir: Path | None, given: Robot | None = None
) -> Robot:
    """The robot of a ``[robot]`` table, with its gravity set.

    ``given`` is the robot to use instead of loading the one the table names
    (a result directory's stored copy of it): the table is still checked, its
    gravity applied to ``given``.

    Raises
    ------
    TaskError
        A malformed table, or a robot that cannot be loaded (the message says why).
    """
    rt.check_unknown(
        {
            "name",
            "urdf",
            "mount",
            "base",
            "side",
            "payload_frame",
            "base_joints",
            "gravity",
            "armature",
        }
    )
    gravity = rt.vector("gravity", 3, default=[0.0, 0.0, -9.81], max_abs=MAX_GRAVITY)
    rname = rt.string("name", None)
    urdf = rt.string("urdf", None)
    arm = rt.string("mount", None)
    if sum(x is not None for x in (rname, urdf, arm)) != 1:
        raise rt.err(
            "name",
            "give exactly one of robot.name (bundled), robot.urdf (a path) or robot.mount "
            "(an arm or mobile manipulator put on maxload's base)",
        )
    if arm is None:
        for key in ("base", "side"):
            if rt.has(key):
                raise rt.err(key, "only with robot.mount")
    armature = rt.get("armature", None)
    if given is not None:
        if armature is not None:
            given = _with_armature(given, armature, source)
        given.set_gravity(gravity)
        return given
    try:
        if arm is not None:
            from maxload.model.mount import mount

            if rt.has("base_joints"):
                raise rt.err("base_joints", "not with robot.mount (the base is maxload's)")
            arm_path = Path(arm)
            if _looks_like_file(arm) and not arm_path.is_absolute() and base_dir is not None:
                arm = str(base_dir / arm_path)
            robot = mount(
                arm,
                base=rt.string("base", "planar"),
                payload_frame=rt.string("payload_frame", None),
                side=rt.string("side", None),
            )
        elif rname is not None:
            if rname not in BUNDLED_ROBOTS:
                raise UnknownNameError("robot", rname, BUNDLED_ROBOTS)
            robot = load_robot(rname)
            if rt.has("payload_frame") or rt.has("base_joints"):
                frame = rt.string("payload_frame", robot.payload_frame)
                bj = rt.get("base_joints", list(robot.base_joints))
                robot = Robot(
                    robot.model,
                    payload_frame=frame,
                    base_joints=_names(rt, bj),
                    urdf_xml=robot.urdf_xml,
                    urdf_path=robot.urdf_path,
                    name=rname,
                )
        else:
            path = Path(urdf)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            robot = Robot.from_urdf(
                path,
                payload_frame=rt.string("payload_frame", "tool"),
                base_joints=_names(rt, rt.get("base_joints", [])),
            )
    except TaskError:
        raise
    except MaxloadError as exc:
        raise TaskError("robot", str(exc), source) from None
    if armature is not None:
        robot = _with_armature(robot, armature, source)
    robot.set_gravity(gravity)
    return robot


def _with_armature(robot: Robot, armature: Any, source: str | None) -> Robot:
    """``robot`` with the table's ``armature`` (a bad value is a TaskError naming it)."""
    try:
        return robot.with_armature(armature)
    except MaxloadError as exc:
        raise TaskError("robot.armature", str(exc), source) from None


def _looks_like_file(text: str) -> bool:
    return "/" in text or text.lower().endswith((".urdf", ".xml"))


def _names(reader: TableReader, val: Any) -> list[str]:
    if not isinstance(val, list) or not all(isinstance(x, str) for x in val):
        raise reader.err("base_joints", f"expected a list of joint names, got {val!r}")
    return val
