"""Cold starts that converge: the ladder of guesses and homotopies a guess-less solve climbs.

:func:`maxload.indirect.bvp.solve_tpbvp` without a guess first solves from the quintic
rest-to-rest guess with zero costates at the requested tolerance (as it always did, so
every problem that converged that way converges with the same numbers).  When that
fails, :func:`cold_ladder` tries each rung warm-started from the last
rung's converged solution and each solve recorded as an attempt:

1. ``"min-cost direct"``: the guess of a direct NLP of the same regularised problem
   (Eq. 26 minimised at the payload; states and costates from its multipliers), from
   a provider registered by the direct layer (:func:`register_cold_guess`;
   :mod:`maxload.direct.min_cost` registers itself when imported, which
   ``import maxload`` does).  The indirect layer does not import the direct one.
   First because it was the cheapest rung wherever the quintic failed, and it lands
   on the extremal of lowest cost (see :data:`RUNGS`).
2. ``"staged tolerance"``: the quintic at solve_bvp tolerance 1e-1, then 1e-2
   (:data:`STAGED_TOLERANCES`), then the requested one: a loose tolerance accepts a
   coarse mesh, and a converged coarse solution is a better guess than the quintic.
3. ``"gravity homotopy"``: gravity scaled by :data:`GRAVITY_STEPS` from 0 to its value
   (skipped when the task has no gravity), from the quintic.
4. ``"payload homotopy"``: the payload raised through :data:`PAYLOAD_STEPS` of its value
   from 0 (skipped at 0 kg), from the quintic.  The homotopies pass each step's
   solution on coarsened to the task's ``warm_nodes``.
5. ``"smoothed saturation"``: the smooth clip's sharpness raised to the exact clip
   (:func:`maxload.indirect.bvp.solve_problem`'s strategy), from the quintic.
6. ``"R descent"``: the min-cost direct guess of the task with R raised
   (:data:`~maxload.indirect.continuation.R_DESCENT_START`), its TPBVP solved there and
   carried down to the task's R (:func:`maxload.indirect.continuation.r_descent`): the
   costliest rung (ten solves or more), and the one that converges near the limit of
   a stiff arm where the others fail (``tiago-planar-gravity`` at 15.8 kg).  Skipped
   when the first rung's NLP found no solution (raising R changes the cost, not the
   constraints).

If every rung fails the caller falls back to the R-continuation it always ran.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.indirect.continuation import R_DESCENT_START, r_descent, raised_problem
from maxload.indirect.mesh import coarsen_guess, grade_guess
from maxload.indirect.pmp import PMPProblem, build_problem

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: solve_bvp tolerances of the staged rung before the requested one [1].
STAGED_TOLERANCES = (1e-1, 1e-2)
#: Fractions of the task's gravity of the gravity homotopy [1].
GRAVITY_STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Fractions of the payload of the payload homotopy [1].
PAYLOAD_STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: The rungs, in the order they are tried.
#: The min-cost direct guess comes first: on the hard cold starts measured (a three-link arm
#: with strong motors at 5-30 kg) it converged faster than the staged tolerances in every
#: case (5.6-10.3 s against 6.4-18.6 s) and to the extremal of lower cost (J 14 % and 33 %
#: lower at 5 and 10 kg, where the staged tolerances found another extremal); the quintic's
#: own first attempt, which solves the easy cases, is tried before any rung.
RUNGS = (
    "min-cost direct",
    "staged tolerance",
    "gravity homotopy",
    "payload homotopy",
    "smoothed saturation",
    "R descent",
)
#: Each R-descent stage may build this many times the task's largest mesh [1] (the
#: search's ``"fine mesh"`` factor: TIAGo at 15.3 kg ends on 1691 nodes).
DESCENT_NODES_FACTOR = 3

#: Cold-guess providers by name: ``provider(task, payload, final_time) -> (guess, record)``,
#: ``guess`` an object with ``tpbvp_guess(problem)`` (None when it failed), ``record`` a
#: dict of what it did (status, success, nodes, time) for the attempts list.
COLD_GUESS_PROVIDERS: dict[str, Callable[..., tuple[Any, dict]]] = {}

#: ``solve(prob, t, y, strategy, stage, tol=None, factor=1.0, nodes=None) -> (res, ok)``: one
#: recorded solve_bvp call (``factor``: R's, recorded; ``nodes``: its largest mesh).
Solve = Callable[..., tuple[Any, bool]]


def register_cold_guess(name: str, provider: Callable[..., tuple[Any, dict]]) -> None:
    """Register a cold-guess provider (the ``"min-cost direct"`` rung calls ``name`` =
    ``"min-cost direct"``); see :data:`COLD_GUESS_PROVIDERS`."""
    COLD_GUESS_PROVIDERS[name] = provider


def _with_gravity(task: Task, factor: float) -> Task:
    """A copy of the task whose robot's gravity is ``factor`` × the task's (own model)."""
    robot = task.robot.at_payload(task.robot.payload)
    robot.set_gravity(factor * task.robot.gravity_vector)
    return dataclasses.replace(task, robot=robot)


def _staged(ctx: _Ladder) -> tuple[Any, bool]:
    t, y = ctx.quintic
    for k in STAGED_TOLERANCES:
        if k <= ctx.tol:
            continue
        res, ok = ctx.solve(ctx.problem, t, y, "staged tolerance", f"tol {k:g}", tol=k)
        if not ok:
            return None, False
        t, y = res.x, res.y
    return ctx.solve(ctx.problem, t, y, "staged tolerance", f"tol {ctx.tol:g}")


def _min_cost(ctx: _Ladder) -> tuple[Any, bool]:
    provider = COLD_GUESS_PROVIDERS.get("min-cost direct")
    if provider is None:
        return None, False
    t_start = time.perf_counter()
    guess, record = provider(ctx.task, ctx.payload, ctx.problem.final_time)
    ctx.attempts.append(
        {
            "strategy": "min-cost direct",
            "stage": "direct NLP",
            **record,
            "time": record.get("time", time.perf_counter() - t_start),
        }
    )
    ctx.nlp_failed = guess is None
    if guess is None:
        return None, False
    t, y = grade_guess(ctx.problem, guess.tpbvp_guess(ctx.problem))
    return ctx.solve(ctx.problem, t, y, "min-cost direct", "from the NLP")


def _descent(ctx: _Ladder) -> tuple[Any, bool]:
    provider = COLD_GUESS_PROVIDERS.get("min-cost direct")
    if provider is None or ctx.nlp_failed:
        # R weighs the cost, not the constraints: an NLP that found no solution at the
        # task's R is not tried again at 10 R (Case 1 at 60 kg, infeasible: 3000 IPOPT
        # iterations and 65 s each)
        return None, False
    t_start = time.perf_counter()
    raised = dataclasses.replace(ctx.task, R=ctx.task.R * R_DESCENT_START)
    guess, record = provider(raised, ctx.payload, ctx.problem.final_time)
    ctx.attempts.append(
        {
            "strategy": "R descent",
            "stage": "direct NLP",
            "R_factor": R_DESCENT_START,
            **record,
            "time": record.get("time", time.perf_counter() - t_start),
        }
    )
    if guess is None:
        return None, False
    guess_y = guess.tpbvp_guess(raised_problem(ctx.problem, R_DESCENT_START))

    def attempt(prob, t, y, stage, factor, nodes=None):
        return ctx.solve(prob, t, y, "R descent", f"R x {factor:.4g}", factor=factor, nodes=nodes)

    nodes = DESCENT_NODES_FACTOR * ctx.task.solver.max_nodes
    res, ok = r_descent(ctx.problem, guess_y, R_DESCENT_START, attempt, max_nodes=nodes)
    return (res, ok) if ok else (None, False)


def _homotopy(ctx: _Ladder, name: str, problems: list[tuple[PMPProblem, str]]) -> tuple[Any, bool]:
    """Solve each problem from the last one's solution (the last one is ``ctx.problem``).

    Each solution is coarsened to ``task.solver.warm_nodes`` before it seeds the next
    step, as the search's warm starts are (solve_bvp only adds nodes, so the full
    meshes would grow from step to step: Case 1's payload steps 0 → 10 kg reach
    554 nodes and then the node limit).
    """
    t, y = ctx.quintic
    res, ok = None, False
    for prob, stage in problems:
        res, ok = ctx.solve(prob, t, y, name, stage)
        if not ok:
            return (res, ok) if prob is ctx.problem else (None, False)
        t, y = grade_guess(ctx.problem, coarsen_guess(res, ctx.task.solver.warm_nodes), res.sol)
    return res, ok


def _gravity(ctx: _Ladder) -> tuple[Any, bool]:
    task = ctx.task
    if not np.any(task.robot.gravity_vector):
        return None, False
    steps = [
        (build_problem(_with_gravity(task, f), ctx.payload, ctx.problem.final_time), f"x {f:g}")
        for f in GRAVITY_STEPS[:-1]
    ]
    return _homotopy(ctx, "gravity homotopy", [*steps, (ctx.problem, "x 1")])


def _payload(ctx: _Ladder) -> tuple[Any, bool]:
    if ctx.payload <= 0.0:
        return None, False
    steps = [
        (
            build_problem(ctx.task, f * ctx.payload, ctx.problem.final_time),
            f"{f * ctx.payload:.6g} kg",
        )
        for f in PAYLOAD_STEPS[:-1]
    ]
    return _homotopy(ctx, "payload homotopy", [*steps, (ctx.problem, f"{ctx.payload:.6g} kg")])


def _smoothed(ctx: _Ladder) -> tuple[Any, bool]:
    if ctx.problem.bounds is None:
        return None, False
    res, ok = ctx.smoothed(*ctx.quintic)
    return (res, ok) if ok else (None, False)


@dataclasses.dataclass
class _Ladder:
    task: Task
    problem: PMPProblem
    payload: float
    quintic: tuple[np.ndarray, np.ndarray]
    solve: Solve
    tol: float
    attempts: list[dict]
    smoothed: Callable[[np.ndarray, np.ndarray], tuple[Any, bool]]
    #: The "min-cost direct" rung's NLP found no solution (the R descent then skips its own).
    nlp_failed: bool = False


_RUNG_FUNCTIONS: dict[str, Callable[[_Ladder], tuple[Any, bool]]] = {
    "staged tolerance": _staged,
    "min-cost direct": _min_cost,
    "gravity homotopy": _gravity,
    "payload homotopy": _payload,
    "smoothed saturation": _smoothed,
    "R descent": _descent,
}


def cold_ladder(
    task: Task,
    problem: PMPProblem,
    payload: float,
    quintic: tuple[np.ndarray, np.ndarray],
    solve: Solve,
    tol: float,
    attempts: list[dict],
    smoothed: Callable[[np.ndarray, np.ndarray], tuple[Any, bool]],
    rungs: tuple[str, ...] = RUNGS,
) -> tuple[Any, bool]:
    """Climb the rungs (module docstring) until one converges on ``problem`` itself.

    Parameters
    ----------
    task, problem, payload
        The task, the exact problem (its payload [kg] and final time) to solve.
    quintic
        The quintic guess ``(t, y)`` in solver scaling.
    solve
        One recorded solve_bvp call (:data:`Solve`); ``ok`` is convergence plus the
        caller's acceptance test.
    tol
        The requested solve_bvp tolerance [1].
    attempts
        The attempts list the non-solve_bvp steps (the direct NLP) are appended to.
    smoothed
        The smoothed-saturation strategy from a guess ``(t, y)``.
    rungs
        The rungs to try, in order (names of :data:`RUNGS`).

    Returns
    -------
    (res, ok)
        The last solve_bvp result on ``problem`` (None when no rung reached it) and
        whether it converged.
    """
    ctx = _Ladder(task, problem, payload, quintic, solve, tol, attempts, smoothed)
    last: tuple[Any, bool] = (None, False)
    for name in rungs:
        res, ok = _RUNG_FUNCTIONS[name](ctx)
        if ok:
            log.info("cold start m_p = %.4g kg converged by the %s rung", payload, name)
            return res, ok
        if res is not None:
            last = (res, ok)
    return last


__all__ = [
    "COLD_GUESS_PROVIDERS",
    "DESCENT_NODES_FACTOR",
    "GRAVITY_STEPS",
    "PAYLOAD_STEPS",
    "RUNGS",
    "STAGED_TOLERANCES",
    "cold_ladder",
    "register_cold_guess",
]
