"""The direct method: the maximum-payload problem as one nonlinear program (IPOPT).

:mod:`~maxload.direct.transcription` transcribes the task by trapezoidal or
Hermite–Simpson collocation (variables, constraints, derivatives);
:mod:`~maxload.direct.solve` solves it with IPOPT through CasADi
(:func:`~maxload.direct.solve.max_payload_direct`, :class:`~maxload.direct.solve.DirectResult`);
:mod:`~maxload.direct.nlp` re-exports both under the former module name;
:mod:`~maxload.direct.warm_start` turns a direct solution into a TPBVP guess;
:mod:`~maxload.direct.min_cost` minimises Eq. 26 at a fixed payload
(:func:`~maxload.direct.min_cost.solve_min_cost`; on a mesh that resolves the TPBVP's
fastest mode, :func:`~maxload.direct.min_cost.solve_min_cost_guess`) and estimates the
costates from the multipliers; :mod:`~maxload.direct.multistart` solves the
maximum-payload NLP from k guesses (``max_payload_direct(task, starts=k)``, the record in
:mod:`~maxload.direct.optima`).
"""

from maxload.direct.min_cost import MinCostResult, solve_min_cost, solve_min_cost_guess
from maxload.direct.multistart import multistart_direct
from maxload.direct.optima import LocalOptimum, MultistartRecord, direct_claim
from maxload.direct.solve import DIRECT_TOLERANCE, HESSIANS, DirectResult, max_payload_direct
from maxload.direct.transcription import DEFAULT_NODES, METHODS, OBJECTIVES, DirectTranscription
from maxload.direct.warm_start import guess_from_direct

__all__ = [
    "DEFAULT_NODES",
    "DIRECT_TOLERANCE",
    "HESSIANS",
    "METHODS",
    "OBJECTIVES",
    "DirectResult",
    "DirectTranscription",
    "LocalOptimum",
    "MinCostResult",
    "MultistartRecord",
    "direct_claim",
    "guess_from_direct",
    "max_payload_direct",
    "multistart_direct",
    "solve_min_cost",
    "solve_min_cost_guess",
]
