"""One trajectory type: what every solution of the package offers.

A TPBVP solution (:class:`~maxload.indirect.bvp.TPBVPResult`), a direct
solution (:class:`~maxload.direct.solve.DirectResult`) and a solution read back
from a result directory are all :class:`Trajectory` objects, so plots,
playback, verification and result files ask for the same fields whatever
produced them, instead of guessing the kind of solution from attribute names.

Like toppra's trajectories, a trajectory is callable: ``traj(t)`` is the arm
state x = [q, v] at any time in [0, ``traj.duration``].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import Enum
from typing import ClassVar

import numpy as np

from maxload._checks import TIME_MATCH, same_time


class Trajectory(ABC):
    """A motion of the arm along the prescribed base motion, with its torques.

    Subclasses are dataclasses holding at least these fields (arrays on the
    trajectory's own time grid ``t``):

    Attributes
    ----------
    kind : str
        ``"indirect"`` (Pontryagin TPBVP) or ``"direct"`` (collocation NLP).
    payload : float [kg]
    final_time : float [s]
    t : (N,) [s]
    q, v : (m, N) [rad or m, rad/s or m/s]
        Arm joint positions and velocities.
    u : (m, N) [N·m or N]
        Arm torques.
    upper, lower : (m, N) [N·m or N]
        Torque bounds U±(v) along t (Eq. 24).
    base_force : (n_base, N) [N or N·m]
        What the base drive supplies along the motion.
    base_upper, base_lower : (n_base, N) or None
        The base drive's bounds, when the task gives them.
    """

    kind: ClassVar[str] = ""

    # the fields every subclass provides (declared here for type checkers only)
    payload: float
    final_time: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    base_upper: np.ndarray | None
    base_lower: np.ndarray | None

    @property
    def duration(self) -> float:
        """The final time t_f [s]."""
        return float(self.final_time)

    @property
    def m(self) -> int:
        """Number of arm joints."""
        return int(np.shape(self.q)[0])

    @abstractmethod
    def state(self, t: float | np.ndarray) -> np.ndarray:
        """Arm state x = [q, v] at times t, (2m,) or (2m, N)."""

    @abstractmethod
    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """Arm torques at times t, (m,) or (m, N) [N·m or N]."""

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """The arm state x = [q, v] at times t (see :meth:`state`)."""
        return self.state(t)


def short_repr(traj: Trajectory, fields: tuple[str, ...]) -> str:
    """``Name(field=value, ..., t=(N,), q=(m, N), v=..., u=...)``: a result's headline.

    Floats to 6 significant digits, enums by name and value, and the trajectory's
    arrays by their shapes only (a solution's full repr runs to tens of thousands
    of characters).
    """
    parts = []
    for name in fields:
        value = getattr(traj, name)
        if isinstance(value, Enum):
            text = f"{value.name}({value.value})"
        elif isinstance(value, float):
            text = f"{value:.6g}"
        else:
            text = repr(value)
        parts.append(f"{name}={text}")
    parts.extend(f"{name}={np.shape(getattr(traj, name))}" for name in ("t", "q", "v", "u"))
    return f"{type(traj).__name__}({', '.join(parts)})"


__all__ = ["TIME_MATCH", "Trajectory", "same_time", "short_repr"]
