"""The direct method: the maximum-payload problem as one nonlinear program (IPOPT).

:mod:`~maxload.direct.nlp` transcribes the task by trapezoidal or
Hermite–Simpson collocation and solves it through CasADi;
:mod:`~maxload.direct.warm_start` turns a direct solution into a TPBVP guess.
"""

from maxload.direct.nlp import (
    DEFAULT_NODES,
    DIRECT_TOLERANCE,
    HESSIANS,
    METHODS,
    DirectResult,
    DirectTranscription,
    max_payload_direct,
)
from maxload.direct.warm_start import guess_from_direct

__all__ = [
    "DEFAULT_NODES",
    "DIRECT_TOLERANCE",
    "HESSIANS",
    "METHODS",
    "DirectResult",
    "DirectTranscription",
    "guess_from_direct",
    "max_payload_direct",
]
