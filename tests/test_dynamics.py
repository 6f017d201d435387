"""Tests of :mod:`maxload.dynamics`: the reduced arm dynamics along a prescribed base motion.

The Case 1 reference is Eq. 41–44 written out here from the Appendix (J₁₄ … J₅₅,
typed by hand) with C₄, C₅ derived in this file with sympy from the kinetic
energy of Eq. 35 by the Christoffel rule; only the robot (the comparison
target) and the base motion come from the package.  Derivatives are checked
against central finite differences of ``f``; the base force against the base
rows of RNEA.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import sympy as sp

import maxload
from maxload.base_motion import DifferentialDrive, QuinticTrack
from maxload.dynamics import ReducedDynamics
from maxload.errors import InvalidValueError
from maxload.model.robot import Robot

# Case 1 parameters (§5.1, Table I read literally: I about each link's centre of mass)
L0 = 0.4
L1 = L2 = 0.5
LC1 = LC2 = 0.25
M1, M2 = 5.0, 3.0
I1, I2 = 0.416, 0.0625
MB, IB = 20.0, 1.4833  # the base (not in the paper; from the URDF; not in the arm rows)
CASE1_TF = 1.9

N_RANDOM = 24  # ≥ 20 random (t, x, u) per check
REL_TOL_CLOSED_FORM = 1e-9
REL_TOL_FD = 1e-6
FD_STEP = 1e-6


def rel_err(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def case1_motion() -> DifferentialDrive:
    return DifferentialDrive((0.75, 0.2), (1.6, 0.5), CASE1_TF, offset=L0, heading=0.0)


# --------------------------------------------- C4, C5 from Eq. 35 (sympy, Christoffel)
def _derive_arm_coriolis() -> Callable:
    """C₄, C₅ (the θ₁, θ₂ rows of C in Eq. 36) as a numpy function of (q, q̇, m_p)."""
    q = sp.symbols("x_f y_f theta0 theta1 theta2", real=True)
    v = sp.symbols("xd yd th0d th1d th2d", real=True)
    mp = sp.Symbol("m_p", nonnegative=True)
    xf, yf, t0, t1, t2 = q
    t10, t210 = t0 + t1, t0 + t1 + t2
    l0, l1, l2 = sp.Rational(2, 5), sp.Rational(1, 2), sp.Rational(1, 2)
    lc1 = lc2 = sp.Rational(1, 4)
    m1, m2, mb = sp.Integer(5), sp.Integer(3), sp.Integer(20)
    i1, i2, ib = sp.Rational(416, 1000), sp.Rational(625, 10000), sp.Rational(14833, 10000)
    # Eq. 34
    r_b = sp.Matrix([xf - l0 * sp.cos(t0), yf - l0 * sp.sin(t0)])
    r_1 = sp.Matrix([xf + lc1 * sp.cos(t10), yf + lc1 * sp.sin(t10)])
    r_2 = sp.Matrix(
        [xf + l1 * sp.cos(t10) + lc2 * sp.cos(t210), yf + l1 * sp.sin(t10) + lc2 * sp.sin(t210)]
    )
    r_p = sp.Matrix(
        [xf + l1 * sp.cos(t10) + l2 * sp.cos(t210), yf + l1 * sp.sin(t10) + l2 * sp.sin(t210)]
    )
    qv, vv = sp.Matrix(q), sp.Matrix(v)

    def speed2(r: sp.Matrix) -> sp.Expr:
        rd = r.jacobian(qv) * vv
        return (rd.T * rd)[0, 0]

    w0, w1, w2 = v[2], v[2] + v[3], v[2] + v[3] + v[4]
    # Eq. 35
    kinetic = sp.Rational(1, 2) * (
        mb * speed2(r_b) + m1 * speed2(r_1) + m2 * speed2(r_2) + mp * speed2(r_p)
    ) + sp.Rational(1, 2) * (ib * w0**2 + i1 * w1**2 + i2 * w2**2)
    M = sp.hessian(kinetic, v)
    dM = [M.diff(qk) for qk in q]  # dM[k][i, j] = ∂M_ij/∂q_k
    rows = []
    for i in (3, 4):  # θ1, θ2
        ci = sp.Integer(0)
        for j in range(5):
            for k in range(5):
                gamma = sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
                ci += gamma * v[j] * v[k]
        rows.append(sp.expand(ci))
    return sp.lambdify((q, v, mp), sp.Matrix(rows), "numpy")


ARM_CORIOLIS = _derive_arm_coriolis()


def appendix_arm_rows(q: np.ndarray, mp: float) -> dict[str, float]:
    """J₁₄, J₂₄, J₃₄, J₄₄, J₁₅, J₂₅, J₃₅, J₄₅, J₅₅ from the Appendix (H₁ read as I₁)."""
    _, _, t0, t1, t2 = q
    s10, c10 = math.sin(t0 + t1), math.cos(t0 + t1)
    s210, c210 = math.sin(t0 + t1 + t2), math.cos(t0 + t1 + t2)
    c2 = math.cos(t2)
    a1 = mp * L2 + M2 * LC2
    a2 = mp * L1 * L2 + M2 * L1 * LC2
    a3 = mp * L1 + M2 * L1 + M1 * LC1
    return {
        "J14": -a3 * s10 - a1 * s210,
        "J15": -a1 * s210,
        "J24": a3 * c10 + a1 * c210,
        "J25": a1 * c210,
        "J34": 2 * a2 * c2
        + mp * L2**2
        + M1 * LC1**2
        + M2 * L1**2
        + M2 * LC2**2
        + mp * L1**2
        + I2
        + I1,
        "J35": I2 + a2 * c2 + mp * L2**2 + M2 * LC2**2,
        "J44": 2 * a2 * c2
        + I1  # printed: H1
        + I2
        + mp * L1**2
        + mp * L2**2
        + M2 * LC2**2
        + M1 * LC1**2
        + M2 * L1**2,
        "J45": M2 * LC2**2 + mp * L2**2 + I2 + a2 * c2,
        "J55": I2 + mp * L2**2 + M2 * LC2**2,
    }


def eq44_acceleration(
    q: np.ndarray, qd: np.ndarray, qdd_base: np.ndarray, u: np.ndarray, mp: float
) -> np.ndarray:
    """θ̈₁, θ̈₂ by Eq. 41–44 with full q = [x_f, y_f, θ0, θ1, θ2] and q̇, base q̈."""
    J = appendix_arm_rows(q, mp)
    C4, C5 = np.asarray(ARM_CORIOLIS(q, qd, mp), dtype=float).ravel()
    xdd, ydd, th0dd = qdd_base
    R1 = J["J14"] * xdd + J["J24"] * ydd + J["J34"] * th0dd + C4  # Eq. 42
    R2 = J["J15"] * xdd + J["J25"] * ydd + J["J35"] * th0dd + C5
    Jb11, Jb12, Jb22 = J["J44"], J["J45"], J["J55"]
    P = 1.0 / (Jb11 * Jb22 - Jb12**2)
    x2dot = P * (Jb22 * (u[0] - R1) - Jb12 * (u[1] - R2))  # Eq. 44
    x4dot = P * (-Jb12 * (u[0] - R1) + Jb11 * (u[1] - R2))
    return np.array([x2dot, x4dot])


# -------------------------------------------------------------------- fixtures
@pytest.fixture
def wheeled() -> Robot:
    return maxload.load_robot("wheeled-2link")


@pytest.fixture
def case1(wheeled: Robot) -> ReducedDynamics:
    return ReducedDynamics(wheeled, case1_motion())


def puma_with_gravity() -> ReducedDynamics:
    robot = maxload.load_robot("puma-track")
    robot.set_gravity((0.0, 0.0, -9.81))
    return ReducedDynamics(robot, QuinticTrack([0.0], [0.437], 2.4))


def random_samples(dyn: ReducedDynamics, rng: np.random.Generator, n: int):
    m = dyn.m
    T = dyn.base_motion.duration
    t = rng.uniform(0.0, T, n)
    q = rng.uniform(-math.pi, math.pi, (m, n))
    v = rng.uniform(-3.0, 3.0, (m, n))
    u = rng.uniform(-30.0, 30.0, (m, n))
    return t, q, v, u


def full_state(dyn: ReducedDynamics, t: float, q_nr, v_nr, a_nr=None):
    robot = dyn.robot
    qr, vr, ar = dyn.base_motion(t)
    q = np.empty(robot.nq)
    v = np.empty(robot.nv)
    a = np.empty(robot.nv)
    q[robot.base_q], q[robot.arm_q] = qr, q_nr
    v[robot.base_v], v[robot.arm_v] = vr, v_nr
    a[robot.base_v] = ar
    a[robot.arm_v] = 0.0 if a_nr is None else a_nr
    return q, v, a


# --------------------------------------------------- 1. Eq. 41–44 closed form
def test_symbolic_coriolis_is_nontrivial() -> None:
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    assert np.all(np.abs(np.asarray(ARM_CORIOLIS(q, np.ones(5), 5.0), float)) > 1e-2)
    np.testing.assert_allclose(np.asarray(ARM_CORIOLIS(q, np.zeros(5), 5.0), float), 0.0)


def test_case1_matches_eq41_44(wheeled: Robot, case1: ReducedDynamics) -> None:
    rng = np.random.default_rng(4144)
    motion = case1.base_motion
    worst = 0.0
    for _ in range(N_RANDOM):
        mp = rng.uniform(0.0, 30.0)
        case1 = ReducedDynamics(wheeled, motion, payload=mp)
        t, q, v, u = random_samples(case1, rng, 1)
        ev = case1.evaluate(t, q, v, u)
        qr, vr, ar = motion(t[0])
        qfull = np.concatenate([qr, q[:, 0]])
        qdfull = np.concatenate([vr, v[:, 0]])
        expected = eq44_acceleration(qfull, qdfull, ar, u[:, 0], mp)
        err = rel_err(ev.a[:, 0], expected)
        worst = max(worst, err)
        assert err <= REL_TOL_CLOSED_FORM, (t, q, v, u, mp)
        # Z = J̄⁻¹ of Eq. 41
        J = appendix_arm_rows(qfull, mp)
        Jbar = np.array([[J["J44"], J["J45"]], [J["J45"], J["J55"]]])
        assert rel_err(ev.Z[0], np.linalg.inv(Jbar)) <= REL_TOL_CLOSED_FORM
    print(f"worst relative error vs Eq. 41-44: {worst:.2e}")


def test_case1_vectorised_matches_eq41_44(wheeled: Robot, case1: ReducedDynamics) -> None:
    rng = np.random.default_rng(44)
    mp = 12.5
    case1 = ReducedDynamics(wheeled, case1.base_motion, payload=mp)
    t, q, v, u = random_samples(case1, rng, N_RANDOM)
    ev = case1.evaluate(t, q, v, u)
    assert ev.a.shape == (2, N_RANDOM)
    assert ev.Z.shape == (N_RANDOM, 2, 2)
    assert ev.tau0.shape == (2, N_RANDOM)
    for k in range(N_RANDOM):
        qr, vr, ar = case1.base_motion(t[k])
        expected = eq44_acceleration(
            np.concatenate([qr, q[:, k]]), np.concatenate([vr, v[:, k]]), ar, u[:, k], mp
        )
        assert rel_err(ev.a[:, k], expected) <= REL_TOL_CLOSED_FORM
        # τ₀ = R̄ (Eq. 42): the torque for zero arm acceleration
        zero = eq44_acceleration(
            np.concatenate([qr, q[:, k]]), np.concatenate([vr, v[:, k]]), ar, ev.tau0[:, k], mp
        )
        np.testing.assert_allclose(zero, 0.0, atol=1e-9 * np.abs(ev.tau0[:, k]).max())


def test_payload_changes_the_reduced_dynamics(wheeled: Robot, case1: ReducedDynamics) -> None:
    t = np.array([0.9])
    q, v, u = np.array([[0.4], [1.2]]), np.array([[1.0], [-0.5]]), np.array([[3.0], [-1.0]])
    a0 = ReducedDynamics(wheeled, case1.base_motion, payload=0.0).evaluate(t, q, v, u).a
    a10 = ReducedDynamics(wheeled, case1.base_motion, payload=10.0).evaluate(t, q, v, u).a
    assert rel_err(a10, a0) > 0.1
    qr, vr, ar = case1.base_motion(0.9)
    expected = eq44_acceleration(np.r_[qr, q[:, 0]], np.r_[vr, v[:, 0]], ar, u[:, 0], 10.0)
    assert rel_err(a10[:, 0], expected) <= REL_TOL_CLOSED_FORM


# ------------------------------------------------------- 2. derivatives vs FD
def fd_jacobians(dyn: ReducedDynamics, t: float, x: np.ndarray, u: np.ndarray):
    n, m = x.size, u.size
    fx = np.empty((n, n))
    fu = np.empty((n, m))
    for j in range(n):
        e = np.zeros(n)
        e[j] = FD_STEP
        fx[:, j] = (dyn.f(t, x + e, u) - dyn.f(t, x - e, u)) / (2 * FD_STEP)
    for j in range(m):
        e = np.zeros(m)
        e[j] = FD_STEP
        fu[:, j] = (dyn.f(t, x, u + e) - dyn.f(t, x, u - e)) / (2 * FD_STEP)
    return fx, fu


@pytest.mark.parametrize("case", ["case1", "puma-gravity"])
def test_state_jacobians_match_finite_differences(case: str) -> None:
    if case == "case1":
        dyn = ReducedDynamics(maxload.load_robot("wheeled-2link"), case1_motion())
    else:
        dyn = puma_with_gravity()
        assert np.allclose(dyn.robot.gravity_vector, [0.0, 0.0, -9.81])
    m = dyn.m
    rng = np.random.default_rng(1010)
    worst = 0.0
    for _ in range(N_RANDOM):
        dyn = ReducedDynamics(dyn.robot, dyn.base_motion, payload=rng.uniform(0.0, 20.0))
        t, q, v, u = random_samples(dyn, rng, 1)
        x = np.concatenate([q[:, 0], v[:, 0]])
        fx_fd, fu_fd = fd_jacobians(dyn, float(t[0]), x, u[:, 0])
        ev = dyn.evaluate(t, q, v, u)
        assert np.linalg.norm(fx_fd[m:, :m]) > 1e-3 and np.linalg.norm(fx_fd[m:, m:]) > 1e-3
        for analytic, fd in ((ev.da_dq[0], fx_fd[m:, :m]), (ev.da_dv[0], fx_fd[m:, m:])):
            err = rel_err(analytic, fd)
            worst = max(worst, err)
            assert err <= REL_TOL_FD
        fx, fu = dyn.jacobians(float(t[0]), x, u[:, 0])
        assert fx.shape == (2 * m, 2 * m) and fu.shape == (2 * m, m)
        assert rel_err(fx, fx_fd) <= REL_TOL_FD
        assert rel_err(fu, fu_fd) <= REL_TOL_FD
        np.testing.assert_array_equal(fx[:m, :m], 0.0)
        np.testing.assert_array_equal(fx[:m, m:], np.eye(m))
    print(f"{case}: worst relative error of da/dx vs FD: {worst:.2e}")


@pytest.mark.parametrize("case", ["case1", "puma-gravity"])
def test_control_jacobian_is_inverse_arm_inertia(case: str) -> None:
    if case == "case1":
        dyn = ReducedDynamics(maxload.load_robot("wheeled-2link"), case1_motion())
    else:
        dyn = puma_with_gravity()
    m = dyn.m
    rng = np.random.default_rng(77)
    for _ in range(N_RANDOM):
        dyn = ReducedDynamics(dyn.robot, dyn.base_motion, payload=rng.uniform(0.0, 20.0))
        robot = dyn.robot
        t, q, v, u = random_samples(dyn, rng, 1)
        x = np.concatenate([q[:, 0], v[:, 0]])
        _, fu = dyn.jacobians(float(t[0]), x, u[:, 0])
        qfull, _, _ = full_state(dyn, float(t[0]), q[:, 0], v[:, 0])
        Mnn = robot.mass_matrix(qfull)[np.ix_(robot.arm_v, robot.arm_v)]
        np.testing.assert_allclose(fu[:m], 0.0, atol=0)
        assert rel_err(fu[m:], np.linalg.inv(Mnn)) <= 1e-12
        assert rel_err(dyn.evaluate(t, q, v, u).Z[0], np.linalg.inv(Mnn)) <= 1e-12


def test_vectorised_derivatives_match_single_point() -> None:
    dyn = puma_with_gravity()
    dyn = ReducedDynamics(dyn.robot, dyn.base_motion, payload=4.0)
    rng = np.random.default_rng(12)
    t, q, v, u = random_samples(dyn, rng, 9)
    ev = dyn.evaluate(t, q, v, u)
    assert ev.da_dq.shape == ev.da_dv.shape == (9, 3, 3)
    for k in range(9):
        x = np.concatenate([q[:, k], v[:, k]])
        fx, _ = dyn.jacobians(float(t[k]), x, u[:, k])
        np.testing.assert_allclose(ev.da_dq[k], fx[3:, :3], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ev.da_dv[k], fx[3:, 3:], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------- 3. base force
@pytest.mark.parametrize("case", ["case1", "puma-gravity"])
def test_base_force_is_base_rows_of_rnea(case: str) -> None:
    if case == "case1":
        dyn = ReducedDynamics(maxload.load_robot("wheeled-2link"), case1_motion())
    else:
        dyn = puma_with_gravity()
    dyn = ReducedDynamics(dyn.robot, dyn.base_motion, payload=6.0)
    robot = dyn.robot
    rng = np.random.default_rng(303)
    t, q, v, u = random_samples(dyn, rng, 12)
    ev = dyn.evaluate(t, q, v, u, derivatives=True, base_force=True)
    bf = dyn.base_force(t, q, v, u)  # the derivatives=False path
    assert ev.base_force.shape == bf.shape == (robot.n_base, 12)
    for k in range(12):
        qf, vf, af = full_state(dyn, float(t[k]), q[:, k], v[:, k], ev.a[:, k])
        tau = robot.rnea(qf, vf, af)
        np.testing.assert_allclose(ev.base_force[:, k], tau[robot.base_v], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(bf[:, k], tau[robot.base_v], rtol=1e-12, atol=1e-9)
        # and the arm rows of RNEA at the same accelerations are the applied torques
        np.testing.assert_allclose(tau[robot.arm_v], u[:, k], rtol=1e-10, atol=1e-9)
    assert np.linalg.norm(bf) > 1.0


def test_base_force_case1_from_appendix_first_row(wheeled: Robot, case1) -> None:
    """F_x of Eq. 36 at rest of the arm relative to the base: J₁₁ ẍ_f + J₁₃ θ̈₀ + … + C₁.

    With θ̇₀ = θ̇₁ = θ̇₂ = 0 (t = 0: the base is at rest) C₁ vanishes, so F_x is the first row
    of the Appendix's J times q̈.
    """
    mp = 3.0
    case1 = ReducedDynamics(wheeled, case1.base_motion, payload=mp)
    t = np.array([0.0])
    q = np.array([[1.554], [1.998]])
    v = np.zeros((2, 1))
    u = np.array([[5.0], [-2.0]])
    ev = case1.evaluate(t, q, v, u, derivatives=False, base_force=True)
    qr, _, ar = case1.base_motion(0.0)
    J = appendix_arm_rows(np.r_[qr, q[:, 0]], mp)
    _, _, t0, t1, t2 = np.r_[qr, q[:, 0]]
    a3 = mp * L1 + M2 * L1 + M1 * LC1
    a1 = mp * L2 + M2 * LC2
    J11 = MB + M1 + M2 + mp
    J13 = MB * L0 * math.sin(t0) - a3 * math.sin(t0 + t1) - a1 * math.sin(t0 + t1 + t2)
    Fx = J11 * ar[0] + J13 * ar[2] + J["J14"] * ev.a[0, 0] + J["J15"] * ev.a[1, 0]
    assert ev.base_force[0, 0] == pytest.approx(Fx, rel=1e-10)
    assert abs(Fx) > 1.0


# ------------------------------------------------------ 4. f and evaluate agree
@pytest.mark.parametrize("case", ["case1", "puma-gravity"])
def test_single_point_f_equals_vectorised_evaluate(case: str) -> None:
    if case == "case1":
        dyn = ReducedDynamics(maxload.load_robot("wheeled-2link"), case1_motion())
    else:
        dyn = puma_with_gravity()
    dyn = ReducedDynamics(dyn.robot, dyn.base_motion, payload=2.5)
    m = dyn.m
    rng = np.random.default_rng(2)
    t, q, v, u = random_samples(dyn, rng, N_RANDOM)
    ev = dyn.evaluate(t, q, v, u, derivatives=False)
    for k in range(N_RANDOM):
        fk = dyn.f(float(t[k]), np.concatenate([q[:, k], v[:, k]]), u[:, k])
        np.testing.assert_allclose(fk[:m], v[:, k], rtol=0, atol=0)
        np.testing.assert_allclose(fk[m:], ev.a[:, k], rtol=1e-12, atol=1e-12)


def test_base_state_cache_is_refreshed(case1: ReducedDynamics) -> None:
    q, v, u = np.full((2, 3), 0.5), np.full((2, 3), 0.1), np.full((2, 3), 1.0)
    t1 = np.array([0.1, 0.5, 0.9])
    t2 = np.array([1.0, 1.4, 1.8])  # same shape, other times
    a1 = case1.evaluate(t1, q, v, u, derivatives=False).a
    a2 = case1.evaluate(t2, q, v, u, derivatives=False).a
    assert not np.allclose(a1, a2)
    for k in range(3):
        x = np.concatenate([q[:, k], v[:, k]])
        np.testing.assert_allclose(case1.f(t2[k], x, u[:, k])[2:], a2[:, k], rtol=1e-12)


# ------------------------------------------------------------------ 5. errors
def test_wrong_number_of_base_coordinates(wheeled: Robot) -> None:
    with pytest.raises(InvalidValueError) as info:
        ReducedDynamics(wheeled, QuinticTrack([0.0], [1.0], 1.0))
    assert info.value.field == "base_motion"
    assert "3 base coordinates" in str(info.value)
    puma = maxload.load_robot("puma-track")
    with pytest.raises(InvalidValueError):
        ReducedDynamics(puma, case1_motion())
    with pytest.raises(InvalidValueError):
        ReducedDynamics(puma)  # no base motion for a robot with a track


def test_evaluate_needs_torques_or_a_control_law(case1: ReducedDynamics) -> None:
    with pytest.raises(InvalidValueError) as info:
        case1.evaluate(np.array([0.1]), np.zeros((2, 1)), np.zeros((2, 1)), None)
    assert info.value.field == "u"


def test_control_callback_receives_z_and_tau0(case1: ReducedDynamics) -> None:
    seen = {}

    def control(Z, tau0, v_nr):
        seen["Z"], seen["tau0"] = Z, tau0
        return tau0 + 1.0

    t = np.array([0.3, 1.1])
    q = np.array([[0.2, 0.4], [1.0, 1.5]])
    v = np.array([[0.1, -0.3], [0.5, 0.0]])
    ev = case1.evaluate(t, q, v, None, derivatives=False, control=control)
    np.testing.assert_allclose(ev.a, np.einsum("kij,j->ik", seen["Z"], [1.0, 1.0]), rtol=1e-12)
    ref = case1.evaluate(t, q, v, seen["tau0"] + 1.0, derivatives=False)
    np.testing.assert_allclose(ev.a, ref.a, rtol=1e-14)


# ------------------------------------------------- second-order terms of the TPBVP Jacobian
@pytest.mark.parametrize("name", ["wheeled-2link", "tiago-planar-gravity"])
def test_mass_derivative_and_christoffel_hessian(name: str) -> None:
    """B = ∂(M w)/∂q against differences of M w, and ∂²(wᵀτ)/∂v² = B + Bᵀ − ∂M/∂q[w]
    against differences of RNEA's ∂τ/∂v (linear in v, so exact up to rounding)."""
    task = maxload.load_task(name)
    dyn = ReducedDynamics(task.robot, task.base_motion, payload=3.0)
    m = dyn.m
    rng = np.random.default_rng(9)
    N = 5
    t = rng.uniform(0.0, task.final_time, N)
    q, v, a, w = (rng.uniform(-1.0, 1.0, (m, N)) for _ in range(4))
    B = dyn.mass_derivative(t, q, w)
    M0 = dyn.rnea_derivatives(t, q, v, a)[3]
    h = 1e-6
    for j in range(m):
        qp = q.copy()
        qp[j] += h
        col = (np.einsum("kij,jk->ki", dyn.rnea_derivatives(t, qp, v, a)[3] - M0, w)) / h
        np.testing.assert_allclose(B[:, :, j], col, rtol=0, atol=1e-5 * np.abs(B).max())
    H = B + B.transpose(0, 2, 1) - dyn.mass_along(t, q, w, 1e-7)
    Dv0 = dyn.rnea_derivatives(t, q, v, a)[1]
    for j in range(m):
        vp = v.copy()
        vp[j] += 1.0
        Dv = dyn.rnea_derivatives(t, q, vp, a)[1]
        col = np.einsum("kil,ik->kl", Dv - Dv0, w)  # ∂(wᵀ ∂τ/∂v)/∂v_j, exact: linear in v
        np.testing.assert_allclose(H[:, :, j], col, rtol=0, atol=1e-7 * np.abs(H).max())


def test_rnea_derivatives_give_rnea_and_the_mass_matrix() -> None:
    task = maxload.load_task("ur5-track-gravity")
    dyn = ReducedDynamics(task.robot, task.base_motion, payload=5.0)
    rng = np.random.default_rng(4)
    t = np.array([0.3, 1.1])
    q, v, a = (rng.uniform(-1.0, 1.0, (dyn.m, 2)) for _ in range(3))
    Dq, Dv, tau, M = dyn.rnea_derivatives(t, q, v, a)
    ev = dyn.evaluate(t, q, v, tau)  # the torques RNEA gave: the accelerations come back
    np.testing.assert_allclose(ev.a, a, rtol=0, atol=1e-9)
    np.testing.assert_allclose(M, ev.M, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(Dq, ev.dtau_dq, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(Dv, ev.dtau_dv, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(M, M.transpose(0, 2, 1))
