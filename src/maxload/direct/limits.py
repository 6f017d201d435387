"""Joint position and velocity limits as bounds of the direct NLP's state variables.

The arm's limits are the URDF's ``<limit lower upper velocity>`` or the task's
``[limits]`` overrides (:func:`maxload.task.limit_settings`, with their sources),
checked on the boundary states when a task is loaded (:mod:`maxload.boundary`).  The
direct transcription also imposes them along the motion: ``lower ≤ q_j ≤ upper`` at
every collocation point j, and ``|v_j| ≤ v_max`` where a velocity limit is given.

The speed–torque line (Eq. 24) does not make a velocity limit at the no-load speed
ω_s = K₁ / K₂ redundant: beyond ω_s it still admits the braking torques
[−K₁ − K₂ v, K₁ − K₂ v] < 0, so gravity and the other joints can drive a joint past it
(measured on ``ur5-track-gravity`` without the bounds: 6.3 rad/s against limits of
3.15–3.2 rad/s, which are also its motors' ω_s).  ``StateBounds.bounded`` also lists
the joints whose limit is below ω_s.

The bounds are on by default where the arm has limits; the task's ``[direct]`` table
turns them off (``position_limits = false``, ``velocity_limits = false``).  They hold
at the collocation points; between them the cubic state interpolant may overshoot a
bound by O(h²) where the motion touches it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from maxload.task import limit_settings

if TYPE_CHECKING:
    from maxload.task import Task

#: A URDF velocity limit counts as tighter than the no-load speed below this fraction of it [1].
TIGHTER_FRACTION = 1.0 - 1e-6
#: A state within this of its limit counts as on it [rad or m, rad/s or m/s].
ACTIVE_TOLERANCE = 1e-6


@dataclass
class StateBounds:
    """The state bounds a transcription imposes on the arm (±inf where none).

    Attributes
    ----------
    position : (lower (m,), upper (m,)) [rad or m]
    velocity : (lower (m,), upper (m,)) [rad/s or m/s]
    joints : tuple of str
        The arm joints, in order.
    position_enabled, velocity_enabled : bool
        What the task (or the caller) asked for.
    """

    position: tuple[np.ndarray, np.ndarray]
    velocity: tuple[np.ndarray, np.ndarray]
    joints: tuple[str, ...] = ()
    position_enabled: bool = True
    velocity_enabled: bool = True
    bounded: dict[str, list[str]] = field(default_factory=dict)

    def active(self, q: np.ndarray, v: np.ndarray) -> list[dict]:
        """The limits a motion touches (within :data:`ACTIVE_TOLERANCE`).

        Parameters
        ----------
        q, v : (m, P) [rad or m, rad/s or m/s]

        Returns
        -------
        list of dict
            One per joint, kind and side touched: ``joint``, ``kind`` ("position" or
            "velocity"), ``side`` ("lower" or "upper"), ``bound`` [rad, rad/s, m, m/s],
            ``points`` (how many collocation points are on it).
        """
        out = []
        for kind, x, (lo, up) in (("position", q, self.position), ("velocity", v, self.velocity)):
            for side, bound, on in (
                ("lower", lo, x <= lo[:, None] + ACTIVE_TOLERANCE),
                ("upper", up, x >= up[:, None] - ACTIVE_TOLERANCE),
            ):
                for i in np.flatnonzero(np.isfinite(bound) & np.any(on, axis=1)):
                    out.append(
                        {
                            "joint": self.joints[i],
                            "kind": kind,
                            "side": side,
                            "bound": float(bound[i]),
                            "points": int(np.sum(on[i])),
                        }
                    )
        return out

    def describe(self) -> dict:
        """JSON-friendly: what is enabled and which joints are bounded."""
        return {
            "position_limits": self.position_enabled,
            "velocity_limits": self.velocity_enabled,
            "bounded": {k: list(v) for k, v in self.bounded.items()},
        }


def joint_limit_bounds(task: Task, enabled: bool | None = None) -> StateBounds:
    """The URDF limits of the task's arm as NLP state bounds (see the module docstring).

    Parameters
    ----------
    task
        The task; its ``direct`` settings say which limits are on.
    enabled
        Override both settings (True: on where the robot has limits; False: off).

    Returns
    -------
    StateBounds
    """
    robot = task.robot
    m = robot.n_arm
    settings = task.direct
    limits = limit_settings(task).limits
    use_q = settings.position_limits if enabled is None else bool(enabled)
    use_v = settings.velocity_limits if enabled is None else bool(enabled)
    inf = np.full(m, np.inf)
    q_lo, q_up, v_lo, v_up = -inf, inf.copy(), -inf, inf.copy()
    bounded: dict[str, list[str]] = {"position": [], "velocity": []}
    joints = tuple(robot.arm_joints)
    if use_q:
        lo, up = np.asarray(limits.lower, dtype=float), np.asarray(limits.upper, dtype=float)
        has = np.isfinite(lo) & np.isfinite(up) & (lo < up)
        q_lo = np.where(has, lo, -np.inf)
        q_up = np.where(has, up, np.inf)
        bounded["position"] = [joints[i] for i in np.flatnonzero(has)]
    if use_v:
        speed = np.asarray(limits.velocity, dtype=float)
        has = np.isfinite(speed) & (speed > 0)
        tighter = has & (speed < TIGHTER_FRACTION * task.actuators.no_load_speed)
        bounded["velocity_below_no_load_speed"] = [joints[i] for i in np.flatnonzero(tighter)]
        v_lo = np.where(has, -speed, -np.inf)
        v_up = np.where(has, speed, np.inf)
        bounded["velocity"] = [joints[i] for i in np.flatnonzero(has)]
    return StateBounds((q_lo, q_up), (v_lo, v_up), joints, use_q, use_v, bounded)


__all__ = ["ACTIVE_TOLERANCE", "TIGHTER_FRACTION", "StateBounds", "joint_limit_bounds"]
