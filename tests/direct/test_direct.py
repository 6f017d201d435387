"""Direct transcription (maxload.direct) against closed forms, the indirect search and replays.

Tolerances, each with its reason:

* single link: the discrete payload within 0.5 % of the continuous closed form
  (u_max t_f² / (4 Δθ) − I) / L² (measured: 0.013 % trapezoidal, 0.003 %
  Hermite–Simpson at 100 nodes; the bang-bang switch costs O(h²));
* Case 1: direct and indirect payloads within the search accuracy e = 0.1 kg of
  each other (measured: 0.02 kg; the indirect search reports the lower end of a
  bracket of width e, and R = 1e-5 makes its torques nearly bang-bang);
* replay: the open-loop final-state error falls at least 3× per doubling of the
  trapezoidal mesh (second order: 4× expected);
* bounds: held at the collocation points within 1e-6 of the stall torque (the
  NLP's tolerance is 1e-8 on the scaled constraints).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import maxload
from maxload.direct.solve import DirectResult, max_payload_direct
from maxload.direct.transcription import DirectTranscription
from maxload.errors import InvalidValueError
from maxload.trajectory import Trajectory
from maxload.verification import BOUND_TOLERANCE, verify_direct

# single link: uniform rod m = 1 kg, L = 1 m, I_joint = 1/3 kg m², |u| ≤ 10 N m, quarter turn in 1 s
I_LINK = 1.0 / 3.0
U_MAX = 10.0
DTHETA = math.pi / 2
LENGTH = 1.0
#: Direct vs closed form, single link [1].
CLOSED_FORM_RTOL = 5e-3


@pytest.fixture(scope="module")
def single() -> maxload.Task:
    return maxload.load_task("single-link")


@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def case2() -> maxload.Task:
    return maxload.load_task("puma-track")


@pytest.fixture(scope="module")
def case1_indirect(case1: maxload.Task) -> maxload.PayloadResult:
    res = maxload.max_payload(case1, certify=False)
    assert res.success
    return res


@pytest.fixture(scope="module")
def case1_trapezoidal(case1: maxload.Task) -> dict[int, DirectResult]:
    return {n: max_payload_direct(case1, n) for n in (50, 100, 200)}


def _dense(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape) -> np.ndarray:
    out = np.zeros(shape)
    np.add.at(out, (rows, cols), vals)
    return out


@pytest.mark.parametrize(
    ("name", "method"), [("wheeled-2link", "trapezoidal"), ("puma-track", "hermite-simpson")]
)
def test_derivatives_match_finite_differences(name: str, method: str) -> None:
    """The analytic constraint Jacobian and the Hessian of the Lagrangian, on random points."""
    task = maxload.load_task(name)
    prob = DirectTranscription(task, 4, method)
    rng = np.random.default_rng(7)
    w = prob.initial_guess() + 0.3 * rng.standard_normal(prob.n_w)
    w[0] = 3.0
    g, jac = prob.jacobian(w)
    np.testing.assert_allclose(g, prob.constraints(w), rtol=0, atol=1e-12)
    J = _dense(prob.jac_rows, prob.jac_cols, jac, (prob.n_g, prob.n_w))
    lam = rng.standard_normal(prob.n_g)
    H = _dense(prob.hess_rows, prob.hess_cols, prob.hessian(w, lam), (prob.n_w, prob.n_w))
    assert np.all(prob.hess_rows <= prob.hess_cols)  # upper triangle, as IPOPT wants it
    H = H + np.triu(H, 1).T
    eps = 1e-6
    J_fd = np.empty_like(J)
    H_fd = np.empty_like(H)
    for i in range(prob.n_w):
        wp, wm = w.copy(), w.copy()
        wp[i] += eps
        wm[i] -= eps
        J_fd[:, i] = (prob.constraints(wp) - prob.constraints(wm)) / (2 * eps)
        Jp = _dense(prob.jac_rows, prob.jac_cols, prob.jacobian(wp)[1], J.shape)
        Jm = _dense(prob.jac_rows, prob.jac_cols, prob.jacobian(wm)[1], J.shape)
        H_fd[:, i] = lam @ (Jp - Jm) / (2 * eps)
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7 * max(1.0, np.abs(J).max()))
    np.testing.assert_allclose(H, H_fd, rtol=0, atol=1e-5 * max(1.0, np.abs(H).max()))


def _reference_hessian(prob: DirectTranscription, w: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """∇²(λᵀ g) as a dense (n_w, n_w) matrix, point by point from Robot.rnea_derivatives.

    The library's recipe written out plainly: per point, G(z) = (∂τ/∂z)ᵀ μ with
    μ = λ_j / K₁; forward differences of G over q at the current payload; the (q, v)
    block from their v rows and the (q, a) block from their M rows; the (v, v) block by
    forward differences of G's v rows over v (exact but for rounding: ∂τ/∂v is linear
    in v); the (v, a) and (a, a) blocks zero; the (m_p, z) row G₁ − G₀.
    """
    task, m = prob.task, prob.m
    robot = task.robot
    mp, q_arm, v_arm, a_arm = prob.unpack(w)
    qr, vr, ar = task.base_motion(prob.t)
    copies = []
    for payload in (0.0, 1.0, max(mp, 0.0)):
        copies.append(robot.at_payload(payload))
    rows, arm_v = prob.rows, robot.arm_v
    mu = lam[prob.n_lin :].reshape(prob.P, prob.n_c) / prob.k1
    H = np.zeros((prob.n_w, prob.n_w))

    def G(r: maxload.Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, mu_j) -> np.ndarray:
        dq, dv, M = r.rnea_derivatives(q, v, a)
        return np.concatenate([d[np.ix_(rows, arm_v)].T @ mu_j for d in (dq, dv, M)])

    for j in range(prob.P):
        q, v, a = np.zeros(robot.nq), np.zeros(robot.nv), np.zeros(robot.nv)
        q[robot.base_q], v[robot.base_v], a[robot.base_v] = qr[..., j], vr[..., j], ar[..., j]
        q[robot.arm_q], v[robot.arm_v], a[robot.arm_v] = q_arm[:, j], v_arm[:, j], a_arm[:, j]
        g0, g1 = G(copies[0], q, v, a, mu[j]), G(copies[1], q, v, a, mu[j])
        gm = g0 + copies[2].payload * (g1 - g0)
        Hj = np.zeros((3 * m, 3 * m))
        for k in range(m):
            for col, x, idx in ((k, q, robot.arm_q[k]), (m + k, v, robot.arm_v[k])):
                step = 1e-7 * max(1.0, abs(x[idx]))  # maxload.direct.transcription.FD_STEP
                if col >= m:
                    step = 1.0  # G's v rows are linear in v: any step is exact
                xp = x.copy()
                xp[idx] += step
                args = (xp, v, a) if col < m else (q, xp, a)
                Hj[:, col] = (G(copies[2], *args, mu[j]) - gm) / step
        Hj[:m, m : 2 * m] = Hj[m : 2 * m, :m].T  # (q, v) from the q differences
        Hj[2 * m :, m : 2 * m] = 0.0  # M does not depend on v
        Hj[:m, 2 * m :] = Hj[2 * m :, :m].T  # (q, a) from the M rows; (a, a) stays 0
        Hj[: 2 * m, : 2 * m] = 0.5 * (Hj[: 2 * m, : 2 * m] + Hj[: 2 * m, : 2 * m].T)
        z = np.concatenate([prob.iq[j], prob.iv[j], prob.ia[j]])
        H[np.ix_(z, z)] = Hj
        H[0, z] = H[z, 0] = g1 - g0
    return H


@pytest.mark.parametrize(
    ("name", "method"), [("wheeled-2link", "trapezoidal"), ("puma-track", "hermite-simpson")]
)
def test_hessian_matches_a_per_point_reference(name: str, method: str) -> None:
    """The vectorised Hessian callback against the per-point recipe, on a random point.

    Same finite-difference steps, so the two differ only by the rounding of the
    products with μ, amplified by 1/step: not at all here (both go through numpy's
    BLAS), 2e-9 of the largest entry at this point (8e-9 at worst over 120 random
    ones) when the sums are rounded otherwise (einsum instead of BLAS).  Dropping
    the symmetrisation of the (q, v) block costs 3e-8 here, a wrong row, column,
    transpose, payload or cached derivative O(1).  Points with λ = 0 must give exact
    zeros, and a Jacobian evaluated in between (at this w or another one) must not
    change the result.
    """
    task = maxload.load_task(name)
    prob = DirectTranscription(task, 6, method)
    rng = np.random.default_rng(11)
    w = prob.initial_guess() + 0.3 * rng.standard_normal(prob.n_w)
    w[0] = 4.0
    lam = rng.standard_normal(prob.n_g)
    lam[prob.n_lin + 2 * prob.n_c : prob.n_lin + 3 * prob.n_c] = 0.0  # point 2 inactive
    vals = prob.hessian(w, lam)
    H = _dense(prob.hess_rows, prob.hess_cols, vals, (prob.n_w, prob.n_w))
    H = H + np.triu(H, 1).T
    ref = _reference_hessian(prob, w, lam)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(H, ref, rtol=0, atol=1e-8 * scale)
    z2 = np.concatenate([prob.iq[2], prob.iv[2], prob.ia[2]])
    assert not np.any(H[z2]) and not np.any(H[:, z2])
    # the Jacobian's cached derivatives: used at the same w, ignored at another one
    prob.jacobian(w)
    np.testing.assert_array_equal(prob.hessian(w, lam), vals)
    prob.jacobian(w + 0.01)
    np.testing.assert_array_equal(prob.hessian(w, lam), vals)
    assert np.all(prob.hessian(w, np.zeros(prob.n_g)) == 0.0)


@pytest.mark.parametrize("method", ["trapezoidal", "hermite-simpson"])
def test_single_link_matches_closed_form(single: maxload.Task, method: str) -> None:
    closed = (U_MAX * single.final_time**2 / (4 * DTHETA) - I_LINK) / LENGTH**2
    res = max_payload_direct(single, 100, method=method)
    assert res.success, res.message
    assert res.payload == pytest.approx(closed, rel=CLOSED_FORM_RTOL)
    # bang-bang: the torque sits on its bound at almost every point
    on_bound = np.isclose(np.abs(res.u), U_MAX, rtol=1e-6)
    assert on_bound.mean() > 0.95
    assert verify_direct(res, single).passed


def test_limited_memory_hessian_is_an_option(single: maxload.Task) -> None:
    res = max_payload_direct(single, 30, hessian="limited-memory", max_iter=300)
    assert res.hessian == "limited-memory"
    assert res.status in (0, 1, 3)  # converges slowly: a status, never an exception


def test_case1_direct_agrees_with_indirect(
    case1: maxload.Task,
    case1_indirect: maxload.PayloadResult,
    case1_trapezoidal: dict[int, DirectResult],
) -> None:
    e = case1.search.accuracy
    lo, hi = case1_indirect.bracket
    for res in case1_trapezoidal.values():
        assert res.success, res.message
        assert abs(res.payload - case1_indirect.payload) <= e
    # the finest mesh lies inside the indirect bracket [largest feasible, smallest infeasible)
    assert lo - 1e-3 <= case1_trapezoidal[200].payload < hi
    hs = max_payload_direct(case1, 100, method="hermite-simpson")
    assert hs.success
    assert abs(hs.payload - case1_indirect.payload) <= e


def test_case1_warm_start_from_the_indirect_solution(
    case1: maxload.Task,
    case1_indirect: maxload.PayloadResult,
    case1_trapezoidal: dict[int, DirectResult],
) -> None:
    warm = max_payload_direct(case1, 100, warm_start=case1_indirect.solution)
    assert warm.success
    assert warm.payload == pytest.approx(case1_trapezoidal[100].payload, rel=1e-6)
    again = max_payload_direct(case1, 100, method="hermite-simpson", warm_start=warm)
    assert again.success
    assert again.iterations <= warm.iterations + 10


def test_case1_replay_error_shrinks_with_the_mesh(
    case1: maxload.Task, case1_trapezoidal: dict[int, DirectResult]
) -> None:
    checks = {n: verify_direct(r, case1) for n, r in case1_trapezoidal.items()}
    errors = [checks[n].final_error for n in (50, 100, 200)]
    assert errors[0] > 3 * errors[1] > 9 * errors[2]
    for check in checks.values():
        assert check.point_bound_violation <= BOUND_TOLERANCE
    assert checks[200].passed, checks[200].message
    assert checks[200].to_dict()["point_bound_violation"] <= BOUND_TOLERANCE
    # between the points the linear torque leaves its speed-dependent bound by O(h²) only
    assert checks[200].bound_violation < 0.25 * checks[50].bound_violation
    # the replayed motion ends where the transcription says it does
    np.testing.assert_allclose(checks[200].final_state, case1.xf, atol=1e-3)


def test_case2_respects_the_base_drive_bound(case2: maxload.Task) -> None:
    res = max_payload_direct(case2, 60)
    assert res.success, res.message
    bounds = case2.base_actuators
    v_base = case2.base_motion(res.t)[1]
    assert np.max(bounds.violation(res.base_force, v_base)) <= BOUND_TOLERANCE
    assert np.max(case2.actuators.violation(res.u, res.v)) <= BOUND_TOLERANCE
    np.testing.assert_allclose(res.base_upper, bounds.upper(v_base))
    # the base bound is active: it has multipliers, and dropping it allows far more payload
    assert np.max(np.abs(res.multipliers["base"])) > 1e-3
    free = max_payload_direct(dataclasses.replace(case2, base_actuators=None), 60)
    assert free.success
    assert free.multipliers["base"] is None
    assert free.payload > 1.3 * res.payload
    # the direct optimum shapes the motion around the base bound; the indirect search can only
    # check it afterwards (its payload, 14.9 kg, is limited there), so the direct one is larger
    assert res.payload > 14.9
    check = verify_direct(res, case2)
    assert check.point_base_bound_violation <= BOUND_TOLERANCE


def test_failures_are_statuses_and_bad_input_raises(single: maxload.Task) -> None:
    res = max_payload_direct(single, 20, max_iter=1)
    assert not res.success
    assert res.status == 3
    assert "Iterations" in res.message
    with pytest.raises(InvalidValueError, match="method"):
        max_payload_direct(single, 20, method="euler")
    with pytest.raises(InvalidValueError, match="nodes"):
        max_payload_direct(single, 2)
    with pytest.raises(InvalidValueError, match="hessian"):
        max_payload_direct(single, 20, hessian="exact")
    with pytest.raises(InvalidValueError, match="warm_start"):
        DirectTranscription(single, 10).initial_guess(warm_start="guess")  # type: ignore[arg-type]


def test_result_interpolants(single: maxload.Task) -> None:
    res = max_payload_direct(single, 21, method="hermite-simpson")
    assert res.points == 41
    np.testing.assert_allclose(res.torque(res.t), res.u, atol=1e-12)
    np.testing.assert_allclose(res.state(res.t), np.vstack([res.q, res.v]), atol=1e-12)
    assert res.torque(0.5).shape == (1,)
    assert res.summary()["points"] == 41
    assert set(res.multipliers) == {"collocation", "torque", "base", "x"}
    assert res.multipliers["collocation"].shape == (4, 20)


#: Longest admissible repr of a result [characters].
REPR_LENGTH = 500


def test_result_is_a_trajectory_with_a_short_repr(single: maxload.Task) -> None:
    res = max_payload_direct(single, 21)
    assert isinstance(res, Trajectory) and res.kind == "direct"
    assert res.duration == res.final_time == res.t[-1]
    np.testing.assert_array_equal(res(res.t), res.state(res.t))
    text = repr(res)
    assert len(text) < REPR_LENGTH, text
    assert text.startswith("DirectResult(success=True, status=0, payload=")
    assert "method='trapezoidal'" in text and "q=(1, 21)" in text


def test_former_module_reexports_the_split_one() -> None:
    import maxload.direct.nlp as nlp
    import maxload.direct.solve as solve
    import maxload.direct.transcription as transcription

    assert nlp.DirectResult is solve.DirectResult
    assert nlp.max_payload_direct is solve.max_payload_direct
    assert nlp.DirectTranscription is transcription.DirectTranscription
