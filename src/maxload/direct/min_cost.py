"""The min-cost direct pre-solve: Eq. 26 minimised by collocation, costates from its multipliers.

:func:`solve_min_cost` solves, at a *fixed* payload, the same regularised problem the
TPBVP of :mod:`maxload.indirect` solves (Eq. 26's cost, with the joint-limit barrier P
added to L under ``[limits] indirect = "penalty"`` as the TPBVP adds it, the same
dynamics, boundary states, DC-motor bounds and base-drive bound; the costate mapping
below holds with that L), by the transcription the maximum-payload
NLP uses (:class:`~maxload.direct.transcription.DirectTranscription` with
``objective="cost"``).  Its states and the costates estimated from its multipliers
seed solve_bvp (von Stryk and Bulirsch's DIRCOL → multiple shooting).

Costates from the multipliers (trapezoidal)
-------------------------------------------
The NLP minimises f = J / s (s = mean(diag R)) with the defects divided by h,
``g_k = (x_{k+1} − x_k) / h − (φ_k + φ_{k+1}) / 2`` (x = [q, v], φ = [v, a]), and
CasADi's Lagrangian ``f + Σ_k λ_kᵀ g_k + (bound terms)``.  J's quadrature is
``Σ_k h (L_k + L_{k+1}) / 2``.  Stationarity in an interior node's x_k:

    (h / s) ∂L_k/∂x + (λ_{k−1} − λ_k) / h − ½ (λ_{k−1} + λ_k)ᵀ ∂φ_k/∂x + (bound terms) = 0.

Multiply by s / h and write ψ_{k+½} = −s λ_k / h:

    (ψ_{k+½} − ψ_{k−½}) / h = −∂L/∂x − ψ̄ᵀ ∂φ/∂x − (bound terms),

the trapezoidal discretisation of ψ̇ = −∂H/∂x.  So the costate on interval k (at its
midpoint) is ``ψ_{k+½} = −s λ_k / h``: minus the multiplier, divided by the quadrature
weight h of the interval (the cost's weight per interval; h once more because the
defects are divided by h, i.e. weighted 1/h) and multiplied back by the objective
scale.  At the interior nodes the estimate is the mean of the two neighbouring
intervals, at t₀ and t_f the one interval's value: first order in h.

With the torque eliminated (controls a, ``u = RNEA``), the bound terms are the torque
bounds' multipliers times the bounds' x-derivatives, K₂ included: the KKT form of
:mod:`maxload.indirect.pmp` (``bound_sensitivity=True``).  The costates are those of
the paper's Hamiltonian all the same: they are the value function's gradient in x,
which does not depend on how the control is parametrised.

Hermite–Simpson: the same mapping is applied to the Simpson rows of each interval
(``ψ ≈ −s λ^S_k / h``), the midpoints taking the interval's value; the Hermite rows'
multipliers are not used.  Measured on Case 1 at 10 kg against the TPBVP (not pinned
by a test): the largest costate error 6.7 % → 3.4 % of max |ψ| at 25 → 50 nodes (first
order, as the trapezoidal estimate), J within 9e-6 → 5e-8 relative (fourth order).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from maxload.direct.solve import DIRECT_TOLERANCE, DirectResult, solve_transcription
from maxload.direct.transcription import DEFAULT_NODES, DirectTranscription
from maxload.errors import InvalidValueError
from maxload.indirect.cold import register_cold_guess
from maxload.task import task_at
from maxload.trajectory import Trajectory, short_repr

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Mesh nodes of the first min-cost NLP a TPBVP guess is built from (cold starts and
#: probes; :func:`solve_min_cost_guess` refines it when the TPBVP is stiff).
COLD_GUESS_NODES = DEFAULT_NODES
#: Largest λ·h of a search probe's min-cost guess, λ the TPBVP's fastest mode [1]
#: (:func:`guess_nodes`) ...
GUESS_MODE_STEP = 1.0
#: ... and the most nodes its mesh gets [nodes].
GUESS_NODES_MAX = 800


@dataclass(repr=False)
class MinCostResult(DirectResult):
    """Result of :func:`solve_min_cost`: a :class:`DirectResult` at a fixed payload.

    Attributes (beyond :class:`DirectResult`'s)
    ----------
    cost : float
        Eq. 26's J of the discrete solution by the scheme's quadrature [cost units].
    costate : (2m, P)
        ψ = [ψ₁; ψ₂] at the collocation points in the units of the task's cost (as
        :attr:`maxload.indirect.bvp.TPBVPResult.costate`), from the multipliers of the
        collocation constraints (module docstring).
    scale : float
        s = mean(diag R), the scaling of the NLP's objective and of the TPBVP's costates.
    """

    cost: float = float("nan")
    costate: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    scale: float = 1.0

    def __repr__(self) -> str:
        return short_repr(self, ("success", "status", "payload", "cost", "method", "nodes"))

    def tpbvp_guess(self, problem: PMPProblem) -> tuple[np.ndarray, np.ndarray]:
        """A TPBVP guess ``(t, y)`` in ``problem``'s scaling: these states and costates.

        On the NLP's nodes; the states by :meth:`state` (boundary states exact), the
        costates linear between the node estimates, divided by ``problem.scale``.
        """
        m = problem.m
        t = np.linspace(0.0, problem.final_time, self.nodes)
        tt = np.clip(t * self.final_time / problem.final_time, 0.0, self.final_time)
        x = self.state(tt)
        x[m:] *= self.final_time / problem.final_time
        psi = np.array([np.interp(tt, self.t, row) for row in self.costate])
        y = np.vstack([x, psi / problem.scale])
        y[: 2 * m, 0] = problem.x0
        y[: 2 * m, -1] = problem.xf
        return t, y

    def summary(self) -> dict:
        """JSON-friendly summary (no arrays)."""
        return {**super().summary(), "cost": float(self.cost)}


def costates_from_multipliers(prob: DirectTranscription, lam_coll: np.ndarray) -> np.ndarray:
    """ψ (2m, P) at the collocation points from the collocation multipliers (module doc).

    Parameters
    ----------
    prob
        The ``objective="cost"`` transcription solved.
    lam_coll : (rows, nodes − 1)
        CasADi's multipliers of the collocation rows (``DirectResult.multipliers
        ["collocation"]``).
    """
    m, h = prob.m, prob.h
    s = 1.0 / prob.cost_scale
    if prob.method == "trapezoidal":
        lam = lam_coll  # rows [q, v]
    else:
        lam = np.vstack([lam_coll[:m], lam_coll[2 * m : 3 * m]])  # Simpson rows of q, v
    mid = -s * lam / h  # (2m, nodes − 1): ψ at the interval midpoints
    nodes = np.empty((2 * m, prob.nodes))
    nodes[:, 0], nodes[:, -1] = mid[:, 0], mid[:, -1]
    nodes[:, 1:-1] = 0.5 * (mid[:, :-1] + mid[:, 1:])
    if prob.method == "trapezoidal":
        return nodes
    out = np.empty((2 * m, prob.P))
    out[:, ::2] = nodes
    out[:, 1::2] = mid
    return out


def solve_min_cost(
    task: Task,
    payload: float,
    nodes: int = DEFAULT_NODES,
    method: Literal["trapezoidal", "hermite-simpson"] = "trapezoidal",
    final_time: float | None = None,
    warm_start: Trajectory | None = None,
    *,
    tol: float = DIRECT_TOLERANCE,
    max_iter: int = 3000,
    verbose: bool = False,
) -> MinCostResult:
    """Minimise Eq. 26's cost at a fixed payload by direct collocation (module docstring).

    Parameters
    ----------
    task
        The task (its W₁, W₂, R, bounds and boundary states).
    payload
        The fixed payload [kg], ≥ 0.
    nodes
        Mesh nodes (uniform), ≥ 3.
    method
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    final_time
        Another t_f [s] (the task re-timed); None: the task's.
    warm_start
        A previous direct or TPBVP solution at the same final time; default the quintic.
    tol, max_iter, verbose
        IPOPT settings as in :func:`~maxload.direct.solve.max_payload_direct`.

    Returns
    -------
    MinCostResult
        Non-convergence is a status (``success = False``), never an exception.
    """
    t_start = time.perf_counter()
    if not (np.isfinite(tol) and tol > 0):
        raise InvalidValueError("tol", tol, "a tolerance > 0")
    if final_time is not None:
        task = task_at(task, final_time)
    prob = DirectTranscription(task, nodes, method, objective="cost", payload=payload)
    result = solve_transcription(
        prob, warm_start, tol=tol, max_iter=max_iter, verbose=verbose, result_type=MinCostResult
    )
    w = prob.pack(result.payload, result.q, result.v, result.a)
    result.cost = prob.cost(w)
    result.scale = 1.0 / prob.cost_scale
    result.costate = costates_from_multipliers(prob, result.multipliers["collocation"])
    result.solve_time = time.perf_counter() - t_start
    log.info(
        "min-cost direct %s, %d nodes, m_p = %.5g kg: J = %.6g, %s (%d iterations, %.2f s)",
        method,
        prob.nodes,
        result.payload,
        result.cost,
        result.message,
        result.iterations,
        result.solve_time,
    )
    return result


def guess_nodes(task: Task, payload: float, coarse: MinCostResult) -> int:
    """Uniform mesh nodes on which a min-cost guess resolves the TPBVP's fastest mode.

    λ is the largest growth rate of the state–costate system along ``coarse``'s guess
    (:func:`~maxload.indirect.mesh.fastest_mode`); its layers at t₀ and t_f are 1/λ
    wide, and the costate estimate, first order in h, is a guess for them only where
    λ h ≲ 1.  So ``ceil(λ t_f / GUESS_MODE_STEP) + 1`` nodes, at least ``coarse``'s, at
    most :data:`GUESS_NODES_MAX`.  Measured: 100 nodes stay on Case 1 near its limit and on
    the single link, 168 on ``wheeled-3link-strong`` at 30 kg; λ·t_f is 541 / 595 / 732 on
    the UR5, Panda and TIAGo tasks with their rotor inertia, where the 100-node guess did
    not converge the TPBVP at 97–99 % of the direct limit and 300 or 600 nodes did
    (BENCHMARKS.md).
    """
    from maxload.indirect.mesh import fastest_mode
    from maxload.indirect.pmp import build_problem

    problem = build_problem(task, float(payload))
    t, y = coarse.tpbvp_guess(problem)
    lam = fastest_mode(problem, t, y)
    wanted = math.ceil(lam * float(task.final_time) / GUESS_MODE_STEP) + 1
    return int(min(GUESS_NODES_MAX, max(int(coarse.nodes), wanted)))


def solve_min_cost_guess(
    task: Task,
    payload: float,
    warm_start: Trajectory | None = None,
    final_time: float | None = None,
) -> MinCostResult:
    """The min-cost NLP at ``payload`` [kg] on a mesh that resolves the TPBVP's fastest mode.

    First on :data:`COLD_GUESS_NODES` nodes (from ``warm_start``), then, when
    :func:`guess_nodes` asks for more, again on that many, warm-started from the first;
    the finer solution when it converged, else the first.  This is the guess a payload
    probe's ``"direct guess"`` and a cold start's ``"min-cost direct"`` rung start the
    TPBVP from.  ``final_time``: another t_f [s] (the task re-timed); None: the task's.
    """
    if final_time is not None:
        task = task_at(task, final_time)
    coarse = solve_min_cost(task, payload, nodes=COLD_GUESS_NODES, warm_start=warm_start)
    if not coarse.success:
        return coarse
    nodes = guess_nodes(task, payload, coarse)
    if nodes <= coarse.nodes:
        return coarse
    fine = solve_min_cost(task, payload, nodes=nodes, warm_start=coarse)
    return fine if fine.success else coarse


def _cold_guess(task: Task, payload: float, final_time: float) -> tuple[MinCostResult | None, dict]:
    """The ``"min-cost direct"`` rung of a cold TPBVP start (:mod:`maxload.indirect.cold`)."""
    r = solve_min_cost_guess(task, payload, final_time=final_time)
    record = {
        "status": int(r.status),
        "success": bool(r.success),
        "nodes": int(r.nodes),
        "iterations": int(r.iterations),
        "time": float(r.solve_time),
        "message": r.message,
    }
    return (r if r.success else None), record


register_cold_guess("min-cost direct", _cold_guess)


__all__ = [
    "COLD_GUESS_NODES",
    "GUESS_MODE_STEP",
    "GUESS_NODES_MAX",
    "MinCostResult",
    "costates_from_multipliers",
    "guess_nodes",
    "solve_min_cost",
    "solve_min_cost_guess",
]
