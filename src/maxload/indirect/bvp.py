"""The two-point boundary-value problem: ``solve_tpbvp`` and its result (§4.2, Eq. 33).

``scipy.integrate.solve_bvp`` (4th-order collocation with residual-controlled
mesh refinement; the counterpart of MATLAB's ``bvp4c`` the paper used) solves
the state–costate ODE of :mod:`maxload.indirect.pmp` with its vectorised right-hand
side and semi-analytic Jacobian, one mesh at a time (:mod:`maxload.indirect.mesh`).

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
fails (and ``continuation`` is on), the cold-start ladder of
:mod:`maxload.indirect.cold` runs (the min-cost direct guess, staged tolerances,
gravity and payload homotopies, the smoothed saturation), and when that fails too a
continuation: the control weight R raised (smoother, less saturated), then lowered to
the task's value, each stage from the last (the ``"R descent"`` of
:mod:`~maxload.indirect.continuation` instead starts from a direct guess at a raised R).
Stiff problems: :func:`~.mesh.grade_guess`.
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from maxload.base_motion import quintic
from maxload.errors import InvalidValueError
from maxload.indirect.cold import cold_ladder
from maxload.indirect.continuation import (  # noqa: F401  (re-exported from their old home)
    R_CONTINUATION,
    SHARPNESS_STEPS,
    r_descent,
    raised_problem,
    sharpness_steps,
)
from maxload.indirect.control import _control_on, solution_control, solution_cost  # noqa: F401
from maxload.indirect.mesh import (  # noqa: F401  (re-exported from their old home)
    BC_TOLERANCE,
    DIVERGENCE_GROWTH,
    DIVERGENCE_RESIDUAL,
    FINE_MESH_NODES,
    FINE_MESH_SPLIT,
    MIN_INTERVAL,
    SOLVE_TIME_LIMIT,
    TAIL_INTERVALS,
    TAIL_SPLIT,
    _run,
    coarsen_guess,
    diverging,
    grade_guess,
    refine_guess,
    rescale_guess,
)
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.indirect.status import TPBVPStatus, final_state_error
from maxload.trajectory import Trajectory, same_time, short_repr

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Relative collocation residual tolerance of solve_bvp [1].
BVP_TOLERANCE = 1e-3
#: Largest mesh solve_bvp may build [nodes].
MAX_NODES = 1_000
#: Nodes of the default initial mesh (cold starts).  solve_bvp only ever adds nodes, so a
#: coarse start ends on a smaller mesh: Case 1 at 10 kg ends on 80 nodes from 21 and on 114
#: from 41 (0.11 s against 0.15 s), at 23.875 kg on 150 against 274.
INITIAL_NODES = 21
#: Ways to solve one TPBVP (see :func:`solve_problem`); the robust search retries a failed
#: warm start with the others, in this order.
STRATEGIES = (
    *("warm start", "smoothed saturation", "fine mesh", "R continuation", "direct guess"),
    "R descent",
)
#: Fine-mesh strategy: this factor on the largest mesh solve_bvp may build [1].
FINE_MAX_NODES_FACTOR = 3


@dataclass(repr=False)
class TPBVPResult(Trajectory):
    """Solution of the TPBVP at one payload (scipy ``OptimizeResult`` habits).

    A :class:`~maxload.trajectory.Trajectory` (``kind = "indirect"``): ``result(t)``
    and :meth:`state` give the arm state [q, v] at any t, :meth:`torque` the
    torque of Eq. 32 there, and :meth:`state_costate` the whole y = [q, v, ψ₁, ψ₂].

    Attributes
    ----------
    success : bool
        solve_bvp converged and the Eq. 33 error is ≤ ε.
    status : TPBVPStatus
        An ``IntEnum``: solve_bvp's status (0 converged, 1 too many nodes,
        2 singular Jacobian, 3 tolerance not met), 4 when it converged but
        Eq. 33 fails, 5 when the call was stopped by :data:`SOLVE_TIME_LIMIT`,
        or 6 when it was stopped as diverging (:func:`diverging`); the messages
        are in :data:`maxload.indirect.status.MESSAGES`.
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
    cost : float
        Eq. 26's J of the solution [cost units], Simpson's rule on the solution's
        mesh (:func:`solution_cost`); NaN when not computed (a result read back).
    bc_residual : float
        Largest boundary-condition residual [rad, rad/s].
    max_rms_residual : float
        Largest relative collocation residual over the mesh intervals.
    n_rhs, n_jac : int
        Right-hand-side and Jacobian evaluations (over all attempts).
    solve_time : float [s]
    attempts : list of dict
        Each solve_bvp call: strategy (the rung of a cold start's ladder,
        :mod:`maxload.indirect.cold`), stage, R factor, sharpness, tol, status,
        success, nodes, iterations, time [s]; the ladder's direct NLP adds one
        record (status, success, nodes, iterations, time, message).
    raw : scipy result of the last call
    problem : PMPProblem or None
        The problem solved (its payload and final time), for :meth:`torque`.
    """

    kind: ClassVar[str] = "indirect"

    success: bool
    status: TPBVPStatus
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
    cost: float = float("nan")
    attempts: list[dict] = field(default_factory=list)
    raw: object | None = None
    task_name: str = ""
    scale: float = 1.0
    problem: PMPProblem | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.status = TPBVPStatus(self.status)

    def state_costate(self, t: float | np.ndarray) -> np.ndarray:
        """State–costate y(t) = [q, v, ψ₁, ψ₂] from solve_bvp's interpolant, (4m,) or (4m, N)."""
        y = self.raw.sol(t)
        m = self.q.shape[0]
        y = np.array(y, dtype=float)
        y[2 * m :] *= self.scale
        return y

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """Arm state x = [q, v] from solve_bvp's interpolant, (2m,) or (2m, N)."""
        return np.array(self.raw.sol(t)[: 2 * self.m], dtype=float)

    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """Torque of Eq. 32 on the interpolant at times t, (m,) or (m, N) [N·m or N].

        Uses the problem the result was solved on (:func:`solution_control`); a
        result built without one (read back from a file) raises.
        """
        if self.problem is None:
            raise InvalidValueError(
                "result.problem", None, "the PMPProblem solved (use solution_control(task, ...))"
            )
        u = solution_control(None, self, np.atleast_1d(t), self.problem)
        return u[:, 0] if np.ndim(t) == 0 else u

    def __repr__(self) -> str:
        return short_repr(self, ("success", "status", "payload", "final_time", "nodes"))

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
            "cost": float(self.cost),
            "bc_residual": float(self.bc_residual),
            "max_rms_residual": float(self.max_rms_residual),
            "n_rhs": int(self.n_rhs),
            "n_jac": int(self.n_jac),
            "solve_time": float(self.solve_time),
            "attempts": self.attempts,
        }


def initial_guess(problem: PMPProblem, nodes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A rest-to-rest quintic from x₀ to x_f for the states and zero costates (ψ(0) = 0).

    Parameters
    ----------
    problem
        The PMP problem.
    nodes
        Uniform mesh nodes [1] (default :data:`INITIAL_NODES`, read at call time).

    Returns
    -------
    t : (nodes,) [s], y : (4m, nodes)
    """
    m = problem.m
    tf = problem.final_time
    nodes = INITIAL_NODES if nodes is None else int(nodes)
    t = np.linspace(0.0, tf, nodes)
    s, ds, _ = quintic(t, tf)
    q0, qf = problem.x0[:m], problem.xf[:m]
    y = np.zeros((4 * m, nodes))
    y[:m] = q0[:, None] + (qf - q0)[:, None] * s
    y[m : 2 * m] = (qf - q0)[:, None] * ds
    return t, y


def solve_problem(
    problem: PMPProblem,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    tol: float = BVP_TOLERANCE,
    max_nodes: int = MAX_NODES,
    continuation: bool = True,
    analytic_jacobian: bool = True,
    accept: Callable[[object], bool] | None = None,
    strategy: str = "warm start",
    time_limit: float = SOLVE_TIME_LIMIT,
    ladder: Callable | None = None,
    r_factor: float = 1.0,
) -> tuple[object, list[dict]]:
    """Run solve_bvp on a PMP problem with one of the :data:`STRATEGIES`.

    Parameters
    ----------
    problem
        The PMP problem (exact saturation, the task's R).
    guess
        ``(t, y)`` in solver scaling; None: the quintic cold start.
    tol, max_nodes
        solve_bvp settings (``"fine mesh"`` multiplies ``max_nodes`` by
        :data:`FINE_MAX_NODES_FACTOR`).
    continuation
        ``"warm start"`` only: fall back to R-continuation when the first
        attempt fails.
    accept
        Extra acceptance test of a converged solve_bvp result (Eq. 33).
    strategy
        ``"warm start"`` (one solve from the guess; with ``continuation``, the
        R-continuation after a failure), ``"smoothed saturation"`` (a smooth
        clip, its sharpness raised through :func:`sharpness_steps` back to the
        exact clip, each stage warm-started from the last), ``"fine mesh"``
        (the guess on :func:`refine_guess`'s mesh, more nodes allowed), ``"R
        continuation"`` (R × :data:`R_CONTINUATION` down to the task's R, from
        the guess) or ``"direct guess"`` (one solve from the guess, which the
        caller built from a direct solution, then the R-continuation from it) or ``"R
        descent"`` (the guess is one of the problem with R × ``r_factor``, solved there
        first and carried down to the task's R in adaptive steps,
        :func:`~maxload.indirect.continuation.r_descent`, each stage allowed
        :data:`FINE_MAX_NODES_FACTOR` × ``max_nodes`` nodes).
    time_limit
        Wall-time limit of each solve_bvp call [s]; a call past it stops with
        status 5 (solve_bvp has no limit of its own, and a Newton iteration that
        makes no progress can refine the mesh a few nodes at a time for minutes).
    ladder
        A cold start's fallbacks before the R-continuation,
        ``ladder((t, y), solve, tol, attempts, smoothed) -> (res, ok)``
        (:func:`maxload.indirect.cold.cold_ladder` bound to the task), run when the
        first cold attempt fails and ``continuation`` is on.
    r_factor
        ``"R descent"`` only: the factor on R of the problem the guess belongs to [1].

    Returns
    -------
    res
        The scipy result of the last solve_bvp call (on ``problem`` itself).
    attempts : list of dict
        Each solve_bvp call: strategy, stage, R factor, sharpness, tol, status,
        success, nodes, iterations, time [s] (and the ladder's direct NLP, see
        :mod:`maxload.indirect.cold`).
    """
    if strategy not in STRATEGIES:
        raise InvalidValueError("strategy", strategy, f"one of {list(STRATEGIES)}")
    attempts: list[dict] = []

    def attempt(
        prob: PMPProblem,
        t,
        y,
        stage: str,
        factor: float = 1.0,
        nodes: int = max_nodes,
        name: str | None = None,
        stage_tol: float | None = None,
    ):
        t0 = time.perf_counter()
        k = tol if stage_tol is None else stage_tol
        res = _run(prob, t, y, k, nodes, analytic_jacobian, time_limit)
        ok = res.status == TPBVPStatus.CONVERGED and (accept is None or accept(res))
        attempts.append(
            {
                "strategy": strategy if name is None else name,
                "stage": stage,
                "R_factor": factor,
                "sharpness": prob.sharpness,
                "tol": k,
                "status": int(res.status),
                "success": bool(ok),
                "nodes": int(res.x.size),
                "iterations": int(res.niter),
                "time": time.perf_counter() - t0,
            }
        )
        log.debug(
            "solve_bvp %s/%s (R x %g, sharpness %s, tol %g): status %d, %d nodes",
            strategy if name is None else name,
            stage,
            factor,
            prob.sharpness,
            k,
            res.status,
            res.x.size,
        )
        return res, ok

    def r_continuation(t, y):
        res = None
        for factor in R_CONTINUATION:
            # costates are scaled by mean(diag R) (see maxload.indirect.pmp), so a stage's
            # solution is a good guess for the next, smaller R
            prob = problem if factor == 1.0 else problem.with_options(R=problem.R * factor)
            res, ok = attempt(prob, t, y, "continuation", factor)
            if ok:
                t, y = res.x, res.y
        return res

    if strategy == "R descent" and guess is not None:
        nodes = max_nodes * FINE_MAX_NODES_FACTOR
        return r_descent(problem, guess, r_factor, attempt, max_nodes=nodes)[0], attempts
    cold = guess is None
    if cold:
        guess = initial_guess(problem)
    t, y = grade_guess(problem, guess)  # a stiff problem's layers resolved (mesh.py)
    if strategy == "R continuation":
        return r_continuation(t, y), attempts
    if strategy == "fine mesh":
        t, y = refine_guess((t, y))
        res, _ok = attempt(problem, t, y, "fine mesh", nodes=max_nodes * FINE_MAX_NODES_FACTOR)
        return res, attempts

    def smoothed(t, y, name: str | None = None):
        for k in sharpness_steps(problem):
            res, ok = attempt(problem.with_options(sharpness=k), t, y, "smoothed", name=name)
            if not ok:
                return res, False
            t, y = res.x, res.y
        return attempt(problem, t, y, "exact clip", name=name)

    if strategy == "smoothed saturation" and problem.bounds is not None:
        return smoothed(t, y)[0], attempts
    stage = {"direct guess": "direct guess"}.get(strategy, "cold start" if cold else "warm start")
    res, ok = attempt(problem, t, y, stage)
    if ok or not (continuation or strategy == "direct guess"):
        return res, attempts
    if cold and ladder is not None and strategy == "warm start":

        def solve(prob, t, y, name, stage, tol=None, factor=1.0, nodes=None):
            n = max_nodes if nodes is None else nodes
            return attempt(prob, t, y, stage, factor, nodes=n, name=name, stage_tol=tol)

        def smoothed_rung(t, y):
            return smoothed(t, y, name="smoothed saturation")

        res_l, ok = ladder((t, y), solve, tol, attempts, smoothed_rung)
        if ok:
            return res_l, attempts
    return r_continuation(t, y), attempts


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
    strategy: str = "warm start",
    r_factor: float = 1.0,
) -> TPBVPResult:
    """Solve the maximum-payload TPBVP of §4.1 for one payload.

    Parameters
    ----------
    task
        The task (robot, base motion, boundary conditions, actuators, weights).
    payload
        Payload [kg].
    guess
        Warm start: a previous result, a ``(t, y)`` pair in solver scaling, or
        any object with a ``tpbvp_guess(problem) -> (t, y)`` method, such as a
        :class:`maxload.direct.DirectResult` (see
        :func:`maxload.direct.warm_start.guess_from_direct`).
    final_time
        Override the task's t_f [s] (the base motion is re-timed).
    tol, max_nodes
        solve_bvp settings (defaults from the task's ``[solver]`` table).
    continuation
        Fall back (cold start: the ladder of :mod:`maxload.indirect.cold`, then) to the
        R-continuation when the first attempt fails.
    analytic_jacobian
        Pass the semi-analytic Jacobian (False: solve_bvp's finite differences).
    bounds
        Apply the torque bounds (False: the unconstrained problem, used to
        diagnose which actuator runs out).
    strategy
        One of :data:`STRATEGIES` (see :func:`solve_problem`).  With
        ``"fine mesh"`` a previous result's full mesh is refined (not coarsened
        to ``warm_nodes``).
    r_factor
        ``"R descent"``: the guess belongs to the problem with R × ``r_factor`` (a
        direct solution's guess is built in that problem's scaling) [1].

    Returns
    -------
    TPBVPResult
        Non-convergence is a status (``success = False``), never an exception.
    """
    t_start = time.perf_counter()
    problem = build_problem(task, payload, final_time=final_time, bounds=bounds)
    tol = task.solver.tol if tol is None else tol
    max_nodes = task.solver.max_nodes if max_nodes is None else max_nodes

    g = None
    if isinstance(guess, TPBVPResult):
        if strategy == "fine mesh":
            g = guess.raw.x, guess.raw.y
        else:
            g = coarsen_guess(guess.raw, task.solver.warm_nodes)
        if not same_time(g[0][-1], problem.final_time):
            g = rescale_guess(g, problem.final_time)
        else:  # a stiff problem's layers from the solution's own interpolant
            g = grade_guess(problem, g, sol=guess.raw.sol)
    elif hasattr(guess, "tpbvp_guess"):
        raised = strategy == "R descent" and r_factor != 1.0
        g = guess.tpbvp_guess(raised_problem(problem, r_factor) if raised else problem)
    elif guess is not None:
        g = guess
    eps = task.accuracy.epsilon

    def accept(res) -> bool:
        return final_state_error(problem, res.y[:, -1], task.accuracy.Wp, task.accuracy.Wv) <= eps

    ladder = None
    if g is None:
        ladder = functools.partial(cold_ladder, task, problem, float(payload))
    res, attempts = solve_problem(
        problem,
        g,
        tol=tol,
        max_nodes=max_nodes,
        continuation=continuation,
        analytic_jacobian=analytic_jacobian,
        accept=accept,
        strategy=strategy,
        ladder=ladder,
        r_factor=r_factor,
    )
    out = package_result(task, problem, res, attempts, payload, time.perf_counter() - t_start)
    problem.forget()  # the result keeps the problem for torque(), not its last evaluations
    log.info(
        "TPBVP m_p = %.4g kg, %s: %s (%d nodes, %d attempts, %.3f s)",
        payload,
        strategy,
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
    rows = {"base_rows": True} if problem.base_constrained else {}
    law_fn = problem.control_callback(t, p2, ev_law)
    ev = problem.dynamics.evaluate(
        t, q, v, None, derivatives=False, base_force=True, control=law_fn, **rows
    )
    law = ev_law[0]
    fe = final_state_error(problem, y[:, -1], task.accuracy.Wp, task.accuracy.Wv)
    bc = float(np.max(np.abs(problem.bc(y[:, 0], y[:, -1]))))
    converged = res.status == TPBVPStatus.CONVERGED
    success = bool(converged and fe <= task.accuracy.epsilon)
    if not converged:
        status = TPBVPStatus(int(res.status))
    else:
        status = TPBVPStatus.CONVERGED if success else TPBVPStatus.FINAL_ERROR_TOO_LARGE
    if status == TPBVPStatus.FINAL_ERROR_TOO_LARGE:
        message = status.describe(final_error=fe)
    else:
        message = res.message  # solve_bvp's (the table's for 0-3) or mesh._run's (5, 6)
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
        cost=solution_cost(problem, res),
        bc_residual=bc,
        max_rms_residual=rms,
        n_rhs=problem.n_rhs,
        n_jac=problem.n_jac,
        solve_time=elapsed,
        attempts=attempts,
        raw=res,
        task_name=task.name,
        scale=problem.scale,
        problem=problem,
    )
