"""One probe of a search: solve, verify, check the base drive, retry, prove.

A probe is *feasible* when the TPBVP converges (solve_bvp success and Eq. 33
≤ ε), the solution passes :func:`maxload.verification.verify`, and every actuator
that is not a control of the TPBVP (the base drive) stays within its DC-motor
bound along the motion (outcomes: :data:`~maxload.search.outcomes.OUTCOME_MEANINGS`).

Retry policy
------------
A solver failure is not proof that a payload is infeasible.  Before a failed
probe counts as failed, and unless it is proved infeasible
(:func:`~maxload.search.proofs.infeasibility_proof`), it is retried with
:data:`RETRY_STRATEGIES` (see :func:`maxload.indirect.bvp.solve_problem`):
warm-started payload steps from the best feasible solution (:func:`payload_steps`,
a homotopy in m_p); a multi-arc TPBVP warm-started from the best feasible solution
(:func:`maxload.indirect.multiarc.solve_multiarc`, see :func:`multi_arc_applies`); a
smoothed saturation whose sharpness is raised back to the exact clip; a finer
initial mesh with more nodes; continuation in R from 10⁴ R down; a guess
built from the direct solution at that payload
(:func:`maxload.direct.warm_start.guess_from_direct`); and the R descent
(:func:`descent_guess`, :func:`maxload.indirect.continuation.r_descent`): the
min-cost direct solution of the task with R raised, its TPBVP solved there and
carried down to the task's R.  The R descent is also the one retry of direct
bracketing's way down, after its direct guess fails: near the limit of a stiff
arm (``tiago-planar-gravity`` from 15.06 to 15.8 kg, where every other start
failed) the raised-R problem converges from its own direct guess and the descent
arrives at the task's R.

The payload steps come first: the failed warm start's own guess, reached in
smaller steps, at the price of two to four warm solves (on the real arms each of
the other retries cost as much and failed where the steps converged).  The
multi-arc retry comes next: near the limit the
torques of Eq. 32 ride on their bounds (Eq. 24) almost everywhere and the
single-arc Newton iteration meets a singular Jacobian, where the multi-arc one,
its switching structure read off the best solution, converges in a few seconds;
the single-arc retries after it (R-continuation above all) cost more and fail
there (``benchmarks/bench_multiarc_search.py``).  It is not tried under the
base-drive bound inside the PMP (``[solver] base_constraint = "pmp"`` with a
``[base_actuators]`` table), which the multi-arc formulation does not model, nor
without a warm start, nor with another t_f (the minimum-time search).  A verification failure
(the solution converged) is retried on a finer mesh from its own solution:
solve_bvp's residual control is relative (to 1 + |f|), so with strong motors
(large accelerations) it accepts velocity errors that the replay's check of the
speed-dependent bounds along the simulated motion rejects; a mesh finer than
the residual control asks for removes them.  Every attempt is logged in
:attr:`~maxload.search.outcomes.Probe.attempts`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Sequence

import maxload.direct as direct_method
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import STRATEGIES, TPBVPResult, solve_tpbvp
from maxload.indirect.continuation import R_DESCENT_START
from maxload.indirect.multiarc import solve_multiarc
from maxload.search.outcomes import (
    BASE_OVER,
    FEASIBLE,
    INFEASIBLE,
    NOT_CONVERGED,
    UNPROVEN,
    VERIFICATION_FAILED,
    Outcome,
    Probe,
)
from maxload.search.proofs import DirectLimit, base_bound_ratio, infeasibility_proof
from maxload.task import Task
from maxload.verification import Verification, verify

log = logging.getLogger(__name__)

#: Relative tolerance on the base drive's bound [1].
BASE_BOUND_TOLERANCE = 1e-6
#: The retry from a guess built from a direct solution (:func:`direct_guess`).
DIRECT_GUESS = "direct guess"
#: The retry by the multi-arc TPBVP from the best solution (:func:`multi_arc_applies`).
MULTI_ARC = "multi-arc"
#: The retry by warm-started payload steps from the best solution (:func:`payload_steps`).
PAYLOAD_STEPS = "payload steps"
#: The retry from the direct solution at a raised R, carried down to the task's R
#: (:func:`descent_guess`).
R_DESCENT = "R descent"
#: :func:`payload_steps`: the first step is this fraction of the way [1] ...
FIRST_STEP = 0.5
#: ... a failed step is halved, down to this fraction of the way [1].
SMALLEST_STEP = 0.25
#: Strategies a failed warm start is retried with, in this order (see maxload.indirect.bvp;
#: :data:`MULTI_ARC` is :func:`maxload.indirect.multiarc.solve_multiarc`, :data:`PAYLOAD_STEPS`
#: :func:`payload_steps`).
RETRY_STRATEGIES = (
    PAYLOAD_STEPS,
    MULTI_ARC,
    "smoothed saturation",
    "fine mesh",
    "R continuation",
    DIRECT_GUESS,
    R_DESCENT,
)
#: Every strategy ``retries`` of :func:`evaluate_probe` accepts.
PROBE_STRATEGIES = (*STRATEGIES, MULTI_ARC, PAYLOAD_STEPS)  # R_DESCENT is one of STRATEGIES
#: The first attempts a probe can make (``first`` of :func:`evaluate_probe`).
FIRST_ATTEMPTS = ("warm start", DIRECT_GUESS)
#: Status of an attempt that was not solved (the direct method had no guess).
SKIPPED = "skipped"
#: Name of the min-cost direct solver in :mod:`maxload.direct`, used when it exists.
MIN_COST_SOLVER = "solve_min_cost_guess"
#: A probe's retries stop once it has taken this many times the slowest feasible probe of
#: the search so far (:func:`retry_budget`) [1] ...
RETRY_BUDGET_FACTOR = 10.0
#: ... but never before this long [s] (one solve_bvp call's time limit).
RETRY_BUDGET_MIN = 60.0


def direct_guess(task: Task, payload: float, direct: DirectLimit | None):
    """The direct solution a probe's ``"direct guess"`` starts from, or None.

    The min-cost direct NLP at ``payload`` (``maxload.direct.solve_min_cost_guess``,
    whose multipliers give costate estimates, on a mesh that resolves the TPBVP's
    fastest mode; started from the best local optimum of
    a multistarted direct limit, :attr:`DirectLimit.guess_start`) when the package has it and the
    NLP and the TPBVP are the same problem: the task does not bound the base
    drive, or bounds it inside the TPBVP (``base_constraint = "pmp"``).  Under
    the paper's post-check the NLP would bound it and the TPBVP not (on
    puma-track its guess at the direct limit does not converge, where the
    max-payload NLP's converges and fails the base-drive check); then, and when
    the min-cost NLP fails, the max-payload NLP capped at ``payload``
    (:meth:`DirectLimit.at`).  Either
    offers ``tpbvp_guess(problem)``.  None without a direct method (``direct``
    None) or when the NLP found no solution at ``payload``.

    Parameters
    ----------
    task
    payload : float [kg]
    direct
        The direct method of the search.
    """
    if direct is None:
        return None
    if min_cost_applies(task):
        # from the best local optimum's motion when the limit is the best of k > 1
        res = getattr(direct_method, MIN_COST_SOLVER)(task, payload, warm_start=direct.guess_start)
        if getattr(res, "success", False):
            return res
        log.info("min-cost direct NLP at %.4g kg failed; the max-payload NLP's guess", payload)
    return direct.at(payload)


def descent_guess(task: Task, payload: float, direct: DirectLimit | None):
    """The direct solution a probe's ``"R descent"`` starts from, or None.

    The min-cost direct NLP at ``payload`` of the task with R ×
    :data:`~maxload.indirect.continuation.R_DESCENT_START` (the TPBVP solved from it
    is that problem's, then carried down to the task's R), under the same conditions
    as :func:`direct_guess`'s min-cost NLP: the package has it, and the NLP and the
    TPBVP are the same problem.  None otherwise, or when the NLP fails.
    """
    if direct is None or not min_cost_applies(task):
        return None
    solver = getattr(direct_method, MIN_COST_SOLVER)
    raised = dataclasses.replace(task, R=task.R * R_DESCENT_START)
    res = solver(raised, payload, warm_start=direct.guess_start)
    return res if getattr(res, "success", False) else None


def min_cost_applies(task: Task) -> bool:
    """Whether the min-cost NLP gives a probe's guesses (``"direct guess"``, ``"R descent"``).

    The package has it, and it is the TPBVP's problem: the task does not bound the base
    drive, or bounds it inside the PMP.  The NLP always bounds the base drive; under the
    paper's post-check the TPBVP does not, so the two are different problems and the
    NLP's costates are no guess for the TPBVP.
    """
    same = task.base_actuators is None or task.solver.base_constraint == "pmp"
    return same and getattr(direct_method, MIN_COST_SOLVER, None) is not None


def payload_steps_apply(
    guess: TPBVPResult | None, payload: float, final_time: float | None
) -> bool:
    """Whether a probe's ``"payload steps"`` retry is tried: from a converged solution below.

    It needs a converged TPBVP solution at a smaller payload to step from (the best
    feasible one), at the task's t_f (``final_time`` None: the minimum-time search
    steps in t_f, not in payload).
    """
    return (
        guess is not None
        and guess.success
        and final_time is None
        and guess.payload is not None
        and float(guess.payload) < float(payload)
    )


def payload_steps(
    task: Task, payload: float, guess: TPBVPResult
) -> tuple[TPBVPResult, list[float]]:
    """The TPBVP at ``payload`` [kg] reached from ``guess`` by warm-started payload steps.

    A homotopy in the payload: from the converged solution at m_b < m_p, solve at
    m_b + h with h = :data:`FIRST_STEP` (m_p − m_b), warm-started, and go on from
    each converged step; a step that fails is halved and tried again from the
    last converged one, down to :data:`SMALLEST_STEP` (m_p − m_b).  The TPBVP's
    solution moves continuously with m_p, and Newton's method from a neighbouring
    solution converges where the full step's guess lies outside its basin (a
    six-joint arm near its limit: the warm start across 2.5 e fails after every
    other retry, and two steps of 1.25 e converge, BENCHMARKS.md).  Each step is
    one solve_bvp run (no R-continuation); the intermediate solutions only carry
    the path and are not verified: the answer at m_p is checked as any probe's.

    Returns
    -------
    solution, payloads
        The last solve (converged at ``payload``, or the step that failed last) and
        the payloads [kg] solved on the way, in order.
    """
    start = float(guess.payload)
    way = float(payload) - start
    h = FIRST_STEP * way
    here, at = guess, start
    tried: list[float] = []
    last = guess
    while True:
        target = float(payload) if at + h >= float(payload) - 1e-12 * way else at + h
        sol = solve_tpbvp(task, target, guess=here, continuation=False)
        tried.append(target)
        last = sol
        if sol.success:
            if target == float(payload):
                return sol, tried
            here, at = sol, target
            continue
        h /= 2.0
        if h < SMALLEST_STEP * way * (1.0 - 1e-9):
            return last, tried


def multi_arc_applies(task: Task, guess: TPBVPResult | None, final_time: float | None) -> bool:
    """Whether a probe's ``"multi-arc"`` retry is tried.

    It needs a converged TPBVP solution to start from (``guess``: the best
    feasible one; from the direct guess alone the multi-arc Newton iteration
    rarely places the switches), the task's t_f (``final_time`` None), and no
    base-drive bound inside the PMP (``base_constraint = "pmp"`` with
    ``[base_actuators]``): the multi-arc TPBVP switches on the arm's torque
    bounds (Eq. 24) only.
    """
    if guess is None or not guess.success or final_time is not None:
        return False
    return task.base_actuators is None or task.solver.base_constraint != "pmp"


def check_solution(
    task: Task, payload: float, sol: TPBVPResult, final_time: float | None
) -> tuple[Outcome, str, Verification | None, float | None]:
    """Outcome, message, verification and base-bound ratio of one TPBVP solution.

    The feasibility test of a probe: converged, verified open loop, base drive
    within its bound (``final_time``: another t_f [s], None for the task's).
    """
    if not sol.success:
        return NOT_CONVERGED, sol.message, None, None
    t_task = task if final_time is None else task.with_final_time(final_time)
    ver = verify(sol, t_task)
    ratio = base_bound_ratio(task, sol)
    if not ver.passed:
        return VERIFICATION_FAILED, ver.message, ver, ratio
    if ratio is not None and ratio > 1.0 + BASE_BOUND_TOLERANCE:
        return (
            BASE_OVER,
            f"base force exceeds its bound by {100 * (ratio - 1):.3g} % of stall",
            ver,
            ratio,
        )
    return FEASIBLE, ver.message, ver, ratio


def retry_budget(feasible_times: Sequence[float]) -> float | None:
    """The wall time after which a probe's retries stop [s], or None (no budget yet).

    :data:`RETRY_BUDGET_FACTOR` times the slowest feasible probe so far, at least
    :data:`RETRY_BUDGET_MIN`; None before any probe was feasible.  A converged probe
    near the limit shows what a solve there costs; a failure that has taken ten times
    that is spending it on solve_bvp's node and time limits (puma-track with one
    direct start, the base drive inside the PMP: feasible probes 3–8 s, its four
    failures 53–204 s each over four retries, none of which converged; with the budget
    the same probes and bracket in half the time, BENCHMARKS.md).  A probe stopped by
    its budget is not converged (unproven), as after its last retry.

    Parameters
    ----------
    feasible_times : sequence of float [s]
        Wall times of the search's feasible probes.
    """
    times = [float(x) for x in feasible_times if x > 0]
    if not times:
        return None
    return max(RETRY_BUDGET_MIN, RETRY_BUDGET_FACTOR * max(times))


def retry_order(
    retries: Sequence[str], outcome: Outcome, *, direct_first: bool, direct_tried: bool
) -> list[str]:
    """The retry strategies for a first attempt that ended with ``outcome``, in order.

    ``"not converged"``: all of ``retries`` (``"direct guess"`` first with
    ``direct_first``); ``"verification failed"``: ``"fine mesh"`` only;
    ``"base drive over its bound"``: ``"direct guess"`` only.  ``"direct guess"``
    is left out when the first attempt was already that (``direct_tried``).
    """
    order = [r for r in retries if not (direct_tried and r == DIRECT_GUESS)]
    if direct_first and DIRECT_GUESS in order:
        order.remove(DIRECT_GUESS)
        order.insert(0, DIRECT_GUESS)
    if outcome == VERIFICATION_FAILED:
        return [r for r in order if r == "fine mesh"]
    if outcome == BASE_OVER:
        return [DIRECT_GUESS] if DIRECT_GUESS in order else []
    return order


def evaluate_probe(
    task: Task,
    payload: float,
    guess: TPBVPResult | None,
    final_time: float | None = None,
    *,
    retries: Sequence[str] = (),
    direct: DirectLimit | None = None,
    direct_first: bool = False,
    prove: bool | None = None,
    first: str = "warm start",
    single: bool = False,
    budget: float | None = None,
) -> tuple[Probe, TPBVPResult, Verification | None]:
    """Solve, verify and check the base drive at one payload (the feasibility test).

    Parameters
    ----------
    task
    payload : float [kg]
    guess
        Warm start (None: a cold start with R-continuation).
    final_time : float or None [s]
        Another t_f (minimum-time search).
    retries
        Strategies of :data:`PROBE_STRATEGIES` to retry a failure with, in
        order (empty: the plain Fig. 1 test, one solve); see :func:`retry_order`
        for which of them a failure gets.  Before retrying, the probe is checked
        for a proof of infeasibility (:func:`~maxload.search.proofs.infeasibility_proof`).
    direct
        The direct method of the task (proofs and ``"direct guess"``); None: no
        direct proofs and no ``"direct guess"``.
    direct_first
        Try ``"direct guess"`` first among the retries, and also after a
        ``"base drive over its bound"`` (certification's resumed search).
    prove
        Look for a proof of infeasibility after a failure (default: when there are
        ``retries``); a proved probe is ``"infeasible"`` and not retried.
    first
        The first attempt: ``"warm start"`` (from ``guess``; a cold start when it
        is None) or ``"direct guess"`` (from ``direct.at(payload)``, the
        direct-bracketing search; falls back to the warm start when the direct
        method has no solution there).
    single
        A ``"direct guess"`` first attempt is one solve_bvp run, without the
        R-continuation that follows a failed one otherwise (direct bracketing's way
        down, where a failure only sends the search lower: on ur5-track-gravity at
        30 kg the continuation's five solves took 150 of the probe's 184 s, all failed);
        of ``retries`` only ``"fine mesh"`` after a verification failure is tried
        (a converged solution refined: on wheeled-3link-strong the way down's
        verification failures at 29.875, 29.625 and 29.125 kg sent the search 1.75 kg
        below the limit, where one refinement each, 1–2 s, would have passed), and
        :data:`R_DESCENT` after a failure to converge, when it is among ``retries``.
    budget : float or None [s]
        No retry starts once the probe has taken this long (:func:`retry_budget`; the
        message says so); None: every retry runs.

    Returns
    -------
    probe, solution, verification
        The solution is the first feasible one, else the last converged one, else
        the first attempt's.
    """
    for r in retries:
        if r not in PROBE_STRATEGIES:
            raise InvalidValueError("retries", r, f"strategies from {list(PROBE_STRATEGIES)}")
    t0 = time.perf_counter()
    robust = bool(retries)
    prove = robust if prove is None else prove
    attempts: list[dict] = []

    def run(
        strategy: str, g, once: bool = False
    ) -> tuple[TPBVPResult, Outcome, str, Verification | None, float | None]:
        ta = time.perf_counter()
        steps: list[float] | None = None
        if strategy == MULTI_ARC:
            sol = solve_multiarc(task, payload, g)
        elif strategy == PAYLOAD_STEPS:
            sol, steps = payload_steps(task, payload, g)
        elif strategy == R_DESCENT:
            sol = solve_tpbvp(task, payload, g, strategy=R_DESCENT, r_factor=R_DESCENT_START)
        else:
            # Fig. 1: a warm-started probe that fails counts as a failure (no
            # R-continuation); the cold first probe uses the continuation to get started.
            sol = solve_tpbvp(
                task,
                payload,
                guess=g,
                final_time=final_time,
                continuation=g is None,
                strategy="warm start" if once else strategy,
            )
        outcome, msg, ver, ratio = check_solution(task, payload, sol, final_time)
        attempts.append(
            {
                "strategy": strategy if g is not None or strategy != "warm start" else "cold start",
                "status": outcome,
                "nodes": int(sol.nodes),
                "time": time.perf_counter() - ta,
                "solve_bvp_calls": len(sol.attempts) if steps is None else len(steps),
                "message": msg,
            }
        )
        if steps is not None:
            attempts[-1]["payloads"] = steps
        if strategy in (DIRECT_GUESS, R_DESCENT) and getattr(g, "nodes", None) is not None:
            attempts[-1]["guess_nodes"] = int(g.nodes)  # the direct NLP's mesh
        return sol, outcome, msg, ver, ratio

    if first not in FIRST_ATTEMPTS:
        raise InvalidValueError("first", first, " or ".join(f'"{f}"' for f in FIRST_ATTEMPTS))
    at = direct_guess(task, payload, direct) if first == "direct guess" else None
    if at is not None:
        sol, outcome, msg, ver, ratio = run("direct guess", at, once=single)
    else:
        sol, outcome, msg, ver, ratio = run("warm start", guess)
    proof = ""
    if prove and outcome in UNPROVEN:
        proof = infeasibility_proof(task, payload, direct, guess)
    if proof:
        outcome, msg = INFEASIBLE, proof
    elif robust and (outcome in UNPROVEN or (outcome == BASE_OVER and direct_first)):
        tried = at is not None
        order = retry_order(retries, outcome, direct_first=direct_first, direct_tried=tried)
        if single and outcome != VERIFICATION_FAILED:
            order = [r for r in order if r == R_DESCENT]
        while order:
            spent = time.perf_counter() - t0
            if budget is not None and spent > budget:
                log.info(
                    "probe m_p = %.4g kg: %.1f s over its budget of %.3g s; not retried with %s",
                    payload,
                    spent,
                    budget,
                    ", ".join(order),
                )
                msg += f"; retries stopped after {spent:.3g} s (budget {budget:.3g} s)"
                break
            strategy = order.pop(0)
            # a verification failure converged: refine its own solution, not the warm start
            g = sol if outcome == VERIFICATION_FAILED and sol.success else guess
            if strategy == MULTI_ARC and not multi_arc_applies(task, guess, final_time):
                continue
            if strategy == PAYLOAD_STEPS and (
                outcome == VERIFICATION_FAILED
                or not payload_steps_apply(guess, payload, final_time)
            ):
                continue
            if strategy in (DIRECT_GUESS, R_DESCENT):
                if direct is None or final_time is not None:
                    continue
                if strategy == R_DESCENT and not min_cost_applies(task):
                    continue
                ta = time.perf_counter()
                build = direct_guess if strategy == DIRECT_GUESS else descent_guess
                g = build(task, payload, direct)
                if g is None:
                    attempts.append(
                        {
                            "strategy": strategy,
                            "status": SKIPPED,
                            "nodes": 0,
                            "time": time.perf_counter() - ta,
                            "solve_bvp_calls": 0,
                            "message": "the direct method found no solution at this payload",
                        }
                    )
                    continue
            res = run(strategy, g)
            if res[1] in (FEASIBLE, BASE_OVER):
                # converged and verified: feasible, or a motion the base drive cannot follow
                sol, outcome, msg, ver, ratio = res
                break
            if res[0].success and not sol.success:
                sol, outcome, msg, ver, ratio = res  # keep a converged one
            if strategy == MULTI_ARC and res[1] == VERIFICATION_FAILED and "fine mesh" in order:
                # converged, its structure holding, but too coarse for the replay: refine it
                # next (wheeled-3link-strong at 30.125 kg: the smoothed saturation between
                # took 7 s and failed)
                order.remove("fine mesh")
                order.insert(0, "fine mesh")
    if robust and len(attempts) > 1:
        log.info(
            "probe m_p = %.4g kg: %s after %d retries (%s)",
            payload,
            outcome,
            len(attempts) - 1,
            ", ".join(f"{a['strategy']}: {a['status']}" for a in attempts[1:]),
        )
    probe = Probe(
        value=float(final_time if final_time is not None and payload is None else payload),
        feasible=outcome == FEASIBLE,
        outcome=outcome,
        final_error=sol.final_error,
        cost=sol.cost,
        nodes=sol.nodes,
        iterations=sol.iterations,
        time=time.perf_counter() - t0,
        verification=None if ver is None else ver.to_dict(),
        base_bound_ratio=ratio,
        message=msg,
        warm_start=None
        if guess is None
        else float(guess.payload if final_time is None else guess.final_time),
        attempts=attempts,
        proof=proof,
    )
    return probe, sol, ver
