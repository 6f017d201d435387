"""The ``[limits]`` table of a task: joint position and speed limits, and how the indirect
method treats them.

::

    [limits]
    indirect = "check"            # or "penalty"
    upper = { joint1 = 1.2 }      # [rad or m]: replaces the URDF's value of that joint
    lower = { joint1 = -0.5 }
    velocity = { joint2 = 2.0 }   # [rad/s or m/s]
    penalty_weight = 0.1          # the penalty on a limit, per the motors' stall cost [1]
    penalty_margin = 0.05         # where it starts, as a fraction of range and speed [1]

Every joint keeps its URDF limits unless the table replaces them
(:class:`~maxload.model.joint_limits.JointLimits` keeps each value's source).
``indirect = "check"`` (the default) leaves the paper's problem as it is and reports
the worst excursion of each joint along the answer in its verification;
``"penalty"`` adds the smooth barrier of :mod:`maxload.indirect.limits` to the
cost L of Eq. 26 of the indirect method (the direct NLP does not see it).
"""

from __future__ import annotations

from dataclasses import dataclass

from maxload._checks import TableReader
from maxload.errors import MaxloadError, TaskError
from maxload.model.joint_limits import JointLimits
from maxload.model.robot import Robot

#: How the indirect method treats the joint limits.
LIMIT_MODES = ("check", "penalty")
#: Default penalty weight: the penalty rate on a limit as a fraction of the cost rate of
#: every motor at its stall torque (:func:`maxload.indirect.limits.stall_cost_rate`) [1].
PENALTY_WEIGHT = 0.1
#: Default start of the penalty inside each limit, as a fraction of range and speed [1].
PENALTY_MARGIN = 0.05
#: Largest penalty weight [1].
MAX_PENALTY_WEIGHT = 1e12


@dataclass(frozen=True)
class LimitSettings:
    """The joint limits of a task and how the indirect method treats them.

    Attributes
    ----------
    limits : JointLimits
    mode : str
        ``"check"`` or ``"penalty"`` (:data:`LIMIT_MODES`).
    weight : float
        Penalty weight [1]: the penalty rate on a limit as a fraction of the cost
        rate of the motors at their stall torques (:mod:`maxload.indirect.limits`).
    margin : float
        The penalty starts this fraction of the range (of the speed limit) inside
        each limit [1], in (0, 0.5].
    """

    limits: JointLimits
    mode: str = "check"
    weight: float = PENALTY_WEIGHT
    margin: float = PENALTY_MARGIN

    @classmethod
    def of_robot(cls, robot: Robot) -> LimitSettings:
        """The URDF's limits, checked only."""
        return cls(JointLimits.of_robot(robot))

    def describe(self) -> dict:
        out: dict = {"indirect": self.mode, "joints": self.limits.describe()}
        if self.mode == "penalty":
            out.update(penalty_weight=self.weight, penalty_margin=self.margin)
        return out


def read_limits(lt: TableReader | None, robot: Robot) -> LimitSettings:
    """The limit settings of a ``[limits]`` table (None: the URDF's, checked only).

    Raises
    ------
    TaskError
        An unknown key or mode, a joint that is not an arm joint, a bad value.
    """
    if lt is None:
        return LimitSettings.of_robot(robot)
    lt.check_unknown({"indirect", "lower", "upper", "velocity", "penalty_weight", "penalty_margin"})
    mode = lt.string("indirect", "check")
    if mode not in LIMIT_MODES:
        raise lt.err("indirect", f"expected one of {list(LIMIT_MODES)}, got {mode!r}")
    weight = lt.number("penalty_weight", PENALTY_WEIGHT, minimum=0.0, strict=True)
    if weight > MAX_PENALTY_WEIGHT:
        raise lt.err("penalty_weight", f"expected a number ≤ {MAX_PENALTY_WEIGHT:g}")
    margin = lt.number("penalty_margin", PENALTY_MARGIN, minimum=0.0, strict=True, maximum=0.5)
    tables = {}
    for key in ("lower", "upper", "velocity"):
        sub = lt.table_of(key)
        tables[key] = None if sub is None else sub.table
    limits = JointLimits.of_robot(robot)
    try:
        limits = limits.with_task_values(**tables)
    except MaxloadError as exc:
        key = next((k for k, t in tables.items() if t and _named(exc) in t), "upper")
        raise TaskError(f"limits.{key}", str(exc), lt.source) from None
    if (
        mode == "penalty"
        and all(s == "none" for s in limits.position_sources)
        and all(s == "none" for s in limits.velocity_sources)
    ):
        raise lt.err("indirect", "'penalty' but no arm joint has a position or speed limit")
    return LimitSettings(limits, mode, weight, margin)


def _named(exc: MaxloadError) -> str | None:
    """The joint an error of :meth:`JointLimits.with_task_values` is about."""
    return getattr(exc, "field", None) or getattr(exc, "name", None)


__all__ = ["LIMIT_MODES", "PENALTY_MARGIN", "PENALTY_WEIGHT", "LimitSettings", "read_limits"]
