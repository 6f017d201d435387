"""Boundary conditions of a task: joint values, tool points or full tool poses (§5).

The ``[boundary]`` table gives the arm's states at t = 0 and t_f in one of three
forms:

``q0``, ``qf``
    joint values [rad or m];
``tool0``, ``toolf`` as lists
    tool *points* along ``axes`` (one axis per arm joint: a square inverse
    kinematics, :func:`~maxload.base_motion.kinematics.inverse_kinematics`,
    with an optional ``branch`` and ``seed``);
``tool0``, ``toolf`` as tables
    full tool *poses* ``{ position = [x, y, z], rpy = [r, p, y] }`` (or
    ``quaternion = [x, y, z, w]``) of the payload frame, solved by closed-loop
    inverse kinematics on Pinocchio
    (:func:`~maxload.base_motion.kinematics.pose_inverse_kinematics`) from
    ``q_seed`` (the final pose from the initial solution unless its own
    ``q_seed`` is given in the table).

``v0``, ``vf`` default to rest.  The resulting joint values must lie within the
joints' position limits and the velocities within their speed limits (the
URDF's, or the task's ``[limits]``: :mod:`maxload.task_limits`); a violation
names the joint and where its limit came from.
"""

from __future__ import annotations

import numpy as np

from maxload._checks import TableReader, short_repr
from maxload.base_motion import BaseMotion, IKBranch, inverse_kinematics
from maxload.base_motion.kinematics import pose_inverse_kinematics, rotation_from
from maxload.errors import MaxloadError, TaskError
from maxload.model.joint_limits import LIMIT_SLACK, JointLimits
from maxload.model.robot import Robot

_AXES = {"x": 0, "y": 1, "z": 2}
#: Largest magnitude of a coordinate or rate [m, rad, m/s, rad/s].
MAX_COORDINATE = 1e4
_KEYS = {"q0", "qf", "v0", "vf", "tool0", "toolf", "axes", "branch", "seed", "q_seed"}


def read_boundary(
    bt: TableReader,
    robot: Robot,
    motion: BaseMotion,
    source: str | None,
    limits: JointLimits | None = None,
) -> tuple[np.ndarray, np.ndarray, tuple | None]:
    """x₀, x_f (2m,) [rad, rad/s] and the tool targets of a ``[boundary]`` table.

    ``limits``: the arm's limits the boundary states must respect (None: the URDF's).

    Raises
    ------
    TaskError
        A malformed field, an unreachable target (with the residual), or a
        boundary value beyond the joint limits (naming the joint).
    """
    m = robot.n_arm
    bt.check_unknown(_KEYS)
    v0 = bt.vector("v0", m, default=[0.0] * m, max_abs=MAX_COORDINATE)
    vf = bt.vector("vf", m, default=[0.0] * m, max_abs=MAX_COORDINATE)
    tool_points = None
    if bt.has("q0") or bt.has("qf"):
        if bt.has("tool0") or bt.has("toolf"):
            raise bt.err("q0", "give joint values (q0, qf) or tool points (tool0, toolf), not both")
        q0 = bt.vector("q0", m, max_abs=MAX_COORDINATE)
        qf = bt.vector("qf", m, max_abs=MAX_COORDINATE)
    elif isinstance(bt.table.get("tool0"), dict) or isinstance(bt.table.get("toolf"), dict):
        q0, qf, tool_points = _poses(bt, robot, motion, source)
    else:
        axes_names = bt.get("axes", ["x", "y", "z"][:m])
        if not isinstance(axes_names, list) or not all(
            isinstance(a, str) and a in _AXES for a in axes_names
        ):
            raise bt.err(
                "axes", f"expected a list drawn from 'x', 'y', 'z', got {short_repr(axes_names)}"
            )
        if len(axes_names) != m:
            raise bt.err("axes", f"expected {m} axes (one per arm joint), got {len(axes_names)}")
        axes = [_AXES[a] for a in axes_names]
        p0 = bt.vector("tool0", m, max_abs=MAX_COORDINATE)
        pf = bt.vector("toolf", m, max_abs=MAX_COORDINATE)
        branch_tab = bt.get("branch", {})
        if not isinstance(branch_tab, dict) or not all(
            k in robot.arm_joints and not isinstance(v, bool) and v in (1, -1)
            for k, v in branch_tab.items()
        ):
            raise bt.err(
                "branch",
                f"expected a table arm-joint = 1 or -1 (joints: "
                f"{list(robot.arm_joints)}), got {short_repr(branch_tab)}",
            )
        branch = IKBranch(dict(branch_tab))
        seed = bt.vector("seed", m, default=None, max_abs=MAX_COORDINATE)
        qr0 = motion(0.0)[0]
        qrf = motion(motion.duration)[0]
        try:
            q0 = inverse_kinematics(robot, qr0, p0, axes, branch, seed)
            qf = inverse_kinematics(robot, qrf, pf, axes, branch, q0 if seed is None else seed)
        except MaxloadError as exc:
            raise TaskError("boundary", str(exc), source) from None
        tool_points = (p0, pf)
    lim = JointLimits.of_robot(robot) if limits is None else limits
    for key, (q, v) in (("0", (q0, v0)), ("f", (qf, vf))):
        where = f"q{key}" if bt.has(f"q{key}") else f"tool{key}"
        _check_joint_limits(lim, q, v, bt, where)
    return np.concatenate([q0, v0]), np.concatenate([qf, vf]), tool_points


def _pose(bt: TableReader, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    pt = bt.table_of(key, required=True)
    pt.check_unknown({"position", "rpy", "quaternion", "q_seed"})
    position = pt.vector("position", 3, max_abs=MAX_COORDINATE)
    rpy = pt.vector("rpy", 3, default=None, max_abs=MAX_COORDINATE)
    quat = pt.vector("quaternion", 4, default=None)
    try:
        rotation = rotation_from(rpy, quat)
    except MaxloadError as exc:
        raise pt.err("rpy" if quat is None else "quaternion", str(exc)) from None
    seed = pt.vector("q_seed", None, default=None, max_abs=MAX_COORDINATE)
    return position, rotation, seed


def _poses(bt: TableReader, robot: Robot, motion: BaseMotion, source: str | None):
    """Joint values of full tool poses, from the seeds."""
    m = robot.n_arm
    seed = bt.vector("q_seed", m, default=None, max_abs=MAX_COORDINATE)
    q = {}
    targets = {}
    for key, t in (("tool0", 0.0), ("toolf", motion.duration)):
        if not isinstance(bt.table.get(key), dict):
            raise bt.err(
                key, "expected a table { position = [...], rpy = [...] }, as the other end"
            )
        position, rotation, own_seed = _pose(bt, key)
        if own_seed is not None and own_seed.size != m:
            raise bt.err(f"{key}.q_seed", f"expected {m} numbers, got {own_seed.size}")
        start = own_seed
        if start is None:
            start = q["tool0"] if key == "toolf" and seed is None else seed
        try:
            q[key] = pose_inverse_kinematics(robot, motion(t)[0], position, rotation, start)
        except MaxloadError as exc:
            raise TaskError(f"boundary.{key}", str(exc), source) from None
        targets[key] = (position, rotation)
    return q["tool0"], q["toolf"], (targets["tool0"], targets["toolf"])


#: Slack of the limit checks of the boundary states [rad or m, rad/s or m/s].
JOINT_LIMIT_SLACK = LIMIT_SLACK


def _check_joint_limits(
    limits: JointLimits, q_arm: np.ndarray, v_arm: np.ndarray, reader: TableReader, key: str
) -> None:
    """Raise a TaskError naming the joint when a boundary state leaves its limits.

    Positions are checked against each joint's range (joints with none, as a
    URDF range with lower = upper, are not), speeds against its speed limit
    (where it has one); the message says whether the limit is the URDF's or the task's.
    """
    for i, name in enumerate(limits.joints):
        lo, up, q = limits.lower[i], limits.upper[i], q_arm[i]
        src = "URDF" if limits.position_sources[i] == "urdf" else "task"
        if not (lo - JOINT_LIMIT_SLACK <= q <= up + JOINT_LIMIT_SLACK):
            raise reader.err(
                key,
                f"joint {name!r} at {q:.6g} is outside its {src} limits [{lo:.6g}, {up:.6g}]",
            )
        speed = limits.velocity[i]
        src = "URDF" if limits.velocity_sources[i] == "urdf" else "task"
        if abs(v_arm[i]) > speed + JOINT_LIMIT_SLACK:
            vkey = "v" + key[-1]
            raise reader.err(
                vkey,
                f"joint {name!r} at {v_arm[i]:.6g} is beyond its {src} velocity limit {speed:.6g}",
            )
