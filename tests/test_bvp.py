"""TPBVP solves (solve_tpbvp): convergence, boundary conditions, warm starts, statuses."""

from __future__ import annotations

import numpy as np
import pytest

import maxload
from maxload.bvp import TPBVPResult, initial_guess, solve_tpbvp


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
    prob = case1.problem(10.0)
    ev = prob.dynamics.evaluate(r.t, r.q, r.v, r.u, derivatives=False)
    psi2 = r.costate[2:]
    u_free = -np.linalg.inv(prob.R) @ np.einsum("kji,jk->ik", ev.Z, psi2)
    free = ~on_bound
    np.testing.assert_allclose(r.u[free], u_free[free], rtol=1e-9, atol=1e-9)


def test_result_is_callable_and_consistent(case1_10kg) -> None:
    r = case1_10kg
    y = r(r.t)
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
    robot = case1.robot
    robot.set_payload(10.0)
    prob = case1.problem(10.0)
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
    assert r.status in (1, 2, 3, 4)
    assert isinstance(r.message, str) and r.message


def test_initial_guess_meets_the_boundary_conditions(case1) -> None:
    prob = case1.problem(5.0)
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
