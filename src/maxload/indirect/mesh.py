"""solve_bvp one mesh at a time, and the meshes of warm starts (§4.2).

:func:`_run` runs scipy's ``solve_bvp`` on one mesh at a time and refines the
mesh itself by solve_bvp's own rule, so a run can stop early when it diverges
(status 6) or runs out of time (status 5), and can split the last few bad
intervals more finely than solve_bvp would (the end game).  The helpers below
build the meshes of warm starts: :func:`coarsen_guess` (a previous solution on
fewer nodes), :func:`rescale_guess` (another final time),
:func:`refine_guess` (a finer mesh for the ``"fine mesh"`` strategy) and
:func:`grade_guess` (boundary layers of a stiff problem resolved from the start).

Stiff problems
--------------
The state–costate system of Eq. 25–31 has modes as fast as λ ≈ √(W₂/R)·Z: a joint
of small inertia (a wrist) under a velocity weight W₂ and a torque weight R has
boundary layers of width 1/λ at t = 0 and t = t_f, where its velocity leaves and
reaches rest.  On the bundled real arms λ·t_f is 3.7·10³ (UR5), 8.7·10³ (TIAGo) and
10⁴ (Panda) against 100–200 on the paper's cases.  A guess on a uniform mesh (a
direct solution on 60–100 nodes, the 21-node quintic) has its first interval a
hundred layer widths long; solve_bvp's residuals are then above 100 tol nearly
everywhere, it splits every interval in three (UR5 at 14.9 kg: 60 → 178 → 532
nodes) and reaches the node limit or a 500-node mesh after eight mesh iterations.
:func:`grade_guess` merges a mesh graded geometrically into both ends (first
interval :data:`LAYER_INTERVAL`/λ) and a uniform one into the guess's: UR5 at 14.9 kg
from the min-cost direct guess, 16.7 s and 523 nodes → 6.6 s and 308 nodes.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_bvp

from maxload.indirect.status import TPBVPStatus

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem

log = logging.getLogger(__name__)

#: Tolerance on the boundary-condition residuals [rad, rad/s].
BC_TOLERANCE = 1e-9
#: Fine-mesh guess (:func:`refine_guess`): sub-intervals per interval of the guess [1] ...
FINE_MESH_SPLIT = 2
#: ... merged with a uniform mesh of this many nodes [1].
FINE_MESH_NODES = 201
#: Shortest mesh interval of a refined guess, relative to the time span [1].
MIN_INTERVAL = 1e-9
#: Wall-time limit of one solve_bvp call [s]: past it the call stops with status 5.
SOLVE_TIME_LIMIT = 60.0
#: A run is diverging (status 6) when its largest relative residual is above this [1] ...
#: (10⁶ times solve_bvp's tolerance: a run on wheeled-3link-strong went 38 → 599, by ×16, and
#: then converged; the diverging Case 1 probes pass 10³ by ×10–10³ on their way to max_nodes)
DIVERGENCE_RESIDUAL = 1000.0
#: ... and has grown by this factor over one mesh refinement [1] (:func:`diverging`).
DIVERGENCE_GROWTH = 10.0
#: A problem is stiff when its fastest mode λ (largest real part of an eigenvalue of the
#: state–costate Jacobian at the guess) times t_f exceeds this [1] (module doc) ...
STIFF_PRODUCT = 1000.0
#: ... the first and last intervals of a graded mesh are this fraction of 1/λ [1] ...
LAYER_INTERVAL = 0.2
#: ... and the intervals grow geometrically by this factor into the interior [1] ...
LAYER_GROWTH = 1.3
#: ... up to the spacing of a uniform mesh of this many nodes, merged in [nodes].
STIFF_INTERIOR_NODES = 101
#: Guess nodes at which λ is estimated (uniform over the guess) [nodes].
STIFFNESS_SAMPLES = 5
#: End-game refinement: when no interval is worse than 100 tol and at most
#: :data:`TAIL_INTERVALS` are above tol, each of those is split in this many parts [1]
#: instead of solve_bvp's 2 (module doc) ...
TAIL_SPLIT = 4
#: ... [intervals].
TAIL_INTERVALS = 16


class _TimeLimit(Exception):
    """Raised from the right-hand side when a solve_bvp call exceeds its time limit."""


@dataclass
class _Stopped:
    """What :func:`_run` returns for a solve_bvp call stopped by its time limit."""

    x: np.ndarray
    y: np.ndarray
    status: int = TPBVPStatus.TIME_LIMIT
    message: str = TPBVPStatus.TIME_LIMIT.message
    niter: int = 0
    rms_residuals: np.ndarray | None = None
    success: bool = False

    def sol(self, t):
        t = np.asarray(t, dtype=float)
        out = np.vstack([np.interp(t.ravel(), self.x, row) for row in self.y])
        return out.reshape((self.y.shape[0], *t.shape))


def _insertions(rms: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """solve_bvp's refinement rule: one node in intervals with tol < r < 100 tol, two above."""
    return (
        np.nonzero((rms > tol) & (rms < 100 * tol))[0],
        np.nonzero(rms >= 100 * tol)[0],
    )


def _refined(x: np.ndarray, insert_1: np.ndarray, insert_2: np.ndarray) -> np.ndarray:
    """The mesh x with solve_bvp's insertions: midpoints, and thirds (its ``modify_mesh``)."""
    return np.sort(
        np.hstack(
            (
                x,
                0.5 * (x[insert_1] + x[insert_1 + 1]),
                (2 * x[insert_2] + x[insert_2 + 1]) / 3,
                (x[insert_2] + 2 * x[insert_2 + 1]) / 3,
            )
        )
    )


def _split(x: np.ndarray, intervals: np.ndarray, parts: int) -> np.ndarray:
    """The mesh x with each of ``intervals`` split in ``parts`` equal parts."""
    h = x[intervals + 1] - x[intervals]
    extra = [x[intervals] + h * (j / parts) for j in range(1, parts)]
    return np.sort(np.concatenate([x, *extra]))


def diverging(residuals: list[float]) -> bool:
    """Whether a refinement history (largest relative residual per mesh) is diverging.

    True when the last residual is above :data:`DIVERGENCE_RESIDUAL` and at least
    :data:`DIVERGENCE_GROWTH` times the one before: the Newton iterate is moving
    away from a solution while solve_bvp splits nearly every interval in three.
    """
    return (
        len(residuals) >= 2
        and residuals[-1] > DIVERGENCE_RESIDUAL
        and residuals[-1] >= DIVERGENCE_GROWTH * residuals[-2]
    )


def _run(
    problem: PMPProblem,
    t: np.ndarray,
    y: np.ndarray,
    tol: float,
    max_nodes: int,
    analytic_jacobian: bool = True,
    time_limit: float = SOLVE_TIME_LIMIT,
    divergence_stop: bool = True,
    tail_split: bool = True,
):
    """solve_bvp, one mesh at a time, stopped early when diverging or after ``time_limit`` [s].

    Each solve_bvp call gets ``max_nodes`` equal to its mesh size, so it runs
    Newton's method on that mesh and returns (status 1, ``MAX_NODES``) as soon as it
    would refine; the mesh is then refined here by solve_bvp's own rule
    (:func:`_insertions`, :func:`_refined`) and the solution's spline
    interpolated on it, exactly what its internal loop does (with both options
    off, bit for bit).  Two differences:

    * ``divergence_stop``: a run whose residual :func:`diverging` says is
      diverging stops with status 6 instead of tripling its mesh until
      ``max_nodes`` (a diverging Case 1 probe: 56 → 166 → 496 nodes, a third of
      a search's time).
    * ``tail_split``: the end game.  Where the torques switch between free and
      saturated the right-hand side has a kink, and solve_bvp's one node per bad
      interval takes a mesh iteration per halving there (Case 1 at 10 kg:
      76 → 77 → 78 → 79 → 80 nodes, a full Newton solve each).  When no interval
      is above 100 tol and at most :data:`TAIL_INTERVALS` are above tol, each is
      split in :data:`TAIL_SPLIT` parts instead (Case 1 at 10 kg: 8 → 6 mesh
      iterations; a Fig. 1 search on Case 1 86 → 64, on puma-track 79 → 55).
      Convergence is still solve_bvp's: every interval's residual ≤ tol.

    Status 5: stopped by the time limit.
    """
    deadline = time.perf_counter() + time_limit

    def fun(tt, yy):
        if time.perf_counter() > deadline:
            raise _TimeLimit
        return problem.rhs(tt, yy)

    kw = dict(
        fun_jac=problem.jac if analytic_jacobian else None,
        bc_jac=problem.bc_jac,
        tol=tol,
        bc_tol=BC_TOLERANCE,
    )
    iterations = 0
    residuals: list[float] = []
    t = np.asarray(t, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            while True:
                res = solve_bvp(fun, problem.bc, t, y, max_nodes=t.size, **kw)
                iterations += res.niter
                res.niter = iterations
                residuals.append(float(np.max(res.rms_residuals)))
                if res.status != TPBVPStatus.MAX_NODES:
                    return res
                insert_1, insert_2 = _insertions(res.rms_residuals, tol)
                if t.size + insert_1.size + 2 * insert_2.size > max_nodes:
                    return res  # status 1, as solve_bvp's own
                if divergence_stop and diverging(residuals):
                    res.status, res.success = TPBVPStatus.DIVERGING, False
                    res.message = TPBVPStatus.DIVERGING.describe(
                        before=residuals[-2], after=residuals[-1], nodes=t.size
                    )
                    log.debug("solve_bvp stopped: %s", res.message)
                    return res
                tail = tail_split and insert_2.size == 0 and insert_1.size <= TAIL_INTERVALS
                if tail and t.size + (TAIL_SPLIT - 1) * insert_1.size <= max_nodes:
                    t = _split(res.x, insert_1, TAIL_SPLIT)
                else:
                    t = _refined(res.x, insert_1, insert_2)
                y = res.sol(t)
        except _TimeLimit:
            log.info("solve_bvp stopped after %.3g s (time limit)", time_limit)
            return _Stopped(t, np.asarray(y, dtype=float))


def coarsen_guess(raw, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """A warm start from a previous solution on at most ``nodes`` mesh points.

    solve_bvp only refines meshes; handing it the previous (dense) mesh makes
    meshes grow from probe to probe.  The previous solution's interpolant is
    evaluated on a coarser mesh that keeps its node density profile (every
    k-th node), and solve_bvp refines where the new solution needs it.
    """
    t = raw.x
    if t.size <= nodes:
        return t, raw.y
    k = int(np.ceil(t.size / nodes))
    tc = t[::k]
    if tc[-1] != t[-1]:
        tc = np.append(tc, t[-1])
    return tc, raw.sol(tc)


def rescale_guess(
    guess: tuple[np.ndarray, np.ndarray], final_time: float
) -> tuple[np.ndarray, np.ndarray]:
    """Stretch a (t, y) guess to a new final time (for minimum-time searches)."""
    t, y = guess
    c = final_time / t[-1]
    y = y.copy()
    m = y.shape[0] // 4
    y[m : 2 * m] /= c
    return t * c, y


def refine_guess(
    guess: tuple[np.ndarray, np.ndarray], split: int = FINE_MESH_SPLIT, nodes: int = FINE_MESH_NODES
) -> tuple[np.ndarray, np.ndarray]:
    """A finer initial mesh: every interval of ``guess`` split in ``split``, plus a uniform mesh.

    Parameters
    ----------
    guess
        ``(t, y)``: mesh (N,) [s] and values (n, N).
    split
        Sub-intervals per interval of the guess [1].
    nodes
        Nodes of the uniform mesh merged in [1].

    Returns
    -------
    t : (N',) [s], y : (n, N')
        ``y`` linearly interpolated on the finer mesh.
    """
    t, y = guess
    sub = np.linspace(0.0, 1.0, split + 1)[:-1]
    fine = (t[:-1, None] + np.diff(t)[:, None] * sub).ravel()
    fine = np.union1d(fine, np.linspace(t[0], t[-1], nodes)[1:-1])
    # drop nodes closer than a tiny fraction of the span to their left neighbour (uniform
    # nodes that coincide with guess nodes up to rounding): solve_bvp's residuals on an
    # interval of length ~1e-16 are NaN, and it then refines four nodes at a time
    keep = np.diff(fine, prepend=-np.inf) > MIN_INTERVAL * (t[-1] - t[0])
    fine = np.append(fine[keep], t[-1])
    if fine[-1] - fine[-2] <= MIN_INTERVAL * (t[-1] - t[0]):
        fine = np.delete(fine, -2)
    return fine, np.vstack([np.interp(fine, t, row) for row in y])


def fastest_mode(problem: PMPProblem, t: np.ndarray, y: np.ndarray) -> float:
    """λ: the largest real part of an eigenvalue of ∂f/∂y at a few nodes of a guess [1/s].

    :data:`STIFFNESS_SAMPLES` nodes spread over the guess; the problem's evaluation
    counters are left as they were (this is no solve).

    Parameters
    ----------
    problem
    t : (N,) [s], y : (4m, N)
        The guess, in solver scaling.
    """
    idx = np.unique(np.linspace(0, t.size - 1, min(STIFFNESS_SAMPLES, t.size)).astype(int))
    jac_calls = problem.counters["jac"]
    J = problem.jac(t[idx], y[:, idx])
    problem.counters["jac"] = jac_calls
    lam = max(float(np.max(np.linalg.eigvals(J[:, :, k]).real)) for k in range(idx.size))
    return max(lam, 0.0)


def layered_mesh(t: np.ndarray, lam: float) -> np.ndarray:
    """The mesh ``t`` [s] with boundary layers of a mode of rate ``lam`` [1/s] resolved.

    Merges a uniform mesh of :data:`STIFF_INTERIOR_NODES` nodes and, at both ends,
    nodes whose spacing starts at :data:`LAYER_INTERVAL`/λ and grows by
    :data:`LAYER_GROWTH` up to the uniform spacing; the nodes of ``t`` are kept
    exactly, a new node closer than :data:`MIN_INTERVAL` of the span to another left out.
    """
    t0, tf = float(t[0]), float(t[-1])
    span = tf - t0
    h_uniform = span / (STIFF_INTERIOR_NODES - 1)
    h = LAYER_INTERVAL / lam
    offsets = [0.0]
    while h < h_uniform and offsets[-1] + h < 0.5 * span:
        offsets.append(offsets[-1] + h)
        h *= LAYER_GROWTH
    layer = np.array(offsets[1:])
    extra = np.unique(
        np.concatenate([np.linspace(t0, tf, STIFF_INTERIOR_NODES), t0 + layer, tf - layer])
    )
    extra = extra[np.diff(extra, prepend=-np.inf) > MIN_INTERVAL * span]
    # the guess's own nodes kept exactly; a new node that close to one of them is left out
    k = np.clip(np.searchsorted(t, extra), 1, t.size - 1)
    near = np.minimum(np.abs(extra - t[k - 1]), np.abs(extra - t[k]))
    return np.union1d(t, extra[near > MIN_INTERVAL * span])


def grade_guess(
    problem: PMPProblem, guess: tuple[np.ndarray, np.ndarray], sol=None
) -> tuple[np.ndarray, np.ndarray]:
    """A stiff problem's guess on a mesh that resolves its boundary layers (module doc).

    Unchanged (the same objects) when the problem is not stiff (λ·t_f ≤
    :data:`STIFF_PRODUCT`, :func:`fastest_mode`) or the guess's mesh is already graded
    (its first and last intervals no longer than the layer's first one).

    Parameters
    ----------
    problem
    guess
        ``(t, y)`` in solver scaling.
    sol
        ``sol(t) -> y``, the interpolant the guess came from (a previous solution's
        cubic); None: ``y`` is interpolated linearly.
    """
    t, y = guess
    t = np.asarray(t, dtype=float)
    lam = fastest_mode(problem, t, y)
    if lam * (t[-1] - t[0]) <= STIFF_PRODUCT:
        return guess
    h_layer = LAYER_INTERVAL / lam
    if t[1] - t[0] <= h_layer * (1.0 + 1e-9) and t[-1] - t[-2] <= h_layer * (1.0 + 1e-9):
        return guess
    fine = layered_mesh(t, lam)
    if sol is not None:
        yy = np.asarray(sol(fine), dtype=float)
    else:
        yy = np.vstack([np.interp(fine, t, row) for row in y])
    # keep the guess's values at its own nodes (its boundary states exact)
    at = np.searchsorted(fine, t)
    ok = (at < fine.size) & (fine[np.minimum(at, fine.size - 1)] == t)
    yy[:, at[ok]] = y[:, ok]
    log.debug(
        "stiff problem (lambda %.3g 1/s, lambda t_f %.3g): guess mesh %d -> %d nodes",
        lam,
        lam * (t[-1] - t[0]),
        t.size,
        fine.size,
    )
    return fine, yy


__all__ = [
    "BC_TOLERANCE",
    "DIVERGENCE_GROWTH",
    "DIVERGENCE_RESIDUAL",
    "FINE_MESH_NODES",
    "FINE_MESH_SPLIT",
    "LAYER_GROWTH",
    "LAYER_INTERVAL",
    "MIN_INTERVAL",
    "SOLVE_TIME_LIMIT",
    "STIFFNESS_SAMPLES",
    "STIFF_INTERIOR_NODES",
    "STIFF_PRODUCT",
    "TAIL_INTERVALS",
    "TAIL_SPLIT",
    "coarsen_guess",
    "diverging",
    "fastest_mode",
    "grade_guess",
    "layered_mesh",
    "refine_guess",
    "rescale_guess",
]
