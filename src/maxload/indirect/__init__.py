"""The indirect method: Pontryagin's necessary conditions as a TPBVP (Eq. 25–33).

:mod:`~maxload.indirect.pmp` builds the state–costate ODE of a task at a
payload (:func:`~maxload.indirect.pmp.build_problem`);
:mod:`~maxload.indirect.bvp` solves it with scipy's ``solve_bvp``
(:func:`~maxload.indirect.bvp.solve_tpbvp`).
"""

from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.pmp import PMPProblem, build_problem

__all__ = ["PMPProblem", "TPBVPResult", "build_problem", "solve_tpbvp"]
