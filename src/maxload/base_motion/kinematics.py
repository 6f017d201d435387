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
