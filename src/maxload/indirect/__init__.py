"""The indirect method: Pontryagin's necessary conditions as a TPBVP (Eq. 25–33).

:mod:`~maxload.indirect.pmp` builds the state–costate ODE of a task at a
payload (:func:`~maxload.indirect.pmp.build_problem`);
:mod:`~maxload.indirect.bvp` solves it with scipy's ``solve_bvp``
(:func:`~maxload.indirect.bvp.solve_tpbvp`), one mesh at a time through
:mod:`~maxload.indirect.mesh`; :mod:`~maxload.indirect.status` holds the
statuses of a solve and their messages.  Near the payload limit
:mod:`~maxload.indirect.multiarc` solves the same TPBVP arc by arc
(:func:`~maxload.indirect.multiarc.solve_multiarc`) on a switching structure
(:mod:`~maxload.indirect.switching`).
"""

from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.multiarc import solve_multiarc
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.indirect.status import TPBVPStatus
from maxload.indirect.switching import SwitchingStructure, switching_structure

__all__ = [
    "PMPProblem",
    "SwitchingStructure",
    "TPBVPResult",
    "TPBVPStatus",
    "build_problem",
    "solve_multiarc",
    "solve_tpbvp",
    "switching_structure",
]
