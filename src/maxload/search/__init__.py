"""The searches of §4.2 and §5.3: maximum payload (Fig. 1) and minimum time.

:mod:`~maxload.search.outcomes` (probe outcomes, statuses, result types),
:mod:`~maxload.search.proofs` (proofs of infeasibility, diagnosis),
:mod:`~maxload.search.probe` (one probe and its retries),
:mod:`~maxload.search.bracket` (Fig. 1 as a bracket-state object),
:mod:`~maxload.search.payload` (the maximum-payload search and its certification),
:mod:`~maxload.search.min_time` (the minimum-time search).
"""

from maxload.search.bracket import Fig1Bracket, grid_step
from maxload.search.min_time import min_time
from maxload.search.outcomes import (
    BASE_OVER,
    FEASIBLE,
    INFEASIBLE,
    NOT_CONVERGED,
    OUTCOME_MEANINGS,
    STATUS_MESSAGES,
    UNPROVEN,
    VERIFICATION_FAILED,
    Diagnosis,
    MinTimeResult,
    Outcome,
    PayloadResult,
    Probe,
    SearchStatus,
)
from maxload.search.payload import BRACKETINGS, CERTIFY_GAP, max_payload
from maxload.search.probe import BASE_BOUND_TOLERANCE, RETRY_STRATEGIES, evaluate_probe
from maxload.search.proofs import (
    DIRECT_NODES,
    DIRECT_PROOF_MARGIN,
    DirectLimit,
    base_bound_ratio,
    diagnose,
    infeasibility_proof,
    static_shortfalls,
)

__all__ = [
    "BASE_BOUND_TOLERANCE",
    "BASE_OVER",
    "BRACKETINGS",
    "CERTIFY_GAP",
    "DIRECT_NODES",
    "DIRECT_PROOF_MARGIN",
    "FEASIBLE",
    "INFEASIBLE",
    "NOT_CONVERGED",
    "OUTCOME_MEANINGS",
    "RETRY_STRATEGIES",
    "STATUS_MESSAGES",
    "UNPROVEN",
    "VERIFICATION_FAILED",
    "Diagnosis",
    "DirectLimit",
    "Fig1Bracket",
    "MinTimeResult",
    "Outcome",
    "PayloadResult",
    "Probe",
    "SearchStatus",
    "base_bound_ratio",
    "diagnose",
    "evaluate_probe",
    "grid_step",
    "infeasibility_proof",
    "max_payload",
    "min_time",
    "static_shortfalls",
]
