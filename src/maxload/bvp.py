"""The two-point boundary-value problem: ``solve_tpbvp`` and its result (§4.2, Eq. 33).

``scipy.integrate.solve_bvp`` (4th-order collocation with residual-controlled
mesh refinement; the counterpart of MATLAB's ``bvp4c`` the paper used) solves
the state–costate ODE of :mod:`maxload.pmp` with its vectorised right-hand
side and semi-analytic Jacobian.

Tolerance: ``tol`` bounds the relative collocation residual of solve_bvp
(default :data:`BVP_TOLERANCE` = 1e-3, the default of solve_bvp and of
MATLAB's bvp4c that the paper used; every reported payload is then checked
by an open-loop forward simulation, :mod:`maxload.verification`, to 1e-3 in the
final state); the boundary conditions are met to
:data:`BC_TOLERANCE` (rad, rad/s).  A result counts as converged when
solve_bvp reports success *and* the Eq. 33 final-state error is ≤ ε.

Warm starts: pass a previous :class:`TPBVPResult` (or a ``(t, y)`` pair) as
``guess``; its mesh and its state–costate trajectory seed the solver.  Without
a guess the solver starts from a rest-to-rest quintic between the boundary
states with zero costates (the paper's ψ(0) = 0).  When that first attempt
fails (and ``continuation`` is on), a continuation runs: the problem is solved
first with a larger control weight R (smoother, less saturated), and R is
lowered towards the task's value, each stage warm-started from the last.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_bvp

from maxload.pmp import PMPProblem
from maxload.redundancy import quintic

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Relative collocation residual tolerance of solve_bvp [1].
BVP_TOLERANCE = 1e-3
#: Tolerance on the boundary-condition residuals [rad, rad/s].
BC_TOLERANCE = 1e-9
#: Largest mesh solve_bvp may build [nodes].
MAX_NODES = 1_000
#: Nodes of the default initial mesh.
INITIAL_NODES = 41
#: Factors by which R is raised at the start of a continuation.
R_CONTINUATION = (1e4, 1e3, 1e2, 1e1, 1.0)


@dataclass
class TPBVPResult:
    """Solution of the TPBVP at one payload (scipy ``OptimizeResult`` habits).

    Attributes
    ----------
    success : bool
        solve_bvp converged and the Eq. 33 error is ≤ ε.
    status : int
        solve_bvp's status (0 converged, 1 too many nodes, 2 singular
        Jacobian, 3 tolerance not met), or 4 when it converged but Eq. 33 fails.
    message : str
    payload : float [kg]
    final_time : float [s]
    iterations : int
        Newton iterations of the last solve_bvp call.
    nodes : int
        Mesh nodes of the solution.
    t : (N,) [s]
    q, v : (m, N) [rad, rad/s]
        Arm joint positions and velocities.
    u : (m, N) [N·m]
        Optimal torques (Eq. 32).
    costate : (2m, N)
        ψ = [ψ₁, ψ₂] in the units of the task's cost.
    upper, lower : (m, N) [N·m]
        Torque bounds U±(v) along t.
    base_force : (n_base, N) [N or N·m]
        What the base drive supplies along the motion.
    base_upper, base_lower : (n_base, N) or None
        Base drive bounds when the task gives them.
    final_error : float
        Eq. 33: ½‖q(t_f) − q_f‖²_Wp + ½‖v(t_f) − v_f‖²_Wv.
    bc_residual : float
        Largest boundary-condition residual [rad, rad/s].
    max_rms_residual : float
        Largest relative collocation residual over the mesh intervals.
    n_rhs, n_jac : int
        Right-hand-side and Jacobian evaluations (over all attempts).
    solve_time : float [s]
    attempts : list of dict
        Each solve_bvp call: stage, R factor, status, nodes, iterations, time.
    raw : scipy result of the last call
    """

    success: bool
    status: int
    message: str
    payload: float
    final_time: float
    iterations: int
    nodes: int
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    costate: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    final_error: float
    bc_residual: float
    max_rms_residual: float
    n_rhs: int
    n_jac: int
    solve_time: float
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    attempts: list[dict] = field(default_factory=list)
    raw: object | None = None
    task_name: str = ""
    scale: float = 1.0

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """State–costate y(t) = [q, v, ψ₁, ψ₂] from solve_bvp's interpolant, (4m,) or (4m, N)."""
        y = self.raw.sol(t)
        m = self.q.shape[0]
        y = np.array(y, dtype=float)
        y[2 * m :] *= self.scale
        return y

    @property
    def scaled_guess(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, y) in the solver's scaling, for warm starts."""
        return self.raw.x, self.raw.y

    def summary(self) -> dict:
        """JSON-friendly summary (no arrays)."""
        return {
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "payload": self.payload,
            "final_time": self.final_time,
            "iterations": int(self.iterations),
            "nodes": int(self.nodes),
            "final_error": float(self.final_error),
            "bc_residual": float(self.bc_residual),
            "max_rms_residual": float(self.max_rms_residual),
            "n_rhs": int(self.n_rhs),
            "n_jac": int(self.n_jac),
            "solve_time": float(self.solve_time),
            "attempts": self.attempts,
        }


def initial_guess(problem: PMPProblem, nodes: int = INITIAL_NODES) -> tuple[np.ndarray, np.ndarray]:
    """A rest-to-rest quintic from x₀ to x_f for the states and zero costates (ψ(0) = 0).

    Returns
    -------
    t : (nodes,) [s], y : (4m, nodes)
    """
    m = problem.m
    tf = problem.final_time
    t = np.linspace(0.0, tf, nodes)
    s, ds, _ = quintic(t, tf)
    q0, qf = problem.x0[:m], problem.xf[:m]
    y = np.zeros((4 * m, nodes))
    y[:m] = q0[:, None] + (qf - q0)[:, None] * s
    y[m : 2 * m] = (qf - q0)[:, None] * ds
    return t, y


def final_state_error(problem: PMPProblem, yb: np.ndarray, Wp, Wv) -> float:
    """Eq. 33: ½‖q(t_f) − q_f‖²_Wp + ½‖v(t_f) − v_f‖²_Wv."""
    m = problem.m
    dq = yb[:m] - problem.xf[:m]
    dv = yb[m : 2 * m] - problem.xf[m:]
    Wp = np.diag(np.broadcast_to(np.asarray(Wp, float), (m,))) if np.ndim(Wp) < 2 else Wp
    Wv = np.diag(np.broadcast_to(np.asarray(Wv, float), (m,))) if np.ndim(Wv) < 2 else Wv
    return float(0.5 * dq @ Wp @ dq + 0.5 * dv @ Wv @ dv)


def _run(
    problem: PMPProblem,
    t: np.ndarray,
    y: np.ndarray,
    tol: float,
    max_nodes: int,
    analytic_jacobian: bool = True,
):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return solve_bvp(
            problem.rhs,
            problem.bc,
            t,
            y,
            fun_jac=problem.jac if analytic_jacobian else None,
            bc_jac=problem.bc_jac,
            tol=tol,
            bc_tol=BC_TOLERANCE,
            max_nodes=max_nodes,
        )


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


def solve_problem(
    problem: PMPProblem,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    tol: float = BVP_TOLERANCE,
    max_nodes: int = MAX_NODES,
    continuation: bool = True,
    analytic_jacobian: bool = True,
    accept: Callable[[object], bool] | None = None,
) -> tuple[object, list[dict]]:
    """Run solve_bvp on a PMP problem with warm start and R-continuation.

    Returns the last scipy result and the list of attempts.
    """
    attempts: list[dict] = []

    def attempt(prob: PMPProblem, t, y, stage: str, factor: float):
        t0 = time.perf_counter()
        res = _run(prob, t, y, tol, max_nodes, analytic_jacobian)
        ok = res.status == 0 and (accept is None or accept(res))
        attempts.append(
            {
                "stage": stage,
                "R_factor": factor,
                "status": int(res.status),
                "success": bool(ok),
                "nodes": int(res.x.size),
                "iterations": int(res.niter),
                "time": time.perf_counter() - t0,
            }
        )
        log.debug(
            "solve_bvp %s (R x %g): status %d, %d nodes", stage, factor, res.status, res.x.size
        )
        return res, ok

    cold = guess is None
    if cold:
        guess = initial_guess(problem)
    res, ok = attempt(problem, guess[0], guess[1], "cold start" if cold else "warm start", 1.0)
    if ok or not continuation:
        return res, attempts
    t, y = guess
    for factor in R_CONTINUATION:
        # costates are scaled by mean(diag R) (see maxload.pmp), so a stage's
        # solution is a good guess for the next, smaller R
        prob = problem if factor == 1.0 else problem.with_options(R=problem.R * factor)
        res, ok = attempt(prob, t, y, "continuation", factor)
        if ok:
            t, y = res.x, res.y
    return res, attempts
    if guess is None:
        guess = initial_guess(problem)
    elif not continuation:  # pragma: no cover
        return res, attempts
    t, y = guess
    res = None
    for factor in R_CONTINUATION:
        # costates are scaled by mean(diag R) (see maxload.pmp), so a stage's
        # solution is a good guess for the next, smaller R
        prob = problem if factor == 1.0 else problem.with_options(R=problem.R * factor)
        res, ok = attempt(prob, t, y, "continuation", factor)
        if ok:
            t, y = res.x, res.y
    return res, attempts


def solve_tpbvp(
    task: Task,
    payload: float,
    guess: TPBVPResult | tuple[np.ndarray, np.ndarray] | None = None,
    *,
    final_time: float | None = None,
    tol: float | None = None,
    max_nodes: int | None = None,
    continuation: bool = True,
    analytic_jacobian: bool = True,
    bounds: bool = True,
) -> TPBVPResult:
    """Solve the maximum-payload TPBVP of §4.1 for one payload.

    Parameters
    ----------
    task
        The task (robot, base motion, boundary conditions, actuators, weights).
    payload
        Payload [kg].
    guess
        Warm start: a previous result or a ``(t, y)`` pair in solver scaling.
    final_time
        Override the task's t_f [s] (the base motion is re-timed).
    tol, max_nodes
        solve_bvp settings (defaults from the task's ``[solver]`` table).
    continuation
        Fall back to R-continuation when the warm start (or cold start) fails.
    analytic_jacobian
        Pass the semi-analytic Jacobian (False: solve_bvp's finite differences).
    bounds
        Apply the torque bounds (False: the unconstrained problem, used to
        diagnose which actuator runs out).

    Returns
    -------
    TPBVPResult
        Non-convergence is a status (``success = False``), never an exception.
    """
    t_start = time.perf_counter()
    problem = task.problem(payload, final_time=final_time, bounds=bounds)
    tol = task.solver.tol if tol is None else tol
    max_nodes = task.solver.max_nodes if max_nodes is None else max_nodes
    g = None
    if isinstance(guess, TPBVPResult):
        g = coarsen_guess(guess.raw, task.solver.warm_nodes)
        if abs(g[0][-1] - problem.final_time) > 1e-12:
            g = rescale_guess(g, problem.final_time)
    elif guess is not None:
        g = guess
    eps = task.accuracy.epsilon

    def accept(res) -> bool:
        return final_state_error(problem, res.y[:, -1], task.accuracy.Wp, task.accuracy.Wv) <= eps

    res, attempts = solve_problem(
        problem,
        g,
        tol=tol,
        max_nodes=max_nodes,
        continuation=continuation,
        analytic_jacobian=analytic_jacobian,
        accept=accept,
    )
    out = package_result(task, problem, res, attempts, payload, time.perf_counter() - t_start)
    log.info(
        "TPBVP m_p = %.4g kg: %s (%d nodes, %d attempts, %.3f s)",
        payload,
        "converged" if out.success else out.message,
        out.nodes,
        len(attempts),
        out.solve_time,
    )
    return out


def package_result(
    task: Task, problem: PMPProblem, res, attempts: list[dict], payload: float, elapsed: float
) -> TPBVPResult:
    """Evaluate controls, bounds and base force on the solution mesh and build the result."""
    m = problem.m
    t, y = res.x, res.y
    q, v, p1, p2 = y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]
    ev_law: list = []

    def control(Z, tau0, v_nr):
        ev_law.append(problem.control(Z, p2, v_nr))
        return ev_law[0].u

    ev = problem.dynamics.evaluate(
        t, q, v, None, derivatives=False, base_force=True, control=control
    )
    law = ev_law[0]
    fe = final_state_error(problem, y[:, -1], task.accuracy.Wp, task.accuracy.Wv)
    bc = float(np.max(np.abs(problem.bc(y[:, 0], y[:, -1]))))
    converged = res.status == 0
    success = bool(converged and fe <= task.accuracy.epsilon)
    status = int(res.status) if not converged else (0 if success else 4)
    message = res.message if status != 4 else f"Eq. 33 error {fe:.3g} > epsilon"
    base_up = base_lo = None
    if task.base_actuators is not None and ev.base_force is not None and ev.base_force.size:
        vr = problem.dynamics.base_states(t)[1]
        base_up = task.base_actuators.upper(vr)
        base_lo = task.base_actuators.lower(vr)
    rms = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.nan
    return TPBVPResult(
        success=success,
        status=status,
        message=message,
        payload=float(payload),
        final_time=problem.final_time,
        iterations=int(res.niter),
        nodes=int(t.size),
        t=t.copy(),
        q=q.copy(),
        v=v.copy(),
        u=law.u.copy(),
        costate=np.vstack([p1, p2]) * problem.scale,
        upper=law.upper.copy(),
        lower=law.lower.copy(),
        base_force=ev.base_force.copy(),
        base_upper=base_up,
        base_lower=base_lo,
        final_error=fe,
        bc_residual=bc,
        max_rms_residual=rms,
        n_rhs=problem.n_rhs,
        n_jac=problem.n_jac,
        solve_time=elapsed,
        attempts=attempts,
        raw=res,
        task_name=task.name,
        scale=problem.scale,
    )
