"""The maximum-payload search (paper §4.2, Fig. 1), robust to solver failures.

The Fig. 1 algorithm (:class:`~maxload.search.bracket.Fig1Bracket`): start at
m_p,min; while the TPBVP at the current payload is feasible, keep it as the
best and grow the payload by the jump Δ; after a failure go back to the best
and halve the jump; stop when the jump is below the accuracy e.  Each probe is
warm-started from the last feasible solution and evaluated by
:func:`~maxload.search.probe.evaluate_probe` (outcomes:
:data:`~maxload.search.outcomes.OUTCOME_MEANINGS`).

Robust search (the default)
---------------------------
A solver failure is not proof that a payload is infeasible.  A failed probe is
checked for a proof of infeasibility (:mod:`maxload.search.proofs`) and, unless
proved, retried (:data:`RETRY_STRATEGIES`, :mod:`maxload.search.probe`).
Retries are spent where a failure could end the search: on the first probe, on
probes less than 2e above the best payload (the last jumps), on the
confirmation of the bracket's upper end (at most 2e above the best), and in
the resumed search.  A stale failure tried again from a new best more than 2e
below it gets only the direct guess: when it fails again the loop bisects
between the two, and the payload is confirmed later from a closer best (on the
real arms a step the retries did not bridge in minutes is bridged by two
warm-started steps half its size: BENCHMARKS.md).  Once the direct limit is known, a
probe above its proof bound is infeasible by proof without solving, and a probe
above the direct NLP's own maximum (below the bound) gets the warm start alone, with
no retries: its failure only bounds the bracket where the certificate does not look.  A failure
farther up is tried once more from the direct guess
(:func:`~maxload.search.probe.direct_guess`) and otherwise halves the jump, as
in Fig. 1; when it ends up bounding the bracket it is confirmed from the best
solution, with retries, before it counts.  The jump grows: it doubles after
every feasible probe and halves after every failure
(:class:`~maxload.search.bracket.Fig1Bracket` with ``regrow``), so a limit far
above m_p,min takes a number of probes logarithmic in it.  ``robust=False`` is
Fig. 1 as printed: the first solver failure counts.

Certification (the default, as ``maxload solve``)
-------------------------------------------------
``certify=True`` runs the direct method after the search (``direct_starts`` = k
guesses: its limit is the best of k local optima of the direct NLP, not an upper
bound on the true maximum); when that limit
exceeds the indirect result by more than :data:`CERTIFY_GAP`, or by more than
the accuracy e, the indirect search resumes upward from the direct solution
(bisection between the two, each probe also tried from a guess built from the
direct solution), and the result reports both figures, the gap left and its cause.
The certified search brackets from the direct limit (``bracketing="auto"``, see
:func:`~maxload.search.bracket.resolve_bracketing` and
:func:`~maxload.search.direct_start.direct_bracket`).

Before searching, the task is checked at m_p,min (once:
:func:`~maxload.search.proofs.static_shortfalls`); when even that is infeasible,
:func:`~maxload.search.proofs.diagnose` says which actuator runs out, when, and
by how much (needed vs available torque).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from maxload._checks import ACCURACY_MIN_KG, check_search_steps
from maxload.direct.optima import check_starts
from maxload.errors import InvalidValueError
from maxload.search.bracket import (
    BRACKETINGS,
    Evaluation,
    Fig1Bracket,
    grid_step,
    resolve_bracketing,
)
from maxload.search.certify import CERTIFY_GAP, certify_search
from maxload.search.direct_start import GRID_TOLERANCE, default_direct_starts, direct_bracket
from maxload.search.min_time import min_time
from maxload.search.outcomes import (
    BASE_OVER,
    FEASIBLE,
    INFEASIBLE,
    NOT_CONVERGED,
    UNPROVEN,
    VERIFICATION_FAILED,
    Diagnosis,
    MinTimeResult,
    Outcome,
    PayloadResult,
    Probe,
    SearchStatus,
)
from maxload.search.probe import (
    BASE_BOUND_TOLERANCE,
    DIRECT_GUESS,
    R_DESCENT,
    RETRY_STRATEGIES,
    check_solution,
    evaluate_probe,
    retry_budget,
)
from maxload.search.proofs import (
    DIRECT_NODES,
    DIRECT_PROOF_MARGIN,
    DirectLimit,
    base_bound_ratio,
    diagnose,
    infeasibility_proof,
    static_proof,
    static_shortfalls,
)
from maxload.search.resume import mesh_matches, solution_from_mesh
from maxload.task import Task

log = logging.getLogger(__name__)

#: Probes closer than this many accuracies e above the best get the retries [1].
NEAR_JUMPS = 2.0
#: Decimals of a payload in the keys of replayed probes.
REPLAY_DECIMALS = 12


class _Prober:
    """The feasibility oracle of :func:`max_payload`: one probe at a payload.

    Warm-starts from the bracket's best solution, spends retries where a failure
    could end the search, replays probes of a resumed search, and records every
    probe on the bracket.
    """

    def __init__(
        self,
        task: Task,
        bracket: Fig1Bracket,
        direct: DirectLimit | None,
        strategies: tuple[str, ...],
        robust: bool,
        history: Sequence[Probe] | None,
        best_mesh: Mapping[str, Any] | None = None,
    ) -> None:
        self.task = task
        self.best_mesh = best_mesh
        self.bracket = bracket
        self.direct = direct
        self.strategies = strategies
        self.robust = robust
        self.done = {(round(p.value, REPLAY_DECIMALS), p.warm_start): p for p in (history or [])}

    def recompute_best(self) -> None:
        """The best's solution after a replay.

        Rebuilt from the checkpoint's mesh of it when there is one (and it still
        passes the feasibility test), else solved cold, else from the direct guess.
        """
        b = self.bracket
        if mesh_matches(self.best_mesh, b.best):
            sol = solution_from_mesh(self.task, self.best_mesh)
            outcome, _msg, ver, _ratio = check_solution(self.task, b.best, sol, None)
            if outcome == FEASIBLE:
                b.solution, b.verification = sol, ver
                return
            log.info("the checkpoint's best solution no longer passes (%s): solving", outcome)
        p, b.solution, b.verification = evaluate_probe(self.task, b.best, None)
        if not p.feasible and self.direct is not None:  # a direct-bracketing best, far from cold
            _p, b.solution, b.verification = evaluate_probe(
                self.task, b.best, None, direct=self.direct, first="direct guess"
            )

    def _proof_probe(self, mp: float) -> Probe:
        """A probe above the direct bound: infeasible by proof, not solved."""
        t1 = time.perf_counter()
        proof = infeasibility_proof(self.task, mp, self.direct)
        p = Probe(
            value=float(mp),
            feasible=False,
            outcome=INFEASIBLE if proof else NOT_CONVERGED,
            final_error=math.nan,
            nodes=0,
            iterations=0,
            time=time.perf_counter() - t1,
            message=proof or "not solved",
            warm_start=self.bracket.best,
            proof=proof,
        )
        log.info("probe m_p = %.4g kg: %s without solving", mp, p.outcome)
        return p

    def _beyond_bound(self, mp: float) -> bool:
        """Whether ``mp`` [kg] is above the direct limit's proof bound (the robust search)."""
        d = self.direct
        return self.robust and d is not None and d.result is not None and mp > d.bound

    def _above_direct(self, mp: float, resumed: bool) -> bool:
        """Whether ``mp`` [kg] is above the direct NLP's own maximum, outside certification.

        Such a probe gets no retries: its failure only bounds the bracket above the
        limit the certificate compares with (UR5: the retries of one probe 0.06 kg above
        it took 140 s, half the search, and failed).
        """
        d = self.direct
        return not resumed and d is not None and d.result is not None and mp > d.payload

    def evaluate(
        self,
        mp: float,
        *,
        resumed: bool = False,
        confirm: bool = False,
        first: str = "warm start",
        scout: bool = False,
    ) -> Evaluation:
        """Probe, solution and verification at ``mp`` [kg] (not yet recorded).

        ``resumed``: certification's resumed search; ``confirm``: a failure tried
        again from the best solution; ``first``: ``"warm start"``, ``"direct guess"``
        or ``"proof"`` (not solved); ``scout``: direct bracketing's way down, no
        retries but the refinement of a verification failure and the R descent (a
        failure is confirmed later).
        """
        b = self.bracket
        key = (round(mp, REPLAY_DECIMALS), None if b.best is None else float(b.best))
        if key in self.done and not resumed:
            return self.done[key], None, None
        if first == "proof" or self._beyond_bound(mp):
            return self._proof_probe(mp), None, None
        if b.best is not None and b.solution is None:
            self.recompute_best()  # after a replay
        gap = math.inf if b.best is None else mp - b.best
        near = (
            gap < NEAR_JUMPS * b.accuracy - GRID_TOLERANCE
            # a confirmation at most 2e above the best is the last word on the bracket's
            # upper end (Fig. 1 leaves brackets up to 2e wide); one farther up is a stale
            # failure tried from a new best, and when it fails again the loop bisects
            # between the two, whose probes warm-start closer to it
            or (confirm and gap <= NEAR_JUMPS * b.accuracy + GRID_TOLERANCE)
            or resumed
        )
        above = self._above_direct(mp, resumed)
        single = scout or above
        if single:  # a verification failure refined (evaluate_probe's single), and on the
            # way down a failure's R descent: the direct guess's one alternative there
            kept = ("fine mesh",) if above else ("fine mesh", R_DESCENT)
            retries: tuple[str, ...] = tuple(r for r in self.strategies if r in kept)
        elif near:
            retries = self.strategies
        else:  # farther up: only the direct guess before it counts as not converged
            retries = tuple(r for r in self.strategies if r == DIRECT_GUESS)
        p, sol, ver = evaluate_probe(
            self.task,
            mp,
            b.solution,
            retries=retries,
            direct=self.direct,
            direct_first=resumed,
            prove=self.robust,
            first=first,
            single=single,
            budget=retry_budget([q.time for q in b.history if q.feasible]),
        )
        log.info("probe m_p = %.4g kg: %s (%.2f s)", mp, p.outcome, p.time)
        return p, sol, ver

    def __call__(self, mp: float, confirm: bool = False) -> Evaluation:
        """The oracle of :meth:`Fig1Bracket.run`."""
        return self.evaluate(mp, confirm=confirm)

    def at(self, mp: float, **kwargs) -> bool:
        """Probe ``mp`` [kg] (options of :meth:`evaluate`), record it; whether it was feasible."""
        return self.bracket.record(*self.evaluate(mp, **kwargs))


def max_payload(
    task: Task,
    *,
    payload_min: float | None = None,
    step: float | None = None,
    accuracy: float | None = None,
    payload_max: float | None = None,
    callback: Callable[[Probe, tuple[float, float]], None] | None = None,
    history: list[Probe] | None = None,
    robust: bool = True,
    certify: bool = True,
    retries: Sequence[str] = RETRY_STRATEGIES,
    bracketing: str = "auto",
    best_mesh: Mapping[str, Any] | None = None,
    on_best: Callable[[Any], None] | None = None,
    direct_starts: int | None = None,
) -> PayloadResult:
    """The Fig. 1 search for the maximum payload, robust to solver failures, certified.

    The defaults are those of ``maxload solve``: the robust search bracketed from the
    direct limit (``bracketing="auto"``, :func:`resolve_bracketing`), then
    certification against the direct method.

    Parameters
    ----------
    task
        The task; its ``[search]`` table gives the defaults below.
    payload_min, step, accuracy, payload_max : float [kg]
        m_p,min, first jump, accuracy e, and a ceiling.
    callback
        Called after every probe with the probe and the current bracket
        (used by the CLI's progress bar and checkpoints).
    history
        Probes already made (for resuming): replayed without solving, except
        that the solution of the best feasible one is recomputed.
    robust
        Retry failed probes (``retries``) and prove infeasibility before a
        failure counts (module docstring).  False: the plain Fig. 1 rule, where
        the first solver failure counts.
    certify
        After the search, compare with the direct method; when its limit is more
        than :data:`CERTIFY_GAP` (or the accuracy e) above, resume the search upward
        from the direct solution and report the gap and its likely cause.  False: the
        uncertified search (``maxload solve --no-certify``; ``--plain`` implies it).
    retries
        The retry strategies, in order (default :data:`RETRY_STRATEGIES`).
    bracketing
        ``"auto"`` (default): ``"direct"`` for the robust, certified search, else
        ``"fig1"`` (:func:`resolve_bracketing`).  ``"fig1"``: the paper's search
        from m_p,min.  ``"direct"``
        (robust only; fewer probes when the two methods agree): the direct
        method's maximum D first; the payload probed first is the largest point
        of Fig. 1's final grid (m_p,min + k h, h the smallest jump ≥ e that Fig. 1
        reaches) at or below D (and below the proof bound), from
        a guess built from the direct solution at that payload; when it is
        feasible, the next grid point is above the bound, so it is infeasible by
        proof and is not solved, and the bracket is the one Fig. 1 finds
        whenever the two methods agree.  When that first probe fails, grid points
        2, 4, 8, ... steps lower are probed (see
        :func:`~maxload.search.direct_start.direct_bracket`) and Fig. 1 continues
        from the first feasible one with a growing jump, or runs from m_p,min
        when none is.
    best_mesh
        With ``history``: the mesh of the best feasible solution of the
        interrupted search (:func:`maxload.results.checkpoint.read_best_mesh`);
        that solution is rebuilt from it (:mod:`maxload.search.resume`) so the
        resumed search warm-starts as the uninterrupted one.  None: the best is
        solved again cold.
    on_best
        Called with the new best solution after every feasible probe that
        solved (before ``callback``; the CLI's checkpoint writes its mesh).
    direct_starts
        k of the direct method's cold multistart (proofs, direct guesses from the best
        optimum, certification; 1: its quintic guess alone).  None (default):
        :func:`~maxload.search.direct_start.default_direct_starts`, 32 when the task
        bounds its base drive inside the PMP, else 1.  The result records k
        (:attr:`PayloadResult.direct_starts`, cold and warm starts) and the spread of
        the local optima.

    Returns
    -------
    PayloadResult
        Its ``bracket`` (feasible, failed) is narrower than 2e, and its upper end
        is proved infeasible or failed when warm-started from the feasible end's
        solution.
    """
    s = task.search
    mp_min = s.payload_min if payload_min is None else float(payload_min)
    jump = s.step if step is None else float(step)
    e = s.accuracy if accuracy is None else float(accuracy)
    mp_max = s.payload_max if payload_max is None else float(payload_max)
    check_search_steps(jump, e, "step", "accuracy", ACCURACY_MIN_KG)
    bracketing = resolve_bracketing(bracketing, robust, certify)
    if bracketing == "direct" and not robust:
        raise InvalidValueError("bracketing", bracketing, '"fig1" with robust=False')
    strategies = tuple(retries) if robust else ()
    rule = "robust" if robust else "plain"
    k = default_direct_starts(task) if direct_starts is None else direct_starts
    k = check_starts(k, 1, "direct_starts")
    direct = DirectLimit(task, starts=k) if (robust or certify) else None
    t0 = time.perf_counter()
    listener = callback
    if on_best is not None:

        def listener(probe: Probe, br: tuple[float, float]) -> None:
            if probe.feasible and bracket.solution is not None and bracket.best == probe.value:
                on_best(bracket.solution)
            if callback is not None:
                callback(probe, br)

    bracket = Fig1Bracket(mp_min, jump, e, mp_max, regrow=robust, listener=listener)
    prober = _Prober(task, bracket, direct, strategies, robust, history, best_mesh)

    def direct_fields() -> dict:
        if direct is None or direct.result is None:
            return {}
        return {
            "direct_payload": direct.payload,
            "direct": direct.result,
            "direct_starts": direct.starts,
            "direct_spread": direct.spread,
        }

    shortfalls = static_shortfalls(task, mp_min)  # the one static check of the search
    hinted = False
    if bracketing == "direct" and not shortfalls:
        hinted = direct_bracket(direct, mp_min, jump, e, mp_max, prober)
    if hinted:
        bracket.start_on_grid()
        bracket.run(prober, from_start=False)
    elif shortfalls or bracket.run(prober).best is None:
        probes = bracket.history
        at_min = [p for p in probes if p.value == mp_min and not shortfalls]
        why = f"at m_p,min: {at_min[-1].outcome} ({at_min[-1].message})" if at_min else None
        diag = diagnose(task, mp_min, shortfalls=shortfalls, failure=why)
        return PayloadResult(
            success=False,
            status=SearchStatus.NONE_FEASIBLE,
            message=diag.message,
            payload=float("nan"),
            solution=None,
            verification=None,
            bracket=(float("nan"), mp_min),
            history=probes,
            diagnosis=diag,
            time=time.perf_counter() - t0,
            task_name=task.name,
            bracket_proved=bool(probes and probes[-1].outcome == INFEASIBLE) or bool(shortfalls),
            rule=rule,
            **direct_fields(),
        )
    status = SearchStatus.CEILING if bracket.at_ceiling else SearchStatus.FOUND
    if bracket.solution is None:  # replayed history: recompute the best solution
        prober.recompute_best()
    cert: dict = {}
    if certify and status == SearchStatus.FOUND:
        cert = certify_search(direct, bracket, prober)
    best, f = bracket.bracket
    if status == SearchStatus.FOUND:
        msg = f"maximum payload {best:.4g} kg (bracket width {f - best:.3g} kg" + (
            ", upper end proved infeasible)" if bracket.bracket_proved else ")"
        )
        if bracket.bracket_proved and cert.get("gap_cause") == "joint limits":
            msg = msg[:-1] + " within the joint limits the direct NLP keeps)"
        if f - best > e + GRID_TOLERANCE:
            msg += (
                f"; wider than the accuracy {e:g} kg: Fig. 1 stops when its jump falls "
                f"below e (its smallest jump ≥ e is {grid_step(jump, e):g} kg)"
            )
    else:
        msg = f"payload_max {mp_max:g} kg reached and still feasible"
    if cert.get("gap_message"):
        msg += "; " + cert["gap_message"]
    return PayloadResult(
        success=True,
        status=status,
        message=msg,
        payload=float(best),
        solution=bracket.solution,
        verification=bracket.verification,
        bracket=(float(best), float(f)),
        history=bracket.history,
        time=time.perf_counter() - t0,
        task_name=task.name,
        bracket_proved=bracket.bracket_proved,
        rule=rule,
        **{**direct_fields(), **cert},
    )


# The names of the search, importable from here as before the split into modules.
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
    "RETRY_STRATEGIES",
    "UNPROVEN",
    "VERIFICATION_FAILED",
    "Diagnosis",
    "DirectLimit",
    "MinTimeResult",
    "Outcome",
    "PayloadResult",
    "Probe",
    "SearchStatus",
    "base_bound_ratio",
    "diagnose",
    "evaluate_probe",
    "infeasibility_proof",
    "max_payload",
    "min_time",
    "resolve_bracketing",
    "static_proof",
    "static_shortfalls",
]
