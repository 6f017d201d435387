"""The indirect method: Pontryagin's necessary conditions as a TPBVP (Eq. 25–33).

:mod:`~maxload.indirect.pmp` builds the state–costate ODE of a task at a
payload (:func:`~maxload.indirect.pmp.build_problem`);
:mod:`~maxload.indirect.bvp` solves it with scipy's ``solve_bvp``
(:func:`~maxload.indirect.bvp.solve_tpbvp`), one mesh at a time through
:mod:`~maxload.indirect.mesh`; :mod:`~maxload.indirect.status` holds the
statuses of a solve and their messages.
"""

from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.indirect.status import TPBVPStatus

__all__ = ["PMPProblem", "TPBVPResult", "TPBVPStatus", "build_problem", "solve_tpbvp"]
