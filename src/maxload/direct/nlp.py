"""The direct method under its former module name.

Re-exports :mod:`~maxload.direct.transcription` (the NLP) and
:mod:`~maxload.direct.solve` (IPOPT, :class:`~maxload.direct.solve.DirectResult`).
"""

from maxload.direct.solve import (  # noqa: F401  (the private helpers' former home too)
    _IPOPT_STATUS,
    DIRECT_TOLERANCE,
    HESSIANS,
    DirectResult,
    _casadi_functions,
    _package,
    _piecewise,
    max_payload_direct,
)
from maxload.direct.transcription import DEFAULT_NODES, FD_STEP, METHODS, DirectTranscription

__all__ = [
    "DEFAULT_NODES",
    "DIRECT_TOLERANCE",
    "FD_STEP",
    "HESSIANS",
    "METHODS",
    "DirectResult",
    "DirectTranscription",
    "max_payload_direct",
]
