"""The torque and the cost of a TPBVP solution: Eq. 32 and Eq. 26 on solve_bvp's interpolant."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from maxload.dynamics import _index_slice, _solve
from maxload.indirect.base_qp import minimise_on_slab_at
from maxload.indirect.pmp import ControlLaw, PMPProblem, build_problem
from maxload.trajectory import Trajectory


def solution_control(
    task, result: Trajectory, t: np.ndarray, problem: PMPProblem | None = None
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
        ``build_problem(task, result.payload, final_time=result.final_time)`` if already built.
    """
    if problem is None:
        problem = build_problem(task, result.payload, final_time=result.final_time)
    return _control_on(problem, result.raw.sol, t)


def _control_on(problem: PMPProblem, sol: Callable, t: np.ndarray) -> np.ndarray:
    """Eq. 32's torque (m, N) [N·m] at times t on ``sol(t) -> y`` (solver scaling).

    With the base drive's bound a constraint of the problem, the minimiser of H over
    the torque box and the base-drive slab (:meth:`PMPProblem.control`), which needs
    the base rows of RNEA as well: one evaluation of the dynamics at the nodes.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = problem.m
    y = sol(t)
    if problem.base_constrained:
        return control_law_on(problem, t, y).u
    robot = problem.dynamics.robot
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


def point_control(problem: PMPProblem, sol: Callable) -> Callable[[float, tuple], np.ndarray]:
    """The torque u(t, base) (m,) [N·m] of a constrained problem on ``sol(t) -> y``, one time.

    For the open-loop replay of a solution whose base-drive bound is a constraint of
    the problem (:attr:`PMPProblem.base_constrained`): q, v, p₂ from ``sol`` at t,
    ``base = (q_r, v_r, a_r)`` the base motion at t; M by CRBA and the base rows
    ``τ0 = RNEA(q, v, [a_r, 0])``, then ``G = M_bn M_nn⁻¹``, ``c = τ0_b − G τ0_n``,
    ``U_f = −R⁻¹ M_nn⁻¹ p₂`` and the node's minimiser over box and slab
    (:func:`~maxload.indirect.base_qp.minimise_on_slab_at`).  The numbers of
    :func:`control_law_on` to rounding, at a fraction of its per-call cost.
    """
    m = problem.m
    robot = problem.dynamics.robot
    model, data = robot.model, robot.data
    crba, rnea = pin.crba, pin.rnea
    bq, aq, bv, av = (
        _index_slice(i) for i in (robot.base_q, robot.arm_q, robot.base_v, robot.arm_v)
    )
    q = np.zeros(robot.nq)
    v = np.zeros(robot.nv)
    a = np.zeros(robot.nv)
    rhs = np.empty((m, 2))
    r = np.diag(problem._R).copy()
    bounds, base_bounds = problem.bounds, problem.base_bounds
    k1, k2 = bounds.k1, bounds.k2
    bk1, bk2 = float(base_bounds.k1[0]), float(base_bounds.k2[0])

    def control(t: float, base: tuple) -> np.ndarray:
        y = np.asarray(sol(t), dtype=float)
        q[bq], q[aq] = base[0], y[:m]
        v[bv], v[av] = base[1], y[m : 2 * m]
        a[bv] = base[2]
        tau0 = rnea(model, data, q, v, a)
        M = crba(model, data, q)  # the Python binding returns M whole
        Mnn = M[av, av]
        rhs[:, 0] = y[3 * m :]
        rhs[:, 1] = M[av, bv][:, 0]
        sol_z = _solve(Mnn, rhs)
        u_free = -sol_z[:, 0] / r
        g = sol_z[:, 1]  # Gᵀ = M_nn⁻¹ M_nb (M symmetric)
        c = float(tau0[bv][0] - g @ tau0[av])
        vel = y[m : 2 * m]
        vb = float(np.atleast_1d(base[1])[0])
        return minimise_on_slab_at(
            u_free, -k1 - k2 * vel, k1 - k2 * vel, r, g, c, -bk1 - bk2 * vb, bk1 - bk2 * vb
        )

    return control


def control_law_on(problem: PMPProblem, t: np.ndarray, y: np.ndarray) -> ControlLaw:
    """The control law at N nodes (t (N,) [s], y (4m, N) in solver scaling), with its
    multipliers: the box saturation and, with the base bound, ν and G.

    Parameters
    ----------
    problem
        The PMP problem.
    t : (N,) [s]
    y : (4m, N)
        State and scaled costate.
    """
    m = problem.m
    law: list[ControlLaw] = []
    rows = {"base_rows": True} if problem.base_constrained else {}
    problem.dynamics.evaluate(
        t,
        y[:m],
        y[m : 2 * m],
        None,
        derivatives=False,
        control=problem.control_callback(t, y[3 * m :], law),
        **rows,
    )
    return law[0]


def solution_cost(problem: PMPProblem, res) -> float:
    """Eq. 26's J of a solve_bvp solution [cost units], by Simpson's rule on its mesh.

    solve_bvp collocates a cubic per mesh interval at its ends and midpoint (Lobatto
    IIIA, fourth order), so the quadrature consistent with it is Simpson's rule on
    each interval, ``h (L_k + 4 L_{k+½} + L_{k+1}) / 6``, with the midpoint state and
    costate from solve_bvp's cubic interpolant and the torque by Eq. 32 from them;
    ``L = ½‖q‖²_W₁ + ½‖v‖²_W₂ + ½‖u‖²_R`` with the task's (unscaled) weights.
    """
    m = problem.m
    t = res.x
    tm = 0.5 * (t[:-1] + t[1:])
    tt = np.concatenate([t, tm])
    y = res.sol(tt)
    u = _control_on(problem, res.sol, tt)
    q, v = y[:m], y[m : 2 * m]
    L = 0.5 * (
        np.einsum("in,ij,jn->n", q, problem.W1, q)
        + np.einsum("in,ij,jn->n", v, problem.W2, v)
        + np.einsum("in,ij,jn->n", u, problem.R, u)
    )
    n = t.size
    h = np.diff(t)
    return float(np.sum(h * (L[: n - 1] + 4.0 * L[n:] + L[1:n]) / 6.0))


__all__ = ["control_law_on", "point_control", "solution_control", "solution_cost"]
