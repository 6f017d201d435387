"""The minimum-time search (paper §5.3): Fig. 1 on the final time, downwards.

From t_f,max down: while the TPBVP at the current final time stays feasible,
keep it as the best and shorten the time by the step; after a failure go back
to the best and halve the step; stop when the step is below the accuracy.
Each probe is warm-started from the last feasible solution.  The task is not
changed: each final time is passed to the solver as an argument.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np

from maxload._checks import ACCURACY_MIN_S, check_search_steps
from maxload.search.bracket import GRID_DECIMALS, VALUE_MATCH
from maxload.search.outcomes import MinTimeResult, Probe, SearchStatus
from maxload.search.probe import evaluate_probe
from maxload.task import Task

log = logging.getLogger(__name__)


def min_time(
    task: Task,
    payload: float,
    *,
    final_time_max: float | None = None,
    step: float | None = None,
    accuracy: float | None = None,
    callback: Callable[[Probe, tuple[float, float]], None] | None = None,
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

    Returns
    -------
    MinTimeResult
        ``status`` ``FOUND`` with a bracket narrower than 2 × accuracy, or
        ``NONE_FEASIBLE`` when t_f,max itself is infeasible.
    """
    s = task.search
    tmax = (s.final_time_max or task.final_time) if final_time_max is None else final_time_max
    jump = s.time_step if step is None else float(step)
    e = s.time_accuracy if accuracy is None else float(accuracy)
    check_search_steps(jump, e, "step", "accuracy", ACCURACY_MIN_S)
    t0 = time.perf_counter()
    probes: list[Probe] = []
    best: float | None = None
    best_sol = best_ver = None
    fail = 0.0  # largest failed final time [s]

    def probe_at(tf: float) -> bool:
        nonlocal best, best_sol, best_ver, fail
        p, sol, ver = evaluate_probe(task, payload, best_sol, final_time=tf)
        p.value = float(tf)
        probes.append(p)
        log.info("probe t_f = %.4g s: %s (%.2f s)", tf, p.outcome, p.time)
        if p.feasible:
            best, best_sol, best_ver = tf, sol, ver
        else:
            fail = max(fail, tf)
        if callback:
            callback(p, (best if best is not None else np.nan, fail))
        return p.feasible

    if not probe_at(tmax):
        return MinTimeResult(
            success=False,
            status=SearchStatus.NONE_FEASIBLE,
            message=f"infeasible at t_f,max = {tmax:g} s",
            final_time=math.nan,
            payload=payload,
            solution=None,
            verification=None,
            bracket=(math.nan, tmax),
            history=probes,
            time=time.perf_counter() - t0,
        )
    tf = tmax
    while jump >= e:
        trial = round(tf - jump, GRID_DECIMALS)
        if trial <= fail + VALUE_MATCH or trial <= 0:
            jump /= 2.0
            continue
        if probe_at(trial):
            tf = trial
        else:
            jump /= 2.0
    return MinTimeResult(
        success=True,
        status=SearchStatus.FOUND,
        message=f"minimum time {best:.4g} s (bracket width {best - fail:.3g} s)",
        final_time=float(best),
        payload=payload,
        solution=best_sol,
        verification=best_ver,
        bracket=(float(best), float(fail)),
        history=probes,
        time=time.perf_counter() - t0,
    )
