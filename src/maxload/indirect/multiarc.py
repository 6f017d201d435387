"""Multi-arc TPBVP near the payload limit: the switching structure fixed, its times unknown.

Near the limit the torques of Eq. 32 ride on their DC-motor bounds (Eq. 24) almost
everywhere; the single-arc TPBVP of :mod:`maxload.indirect.bvp` then has a kink in its
right-hand side at every switch, and solve_bvp buries the short free arcs between them
in mesh nodes.  The multi-arc formulation (the classic finish of hybrid direct–indirect
codes) takes the switching structure from a direct solution
(:func:`~maxload.indirect.switching.switching_structure`) and solves a smooth problem:

* the switch times t₁ < … < t_K of all joints together cut [0, t_f] into K + 1 arcs, on
  each of which every joint's torque is either on a bound, ``u_i = U±_i(v)`` (Eq. 24), or
  free, ``u_i = (−R⁻¹Zᵀψ₂)_i`` (Eq. 32 unclipped); the costate equation (Eq. 30) carries
  the bound-sensitivity term of :mod:`maxload.indirect.pmp` on the bound arcs;
* each arc a is scaled to s ∈ [0, 1], ``t = t_a + s (t_{a+1} − t_a)``, and the K + 1 arcs'
  state–costates y_a = [q, v, p₁, p₂] are stacked into one ODE of dimension (K+1)·4m,
  ``dy_a/ds = (t_{a+1} − t_a) f(t, y_a)``, solved by scipy's solve_bvp with the switch
  times as its unknown parameters ``p``;
* boundary conditions: x(0) = x₀ and x(t_f) = x_f (Eq. 12–13); x and ψ continuous across
  every switch, ``y_a(1) = y_{a+1}(0)``; and at each switch the switching joint's
  unclipped torque equals the bound it joins or leaves,
  ``(−R⁻¹Zᵀψ₂)_i = U±_i(v)``, scaled by K₁,i.

Each solve runs through the tolerances :data:`STAGED_TOLERANCES` to the requested one,
each stage seeding the next.  solve_bvp sees the stacked Jacobian as dense (K+1)·4m blocks;
:mod:`maxload.indirect.blockjac` gives it the block-diagonal form instead.

A converged solution solves the single-arc TPBVP too when its structure holds: on a free
arc the unclipped torque stays within the bounds, on a bound arc it lies beyond its bound
(the multiplier's sign), and every arc has a positive duration.  :func:`solve_multiarc`
checks that to :data:`STRUCTURE_TOLERANCE` × K₁ and, where it fails, solves again (at
most :data:`MAX_RESTRUCTURES` times): arcs whose switch times crossed are merged
(:meth:`SwitchingStructure.merged`) and the solve restarts from the guess; otherwise the
solution's own crossings of the bounds give the new structure (arcs split where the
unclipped torque crosses a bound inside an arc, merged where it no longer reaches it)
and the solve restarts from the solution.  As the payload moves, the previous solution
is the guess, and its structure (or the direct solution's at the new payload, through
``structure=``) the start.

Guesses.  The multi-arc Newton iteration needs costates good enough to place the
switches: from a converged TPBVP solution at a nearby payload it converges where the
single-arc solve fails (``benchmarks/bench_multiarc.py``); from the min-cost direct
solution alone it converged on Case 1 but not on wheeled-3link-strong at 30.1 kg, whose
multiplier costates put the unclipped torque up to 9.7 K₁ off its bound at the switches.

The result is a :class:`~maxload.indirect.bvp.TPBVPResult` like
:func:`~maxload.indirect.bvp.solve_tpbvp`'s: its ``raw`` holds the solution mapped back
to physical time (a cubic ``PPoly`` in t, breakpoints at the switches), and additionally
the switch times (``raw.switch_times`` [s]), the structure (``raw.structure``) and the
stacked solve_bvp result (``raw.stacked``).
"""

from __future__ import annotations

import contextlib
import logging
import time
import warnings
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_bvp
from scipy.interpolate import CubicSpline

from maxload.errors import InvalidValueError
from maxload.indirect import blockjac
from maxload.indirect.arc_problem import (
    ARC_NODES,
    CHECK_SPLIT,
    STRUCTURE_TOLERANCE,
    MultiArcProblem,
    MultiArcSolution,
)
from maxload.indirect.bvp import BVP_TOLERANCE, TPBVPResult, package_result
from maxload.indirect.mesh import BC_TOLERANCE, SOLVE_TIME_LIMIT
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.indirect.status import TPBVPStatus
from maxload.indirect.switching import (
    SwitchingStructure,
    structure_from_interpolant,
    switching_structure,
)

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: solve_bvp tolerances of the stages before the requested one, each seeding the next [1]:
#: a Newton iteration far from the solution refines the mesh where it has not converged
#: yet, and solve_bvp never coarsens (wheeled-3link-strong at 30.1 kg: 75 nodes per arc
#: at 1e-3 directly, 50 through 1e-1 and 1e-2, 12.3 s against 13.6 s).
STAGED_TOLERANCES = (1e-1, 1e-2)
#: Default largest stacked mesh [nodes per arc] (:func:`solve_multiarc`'s ``max_nodes``):
#: the arcs share one mesh in s, so the arc that needs the most nodes sets it for all
#: (ur5-track-gravity at 24 kg from the single-arc solution: 186 per arc, 11 arcs).
MAX_ARC_NODES = 400
#: Solves from a new structure read off the last solution when its structure fails [1].
MAX_RESTRUCTURES = 2


class _TimeLimit(Exception):
    """Raised from the right-hand side when a solve exceeds its time limit."""


def _run(prob: MultiArcProblem, s, Y, p, tol: float, max_nodes: int, time_limit: float):
    """One stacked solve_bvp call (its own mesh refinement), or None past ``time_limit`` [s]."""
    deadline = time.perf_counter() + time_limit
    blocks = blockjac.available()
    context = blockjac.block_jacobian(prob.n) if blocks else contextlib.nullcontext()

    def fun(x, y, par):
        if time.perf_counter() > deadline:
            raise _TimeLimit
        return prob.rhs(x, y, par)

    jac = prob.jac_blocks if blocks else prob.jac
    if prob.K:
        args = dict(fun=fun, bc=prob.bc, p=p, fun_jac=jac, bc_jac=prob.bc_jac)
    else:  # no switch: solve_bvp calls without parameters and wants ∂f/∂y alone
        args = dict(
            fun=lambda x, y: fun(x, y, p),
            bc=lambda ya, yb: prob.bc(ya, yb, p),
            fun_jac=lambda x, y: jac(x, y, p)[0],
            bc_jac=lambda ya, yb: prob.bc_jac(ya, yb, p)[:2],
        )
    with warnings.catch_warnings(), context:
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            res = solve_bvp(x=s, y=Y, tol=tol, bc_tol=BC_TOLERANCE, max_nodes=max_nodes, **args)
        except _TimeLimit:
            return None
    if not prob.K:
        res.p = np.zeros(0)
    return res


def _guess_function(guess, problem: PMPProblem):
    """``y_of_t(t) -> (4m, N)`` in solver scaling from a TPBVP result, an object with
    ``tpbvp_guess(problem)`` (a direct result) or a ``(t, y)`` pair."""
    if isinstance(guess, TPBVPResult) and guess.raw is not None:
        c = problem.final_time / guess.final_time
        if abs(c - 1.0) > 1e-12:
            raise InvalidValueError("guess.final_time", guess.final_time, f"{problem.final_time}")
        return guess.raw.sol
    if hasattr(guess, "tpbvp_guess"):
        tg, yg = guess.tpbvp_guess(problem)
    elif isinstance(guess, tuple) and len(guess) == 2:
        tg, yg = (np.asarray(g, dtype=float) for g in guess)
    else:
        raise InvalidValueError(
            "guess", type(guess).__name__, "a TPBVPResult, a direct result or a (t, y) pair"
        )
    if yg.shape != (4 * problem.m, tg.size):
        raise InvalidValueError("guess", yg.shape, f"y of shape ({4 * problem.m}, {tg.size})")
    return lambda t: np.vstack([np.interp(t, tg, row) for row in yg])


def solve_multiarc(
    task: Task,
    payload: float,
    guess,
    *,
    structure: SwitchingStructure | object | None = None,
    final_time: float | None = None,
    tol: float | None = None,
    max_nodes: int | None = None,
    nodes_per_arc: int = ARC_NODES,
    time_limit: float = SOLVE_TIME_LIMIT,
    restructures: int = MAX_RESTRUCTURES,
) -> TPBVPResult:
    """Solve the TPBVP of §4.1 at one payload by the multi-arc formulation (module doc).

    Parameters
    ----------
    task
        The task.
    payload
        Payload [kg].
    guess
        States and costates to start from: a TPBVP result (single- or multi-arc), a
        min-cost direct result (states and multiplier costates; ``tpbvp_guess``) or a
        ``(t, y)`` pair in solver scaling.
    structure
        The switching structure, or a solution to read it from
        (:func:`~maxload.indirect.switching.switching_structure`, e.g. the direct
        solution at this payload); None: read from ``guess``.
    final_time
        Another t_f [s]; None: the task's.
    tol
        solve_bvp's relative residual tolerance (default the task's).
    max_nodes
        Largest mesh in physical time [nodes]: the stacked mesh in s may grow to
        ``max_nodes // (K + 1) + 1`` nodes.  Default :data:`MAX_ARC_NODES` per arc (the
        task's ``max_nodes`` is a single-arc budget: with the 30 arcs of a six-joint arm
        it would leave 34 nodes to each).
    nodes_per_arc
        Initial mesh nodes of each arc [1], ≥ 3.
    time_limit
        Wall-time limit of each solve_bvp call [s].
    restructures
        Further solves from the solution's own structure when it fails (module doc).

    Returns
    -------
    TPBVPResult
        ``raw`` is a :class:`MultiArcSolution`; ``attempts`` records each solve (its
        structure, arcs, switch times, status, nodes, time).  Status 7 when the solve
        converged but its structure does not hold.
    """
    t_start = time.perf_counter()
    problem = build_problem(task, payload, final_time=final_time)
    if problem.bounds is None:
        raise InvalidValueError("task.actuators", None, "DC-motor bounds to switch on")
    if not (isinstance(nodes_per_arc, int) and nodes_per_arc >= 3):
        raise InvalidValueError("nodes_per_arc", nodes_per_arc, "an integer ≥ 3")
    tol = task.solver.tol if tol is None else tol
    tol = BVP_TOLERANCE if tol is None else tol
    y_of_t = _guess_function(guess, problem)
    if structure is None:
        structure = switching_structure(guess, problem)
    elif not isinstance(structure, SwitchingStructure):
        structure = switching_structure(structure, problem)
    attempts: list[dict] = []
    raw, crossed = None, False
    for round_ in range(restructures + 1):
        prob = MultiArcProblem(problem, structure)
        s, Y, p = prob.initial(y_of_t, nodes_per_arc)
        cap = MAX_ARC_NODES if max_nodes is None else max(max_nodes // prob.arcs + 1, s.size)
        raw, detail = None, None
        stages = [k for k in STAGED_TOLERANCES if k > tol] + [tol]
        for k in stages:
            t0 = time.perf_counter()
            res = _run(prob, s, Y, p, k, cap, time_limit)
            if res is None:
                res = _stopped(s, Y, p)
            raw = prob.solution(res)
            crossed = bool(np.any(np.diff(prob.edges(raw.switch_times)) <= 0))
            if raw.status == TPBVPStatus.CONVERGED and (crossed or k == stages[-1]):
                detail = prob.violation(raw)
            if detail is not None:
                raw.status = int(TPBVPStatus.WRONG_STRUCTURE)
                raw.success = False
                raw.message = TPBVPStatus.WRONG_STRUCTURE.describe(detail=detail)
            attempts.append(
                {
                    "strategy": "multi-arc",
                    "stage": f"structure {round_}, tol {k:g}",
                    "arcs": prob.arcs,
                    "structure": structure.to_dict(),
                    "tol": k,
                    "status": raw.status,
                    "success": raw.status == TPBVPStatus.CONVERGED,
                    "nodes": int(raw.x.size),
                    "arc_nodes": int(res.x.size),
                    "iterations": int(res.niter),
                    "switch_times": raw.switch_times.tolist(),
                    "message": raw.message,
                    "time": time.perf_counter() - t0,
                }
            )
            log.debug("multi-arc %s: %s", attempts[-1]["stage"], raw.message)
            if raw.status != TPBVPStatus.CONVERGED:
                break
            s, Y, p = res.x, res.y, res.p  # each stage seeds the next, tighter one
        if detail is None or round_ == restructures:
            break
        if crossed:  # arcs vanished: merge them, and start again from the guess
            merged = structure.merged(raw.switch_times)
            if merged is None:
                break
            structure = merged
            continue
        grid = np.linspace(0.0, problem.final_time, raw.x.size * CHECK_SPLIT)
        structure = structure_from_interpolant(problem, raw.sol, np.union1d(grid, raw.x))
        y_of_t = raw.sol  # arcs split or merged where the solution crosses the bounds
    out = package_result(task, problem, raw, attempts, payload, time.perf_counter() - t_start)
    problem.forget()
    log.info(
        "multi-arc TPBVP m_p = %.4g kg: %s (%d arcs, %d nodes, %.3f s)",
        payload,
        "converged" if out.success else out.message,
        attempts[-1]["arcs"],
        out.nodes,
        out.solve_time,
    )
    return out


def _stopped(s, Y, p):
    """A stand-in solve_bvp result for a call stopped by its time limit (status 5)."""
    return SimpleNamespace(
        x=s,
        y=Y,
        p=p,
        sol=CubicSpline(s, Y, axis=1),  # a PPoly, (4, N − 1, n) coefficients as solve_bvp's
        status=int(TPBVPStatus.TIME_LIMIT),
        message=TPBVPStatus.TIME_LIMIT.message,
        niter=0,
        rms_residuals=None,
        success=False,
    )


__all__ = [
    "ARC_NODES",
    "MAX_ARC_NODES",
    "MAX_RESTRUCTURES",
    "STRUCTURE_TOLERANCE",
    "MultiArcProblem",
    "MultiArcSolution",
    "SwitchingStructure",
    "solve_multiarc",
    "switching_structure",
]
