"""Open-loop verification of TPBVP solutions."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import maxload
from maxload import verification
from maxload.base_motion.paths import _cubic_at, quintic
from maxload.indirect import pmp
from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.pmp import build_problem
from maxload.replay import SEGMENT_GROWTH, segmented_replay
from maxload.task import with_base_constraint
from maxload.verification import (
    FINAL_ERROR_TOLERANCE,
    VERIFY_ATOL,
    VERIFY_RTOL,
    interpolant_at,
    open_loop_control,
    open_loop_rhs,
    solution_control,
    verify,
)


@pytest.fixture(scope="module")
def case1():
    return maxload.load_task("wheeled-2link")


def test_case1_10kg_passes_verification(case1) -> None:
    r = solve_tpbvp(case1, 10.0)
    v = verify(r, case1)
    assert v.passed, v.message
    assert v.final_error < 1e-4
    assert v.bound_violation <= 1e-6
    np.testing.assert_allclose(v.final_state, case1.xf, atol=FINAL_ERROR_TOLERANCE)
    assert v.to_dict()["passed"] is True


#: verify's final error for Case 1 at 10 kg before TPBVP solutions were judged by the
#: segmented replay (computed on the package as it was then, whose TPBVP Jacobian was
#: the plain differences: the tests below solve with those to meet the same solution
#: bit for bit) [rad, rad/s].
CASE1_10KG_FINAL_ERROR = 1.0146929623144896e-05


@pytest.fixture
def plain_jacobian(monkeypatch):
    """TPBVP solves with the Jacobian of plain differences (the solution the constant had)."""
    monkeypatch.setattr(pmp, "JACOBIAN_METHOD", "differences")


def test_case1_verification_is_the_plain_replay(case1, plain_jacobian) -> None:
    """Case 1's growth is below SEGMENT_GROWTH: one segment, the replay from x₀, and the
    verification's numbers are those before the segmented criterion, bit for bit."""
    v = verify(solve_tpbvp(case1, 10.0), case1)
    assert 1.0 < v.growth < SEGMENT_GROWTH
    assert v.segments == 1
    assert v.segment_error == v.final_error
    assert v.final_error == pytest.approx(CASE1_10KG_FINAL_ERROR, rel=1e-12, abs=0.0)
    assert v.unstable_rate > 0.0  # Case 1 is unstable too, only its growth is small
    d = v.to_dict()
    assert d["segments"] == 1 and d["segment_error"] == d["final_error"]
    assert set(d) >= {"growth", "unstable_rate", "predicted_error", "max_defect"}


@pytest.mark.parametrize("max_growth", [1.2, 2.0])
def test_segments_restart_from_the_solution(case1, monkeypatch, max_growth, plain_jacobian) -> None:
    """Cut into segments of small growth, Case 1's solution still passes (every segment
    ends closer than the replay from x₀, which is reported unchanged), and a solution
    replayed at the wrong payload still fails on every cut."""
    cut = functools.partial(segmented_replay, max_growth=max_growth)
    monkeypatch.setattr(verification, "segmented_replay", cut)
    r = solve_tpbvp(case1, 10.0)
    v = verify(r, case1)
    assert v.segments > 2
    assert v.final_error == pytest.approx(CASE1_10KG_FINAL_ERROR, rel=1e-12, abs=0.0)
    assert v.segment_error < v.final_error
    assert v.passed, v.message
    assert f"{v.segments} segments of growth ≤ {max_growth:g}" in v.message
    r.payload = 14.0
    w = verify(r, case1)
    assert w.segments > 2
    assert not w.passed
    assert w.segment_error > 10 * FINAL_ERROR_TOLERANCE  # measured 0.12 and 0.56


def test_verification_detects_a_wrong_solution(case1) -> None:
    """A solution applied to a heavier robot than it was computed for misses the target."""
    r = solve_tpbvp(case1, 10.0)
    r.payload = 14.0  # verify re-simulates at the result's payload
    v = verify(r, case1)
    assert not v.passed
    assert v.final_error > FINAL_ERROR_TOLERANCE


def test_single_link_verifies(tmp_path) -> None:
    task = maxload.load_task("single-link")
    r = solve_tpbvp(task, 1.0)
    v = verify(r, task)
    assert v.passed, v.message
    # well inside the 1e-3 acceptance; the replay error follows solve_bvp's residual
    # tolerance and mesh (1.4e-4 on the 27 nodes a 21-node cold start ends on, 5.9e-5 on 53)
    assert v.final_error < 0.25 * FINAL_ERROR_TOLERANCE


# ------------------------------------------- the fast open loop against a textbook one
def _reference_rhs(task, result):
    """ẋ(t, x) of the open-loop simulation written the plain way (vector base-motion path,
    full mass matrix, nonlinear effects, ``np.linalg.solve``, ``np.clip``); also returns
    whether each torque was clipped."""
    problem = build_problem(task, result.payload, final_time=result.final_time)
    motion = problem.dynamics.base_motion
    robot = problem.dynamics.robot
    model, data = robot.model, robot.data
    m = problem.m
    arm, base = robot.arm_v, robot.base_v
    R = problem.R / problem.scale  # the costate is that of the cost divided by the scale

    def rhs(t: float, x: np.ndarray):
        qr, vr, ar = (c[:, 0] for c in motion(np.array([t])))
        y = result.raw.sol(np.array([t]))[:, 0]
        q = np.zeros(robot.nq)
        q[robot.base_q], q[robot.arm_q] = qr, y[:m]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        u_free = -np.linalg.solve(R, np.linalg.solve(M[np.ix_(arm, arm)], y[3 * m :]))
        k1, k2, v = task.actuators.k1, task.actuators.k2, y[m : 2 * m]
        u = np.clip(u_free, -k1 - k2 * v, k1 - k2 * v)
        q[robot.arm_q] = x[:m]
        qd = np.zeros(robot.nv)
        qd[base], qd[arm] = vr, x[m:]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, qd)
        acc = np.linalg.solve(M[np.ix_(arm, arm)], u - M[np.ix_(arm, base)] @ ar - h[arm])
        return np.concatenate([x[m:], acc]), u != u_free

    return problem, rhs


@pytest.fixture(scope="module", params=[("wheeled-2link", 20.0), ("puma-track", 10.0)])
def solved(request):
    # Eq. 32's clip on the replay (the base bound inside the PMP: test_base_constraint.py)
    task = with_base_constraint(maxload.load_task(request.param[0]), "post-check")
    return task, solve_tpbvp(task, request.param[1])


def test_interpolant_at_is_the_ppoly(solved) -> None:
    """The scalar evaluator gives sol(t) bit for bit, at breakpoints and beyond the ends too."""
    _, r = solved
    sol = r.raw.sol
    at = interpolant_at(sol)
    assert at is not sol
    rng = np.random.default_rng(0)
    tf = r.final_time
    ts = np.concatenate([rng.uniform(0.0, tf, 300), sol.x, [-0.1, tf + 0.1, np.nextafter(tf, 0)]])
    for t in ts:
        np.testing.assert_array_equal(at(float(t)), sol(float(t)))


def test_open_loop_rhs_matches_reference(solved) -> None:
    """The fused, buffered right-hand side equals the plain one, clipped torques included."""
    task, r = solved
    problem, reference = _reference_rhs(task, r)
    fast = open_loop_rhs(task, problem, r)
    m = problem.m
    rng = np.random.default_rng(1)
    clipped = 0
    for t in rng.uniform(0.0, r.final_time, 200):
        x = r.raw.sol(t)[: 2 * m] + rng.normal(scale=0.05, size=2 * m)
        want, sat = reference(t, x)
        clipped += int(sat.sum())
        np.testing.assert_allclose(fast(t, x), want, rtol=1e-10, atol=1e-10)
    assert clipped > 0  # the bounds are active somewhere


#: Largest admissible |fast − law| of a free open-loop torque, relative to the stall torque
#: [1].  Measured: 1.5e-14.  Not zero: the law (PMPProblem.control) forms Z = M⁻¹ explicitly,
#: the replay solves M z = p₂ (what the textbook simulation does, to whose final state
#: verify must agree to 1e-9: with the law's inverse the replay's final state moves by
#: ~5e-6, through the step-size control at the torque switches).
LAW_AGREEMENT = 1e-13


@pytest.mark.parametrize("costate_gain", [1.0, 3.0])
def test_open_loop_control_is_the_control_law(solved, costate_gain) -> None:
    """The fast scalar Eq. 32 of the replay is PMPProblem.control, the one control law.

    At random times on the solution's interpolant (ψ₂ also tripled, so that more torques
    are clipped), the torque of :func:`open_loop_control` equals
    ``problem.control(M⁻¹, p₂, v).u`` (through :func:`solution_control`) bit for bit where
    both clip, and to :data:`LAW_AGREEMENT` of the stall torque where the torque is free.
    """
    task, r = solved
    problem = build_problem(task, r.payload, final_time=r.final_time)
    m = problem.m
    gain = np.ones(4 * m)
    gain[3 * m :] = costate_gain

    class _Raw:  # the interpolant with ψ₂ scaled: a function of t like solve_bvp's
        @staticmethod
        def sol(t):
            return r.raw.sol(t) * (gain if np.ndim(t) == 0 else gain[:, None])

    class _Result:
        raw = _Raw()
        payload = r.payload
        final_time = r.final_time

    fake = _Result()
    control = open_loop_control(task, problem, fake)
    motion = problem.dynamics.base_motion
    ts = np.random.default_rng(4).uniform(0.0, r.final_time, 300)
    law = solution_control(task, fake, ts, problem)
    fast = np.column_stack([control(float(t), motion(float(t))) for t in ts])
    v = fake.raw.sol(ts)[m : 2 * m]
    up, lo = task.actuators.upper(v), task.actuators.lower(v)
    clipped = (law == up) | (law == lo)
    both = clipped & ((fast == up) | (fast == lo))
    assert both.sum() > 0.1 * both.size and (~clipped).sum() > 0.1 * both.size
    np.testing.assert_array_equal(fast[both], law[both])
    k1 = task.actuators.k1[:, None]
    assert np.max(np.abs(fast - law) / k1) <= LAW_AGREEMENT


def _textbook_final_state(task, result) -> tuple[np.ndarray, np.ndarray]:
    """The open-loop simulation as first written: ``sol(t)``, the base motion once for the
    control and once for the dynamics, ``np.triu`` symmetrisation, ``np.linalg.solve``,
    ``np.clip`` to the bounds' own ``lower``/``upper``; returns (x(t_f), x_f)."""
    problem = build_problem(task, result.payload, final_time=result.final_time)
    motion = problem.dynamics.base_motion
    robot = problem.dynamics.robot
    model, data = robot.model, robot.data
    m = problem.m
    ix = np.ix_(robot.arm_v, robot.arm_v)

    def arm_mass(q):
        M = pin.crba(model, data, q)[ix]
        return np.triu(M) + np.triu(M, 1).T

    def rhs(t, x):
        y = result.raw.sol(t)
        q = np.zeros(robot.nq)
        q[robot.base_q], q[robot.arm_q] = motion(t)[0], y[:m]
        u = -problem._Rinv @ np.linalg.solve(arm_mass(q), y[3 * m :])
        v = y[m : 2 * m]
        u = np.clip(u, task.actuators.lower(v), task.actuators.upper(v))
        qr, vr, ar = motion(t)
        q[robot.base_q], q[robot.arm_q] = qr, x[:m]
        qd, qdd = np.zeros(robot.nv), np.zeros(robot.nv)
        qd[robot.base_v], qd[robot.arm_v], qdd[robot.base_v] = vr, x[m:], ar
        tau0 = pin.rnea(model, data, q, qd, qdd)[robot.arm_v]
        return np.concatenate([x[m:], np.linalg.solve(arm_mass(q), u - tau0)])

    sol = solve_ivp(
        rhs,
        (0.0, result.final_time),
        problem.x0,
        method="DOP853",
        rtol=VERIFY_RTOL,
        atol=VERIFY_ATOL,
        dense_output=True,
    )
    return sol.y[:, -1], problem.xf


def test_verify_matches_textbook_simulation(solved) -> None:
    """verify's final state and error are those of the plainly written simulation to 1e-9.

    The integrator's step-size control at the torque switches turns rhs differences of
    1e-16 into final-state differences of ~1e-6, so this holds only while the fast path
    does the same floating-point operations (it does: the agreement is exact).
    """
    task, r = solved
    xT, xf = _textbook_final_state(task, r)
    v = verify(r, task)
    np.testing.assert_allclose(v.final_state, xT, rtol=0, atol=1e-9)
    assert abs(v.final_error - np.max(np.abs(xT - xf))) <= 1e-9


def test_paper_cases_replay_in_one_segment(solved) -> None:
    """Cases 1 (20 kg) and 2 (10 kg): growth below SEGMENT_GROWTH, so the criterion is
    the replay from x₀ and the simulated motion checked is that replay's."""
    task, r = solved
    v = verify(r, task)
    assert v.growth < SEGMENT_GROWTH
    assert v.segments == 1
    assert v.segment_error == v.final_error
    sim_ok = v.simulated_bound_violation <= 1e-4
    assert v.passed == (
        v.final_error <= FINAL_ERROR_TOLERANCE and v.bound_violation <= 1e-6 and sim_ok
    )


def test_solution_control_matches_the_dynamics_evaluation(solved) -> None:
    """The node torques equal Eq. 32 on a full ReducedDynamics.evaluate."""
    task, r = solved
    problem = build_problem(task, r.payload, final_time=r.final_time)
    m = problem.m
    t = np.linspace(0.0, r.final_time, 101)
    y = r.raw.sol(t)
    ev = problem.dynamics.evaluate(t, y[:m], y[m : 2 * m], np.zeros((m, t.size)), False)
    want = problem.control(ev.Z, y[3 * m :], y[m : 2 * m]).u
    np.testing.assert_allclose(solution_control(task, r, t), want, rtol=1e-13, atol=1e-12)


def test_crba_returns_the_whole_mass_matrix(solved) -> None:
    """The fast paths take pin.crba's output as symmetric (its binding copies the triangle)."""
    task, _ = solved
    robot = task.robot
    rng = np.random.default_rng(3)
    for _ in range(20):
        M = pin.crba(robot.model, robot.data, rng.uniform(-3.0, 3.0, robot.nq))
        np.testing.assert_array_equal(M, M.T)


def test_scalar_heading_is_the_spline() -> None:
    """The differential drive's single-time heading is its spline's value bit for bit."""
    motion = maxload.load_task("wheeled-2link").base_motion
    rng = np.random.default_rng(2)
    for s in np.concatenate([rng.uniform(0.0, 1.0, 500), motion._heading.x]):
        assert _cubic_at(motion._heading_s, motion._heading_c, float(s)) == motion._heading(s)


def test_scalar_track_is_the_quintic() -> None:
    """The track's single-time motion is the quintic's value bit for bit."""
    motion = maxload.load_task("puma-track").base_motion
    d = motion.end - motion.start
    for t in np.linspace(-0.5, motion.duration + 0.5, 301):
        s, ds, dds = quintic(np.asarray(t), motion.duration)
        want = (motion.start + d * s, d * ds, d * dds)
        for a, b in zip(motion(float(t)), want, strict=True):
            np.testing.assert_array_equal(a, b)


def test_scalar_base_motion_matches_vector_path(solved) -> None:
    """The single-time base motion (used per rhs call) agrees with the vectorised one."""
    task, r = solved
    motion = build_problem(task, r.payload, final_time=r.final_time).dynamics.base_motion
    ts = np.linspace(-0.1, r.final_time + 0.1, 97)
    vec = motion(ts)
    for k, t in enumerate(ts):
        for a, b in zip(motion(float(t)), vec, strict=True):
            np.testing.assert_allclose(a, b[:, k], rtol=1e-14, atol=1e-14)
