"""The statuses of a TPBVP solve and their messages, in one table.

Values 0–3 are scipy ``solve_bvp``'s own (its messages word for word); 4–6 are
added by :mod:`maxload.indirect.bvp` and :mod:`maxload.indirect.mesh`, 7 by
:mod:`maxload.indirect.multiarc`.  A status is
an ``IntEnum``, so it compares equal to (and serialises as) its integer.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem


class TPBVPStatus(IntEnum):
    """How a TPBVP solve ended; ``status.message`` is its message (``format`` fields filled
    by :meth:`describe`)."""

    CONVERGED = 0
    MAX_NODES = 1
    SINGULAR_JACOBIAN = 2
    BC_TOLERANCE_NOT_MET = 3
    FINAL_ERROR_TOO_LARGE = 4
    TIME_LIMIT = 5
    DIVERGING = 6
    WRONG_STRUCTURE = 7

    @property
    def message(self) -> str:
        """The message template of this status (see :data:`MESSAGES`)."""
        return MESSAGES[self]

    def describe(self, **values: object) -> str:
        """The message with its ``format`` fields filled from ``values``."""
        return MESSAGES[self].format(**values)


#: Message (template) of each status; 0–3 are scipy solve_bvp's termination messages.
MESSAGES: dict[TPBVPStatus, str] = {
    TPBVPStatus.CONVERGED: "The algorithm converged to the desired accuracy.",
    TPBVPStatus.MAX_NODES: "The maximum number of mesh nodes is exceeded.",
    TPBVPStatus.SINGULAR_JACOBIAN: (
        "A singular Jacobian encountered when solving the collocation system."
    ),
    TPBVPStatus.BC_TOLERANCE_NOT_MET: (
        "The solver was unable to satisfy boundary conditions tolerance on iteration 10."
    ),
    TPBVPStatus.FINAL_ERROR_TOO_LARGE: "Eq. 33 error {final_error:.3g} > epsilon",
    TPBVPStatus.TIME_LIMIT: "The wall-time limit of the solve_bvp call was exceeded.",
    TPBVPStatus.DIVERGING: (
        "Diverging: the largest relative residual grew from {before:.3g} to {after:.3g} "
        "on {nodes} nodes."
    ),
    TPBVPStatus.WRONG_STRUCTURE: (
        "The multi-arc switching structure does not hold at the solution: {detail}."
    ),
}


def final_state_error(problem: PMPProblem, yb: np.ndarray, Wp, Wv) -> float:
    """Eq. 33: ½‖q(t_f) − q_f‖²_Wp + ½‖v(t_f) − v_f‖²_Wv (a converged solve's acceptance)."""
    m = problem.m
    dq = yb[:m] - problem.xf[:m]
    dv = yb[m : 2 * m] - problem.xf[m:]
    Wp = np.diag(np.broadcast_to(np.asarray(Wp, float), (m,))) if np.ndim(Wp) < 2 else Wp
    Wv = np.diag(np.broadcast_to(np.asarray(Wv, float), (m,))) if np.ndim(Wv) < 2 else Wv
    return float(0.5 * dq @ Wp @ dq + 0.5 * dv @ Wv @ dv)


__all__ = ["MESSAGES", "TPBVPStatus", "final_state_error"]
