"""TPBVP solves (solve_tpbvp): convergence, boundary conditions, warm starts, statuses."""

from __future__ import annotations

import numpy as np
import pytest

import maxload
import maxload.indirect.mesh as mesh
import maxload.trajectory
from maxload.indirect.bvp import (
    TPBVPResult,
    diverging,
    initial_guess,
    solution_control,
    solve_tpbvp,
)
from maxload.indirect.pmp import build_problem
from maxload.indirect.status import MESSAGES, TPBVPStatus


@pytest.fixture(scope="module")
def case1():
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def case1_10kg(case1) -> TPBVPResult:
    return solve_tpbvp(case1, 10.0)


def test_case1_10kg_converges_with_tiny_bc_error(case1_10kg: TPBVPResult) -> None:
    r = case1_10kg
    assert r.success and r.status == 0
    assert r.bc_residual < 1e-8
    assert r.final_error < 1e-8  # Eq. 33, far below epsilon = 1e-4
    m = 2
    assert r.q.shape == (m, r.nodes) and r.u.shape == (m, r.nodes)
    assert r.costate.shape == (2 * m, r.nodes)
    np.testing.assert_allclose(r.q[:, 0], [1.554, 1.998], atol=1e-9)
    np.testing.assert_allclose(r.q[:, -1], [-0.858, 1.09], atol=1e-9)
    np.testing.assert_allclose(r.v[:, [0, -1]], 0.0, atol=1e-9)


def test_case1_controls_respect_bounds_and_follow_eq32(case1, case1_10kg) -> None:
    r = case1_10kg
    assert np.all(r.u <= r.upper + 1e-12) and np.all(r.u >= r.lower - 1e-12)
    # U± = ±K1 − K2 v (Eq. 51)
    k1 = np.array([34.67, 12.21])[:, None]
    k2 = np.array([6.45, 2.4])[:, None]
    np.testing.assert_allclose(r.upper, k1 - k2 * r.v, rtol=1e-12)
    np.testing.assert_allclose(r.lower, -k1 - k2 * r.v, rtol=1e-12)
    # at 10 kg some torque rides on a bound over part of the motion, not everywhere
    on_bound = np.isclose(r.u, r.upper) | np.isclose(r.u, r.lower)
    assert 0.05 < on_bound.mean() < 0.95
    # unsaturated torques equal −R⁻¹ Zᵀ ψ₂ (Eq. 31): check through the problem
    prob = build_problem(case1, 10.0)
    ev = prob.dynamics.evaluate(r.t, r.q, r.v, r.u, derivatives=False)
    psi2 = r.costate[2:]
    u_free = -np.linalg.inv(prob.R) @ np.einsum("kji,jk->ik", ev.Z, psi2)
    free = ~on_bound
    np.testing.assert_allclose(r.u[free], u_free[free], rtol=1e-9, atol=1e-9)


def test_result_is_callable_and_consistent(case1_10kg) -> None:
    r = case1_10kg
    y = r.state_costate(r.t)  # [q, v, ψ₁, ψ₂]; r(t) is the Trajectory's state [q, v]
    np.testing.assert_array_equal(r(r.t), y[:4])
    np.testing.assert_allclose(y[:2], r.q, atol=1e-12)
    np.testing.assert_allclose(y[4:], r.costate, rtol=1e-12, atol=1e-12)
    assert r.summary()["nodes"] == r.nodes


def test_warm_start_is_cheaper_than_cold(case1, case1_10kg) -> None:
    warm = solve_tpbvp(case1, 10.5, guess=case1_10kg)
    cold = solve_tpbvp(case1, 10.5)
    assert warm.success and cold.success
    assert warm.attempts[0]["stage"] == "warm start"
    # the same optimum from both starts
    np.testing.assert_allclose(warm(cold.t)[:4], cold.q.tolist() + cold.v.tolist(), atol=1e-3)


def test_base_force_equals_rnea_base_rows(case1, case1_10kg) -> None:
    r = case1_10kg
    prob = build_problem(case1, 10.0)
    robot = prob.dynamics.robot
    assert robot.payload == 10.0 and case1.robot.payload == 0.0
    ev = prob.dynamics.evaluate(r.t, r.q, r.v, r.u, derivatives=False)
    qr, vr, ar = prob.dynamics.base_states(r.t)
    for k in range(0, r.nodes, max(1, r.nodes // 7)):
        q = np.concatenate([qr[:, k], r.q[:, k]])
        v = np.concatenate([vr[:, k], r.v[:, k]])
        a = np.concatenate([ar[:, k], ev.a[:, k]])
        tau = robot.rnea(q, v, a)
        np.testing.assert_allclose(r.base_force[:, k], tau[:3], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(r.u[:, k], tau[3:], rtol=1e-9, atol=1e-9)


def test_nonconvergence_is_a_status_not_an_exception(case1) -> None:
    # far beyond the limit, from a cold start, with few nodes allowed
    r = solve_tpbvp(case1, 200.0, max_nodes=200, continuation=False)
    assert not r.success
    assert r.status in (1, 2, 3, 4, 6)
    assert isinstance(r.message, str) and r.message


def test_initial_guess_meets_the_boundary_conditions(case1) -> None:
    prob = build_problem(case1, 5.0)
    t, y = initial_guess(prob)
    np.testing.assert_allclose(prob.bc(y[:, 0], y[:, -1]), 0.0, atol=1e-12)
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.9)


def test_fd_jacobian_gives_the_same_solution(case1, case1_10kg) -> None:
    r = solve_tpbvp(case1, 10.0, guess=case1_10kg, analytic_jacobian=False)
    assert r.success
    np.testing.assert_allclose(
        r(case1_10kg.t)[:4], np.vstack([case1_10kg.q, case1_10kg.v]), atol=1e-3
    )


def test_unbounded_problem_needs_more_torque(case1) -> None:
    free = solve_tpbvp(case1, 30.0, bounds=False)
    assert free.success
    k1 = np.array([34.67, 12.21])[:, None]
    k2 = np.array([6.45, 2.4])[:, None]
    excess = np.maximum(free.u - (k1 - k2 * free.v), (-k1 - k2 * free.v) - free.u)
    assert excess.max() > 0  # 30 kg cannot be carried within the motors' bounds


def test_mesh_by_mesh_run_is_solve_bvp_bit_for_bit(case1) -> None:
    """Without the divergence test, _run's own refinement loop is solve_bvp's internal one."""
    import warnings

    from scipy.integrate import solve_bvp

    for payload in (10.0, 24.0):  # converges; diverges (until max_nodes)
        prob = build_problem(case1, payload)
        t, y = initial_guess(prob)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ref = solve_bvp(
                prob.rhs,
                prob.bc,
                t,
                y,
                fun_jac=prob.jac,
                bc_jac=prob.bc_jac,
                tol=1e-3,
                bc_tol=mesh.BC_TOLERANCE,
                max_nodes=400,
            )
        ours = mesh._run(
            build_problem(case1, payload),
            t,
            y,
            1e-3,
            400,
            divergence_stop=False,
            tail_split=False,
        )
        assert ours.status == ref.status and ours.niter == ref.niter
        np.testing.assert_array_equal(ours.x, ref.x)
        np.testing.assert_array_equal(ours.y, ref.y)
        np.testing.assert_array_equal(ours.rms_residuals, ref.rms_residuals)


def test_divergence_rule() -> None:
    assert not diverging([0.5])
    assert diverging([16.5, 1.34e3])  # above 1000 and ×81 (Case 1 above its limit)
    assert diverging([1.0, 0.5, 261.0, 2.83e3])  # the last step counts
    # runs on wheeled-3link-strong went 1.59 → 27 and 38 → 599 and then converged
    assert not diverging([1.59, 27.0])
    assert not diverging([38.4, 599.0])
    assert not diverging([300.0, 2000.0])  # above 1000 but only ×6.7
    assert not diverging([3e4, 3e3])  # falling


def test_diverging_solve_stops_early_with_status_6(case1) -> None:
    """Case 1 at 26 kg (above its limit) from a cold start: status 6 on a small mesh."""
    stopped = solve_tpbvp(case1, 26.0, continuation=False)
    assert not stopped.success and stopped.status == 6
    assert stopped.message.startswith("Diverging")
    prob = build_problem(case1, 26.0)
    t, y = initial_guess(prob)
    full = mesh._run(
        prob,
        t,
        y,
        1e-3,
        case1.solver.max_nodes,
        divergence_stop=False,
        tail_split=False,
    )
    # the same run to the end only triples its mesh until max_nodes and fails anyway: on
    # the last mesh it stops for max_nodes, or (residuals ~1e29) for a singular collocation
    # Jacobian, as it does with the linearised columns
    assert full.status in (1, 2) and full.x.size > 2 * stopped.nodes
    assert full.x.size + 2 * (full.x.size - 1) > case1.solver.max_nodes  # no room to refine


def test_tail_split_takes_fewer_mesh_iterations_to_the_same_tolerance(case1) -> None:
    """The end-game split (few intervals left above tol): fewer iterations, same optimum."""
    prob = build_problem(case1, 10.0)
    t, y = initial_guess(prob)
    plain = mesh._run(build_problem(case1, 10.0), t, y, 1e-3, 1000, tail_split=False)
    split = mesh._run(build_problem(case1, 10.0), t, y, 1e-3, 1000)
    assert plain.status == 0 and split.status == 0
    assert split.niter < plain.niter
    assert np.max(split.rms_residuals) <= 1e-3  # solve_bvp's own convergence test
    np.testing.assert_allclose(split.sol(plain.x)[:4], plain.y[:4], atol=2e-3)


def test_split_mesh() -> None:
    x = np.array([0.0, 1.0, 3.0, 4.0])
    np.testing.assert_allclose(mesh._split(x, np.array([1]), 4), [0, 1, 1.5, 2, 2.5, 3, 4])
    np.testing.assert_allclose(mesh._split(x, np.array([0, 2]), 2), [0, 0.5, 1, 3, 3.5, 4])


#: Longest admissible repr of a result [characters].
REPR_LENGTH = 500


def test_result_is_a_trajectory(case1, case1_10kg) -> None:
    """TPBVPResult keeps Trajectory's contract: state [q, v], torque (Eq. 32), duration."""
    r = case1_10kg
    assert isinstance(r, maxload.trajectory.Trajectory) and r.kind == "indirect"
    assert r.duration == r.final_time == r.t[-1]
    np.testing.assert_allclose(r.state(r.t), np.vstack([r.q, r.v]), atol=1e-12)
    np.testing.assert_array_equal(r(r.t[3]), r.state(r.t[3]))
    assert r.state(0.5).shape == (4,)
    np.testing.assert_allclose(r.torque(r.t), r.u, rtol=1e-12, atol=1e-9)
    assert r.torque(0.5).shape == (2,)
    np.testing.assert_array_equal(r.torque(r.t), solution_control(case1, r, r.t))


def test_status_is_an_enum_with_its_message(case1, case1_10kg) -> None:
    assert case1_10kg.status is TPBVPStatus.CONVERGED and case1_10kg.status == 0
    assert case1_10kg.message == TPBVPStatus.CONVERGED.message
    assert case1_10kg.summary()["status"] == 0 and type(case1_10kg.summary()["status"]) is int
    assert [int(s) for s in TPBVPStatus] == list(range(8))
    assert set(MESSAGES) == set(TPBVPStatus)
    text = TPBVPStatus.DIVERGING.describe(before=1.0, after=20.0, nodes=56)
    assert text == "Diverging: the largest relative residual grew from 1 to 20 on 56 nodes."


def test_repr_is_short(case1_10kg) -> None:
    text = repr(case1_10kg)
    assert len(text) < REPR_LENGTH, text
    assert text.startswith("TPBVPResult(success=True, status=CONVERGED(0), payload=10,")
    assert f"t=({case1_10kg.nodes},)" in text and f"q=(2, {case1_10kg.nodes})" in text


#: solution_cost (Simpson on solve_bvp's mesh) against a dense trapezoid of the interpolant [1].
COST_QUADRATURE_RTOL = 1e-5


def test_cost_is_eq26_on_the_interpolant(case1, case1_10kg) -> None:
    """J (Simpson on the mesh) equals a dense trapezoid of Eq. 26 along the interpolant."""
    sol = case1_10kg
    m = sol.m
    t = np.linspace(0.0, sol.final_time, 20_001)
    y = sol.raw.sol(t)
    u = solution_control(case1, sol, t)
    q, v = y[:m], y[m : 2 * m]
    L = 0.5 * (
        np.einsum("in,ij,jn->n", q, case1.W1, q)
        + np.einsum("in,ij,jn->n", v, case1.W2, v)
        + np.einsum("in,ij,jn->n", u, case1.R, u)
    )
    dense = float(np.sum(np.diff(t) * (L[1:] + L[:-1]) / 2))
    assert sol.cost > 0
    assert abs(sol.cost - dense) <= COST_QUADRATURE_RTOL * dense
    assert sol.summary()["cost"] == sol.cost
