"""What a search reports: probe outcomes, search statuses and the result types.

A *probe* is one payload (or final time) tried by a search; its
:class:`Outcome` says what the feasibility test found there.  A search ends
with a :class:`SearchStatus`.  Both are enums whose values are what the result
files store (the outcome's text, the status's integer), so files written
before these enums existed read back unchanged; their meanings are in one
table each (:data:`OUTCOME_MEANINGS`, :data:`STATUS_MESSAGES`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from maxload.errors import InvalidValueError

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.indirect.bvp import TPBVPResult
    from maxload.verification import Verification


class Outcome(enum.StrEnum):
    """The outcome of one probe; its value is the text stored in result files.

    A ``str`` enum (``enum.StrEnum``, a ``str`` and an ``Enum``):
    ``probe.outcome == "feasible"`` holds, and ``str()``, f-strings and JSON give
    the value.
    """

    FEASIBLE = "feasible"
    NOT_CONVERGED = "not converged"
    VERIFICATION_FAILED = "verification failed"
    BASE_OVER = "base drive over its bound"
    INFEASIBLE = "infeasible"

    @property
    def meaning(self) -> str:
        """What the outcome says about the robot (:data:`OUTCOME_MEANINGS`)."""
        return OUTCOME_MEANINGS[self]

    @property
    def proves_nothing(self) -> bool:
        """A solver failure: says nothing about the robot (:data:`UNPROVEN`)."""
        return self in UNPROVEN


#: What each outcome means: the one table of them.
OUTCOME_MEANINGS: dict[Outcome, str] = {
    Outcome.FEASIBLE: (
        "the TPBVP converged (solve_bvp success, Eq. 33 within ε), the replay verified it, "
        "and the base drive stays within its bound"
    ),
    Outcome.NOT_CONVERGED: (
        "the TPBVP did not converge, after any retries: proves nothing about the robot"
    ),
    Outcome.VERIFICATION_FAILED: (
        "the TPBVP converged but the open-loop replay rejected the solution, after any "
        "retries: proves nothing about the robot"
    ),
    Outcome.BASE_OVER: (
        "converged and verified, but the motion needs more than the base drive can give: a "
        "property of that motion (the TPBVP only checks the base drive), not a proof"
    ),
    Outcome.INFEASIBLE: (
        "proved: an actuator cannot hold a boundary configuration at rest, or the payload "
        "exceeds the best local optimum of the direct NLP found by more than its proof margin"
    ),
}

FEASIBLE = Outcome.FEASIBLE
NOT_CONVERGED = Outcome.NOT_CONVERGED
VERIFICATION_FAILED = Outcome.VERIFICATION_FAILED
BASE_OVER = Outcome.BASE_OVER
INFEASIBLE = Outcome.INFEASIBLE
#: Outcomes that prove nothing about the robot (retried by the robust search).
UNPROVEN = (NOT_CONVERGED, VERIFICATION_FAILED)


class SearchStatus(enum.IntEnum):
    """How a search ended; its value is the integer stored in result files.

    :func:`~maxload.search.payload.max_payload` returns ``FOUND``, ``NONE_FEASIBLE``
    or ``CEILING``; :func:`~maxload.search.min_time.min_time` returns ``FOUND`` or
    ``NONE_FEASIBLE``.  ``INTERRUPTED`` is never returned by a search: the result
    files record it for a search stopped before its end.
    """

    FOUND = 0
    NONE_FEASIBLE = 1
    CEILING = 2
    INTERRUPTED = 3

    @property
    def message(self) -> str:
        """What the status means (:data:`STATUS_MESSAGES`)."""
        return STATUS_MESSAGES[self]


#: What each status means: the one table of them.
STATUS_MESSAGES: dict[SearchStatus, str] = {
    SearchStatus.FOUND: "bracket found: the largest feasible value and a failure above it",
    SearchStatus.NONE_FEASIBLE: "nothing is feasible: the first probe failed",
    SearchStatus.CEILING: "the ceiling (payload_max) was reached and is still feasible",
    SearchStatus.INTERRUPTED: "interrupted before the end of the search (result files only)",
}


def _shape(x: object) -> str:
    """A short description of a value for a repr: arrays by shape."""
    if isinstance(x, np.ndarray):
        return f"array{x.shape}"
    return repr(x)


@dataclass(repr=False)
class Probe:
    """One payload (or final time) tried by a search.

    Attributes
    ----------
    value : float
        Payload [kg] (or final time [s] for :func:`~maxload.search.min_time.min_time`).
    feasible : bool
    outcome : Outcome
        One of the five outcomes (:data:`OUTCOME_MEANINGS`); a string in a
        result file becomes the enum.
    final_error : float
        Eq. 33 error of the TPBVP solution.
    cost : float
        Eq. 26's J of the TPBVP solution [cost units] (NaN when not solved).
    nodes, iterations : int
    time : float [s]
        Wall time of the probe (solves, retries and checks).
    verification : dict or None
    base_bound_ratio : float or None
        Largest |base force| / available force along the motion.
    message : str
    warm_start : float or None
        Payload [kg] (or final time [s]) of the solution the probe was warm-started from.
    attempts : list of dict
        Every solve of the probe, the first warm (or cold) start and each retry:
        ``strategy``, ``status`` (the outcome of that attempt), ``nodes``, ``time``
        [s], ``solve_bvp_calls``, ``message``; a ``"direct guess"`` also its NLP's
        ``guess_nodes``, ``"payload steps"`` its ``payloads`` [kg].
    proof : str
        Why an ``"infeasible"`` probe is infeasible (empty otherwise).
    """

    value: float
    feasible: bool
    outcome: Outcome
    final_error: float
    nodes: int
    iterations: int
    time: float
    verification: dict | None = None
    base_bound_ratio: float | None = None
    message: str = ""
    warm_start: float | None = None
    attempts: list[dict] = field(default_factory=list)
    proof: str = ""
    cost: float = math.nan

    def __post_init__(self) -> None:
        if not isinstance(self.outcome, Outcome):
            try:
                self.outcome = Outcome(self.outcome)
            except ValueError:
                raise InvalidValueError(
                    "outcome", self.outcome, f"one of {[o.value for o in Outcome]}"
                ) from None

    @property
    def retries(self) -> int:
        """Attempts after the first one."""
        return max(0, len(self.attempts) - 1)

    def to_dict(self) -> dict:
        """The fields as a dict (the outcome as its text)."""
        d = dict(self.__dict__)
        d["outcome"] = self.outcome.value
        return d

    def __repr__(self) -> str:
        return (
            f"Probe(value={self.value:.6g}, outcome={self.outcome.value!r}, "
            f"final_error={self.final_error:.3g}, nodes={self.nodes}, "
            f"attempts={len(self.attempts)}, time={self.time:.3g})"
        )


@dataclass(repr=False)
class Diagnosis:
    """Why a task is infeasible: the actuator that runs out, when, and by how much.

    Attributes
    ----------
    feasible_static : bool
        Every actuator can hold the boundary configurations at rest.
    shortfalls : list of dict
        One entry per actuator that runs out: ``joint``, ``time`` [s],
        ``needed`` and ``available`` [N·m or N], ``source`` ("static" or
        "dynamic").
    message : str
    """

    feasible_static: bool
    shortfalls: list[dict]
    message: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    def __repr__(self) -> str:
        joints = sorted({s["joint"] for s in self.shortfalls})
        return (
            f"Diagnosis(feasible_static={self.feasible_static}, "
            f"shortfalls={len(self.shortfalls)} {joints})"
        )


def _solution_repr(sol: object) -> str:
    if sol is None:
        return "None"
    t = getattr(sol, "t", None)
    return f"{type(sol).__name__}(nodes={getattr(sol, 'nodes', '?')}, t={_shape(t)})"


@dataclass(repr=False)
class PayloadResult:
    """Result of :func:`~maxload.search.payload.max_payload`.

    Attributes
    ----------
    success : bool
        A feasible payload was found.
    status : SearchStatus
        ``FOUND`` (0): bracket found; ``NONE_FEASIBLE`` (1): no feasible payload
        (see ``diagnosis``); ``CEILING`` (2): stopped at ``payload_max``, still feasible.
    message : str
    payload : float [kg]
        The largest feasible payload (nan when none).
    solution : TPBVPResult or None
        Its TPBVP solution.
    verification : Verification or None
    bracket : (float, float) [kg]
        Largest feasible and smallest failed payload above it.
    history : list of Probe
    diagnosis : Diagnosis or None
        Set when no payload is feasible.
    time : float [s]
    task_name : str
    bracket_proved : bool
        The upper end of the bracket is proved infeasible (outcome ``"infeasible"``).
    direct_payload : float or None [kg]
        The best local optimum of the direct NLP found (``certify=True``, or when the
        robust search needed it for a proof): the best of :attr:`direct_starts`, not an
        upper bound on the true maximum.
    direct : DirectResult or None
        Its solution.
    direct_starts : int or None
        k: the direct NLP's starts (cold multistart and warm starts) behind
        ``direct_payload``.
    direct_spread : float or None [kg]
        Largest minus smallest of their converged local optima (None with fewer than two).
    gap : float or None [kg]
        ``direct_payload − payload`` after certification.
    gap_relative : float or None [1]
        ``gap / payload``.
    gap_cause : str or None
        ``None`` when certified (gap ≤ :data:`~maxload.search.payload.CERTIFY_GAP`), else
        ``"base drive"`` (the probes above the bracket converged and failed only the
        base-drive check), ``"solver"`` (they did not converge or verify despite the
        retries), ``"mixed"``, or ``"direct method failed"``.
    gap_message : str
        The same in words.
    certified : bool or None
        None without ``certify``; else whether the gap is within ``CERTIFY_GAP``.
    rule : str
        ``"robust"`` (retries and proofs, the default) or ``"plain"`` (Fig. 1 as
        printed: the first solver failure counts).
    """

    success: bool
    status: SearchStatus
    message: str
    payload: float
    solution: TPBVPResult | None
    verification: Verification | None
    bracket: tuple[float, float]
    history: list[Probe] = field(default_factory=list)
    diagnosis: Diagnosis | None = None
    time: float = 0.0
    task_name: str = ""
    bracket_proved: bool = False
    direct_payload: float | None = None
    direct: DirectResult | None = None
    direct_starts: int | None = None
    direct_spread: float | None = None
    gap: float | None = None
    gap_relative: float | None = None
    gap_cause: str | None = None
    gap_message: str = ""
    certified: bool | None = None
    rule: str = "robust"

    def __post_init__(self) -> None:
        self.status = SearchStatus(self.status)

    @property
    def probes(self) -> int:
        """Number of probes."""
        return len(self.history)

    @property
    def retries(self) -> int:
        """Retry attempts over all probes."""
        return sum(p.retries for p in self.history)

    def __repr__(self) -> str:
        lo, hi = self.bracket
        return (
            f"PayloadResult(payload={self.payload:.6g} kg, bracket=({lo:.6g}, {hi:.6g}), "
            f"status={self.status.name}, success={self.success}, probes={self.probes}, "
            f"certified={self.certified}, rule={self.rule!r}, task={self.task_name!r}, "
            f"solution={_solution_repr(self.solution)})"
        )


@dataclass(repr=False)
class MinTimeResult:
    """Result of :func:`~maxload.search.min_time.min_time`.

    Attributes
    ----------
    success : bool
        A feasible final time was found.
    status : SearchStatus
        ``FOUND`` (0): bracket found; ``NONE_FEASIBLE`` (1): infeasible at t_f,max.
    message : str
    final_time : float [s]
        The smallest feasible final time (nan when none).
    payload : float [kg]
    solution : TPBVPResult or None
    verification : Verification or None
    bracket : (float, float) [s]
        Smallest feasible and largest failed final time below it.
    history : list of Probe
    time : float [s]
    """

    success: bool
    status: SearchStatus
    message: str
    final_time: float
    payload: float
    solution: TPBVPResult | None
    verification: Verification | None
    bracket: tuple[float, float]
    history: list[Probe] = field(default_factory=list)
    time: float = 0.0

    def __post_init__(self) -> None:
        self.status = SearchStatus(self.status)

    def __repr__(self) -> str:
        hi, lo = self.bracket
        return (
            f"MinTimeResult(final_time={self.final_time:.6g} s, bracket=({hi:.6g}, {lo:.6g}), "
            f"payload={self.payload:.6g} kg, status={self.status.name}, "
            f"success={self.success}, probes={len(self.history)}, "
            f"solution={_solution_repr(self.solution)})"
        )
