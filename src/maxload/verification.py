"""Open-loop verification of a TPBVP solution (issue: every reported payload passes it).

The solution's control ``u(t)`` (Eq. 32 evaluated on solve_bvp's continuous
state–costate interpolant) is applied open loop: the reduced dynamics are
integrated forward from the initial state with ``solve_ivp`` (DOP853,
rtol = 1e-8, atol = 1e-10: far below the 1e-3 acceptance), and we report the
final-state error against the target and the worst violation of the
speed-dependent torque bounds on a fine time grid, evaluated both with the
solution's own velocities and with the simulated ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from maxload.bvp import TPBVPResult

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


def solution_control(task, result: TPBVPResult, t: np.ndarray) -> np.ndarray:
    """The solution's torque at times t, (m, N) [N·m], from the state–costate interpolant."""
    problem = task.problem(result.payload, final_time=result.final_time)
    m = problem.m
    y = result.raw.sol(np.atleast_1d(t))
    law: list = []

    def control(Z, tau0, v_nr):
        law.append(problem.control(Z, y[3 * m :], y[m : 2 * m]))
        return law[0].u

    problem.dynamics.evaluate(
        np.atleast_1d(t), y[:m], y[m : 2 * m], None, derivatives=False, control=control
    )
    return law[0].u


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
    u_nodes = solution_control(task, result, nodes)
    # open-loop control: Eq. 32 on the solution's state–costate interpolant at time t — a
    # function of time only, smooth between switches (a piecewise-linear interpolation of
    # u on a grid would put a kink at every grid point and cost the integrator ~5× the steps)
    robot = task.robot
    model, data = robot.model, robot.data
    sol_y = result.raw.sol
    q_full = np.zeros(robot.nq)
    arm_ix = np.ix_(robot.arm_v, robot.arm_v)
    bounds = task.actuators

    def control(t: float) -> np.ndarray:
        y = sol_y(t)
        q_full[robot.base_q] = dyn.base_motion(t)[0]
        q_full[robot.arm_q] = y[:m]
        M = pin.crba(model, data, q_full)[arm_ix]
        M = np.triu(M) + np.triu(M, 1).T
        u = -problem._Rinv @ np.linalg.solve(M, y[3 * m :])
        v = y[m : 2 * m]
        return np.clip(u, bounds.lower(v), bounds.upper(v))

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return dyn.f(t, x, control(t))

    sol = solve_ivp(
        rhs,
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
