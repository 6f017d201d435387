"""Actuator bounds: the speed–torque line of a permanent-magnet DC motor (Eq. 24, 51).

The bounds of a task come from its ``[actuators]`` table or, joint by joint,
from the URDF's ``<limit effort velocity>`` (:func:`bounds_from_table`).

``U⁺ = K₁ − K₂ q̇`` and ``U⁻ = −K₁ − K₂ q̇`` with ``K₁`` the stall torques and
``K₂ = diag(τ_s / ω_s)`` (stall torque over no-load speed).  A constant
(speed-independent) bound is the special case ``K₂ = 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from maxload._checks import TableReader, float_vector
from maxload.errors import InvalidValueError, TaskError


@dataclass(frozen=True)
class DCMotorBounds:
    """Speed-dependent torque bounds of ``n`` DC motors (Eq. 24).

    Parameters
    ----------
    k1 : (n,) array [N·m or N]
        Stall torques (force for a prismatic joint), > 0.
    k2 : (n,) array [N·m·s/rad or N·s/m]
        Slopes of the speed–torque lines, ≥ 0 (the diagonal of ``K₂``).
    """

    k1: np.ndarray
    k2: np.ndarray

    def __post_init__(self) -> None:
        k1 = float_vector("k1", self.k1)
        k2 = float_vector("k2", self.k2, k1.size)
        if np.any(k1 <= 0):
            raise InvalidValueError("k1", self.k1, "stall torques > 0 [N·m]")
        if np.any(k2 < 0):
            raise InvalidValueError("k2", self.k2, "slopes ≥ 0 [N·m·s/rad]")
        object.__setattr__(self, "k1", k1)
        object.__setattr__(self, "k2", k2)

    @classmethod
    def from_stall(
        cls, stall_torque: Sequence[float], no_load_speed: Sequence[float]
    ) -> DCMotorBounds:
        """Bounds from stall torques τ_s [N·m] and no-load speeds ω_s [rad/s]."""
        ts = float_vector("stall_torque", stall_torque)
        ws = float_vector("no_load_speed", no_load_speed, ts.size)
        if np.any(ts <= 0):
            raise InvalidValueError("stall_torque", stall_torque, "stall torques > 0 [N·m]")
        if np.any(ws <= 0):
            raise InvalidValueError("no_load_speed", no_load_speed, "speeds > 0 [rad/s]")
        return cls(ts, ts / ws)

    @classmethod
    def constant(cls, bound: Sequence[float]) -> DCMotorBounds:
        """Speed-independent symmetric bounds ``|u| ≤ bound`` [N·m]."""
        b = float_vector("bound", bound)
        if np.any(b <= 0):
            raise InvalidValueError("bound", bound, "bounds > 0 [N·m]")
        return cls(b, np.zeros_like(b))

    @property
    def n(self) -> int:
        """Number of actuators."""
        return int(self.k1.size)

    @property
    def no_load_speed(self) -> np.ndarray:
        """No-load speeds ω_s = k1 / k2 [rad/s] (inf where k2 = 0)."""
        with np.errstate(divide="ignore"):
            return np.where(self.k2 > 0, self.k1 / np.where(self.k2 > 0, self.k2, 1.0), np.inf)

    def _velocity(self, v: np.ndarray, name: str = "v") -> np.ndarray:
        """``v`` as a float array of shape (n,) or (n, N); InvalidValueError otherwise."""
        expected = f"an array of shape ({self.n},) or ({self.n}, N)"
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise InvalidValueError(name, v, expected) from None
        if arr.ndim == 0 or arr.shape[0] != self.n:
            raise InvalidValueError(name, f"an array of shape {arr.shape}", expected)
        return arr

    def upper(self, v: np.ndarray) -> np.ndarray:
        """U⁺(v) = K₁ − K₂ v; ``v`` is (n,) or (n, N) [rad/s]; same shape out [N·m]."""
        v = self._velocity(v)
        k1 = self.k1.reshape((-1,) + (1,) * (v.ndim - 1))
        k2 = self.k2.reshape((-1,) + (1,) * (v.ndim - 1))
        return k1 - k2 * v

    def lower(self, v: np.ndarray) -> np.ndarray:
        """U⁻(v) = −K₁ − K₂ v; ``v`` is (n,) or (n, N) [rad/s]; same shape out [N·m]."""
        v = self._velocity(v)
        k1 = self.k1.reshape((-1,) + (1,) * (v.ndim - 1))
        k2 = self.k2.reshape((-1,) + (1,) * (v.ndim - 1))
        return -k1 - k2 * v

    def violation(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Relative bound violation max(u − U⁺, U⁻ − u, 0) / K₁, same shape as ``u`` [1]."""
        u = self._velocity(u, "u")
        v = self._velocity(v)
        try:
            if u.ndim != v.ndim:
                raise ValueError
            np.broadcast_shapes(u.shape, v.shape)
        except ValueError:
            raise InvalidValueError(
                "v", f"an array of shape {v.shape}", f"the shape of u, {u.shape}"
            ) from None
        k1 = self.k1.reshape((-1,) + (1,) * (u.ndim - 1))
        over = np.maximum(u - self.upper(v), self.lower(v) - u)
        return np.maximum(over, 0.0) / k1

    def to_dict(self) -> dict[str, list[float]]:
        """JSON-friendly form."""
        return {"k1": self.k1.tolist(), "k2": self.k2.tolist()}


# ---------------------------------------------------------------- from a task
#: Where a joint's bounds came from (reported in the task's description).
SOURCE_TASK = "task"
SOURCE_URDF = "urdf"
SOURCE_OVERRIDE = "task (per joint)"

_ALL_FORMS = ("k1", "k2", "stall_torque", "no_load_speed", "bound")


def _whole_table(at: TableReader, n: int, big: float) -> DCMotorBounds | None:
    if at.has("k1"):
        return DCMotorBounds(
            at.vector("k1", n, minimum=0.0, strict=True, max_abs=big),
            at.vector("k2", n, minimum=0.0, max_abs=big),
        )
    if at.has("stall_torque"):
        return DCMotorBounds.from_stall(
            at.vector("stall_torque", n, minimum=0.0, strict=True, max_abs=big),
            at.vector("no_load_speed", n, minimum=0.0, strict=True, max_abs=big),
        )
    if at.has("bound"):
        return DCMotorBounds.constant(at.vector("bound", n, minimum=0.0, strict=True, max_abs=big))
    return None


def _one_joint(jt: TableReader, big: float) -> tuple[float, float]:
    """(k1, k2) of one joint's override table."""
    jt.check_unknown(set(_ALL_FORMS))
    b = _whole_table(jt, 1, big)
    if b is None:
        raise jt.err(
            "stall_torque", "missing: give k1 and k2, stall_torque and no_load_speed, or bound"
        )
    return float(b.k1[0]), float(b.k2[0])


def bounds_from_table(
    at: TableReader | None,
    joints: tuple[str, ...],
    effort: np.ndarray,
    velocity: np.ndarray,
    big: float,
) -> tuple[DCMotorBounds, tuple[str, ...]]:
    """Actuator bounds of a task's ``[actuators]`` (or ``[base_actuators]``) table.

    The table gives the whole set (``k1``/``k2``, ``stall_torque``/``no_load_speed``
    or a constant ``bound``, one entry per joint), or nothing but per-joint tables
    (``[actuators.joint2] stall_torque = 30, no_load_speed = 3``) over the URDF's
    defaults; a missing table means the URDF for every joint.  The URDF default of
    a joint is the DC-motor line through its ``<limit effort velocity>``: stall
    torque = effort [N·m or N], no-load speed = velocity [rad/s or m/s] (Eq. 24).

    Parameters
    ----------
    at
        The table, or None when the task has none.
    joints
        The joints, in order.
    effort, velocity : (n,)
        The URDF's effort and velocity limits of those joints (0: not given).
    big
        Largest admissible constant.

    Returns
    -------
    bounds : DCMotorBounds
    sources : tuple of str
        Per joint, where its bound came from: ``"task"``, ``"urdf"`` or
        ``"task (per joint)"``.

    Raises
    ------
    TaskError
        A malformed table, an unknown joint, or a joint with neither a task
        value nor a URDF effort and velocity limit.
    """
    n = len(joints)
    if at is not None:
        whole = _whole_table(at, n, big)
        if whole is not None:
            at.check_unknown(set(_ALL_FORMS))
            return whole, (SOURCE_TASK,) * n
        at.check_unknown(set(joints))
    k1 = np.zeros(n)
    k2 = np.zeros(n)
    sources = []
    for i, name in enumerate(joints):
        jt = at.table_of(name) if at is not None else None
        if jt is not None:
            k1[i], k2[i] = _one_joint(jt, big)
            sources.append(SOURCE_OVERRIDE)
            continue
        if not (effort[i] > 0 and velocity[i] > 0):
            where = at if at is not None else None
            msg = (
                f"joint {name!r} has no bound: give the table's k1/k2, stall_torque/"
                "no_load_speed or bound, or a per-joint table; its URDF <limit> gives effort "
                f"{effort[i]:g} and velocity {velocity[i]:g}, so no DC-motor line follows"
            )
            if where is None:
                raise TaskError("actuators", msg)
            raise where.err(name, msg)
        k1[i], k2[i] = effort[i], effort[i] / velocity[i]
        sources.append(SOURCE_URDF)
    return DCMotorBounds(k1, k2), tuple(sources)
