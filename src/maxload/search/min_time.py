"""The minimum-time search (paper §5.3): Fig. 1 on the final time, downwards.

From t_f,max down: while the TPBVP at the current final time stays feasible,
keep it as the best and shorten the time by the step; after a failure go back
to the best and halve the step; stop when the step is below the accuracy.
Each probe is warm-started from the last feasible solution.  The task is not
changed: each final time is passed to the solver as an argument.

Robust search (the default), as :func:`~maxload.search.payload.max_payload`'s:
a failed probe is first checked for a proof of infeasibility (an actuator
cannot hold a boundary configuration, or the direct method's maximum payload
at that final time is below the payload: :class:`~maxload.search.proofs.DirectLimit`
of the re-timed task), and, unless proved, retried
(:data:`~maxload.search.probe.RETRY_STRATEGIES`); a failure that bounds the
bracket but was warm-started from a longer time than the final best is tried
again from the best before it counts; and the halving goes on until the
bracket is at most the accuracy wide.  An unproved failure is "not
converged", never "infeasible".  ``robust=False``: Fig. 1 as printed.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from maxload._checks import ACCURACY_MIN_S, check_search_steps
from maxload.search.bracket import GRID_DECIMALS, RESTART_JUMPS, VALUE_MATCH
from maxload.search.outcomes import INFEASIBLE, MinTimeResult, Probe, SearchStatus
from maxload.search.probe import RETRY_STRATEGIES, evaluate_probe
from maxload.search.proofs import DirectLimit, infeasibility_proof
from maxload.task import Task

log = logging.getLogger(__name__)


def time_proof(task: Task, payload: float, final_time: float) -> str:
    """Why ``payload`` [kg] cannot be moved in ``final_time`` [s], or "" when not proved.

    The proofs of :func:`~maxload.search.proofs.infeasibility_proof` on the task
    re-timed to ``final_time``: a static shortfall, or the direct method's
    maximum payload at that final time below ``payload``.
    """
    timed = task.with_final_time(final_time)
    proof = infeasibility_proof(timed, payload, DirectLimit(timed))
    return f"at t_f = {final_time:.5g} s: {proof}" if proof else ""


def min_time(
    task: Task,
    payload: float,
    *,
    final_time_max: float | None = None,
    step: float | None = None,
    accuracy: float | None = None,
    callback: Callable[[Probe, tuple[float, float]], None] | None = None,
    robust: bool = True,
    retries: Sequence[str] = RETRY_STRATEGIES,
) -> MinTimeResult:
    """The smallest final time at which the TPBVP with ``payload`` stays feasible (§5.3).

    Parameters
    ----------
    task
        The task (not modified).
    payload : float [kg]
    final_time_max, step, accuracy : float [s]
        Start, first decrement and accuracy (defaults from the task's ``[search]``;
        the start defaults to the task's final time).
    callback
        Called after every probe with the probe and the current bracket
        (smallest feasible, largest failed final time).
    robust
        Retries, proofs of infeasibility, confirmation of the bracket's lower
        end and a bracket at most ``accuracy`` wide (module docstring).  False:
        Fig. 1 as printed, the first solver failure counts.
    retries
        The retry strategies of a failed probe, in order (robust only).

    Returns
    -------
    MinTimeResult
        ``status`` ``FOUND`` with a bracket at most ``accuracy`` wide (robust;
        narrower than 2 × accuracy with ``robust=False``), or ``NONE_FEASIBLE``
        when t_f,max itself is not feasible.
    """
    s = task.search
    tmax = (s.final_time_max or task.final_time) if final_time_max is None else final_time_max
    jump = s.time_step if step is None else float(step)
    e = s.time_accuracy if accuracy is None else float(accuracy)
    check_search_steps(jump, e, "step", "accuracy", ACCURACY_MIN_S)
    strategies = tuple(retries) if robust else ()
    t0 = time.perf_counter()
    probes: list[Probe] = []
    best: float | None = None
    best_sol = best_ver = None
    # failed final time [s] -> (time its probe was warm-started from [s] or None, proved)
    failures: dict[float, tuple[float | None, bool]] = {}
    fail = 0.0  # largest failed final time below the best [s]

    def probe_at(tf: float) -> bool:
        nonlocal best, best_sol, best_ver, fail
        p, sol, ver = evaluate_probe(
            task, payload, best_sol, final_time=tf, retries=strategies, prove=False
        )
        p.value = float(tf)
        if robust and not p.feasible:
            proof = time_proof(task, payload, tf)
            if proof:
                p.outcome, p.proof, p.message = INFEASIBLE, proof, proof
        probes.append(p)
        log.info("probe t_f = %.4g s: %s (%.2f s)", tf, p.outcome, p.time)
        if p.feasible:
            best, best_sol, best_ver = tf, sol, ver
        else:
            failures[tf] = (p.warm_start, p.outcome == INFEASIBLE)
        below = [f for f in failures if best is None or f < best - VALUE_MATCH]
        fail = max(below, default=0.0)
        if callback:
            callback(p, (best if best is not None else np.nan, fail))
        return p.feasible

    def wide(j: float) -> bool:
        return robust and best - fail > e + VALUE_MATCH and j > VALUE_MATCH

    if not probe_at(tmax):
        p = probes[-1]
        return MinTimeResult(
            success=False,
            status=SearchStatus.NONE_FEASIBLE,
            message=f"{p.outcome} at t_f,max = {tmax:g} s: {p.message}",
            final_time=math.nan,
            payload=payload,
            solution=None,
            verification=None,
            bracket=(math.nan, tmax),
            history=probes,
            time=time.perf_counter() - t0,
        )
    while True:
        while jump >= e or wide(jump):
            trial = round(best - jump, GRID_DECIMALS)
            if trial <= fail + VALUE_MATCH or trial <= 0:
                jump /= 2.0
                continue
            if not probe_at(trial):
                jump /= 2.0
        # confirmation: a failure warm-started from a longer time than the best, tried again
        fail_from, proved = failures.get(fail, (None, False))
        if not robust or proved or fail <= 0 or fail_from is None or fail_from == best:
            break
        if not probe_at(fail):
            break
        jump = RESTART_JUMPS * e
    width = best - fail
    proved = failures.get(fail, (None, False))[1]
    note = "" if width <= e + VALUE_MATCH else f"; wider than the accuracy {e:g} s (Fig. 1's rule)"
    return MinTimeResult(
        success=True,
        status=SearchStatus.FOUND,
        message=f"minimum time {best:.4g} s (bracket width {width:.3g} s"
        + (", lower end proved infeasible" if proved else "")
        + ")"
        + note,
        final_time=float(best),
        payload=payload,
        solution=best_sol,
        verification=best_ver,
        bracket=(float(best), float(fail)),
        history=probes,
        time=time.perf_counter() - t0,
    )
