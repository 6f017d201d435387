"""Redundancy resolution: the augmented Jacobian and inverse kinematics (Eq. 4–6, 40).

The augmented Jacobian ``J_a = [J; J_z; J_c]`` of Eq. 4 stacks the tool
Jacobian, the holonomic base constraints and (for a differential drive) the
rolling constraint; Eq. 5–6 give the joint velocities and accelerations from
the tool's and the base's.  :func:`inverse_kinematics` turns tool boundary
points into joint values (Eq. 40 for Case 1).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from maxload._checks import finite_array
from maxload.base_motion.paths import BaseMotion, DifferentialDrive
from maxload.errors import InvalidValueError, SingularConfigurationError, UnknownNameError
from maxload.model.robot import Robot

log = logging.getLogger(__name__)


def full_configuration(robot: Robot, q_r: np.ndarray, q_nr: np.ndarray) -> np.ndarray:
    """Assemble q (nq,) from the base part q_r and the arm part q_nr."""
    q = np.zeros(robot.nq)
    q[robot.base_q] = q_r
    q[robot.arm_q] = q_nr
    return q


def _axes(axes: Sequence[int]) -> list[int]:
    try:
        out = [int(a) for a in axes]
        ok = all(a == b and 0 <= a <= 2 for a, b in zip(out, axes, strict=True))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidValueError("axes", axes, "world axes drawn from 0, 1, 2 (x, y, z)")
    return out


def augmented_jacobian(
    robot: Robot,
    q: np.ndarray,
    axes: Sequence[int] = (0, 1, 2),
    motion: BaseMotion | None = None,
) -> np.ndarray:
    """Augmented Jacobian J_a = [J; J_z; J_c] of Eq. 4, (nv, nv).

    ``J`` is the tool's linear-velocity Jacobian restricted to the task
    ``axes`` (m rows); ``J_z`` selects the holonomically prescribed base
    coordinates (for a differential drive x_f and y_f; otherwise every base
    coordinate); ``J_c`` is the rolling constraint of Eq. 37 for a
    :class:`DifferentialDrive`.

    Raises
    ------
    InvalidValueError
        ``q`` is not (nq,) finite numbers, an axis is not 0, 1 or 2, or the rows
        do not add up to a square matrix.
    """
    q = finite_array("q", q, (robot.nq,), "m, rad")
    axes = _axes(axes)
    J = robot.frame_jacobian(q)[axes]
    rows = [J]
    nonholonomic = isinstance(motion, DifferentialDrive)
    nz = robot.n_base - (1 if nonholonomic else 0)
    Jz = np.zeros((nz, robot.nv))
    for k in range(nz):
        Jz[k, robot.base_v[k]] = 1.0
    rows.append(Jz)
    if nonholonomic:
        Jc = np.zeros((1, robot.nv))
        Jc[0, robot.base_v] = motion.constraint_row(q[robot.base_q])
        rows.append(Jc)
    Ja = np.vstack(rows)
    if Ja.shape[0] != robot.nv:
        raise InvalidValueError(
            "axes", list(axes), f"{robot.nv - Ja.shape[0] + len(axes)} task axes for a square J_a"
        )
    return Ja


def _checked_solve(Ja: np.ndarray, rhs: np.ndarray, q: np.ndarray) -> np.ndarray:
    cond = np.linalg.cond(Ja)
    if not np.isfinite(cond) or cond > 1e12:
        raise SingularConfigurationError(
            f"augmented Jacobian J_a is singular (condition number {cond:.3g}) at "
            f"q = {np.array2string(np.asarray(q), precision=4)}"
        )
    return np.linalg.solve(Ja, rhs)


def joint_velocities(
    robot: Robot,
    q: np.ndarray,
    tool_velocity: np.ndarray,
    base_velocity: np.ndarray,
    axes: Sequence[int] = (0, 1, 2),
    motion: BaseMotion | None = None,
) -> np.ndarray:
    """q̇ = J_a⁻¹ [Ẋ; Ẋ_z; 0] (Eq. 5), (nv,).

    Parameters
    ----------
    tool_velocity : (m,) [m/s]
        Ẋ along ``axes``.
    base_velocity : (nz,) [m/s, rad/s]
        Ẋ_z, the rates of the holonomically prescribed base coordinates.

    Raises
    ------
    InvalidValueError
        An argument of the wrong shape (or not finite).
    SingularConfigurationError
        J_a is singular at ``q`` (the message names the configuration).
    """
    q = finite_array("q", q, (robot.nq,), "m, rad")
    axes = _axes(axes)
    Ja = augmented_jacobian(robot, q, axes, motion)
    m = len(axes)
    nz = robot.n_base - (1 if isinstance(motion, DifferentialDrive) else 0)
    rhs = np.zeros(robot.nv)
    rhs[:m] = finite_array("tool_velocity", tool_velocity, (m,), "m/s")
    rhs[m : m + nz] = finite_array("base_velocity", base_velocity, (nz,), "m/s, rad/s")
    return _checked_solve(Ja, rhs, q)


def joint_accelerations(
    robot: Robot,
    q: np.ndarray,
    qdot: np.ndarray,
    tool_acceleration: np.ndarray,
    base_acceleration: np.ndarray,
    axes: Sequence[int] = (0, 1, 2),
    motion: BaseMotion | None = None,
) -> np.ndarray:
    """q̈ = J_a⁻¹ ([Ẍ; Ẍ_z; 0] − J̇_a q̇) (Eq. 6), (nv,).

    J̇ q̇ of the tool comes from Pinocchio's classical acceleration with q̈ = 0;
    J̇_z = 0; J̇_c q̇ = θ̇₀ (ẋ_f cos θ₀ + ẏ_f sin θ₀) for the differential drive.

    Raises
    ------
    InvalidValueError
        An argument of the wrong shape (or not finite).
    SingularConfigurationError
        J_a is singular at ``q``.
    """
    q = finite_array("q", q, (robot.nq,), "m, rad")
    qdot = finite_array("qdot", qdot, (robot.nv,), "m/s, rad/s")
    axes = _axes(axes)
    Ja = augmented_jacobian(robot, q, axes, motion)
    m = len(axes)
    nz = robot.n_base - (1 if isinstance(motion, DifferentialDrive) else 0)
    tool_acceleration = finite_array("tool_acceleration", tool_acceleration, (m,), "m/s²")
    base_acceleration = finite_array("base_acceleration", base_acceleration, (nz,), "m/s², rad/s²")
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q, qdot, np.zeros(robot.nv))
    drift = pin.getFrameClassicalAcceleration(
        model, data, robot.payload_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ).linear
    rhs = np.zeros(robot.nv)
    rhs[:m] = tool_acceleration - drift[axes]
    rhs[m : m + nz] = base_acceleration
    if isinstance(motion, DifferentialDrive):
        xd, yd, thd = qdot[robot.base_v]
        th = q[robot.base_q][2]
        rhs[-1] = -thd * (xd * np.cos(th) + yd * np.sin(th))
    return _checked_solve(Ja, rhs, q)


# ------------------------------------------------------- inverse kinematics
@dataclass
class IKBranch:
    """Which of several inverse-kinematics solutions to take.

    ``signs`` maps an arm joint name to ``+1`` or ``-1``: the solution whose
    angle of that joint (wrapped to (−π, π]) has that sign.  Among the
    remaining solutions the one nearest ``seed`` wins.
    """

    signs: dict[str, int] = field(default_factory=dict)


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wrap angles to (−π, π] [rad]."""
    return -((-np.asarray(x) + np.pi) % (2 * np.pi) - np.pi)


def inverse_kinematics(
    robot: Robot,
    q_base: np.ndarray,
    target: np.ndarray,
    axes: Sequence[int] = (0, 1, 2),
    branch: IKBranch | None = None,
    seed: np.ndarray | None = None,
    tol: float = 1e-12,
    restarts: int = 24,
    rng_seed: int = 0,
) -> np.ndarray:
    """Arm angles that put the payload frame at ``target`` with the base at ``q_base``.

    Damped Newton steps on Pinocchio forward kinematics from the seed and
    from random restarts; every converged solution is collected, the branch
    filter applied, and the one nearest the seed returned.

    Parameters
    ----------
    q_base : (n_base,) [m, rad]
    target : (len(axes),) [m]
        Tool position along ``axes`` of the world frame.
    branch
        Branch choice (e.g. ``IKBranch({"joint2": +1})`` for elbow-left).
    seed : (n_arm,) [rad], optional

    Raises
    ------
    InvalidValueError
        No solution reaches the target (out of reach) or none on the branch.
    """
    axes = list(axes)
    target = np.asarray(target, dtype=float)
    if target.shape != (len(axes),):
        raise InvalidValueError("target", target.tolist(), f"{len(axes)} coordinates [m]")
    if robot.n_arm != len(axes):
        raise InvalidValueError(
            "axes", axes, f"{robot.n_arm} task axes (one per arm joint) for a square problem"
        )
    rng = np.random.default_rng(rng_seed)
    seeds = [np.zeros(robot.n_arm) if seed is None else np.asarray(seed, dtype=float)]
    seeds += [rng.uniform(-np.pi, np.pi, robot.n_arm) for _ in range(restarts)]
    solutions: list[np.ndarray] = []
    for s in seeds:
        qa = s.copy()
        for _ in range(100):
            q = full_configuration(robot, q_base, qa)
            err = target - robot.frame_position(q)[axes]
            if err @ err < tol**2:
                solutions.append(wrap_angle(qa))
                break
            J = robot.frame_jacobian(q)[axes][:, robot.arm_v]
            lam = 1e-6 + 1e-3 * float(err @ err)
            step = np.linalg.solve(J.T @ J + lam * np.eye(robot.n_arm), J.T @ err)
            qa = qa + step
    if not solutions:
        raise InvalidValueError(
            "tool point", target.tolist(), f"a point the arm can reach with the base at {q_base}"
        )
    if branch is not None:
        for joint, sign in branch.signs.items():
            if joint not in robot.arm_joints:
                raise UnknownNameError("arm joint", joint, robot.arm_joints)
            k = robot.arm_joints.index(joint)
            solutions = [s for s in solutions if np.sign(s[k]) == sign]
        if not solutions:
            raise InvalidValueError("branch", branch.signs, "a branch with a solution")
    ref = seeds[0]
    return min(solutions, key=lambda s: float(np.linalg.norm(wrap_angle(s - ref))))


# -------------------------------------------------------- full-pose targets
#: Position and orientation tolerances of :func:`pose_inverse_kinematics` [m, rad].
POSE_TOLERANCE = (1e-9, 1e-9)
#: Newton iterations per start, and random restarts, of the pose IK.
POSE_ITERATIONS = 200
POSE_RESTARTS = 16
#: Damping of the pose IK's least-squares steps [1].
POSE_DAMPING = 1e-6
#: Longest step of the pose IK [rad or m]: large Newton steps jump between branches.
POSE_MAX_STEP = 0.5


def rotation_from(
    rpy: np.ndarray | None = None, quaternion: np.ndarray | None = None
) -> np.ndarray:
    """A rotation matrix (3, 3) from roll–pitch–yaw [rad] or a unit quaternion [x, y, z, w]."""
    if (rpy is None) == (quaternion is None):
        raise InvalidValueError("orientation", None, "rpy or quaternion, exactly one")
    if rpy is not None:
        return pin.rpy.rpyToMatrix(*finite_array("rpy", rpy, (3,), "rad"))
    xyzw = finite_array("quaternion", quaternion, (4,), "1")
    norm = float(np.linalg.norm(xyzw))
    if abs(norm - 1.0) > 1e-6:
        raise InvalidValueError("quaternion", xyzw.tolist(), "a unit quaternion [x, y, z, w]")
    x, y, z, w = xyzw / norm
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def _nearest_turn(
    robot: Robot, qa: np.ndarray, ref: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """Revolute joints shifted by whole turns towards ``ref``, within their limits."""
    out = qa.copy()
    model = robot.model
    for i, name in enumerate(robot.arm_joints):
        if "Revolute" not in model.joints[model.getJointId(name)].shortname():
            continue
        k = np.round((ref[i] - qa[i]) / (2 * np.pi))
        cand = qa[i] + 2 * np.pi * k
        if lower[i] >= upper[i] or lower[i] <= cand <= upper[i]:
            out[i] = cand
    return out


def pose_inverse_kinematics(
    robot: Robot,
    q_base: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    seed: np.ndarray | None = None,
    frame: str | None = None,
    rng_seed: int = 0,
) -> np.ndarray:
    """Arm joint values that put a frame at a full pose (position and orientation).

    Closed-loop inverse kinematics on Pinocchio: damped least-squares steps on
    the 6-D error log₆(oMf⁻¹ oM_target) in the frame's local axes, with the
    arm Jacobian, from ``seed`` (or zeros) and then from random starts within
    the joint limits; each iterate is clipped to the URDF position limits.
    The first start that reaches :data:`POSE_TOLERANCE` wins (so a redundant
    arm ends near its seed).

    Parameters
    ----------
    robot
        The robot; the base joints are held at ``q_base``.
    q_base : (n_base,) [m, rad]
    position : (3,) [m]
        Target position of the frame in the world.
    rotation : (3, 3)
        Target orientation (see :func:`rotation_from`).
    seed : (n_arm,) [rad or m], optional
    frame
        The frame to place (default: the payload frame).

    Returns
    -------
    (n_arm,) array [rad or m]

    Raises
    ------
    InvalidValueError
        No start reaches the pose; the message gives the smallest residual
        found (position [m], orientation [rad]).
    """
    position = finite_array("position", position, (3,), "m")
    rotation = finite_array("rotation", rotation, (3, 3), "1")
    target = pin.SE3(rotation, position)
    fid = robot._frame_id(frame)
    model, data = robot.model, robot.data
    lower = model.lowerPositionLimit[robot.arm_q]
    upper = model.upperPositionLimit[robot.arm_q]
    limited = lower < upper
    lo = np.where(limited, lower, -np.pi)
    up = np.where(limited, upper, np.pi)
    rng = np.random.default_rng(rng_seed)
    n = robot.n_arm
    starts = [np.zeros(n) if seed is None else finite_array("q_seed", seed, (n,), "rad or m")]
    starts += [rng.uniform(lo, up) for _ in range(POSE_RESTARTS)]
    best = (np.inf, np.inf)
    for start in starts:
        qa = np.clip(start, np.where(limited, lower, -np.inf), np.where(limited, upper, np.inf))
        for _ in range(POSE_ITERATIONS):
            q = full_configuration(robot, q_base, qa)
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(target)).vector
            ep, eo = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            if ep < POSE_TOLERANCE[0] and eo < POSE_TOLERANCE[1]:
                return _nearest_turn(robot, qa, starts[0], lower, upper)
            if (ep, eo) < best:
                best = (ep, eo)
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
            J = np.reshape(J, (6, robot.nv))[:, robot.arm_v]
            Jlog = pin.Jlog6(data.oMf[fid].actInv(target))
            Je = -Jlog @ J
            step = -Je.T @ np.linalg.solve(Je @ Je.T + POSE_DAMPING * np.eye(6), err)
            size = float(np.linalg.norm(step))
            if size > POSE_MAX_STEP:
                step *= POSE_MAX_STEP / size
            qa = qa + step
            qa = np.where(limited, np.clip(qa, lower, upper), qa)
    raise InvalidValueError(
        "tool pose",
        {"position": position.tolist(), "rotation": rotation.round(6).tolist()},
        f"a pose the arm reaches with the base at {np.asarray(q_base).tolist()} (closest: "
        f"{best[0]:.3g} m, {best[1]:.3g} rad off)",
    )
