"""Joint position and speed limits of the arm, and their worst violations along a motion.

The limits come from the URDF (``<limit lower upper velocity>``; a joint whose
URDF gives no range, lower = upper, has none, nor a joint with no positive
``velocity``) and a task may replace any of them per joint (``[limits]``,
:mod:`maxload.task_limits`).  Each value keeps where it came from, so the
summary of a run says which bound is the URDF's and which the task's.

Neither the paper's problem (Eq. 25–33) nor the direct NLP imposes them: the
boundary states are checked on loading (:mod:`maxload.boundary`), and an answer
is checked along its whole motion by :func:`limit_violations` (reported in its
verification, :mod:`maxload.verification`); the indirect method can also treat
them as a penalty in its cost (:mod:`maxload.indirect.limits`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from maxload.errors import InvalidValueError, UnknownNameError
from maxload.model.robot import Robot

#: Where a limit came from.
URDF, TASK, NONE = "urdf", "task", "none"
#: A motion leaves a limit when it passes it by more than this [rad or m, rad/s or m/s].
LIMIT_SLACK = 1e-9


@dataclass(frozen=True)
class JointLimits:
    """Position and speed limits of the arm joints, with their sources.

    Attributes
    ----------
    joints : tuple of str
        The arm joints, in ``q_nr`` order.
    lower, upper : (m,) arrays [rad or m]
        Position range; −inf / +inf where the joint has none.
    velocity : (m,) array [rad/s or m/s]
        Largest speed |v|; +inf where the joint has none.
    position_sources, velocity_sources : tuple of str
        Per joint, ``"urdf"``, ``"task"`` or ``"none"``.
    """

    joints: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    position_sources: tuple[str, ...]
    velocity_sources: tuple[str, ...]

    @classmethod
    def of_robot(cls, robot: Robot) -> JointLimits:
        """The URDF's limits of the arm joints of ``robot``."""
        model = robot.model
        lo = np.array(model.lowerPositionLimit[robot.arm_q], dtype=float)
        up = np.array(model.upperPositionLimit[robot.arm_q], dtype=float)
        speed = np.array(model.velocityLimit[robot.arm_v], dtype=float)
        ranged = np.isfinite(lo) & np.isfinite(up) & (lo < up)
        timed = np.isfinite(speed) & (speed > 0)
        return cls(
            joints=tuple(robot.arm_joints),
            lower=np.where(ranged, lo, -np.inf),
            upper=np.where(ranged, up, np.inf),
            velocity=np.where(timed, speed, np.inf),
            position_sources=tuple(URDF if r else NONE for r in ranged),
            velocity_sources=tuple(URDF if t else NONE for t in timed),
        )

    def with_task_values(
        self,
        lower: Mapping[str, float] | None = None,
        upper: Mapping[str, float] | None = None,
        velocity: Mapping[str, float] | None = None,
    ) -> JointLimits:
        """These limits with some joints' values replaced (source ``"task"``).

        Raises
        ------
        UnknownNameError
            A joint that is not an arm joint.
        InvalidValueError
            A non-finite value, a range with lower ≥ upper, or a speed ≤ 0.
        """
        lo, up, speed = self.lower.copy(), self.upper.copy(), self.velocity.copy()
        psrc, vsrc = list(self.position_sources), list(self.velocity_sources)
        for table, target, sources in (
            (lower, lo, psrc),
            (upper, up, psrc),
            (velocity, speed, vsrc),
        ):
            for name, value in (table or {}).items():
                if name not in self.joints:
                    raise UnknownNameError("joint", name, self.joints)
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise InvalidValueError(name, value, "a finite number")
                if not np.isfinite(value):
                    raise InvalidValueError(name, value, "a finite number")
                i = self.joints.index(name)
                target[i] = float(value)
                sources[i] = TASK
        for i, name in enumerate(self.joints):
            if psrc[i] == TASK and not lo[i] < up[i]:
                raise InvalidValueError(
                    name, [float(lo[i]), float(up[i])], "a range with lower < upper [rad or m]"
                )
            if vsrc[i] == TASK and not speed[i] > 0:
                raise InvalidValueError(name, float(speed[i]), "a speed > 0 [rad/s or m/s]")
        return replace(
            self,
            lower=lo,
            upper=up,
            velocity=speed,
            position_sources=tuple(psrc),
            velocity_sources=tuple(vsrc),
        )

    def describe(self) -> dict:
        """JSON-friendly: per joint its range and speed limit (None: none) and their sources."""

        def num(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            name: {
                "lower": num(self.lower[i]),
                "upper": num(self.upper[i]),
                "position_source": self.position_sources[i],
                "velocity": num(self.velocity[i]),
                "velocity_source": self.velocity_sources[i],
            }
            for i, name in enumerate(self.joints)
        }


@dataclass(frozen=True)
class LimitViolation:
    """The worst excursion of one joint beyond one of its limits along a motion.

    Attributes
    ----------
    joint : str
    quantity : str
        ``"position"`` or ``"velocity"``.
    amount : float [rad or m, rad/s or m/s]
        How far beyond the limit the joint went (> 0).
    time : float [s]
        When (the first time of the worst excursion on the grid).
    value : float [rad or m, rad/s or m/s]
        The joint's position or velocity then.
    limit : float
        The bound it passed (lower or upper position, or ±speed limit).
    source : str
        Where that limit came from (``"urdf"`` or ``"task"``).
    """

    joint: str
    quantity: str
    amount: float
    time: float
    value: float
    limit: float
    source: str

    def to_dict(self) -> dict:
        return {
            "joint": self.joint,
            "quantity": self.quantity,
            "amount": float(self.amount),
            "time": float(self.time),
            "value": float(self.value),
            "limit": float(self.limit),
            "source": self.source,
        }

    def describe(self) -> str:
        """One line: joint, quantity, value, limit (and its source), excess, time."""
        return (
            f"{self.joint} {self.quantity} {self.value:.4g} beyond its {self.source} limit "
            f"{self.limit:.4g} by {self.amount:.3g} at t = {self.time:.3g} s"
        )


def limit_violations(
    limits: JointLimits, t: np.ndarray, q: np.ndarray, v: np.ndarray
) -> list[LimitViolation]:
    """The worst violation of each joint's position and of its speed limit along a motion.

    Parameters
    ----------
    limits
        The arm's limits.
    t : (N,) [s]
        Times of the samples.
    q, v : (m, N) [rad or m, rad/s or m/s]
        The arm's positions and velocities at ``t``.

    Returns
    -------
    list of LimitViolation
        At most one per joint and quantity (the largest excursion), in joint
        order, position before velocity; empty when the motion stays within
        every limit (to :data:`LIMIT_SLACK`).
    """
    t = np.asarray(t, dtype=float)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    v = np.atleast_2d(np.asarray(v, dtype=float))
    out: list[LimitViolation] = []
    with np.errstate(invalid="ignore"):
        below = limits.lower[:, None] - q
        above = q - limits.upper[:, None]
        fast = np.abs(v) - limits.velocity[:, None]
    for i, name in enumerate(limits.joints):
        over = np.maximum(below[i], above[i])
        k = int(np.argmax(over))
        if over[k] > LIMIT_SLACK:
            bound = limits.lower[i] if below[i, k] >= above[i, k] else limits.upper[i]
            out.append(
                LimitViolation(
                    name,
                    "position",
                    float(over[k]),
                    float(t[k]),
                    float(q[i, k]),
                    float(bound),
                    limits.position_sources[i],
                )
            )
        k = int(np.argmax(fast[i]))
        if fast[i, k] > LIMIT_SLACK:
            out.append(
                LimitViolation(
                    name,
                    "velocity",
                    float(fast[i, k]),
                    float(t[k]),
                    float(v[i, k]),
                    float(np.copysign(limits.velocity[i], v[i, k])),
                    limits.velocity_sources[i],
                )
            )
    return out


__all__ = [
    "LIMIT_SLACK",
    "JointLimits",
    "LimitViolation",
    "limit_violations",
]
