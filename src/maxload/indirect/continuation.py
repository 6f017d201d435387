"""Continuations of the TPBVP: the smoothed saturation's stages and the R descent.

Both follow one branch of solutions of the state–costate system of Eq. 25–31 from
an easier problem to the task's: the smoothed saturation raises the sharpness of a
smooth clip back to the exact clip of Eq. 32 (:func:`sharpness_steps`); the R descent
(:func:`r_descent`) lowers the control weight R of Eq. 26 from a raised value back to
the task's, in adaptive steps (with the joint-limit barrier's weight, which the task sets
relative to R: :func:`raised_problem`).

The R descent
-------------
Near the maximum payload the torques of Eq. 32 ride on their bounds (Eq. 24) almost
everywhere: the control is nearly bang-bang, the fastest mode √(W₂/R)·Z of the
state–costate system is stiff, and a TPBVP from the min-cost direct guess at the
task's R may find no Newton basin at all.  With R raised the same payload's optimum
is smoother (fewer and wider saturated arcs, a slower fastest mode) and converges
from the direct guess of *that* problem (the min-cost NLP solved with the raised
R, whose costates are that problem's); its solution is then carried down to the
task's R, each stage warm-started from the last converged one.  Costates are
solved for divided by s = mean(diag R) (:mod:`maxload.indirect.pmp`), so a stage's
solution in solver scaling is a guess of the next, smaller R's.

Two details decide whether the descent arrives (``tiago-planar-gravity`` at 15.3 kg,
the direct guess at the task's R failing; BENCHMARKS.md):

- **the steps adapt**: R falls by :data:`R_DESCENT_RATIO` per stage at most; a stage
  that fails is retried with the square root of the ratio, a converged one lets it
  grow again by :data:`R_DESCENT_GROWTH`, and the descent stops once the ratio falls
  below :data:`R_DESCENT_SMALLEST_RATIO`;
- **each stage starts on a thinned mesh**: solve_bvp only ever adds nodes, so a
  stage started on the previous stage's whole mesh keeps every node it ever needed
  (switching points move as R falls) and the mesh grows stage by stage until the
  node limit (745 → 4000 nodes over eight stages, the last ones failing on it); the
  previous solution at every k-th node (:func:`thin_guess`, at most
  :data:`R_DESCENT_GUESS_NODES`) keeps its density profile and lets solve_bvp add
  what the new stage needs (the same solution: 3816 nodes from its predecessor's
  mesh, 1211 from the thinned one).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from maxload.indirect.mesh import grade_guess

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem

log = logging.getLogger(__name__)

#: Factors by which R is raised at the start of the ``"R continuation"`` strategy.
R_CONTINUATION = (1e4, 1e3, 1e2, 1e1, 1.0)
#: Smoothed-saturation continuation: sharpness × mean stall torque at each stage [1].
SHARPNESS_STEPS = (10.0, 100.0, 1e3, 1e4)
#: The factor on R at which the R descent's direct guess is solved [1].
R_DESCENT_START = 10.0
#: The R descent's first and largest ratio between the R of consecutive stages [1] ...
R_DESCENT_RATIO = 1.3
#: ... a converged stage multiplies the ratio by this (up to :data:`R_DESCENT_RATIO`) [1],
R_DESCENT_GROWTH = 1.5
#: a failed one takes its square root; the descent stops below this ratio [1].
R_DESCENT_SMALLEST_RATIO = 1.02
#: Each R-descent stage starts from the previous solution on at most this many nodes [1].
R_DESCENT_GUESS_NODES = 600


def sharpness_steps(problem: PMPProblem) -> list[float]:
    """The sharpness values [1/(N·m)] of the smoothed-saturation continuation.

    :data:`SHARPNESS_STEPS` divided by the mean stall torque: the smooth clip
    of :func:`maxload.indirect.pmp.smooth_clip` rounds each bound over a torque band of
    about 1/sharpness, i.e. over 10 %, 1 %, 0.1 % and 0.01 % of the stall
    torque; the continuation ends with the exact clip of Eq. 32.
    """
    k1 = float(np.mean(problem.bounds.k1))
    return [c / k1 for c in SHARPNESS_STEPS]


def raised_problem(problem: PMPProblem, factor: float) -> PMPProblem:
    """The problem of the task with R × ``factor``: R and the joint-limit barrier's weight.

    The barrier's weight is set relative to the motors' stall cost, which is linear in R
    (:func:`maxload.indirect.limits.task_penalty`), so this is the problem
    ``build_problem`` makes of the task with R raised, the one whose min-cost NLP gives
    the descent's first guess; the trade-off between torque and limits stays the task's
    along the descent.
    """
    changes: dict = {"R": problem.R * factor}
    if problem.limit_penalty is not None:
        pen = problem.limit_penalty
        changes["limit_penalty"] = dataclasses.replace(pen, weight=pen.weight * factor)
    return problem.with_options(**changes)


def thin_guess(t: np.ndarray, y: np.ndarray, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Every k-th node of a solution ``(t, y)``, at most ``nodes`` of them, the last kept.

    The values at the nodes kept are the solution's own (no interpolation), and the
    mesh keeps the density profile of the solution's (its layers and switches).
    """
    if t.size <= nodes:
        return t, y
    k = math.ceil(t.size / nodes)
    keep = np.arange(0, t.size, k)
    if keep[-1] != t.size - 1:
        keep = np.append(keep, t.size - 1)
    return t[keep], y[:, keep]


def r_descent(
    problem: PMPProblem,
    guess: tuple[np.ndarray, np.ndarray],
    start: float,
    attempt: Callable,
    *,
    max_nodes: int,
) -> tuple[object, bool]:
    """The TPBVP at the task's R from a guess at R × ``start``, R lowered in adaptive steps.

    Parameters
    ----------
    problem
        The PMP problem at the task's R.
    guess
        ``(t, y)`` in solver scaling, a guess of the problem with R × ``start`` (the
        min-cost direct solution of that problem).
    start
        The factor on R of the first stage [1], ≥ 1.
    attempt
        ``attempt(prob, t, y, stage, factor, nodes=...) -> (res, ok)``: one solve_bvp
        run, recorded (:func:`maxload.indirect.bvp.solve_problem`'s).
    max_nodes
        The largest mesh of each stage [nodes].

    Returns
    -------
    res, ok
        The last converged stage's result when the task's R was reached (``ok``), else
        the last failed stage's.
    """

    def at(factor: float) -> PMPProblem:
        return problem if factor == 1.0 else raised_problem(problem, factor)

    factor = max(1.0, float(start))
    first = at(factor)
    res, ok = attempt(first, *grade_guess(first, guess), "R descent", factor, nodes=max_nodes)
    if not ok:
        return res, False
    best, ratio = res, R_DESCENT_RATIO
    while factor > 1.0:
        lower = max(1.0, factor / ratio)
        prob = at(lower)
        t, y = grade_guess(prob, thin_guess(best.x, best.y, R_DESCENT_GUESS_NODES))
        res, ok = attempt(prob, t, y, "R descent", lower, nodes=max_nodes)
        if ok:
            best, factor = res, lower
            ratio = min(ratio * R_DESCENT_GROWTH, R_DESCENT_RATIO)
            continue
        ratio = math.sqrt(ratio)
        if ratio < R_DESCENT_SMALLEST_RATIO:
            log.debug("R descent stopped at R x %.4g (step ratio %.4g)", factor, ratio)
            return res, False
    return best, True


__all__ = [
    "R_CONTINUATION",
    "R_DESCENT_GROWTH",
    "R_DESCENT_GUESS_NODES",
    "R_DESCENT_RATIO",
    "R_DESCENT_SMALLEST_RATIO",
    "R_DESCENT_START",
    "SHARPNESS_STEPS",
    "r_descent",
    "raised_problem",
    "sharpness_steps",
    "thin_guess",
]
