"""Joint limits as a penalty in the indirect method's cost (``[limits] indirect = "penalty"``).

The paper's problem (Eq. 25–33) knows the actuators' torque lines but not the
joints' position and speed limits.  With ``indirect = "penalty"`` the running
cost L of Eq. 26 gains a smooth one-sided barrier per joint,

    P(q, v) = w Σᵢ [ s⁺ᵢ(q)³ + s⁻ᵢ(q)³ + sᵛᵢ(v)³ ],
    s⁺ᵢ = max(0, qᵢ − (q̄ᵢ − δᵢ)) / δᵢ,   s⁻ᵢ = max(0, (q̲ᵢ + δᵢ) − qᵢ) / δᵢ,
    sᵛᵢ = max(0, |vᵢ| − (v̄ᵢ − δᵛᵢ)) / δᵛᵢ,

with δᵢ = margin · (q̄ᵢ − q̲ᵢ) and δᵛᵢ = margin · v̄ᵢ: zero until a joint comes
within the margin of a limit, w [cost units per second] on the limit, growing
as the cube beyond it.  The task's ``penalty_weight`` k [1] sets w relative to
the cost of the motors at their stall torques, w = k · ½ Σᵢ Rᵢᵢ K₁,ᵢ²
(:func:`task_penalty`; ½ Σᵢ Rᵢᵢ when no torque is bounded), so the same k means
the same trade-off whatever the weights' scale (on the single link k = 0.1 holds
the peak speed 2.6 % under a limit the free motion passes by 18 %).  It is twice
continuously differentiable and finite everywhere (a guess outside the limits is
pulled back, not refused).  Through H = L + ψᵀf its gradient enters the costate equations (Eq. 30):

    ψ̇₁ = … − ∂P/∂q,    ψ̇₂ = … − ∂P/∂v,

the term :class:`~maxload.indirect.pmp.PMPProblem` adds when it is given a
:class:`LimitPenalty`.  P is separable per joint and in q and v, so its Hessian
is diagonal: :meth:`LimitPenalty.hessian` returns the two diagonals.  The
solution's reported cost (Eq. 26's J) does not include P; the direct method
does not see it.  Joints without a limit (no URDF range, no speed limit) get no term.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from maxload.task import limit_settings

if TYPE_CHECKING:
    from maxload.task import Task


@dataclass(frozen=True)
class LimitPenalty:
    """The smooth joint-limit barrier P(q, v) of the module docstring.

    Parameters
    ----------
    lower, upper : (m,) [rad or m]
        Position limits (±inf: none).
    velocity : (m,) [rad/s or m/s]
        Speed limits (inf: none).
    weight : float
        w, the penalty rate on a limit [cost units per second], > 0.
    margin : float
        Where the barrier starts inside each limit, as a fraction of the range
        or of the speed limit [1], in (0, 0.5].
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    weight: float
    margin: float

    def _parts(self, q: np.ndarray, v: np.ndarray):
        """Per joint: (s⁺ − s⁻-signed) scaled excesses and their 1/δ, for q and v."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        shape = (-1,) + (1,) * (q.ndim - 1)
        lo, up, vmax = (np.reshape(a, shape) for a in (self.lower, self.upper, self.velocity))
        ranged = np.isfinite(lo) & np.isfinite(up)
        width = np.where(ranged, self.margin * np.where(ranged, up - lo, 1.0), 1.0)
        s_up = np.where(ranged, np.maximum(0.0, q - (up - width)) / width, 0.0)
        s_lo = np.where(ranged, np.maximum(0.0, (lo + width) - q) / width, 0.0)
        timed = np.isfinite(vmax)
        vwidth = np.where(timed, self.margin * np.where(timed, vmax, 1.0), 1.0)
        s_v = np.where(timed, np.maximum(0.0, np.abs(v) - (vmax - vwidth)) / vwidth, 0.0)
        return s_up, s_lo, 1.0 / width, s_v, np.sign(v), 1.0 / vwidth

    def cost(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """P at each node: q, v (m,) or (m, N) → scalar or (N,) [cost units per second]."""
        s_up, s_lo, _, s_v, _, _ = self._parts(q, v)
        return self.weight * np.sum(s_up**3 + s_lo**3 + s_v**3, axis=0)

    def gradient(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∂P/∂q and ∂P/∂v, each shaped like q and v."""
        s_up, s_lo, inv, s_v, sign, vinv = self._parts(q, v)
        w3 = 3.0 * self.weight
        return w3 * (s_up**2 - s_lo**2) * inv, w3 * s_v**2 * sign * vinv

    def hessian(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The diagonals of ∂²P/∂q² and ∂²P/∂v² (the mixed block is zero), shaped like q, v."""
        s_up, s_lo, inv, s_v, _, vinv = self._parts(q, v)
        w6 = 6.0 * self.weight
        return w6 * (s_up + s_lo) * inv**2, w6 * s_v * vinv**2


def stall_cost_rate(task: Task) -> float:
    """½ Σᵢ Rᵢᵢ K₁,ᵢ² [cost units per second]: L of Eq. 26 with every motor at stall torque.

    Joints with no finite stall torque count with K₁ = 1; ½ Σᵢ Rᵢᵢ when none has one.
    """
    r = np.diag(np.asarray(task.R, dtype=float))
    k1 = np.asarray(task.actuators.k1, dtype=float)
    k1 = np.where(np.isfinite(k1) & (k1 > 0), k1, 1.0)
    return float(0.5 * np.sum(r * k1**2))


def task_penalty(task: Task) -> LimitPenalty | None:
    """The task's joint-limit penalty, or None unless ``[limits] indirect = "penalty"``.

    Its weight is the task's ``penalty_weight`` times :func:`stall_cost_rate`.
    """
    settings = limit_settings(task)
    if settings.mode != "penalty":
        return None
    lim = settings.limits
    weight = settings.weight * stall_cost_rate(task)
    return LimitPenalty(lim.lower, lim.upper, lim.velocity, weight, settings.margin)


__all__ = ["LimitPenalty", "stall_cost_rate", "task_penalty"]
