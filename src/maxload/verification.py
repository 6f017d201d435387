"""Open-loop verification of a TPBVP solution (issue: every reported payload passes it).

The solution's control ``u(t)`` (Eq. 32 evaluated on solve_bvp's continuous
state–costate interpolant) is applied open loop: the reduced dynamics are
integrated forward from the initial state with ``solve_ivp`` (DOP853,
rtol = 1e-8, atol = 1e-10: far below the 1e-3 acceptance), and we report the
final-state error against the target and the worst violation of the
speed-dependent torque bounds on a fine time grid, evaluated both with the
solution's own velocities and with the simulated ones.

The right-hand side (:func:`open_loop_rhs`) is the cost of a verification: ~1400 calls
for Case 1.  It evaluates the base motion once per call for control and dynamics and
uses scalar fast paths that give the same numbers as the plain version bit for bit.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from scipy.interpolate import PPoly

from maxload.bvp import TPBVPResult
from maxload.dynamics import _index_slice, _solve
from maxload.pmp import PMPProblem

#: A reported payload's open-loop final-state error must not exceed this [rad, rad/s, m, m/s].
FINAL_ERROR_TOLERANCE = 1e-3
#: ... its torques must respect the bounds along its own motion within this, relative to the
#: stall torque [1] ...
BOUND_TOLERANCE = 1e-6
#: ... and along the simulated motion within this [1]: the simulated velocity differs from the
#: solution's by the collocation error, which shifts the speed-dependent bound by K₂·Δv.
SIMULATED_BOUND_TOLERANCE = 1e-4
#: Integration tolerances of the forward simulation.
VERIFY_RTOL = 1e-8
VERIFY_ATOL = 1e-10


@dataclass
class Verification:
    """Outcome of :func:`verify`.

    Attributes
    ----------
    passed : bool
        Final error ≤ :data:`FINAL_ERROR_TOLERANCE` and bound violation ≤ :data:`BOUND_TOLERANCE`.
    final_error : float
        Largest |x(t_f) − x_f| component of the simulated state [rad, rad/s].
    final_state : (2m,) array
    bound_violation : float
        Largest relative violation max(u − U⁺(v), U⁻(v) − u, 0) / K₁ on the fine grid, with
        v the solution's own velocity [1].
    simulated_bound_violation : float
        The same with v the simulated velocity [1].
    base_bound_violation : float
        The same for the base drive when the task gives its bounds (else 0).
    grid_points : int
    message : str
    """

    passed: bool
    final_error: float
    final_state: np.ndarray
    bound_violation: float
    simulated_bound_violation: float
    base_bound_violation: float
    grid_points: int
    message: str

    def to_dict(self) -> dict:
        return {
            "passed": bool(self.passed),
            "final_error": float(self.final_error),
            "final_state": self.final_state.tolist(),
            "bound_violation": float(self.bound_violation),
            "simulated_bound_violation": float(self.simulated_bound_violation),
            "base_bound_violation": float(self.base_bound_violation),
            "grid_points": int(self.grid_points),
            "message": self.message,
        }


def solution_control(
    task, result: TPBVPResult, t: np.ndarray, problem: PMPProblem | None = None
) -> np.ndarray:
    """The solution's torque at times t, (m, N) [N·m], from the state–costate interpolant.

    Eq. 32 (:meth:`PMPProblem.control`) with Z = M_nr,nr⁻¹ formed node-stacked exactly as
    :meth:`ReducedDynamics.evaluate` forms it (the same numbers), without its RNEA pass.

    Parameters
    ----------
    task
        The task.
    result
        The TPBVP solution.
    t : (N,) [s]
    problem
        ``task.problem(result.payload, final_time=result.final_time)`` if already built.
    """
    if problem is None:
        problem = task.problem(result.payload, final_time=result.final_time)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = problem.m
    y = result.raw.sol(t)
    robot = task.robot
    model, data = robot.model, robot.data
    Q = np.empty((t.size, robot.nq))
    Q[:, robot.base_q] = problem.dynamics.base_states(t)[0].T
    Q[:, robot.arm_q] = y[:m].T
    Mf = np.empty((t.size, robot.nv, robot.nv))
    crba = pin.crba
    for k in range(t.size):
        Mf[k] = crba(model, data, Q[k])
    arm = _index_slice(robot.arm_v)
    Mnn = Mf[:, arm][:, :, arm]
    iu = np.triu_indices(m, 1)
    Mnn[:, iu[1], iu[0]] = Mnn[:, iu[0], iu[1]]  # CRBA fills the upper triangle
    return problem.control(np.linalg.inv(Mnn), y[3 * m :], y[m : 2 * m]).u


def interpolant_at(sol: Callable[[float], np.ndarray]) -> Callable[[float], np.ndarray]:
    """``sol(t)`` for one time t, fast for a cubic ``PPoly`` such as solve_bvp's ``sol``.

    Parameters
    ----------
    sol
        The interpolant; for a ``PPoly`` of cubics with vector values (solve_bvp's, whose
        ``c`` is (4, n, k)) a faster scalar evaluator is returned, otherwise ``sol`` itself.

    Returns
    -------
    Callable
        ``t [s] → (k,) array``, bit for bit ``sol(t)``: the interval is the one scipy's
        ``find_interval`` picks (x_i ≤ t < x_{i+1}, the end ones extrapolating) and the sum
        is formed in scipy's order, c₃ + c₂h + c₁h² + c₀h³ with h² = h·h, h³ = h²·h.  One
        call costs ~2.5 µs instead of ~5.5 µs.
    """
    cubic = isinstance(sol, PPoly) and sol.c.ndim == 3 and sol.c.shape[0] == 4
    if not (cubic and sol.extrapolate is True and sol.x[-1] > sol.x[0]):
        return sol
    breaks = sol.x.tolist()
    last = len(breaks) - 2
    rows = [tuple(sol.c[:, i]) for i in range(sol.c.shape[1])]

    def at(t: float) -> np.ndarray:
        i = bisect_right(breaks, t) - 1
        i = 0 if i < 0 else last if i > last else i
        c0, c1, c2, c3 = rows[i]
        h = t - breaks[i]
        h2 = h * h
        return c3 + c2 * h + c1 * h2 + c0 * (h2 * h)

    return at


def open_loop_rhs(task, problem: PMPProblem, result: TPBVPResult) -> Callable:
    """ẋ(t, x) of the open-loop simulation: Eq. 32 on the solution's interpolant, then f.

    The torque at t is ``u = clip(−R⁻¹ M_nr,nr⁻¹(q_r(t), q(t)) p₂(t), U⁻(v(t)), U⁺(v(t)))``
    with q, v, p₂ from ``result.raw.sol(t)`` (a function of time only), applied to the
    reduced dynamics at the simulated state x.  The base motion is evaluated once per call
    and shared by the two; buffers, slices, scalar fast paths of the interpolant and the
    base motion and a direct LAPACK solve make one call ~4× cheaper than the textbook
    version (~18 µs against ~75 µs for Case 1, ``benchmarks/bench_verify.py``) while doing
    the same floating-point operations: the simulation turns rhs differences of 1e-16
    into final-state differences of ~1e-6 through the step-size control at the torque
    switches, so anything else would change the verification's numbers.

    Parameters
    ----------
    task
        The task (its robot carries ``result.payload``; its arm actuator bounds clip u).
    problem
        ``task.problem(result.payload, final_time=result.final_time)``.
    result
        The TPBVP solution.

    Returns
    -------
    Callable
        ``rhs(t [s], x (2m,)) → (2m,)``.
    """
    dyn = problem.dynamics
    m = problem.m
    robot = task.robot
    model, data = robot.model, robot.data
    crba = pin.crba
    y_at = interpolant_at(result.raw.sol)
    base_motion = dyn.base_motion
    f = dyn.f
    base_q, arm_q, arm = (_index_slice(i) for i in (robot.base_q, robot.arm_q, robot.arm_v))
    block = (arm, arm) if isinstance(arm, slice) else np.ix_(robot.arm_v, robot.arm_v)
    q = np.zeros(robot.nq)
    neg_rinv = -problem._Rinv
    # −R⁻¹ z as a product with the diagonal when R is diagonal (it must be with bounds):
    # the same numbers as the matrix product, whose other terms are exact zeros
    diagonal = not np.any(neg_rinv - np.diag(np.diag(neg_rinv)))
    gain = np.diag(neg_rinv).copy()
    bounds = task.actuators
    k1, k2 = bounds.k1, bounds.k2
    neg_k1 = -k1
    v_part, p2_part = slice(m, 2 * m), slice(3 * m, 4 * m)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        y = y_at(t)
        base = base_motion(t)
        q[base_q] = base[0]
        q[arm_q] = y[:m]
        z = _solve(crba(model, data, q)[block], y[p2_part])  # M_nr,nr⁻¹ p₂ (pin.crba: M whole)
        u = gain * z if diagonal else neg_rinv @ z
        k2v = k2 * y[v_part]
        u = np.minimum(np.maximum(u, neg_k1 - k2v), k1 - k2v)  # clip to [U⁻(v), U⁺(v)]
        return f(t, x, u, base)

    return rhs


def verify(result: TPBVPResult, task=None, grid_points: int = 2001) -> Verification:
    """Integrate the dynamics open loop with the solution's control and check it.

    Parameters
    ----------
    result
        A TPBVP solution.
    task
        Its task (default: the bundled task of ``result.task_name``).
    grid_points
        Points of the fine time grid for the bound check.
    """
    if task is None:
        from maxload.task import load_task

        task = load_task(result.task_name)
    tf = result.final_time
    problem = task.problem(result.payload, final_time=tf)
    dyn = problem.dynamics
    m = problem.m
    grid = np.linspace(0.0, tf, grid_points)
    nodes = np.union1d(grid, result.t)
    u_nodes = solution_control(task, result, nodes, problem)
    # open-loop control: Eq. 32 on the solution's state–costate interpolant at time t — a
    # function of time only, smooth between switches (a piecewise-linear interpolation of
    # u on a grid would put a kink at every grid point and cost the integrator ~5× the steps)
    sol = solve_ivp(
        open_loop_rhs(task, problem, result),
        (0.0, tf),
        problem.x0,
        method="DOP853",
        rtol=VERIFY_RTOL,
        atol=VERIFY_ATOL,
        dense_output=True,
    )
    if not sol.success:
        return Verification(
            False,
            np.inf,
            np.full(2 * m, np.nan),
            np.inf,
            np.inf,
            np.inf,
            grid_points,
            f"forward integration failed: {sol.message}",
        )
    xs = sol.sol(nodes)
    xT = sol.y[:, -1]
    final_error = float(np.max(np.abs(xT - problem.xf)))
    own_v = result.raw.sol(nodes)[m : 2 * m]
    viol = float(np.max(task.actuators.violation(u_nodes, own_v)))
    sim_viol = float(np.max(task.actuators.violation(u_nodes, xs[m:])))
    base_viol = 0.0
    if task.base_actuators is not None and task.robot.n_base:
        bf = dyn.base_force(nodes, xs[:m], xs[m:], u_nodes)
        vr = dyn.base_states(nodes)[1]
        base_viol = float(np.max(task.base_actuators.violation(bf, vr)))
    passed = (
        final_error <= FINAL_ERROR_TOLERANCE
        and viol <= BOUND_TOLERANCE
        and sim_viol <= SIMULATED_BOUND_TOLERANCE
    )
    msg = (
        f"final error {final_error:.2e} (≤ {FINAL_ERROR_TOLERANCE:g}), "
        f"bound violation {viol:.2e} (≤ {BOUND_TOLERANCE:g}) on the solution, "
        f"{sim_viol:.2e} (≤ {SIMULATED_BOUND_TOLERANCE:g}) on the simulated motion"
    )
    return Verification(passed, final_error, xT, viol, sim_viol, base_viol, nodes.size, msg)
