"""Tests of :mod:`maxload.model.robot` against closed forms of the paper (§5.1, §5.2, Appendix).

Every dynamics quantity Pinocchio computes for the bundled robots is checked
against an independent source: the Appendix's printed mass matrix J (typed in
by hand below, never taken from Pinocchio), a sympy derivation from the
kinetic energy of Eq. 35, finite differences, or hand statics.  All random
states come from seeded generators.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import maxload
from maxload.errors import InvalidValueError, MaxloadError, RobotFileError, UnknownNameError
from maxload.model.robot import Robot, urdf_directory

# ----------------------------------------------------------------- parameters
# Case 1 (§5.1, Table I read literally: I about each link's centre of mass).
L0 = 0.4
L1 = L2 = 0.5
LC1 = LC2 = 0.25
M1, M2 = 5.0, 3.0
I1, I2 = 0.416, 0.0625
MB, IB = 20.0, 1.4833  # base: not in the paper, taken from the URDF

G0 = 9.81  # [m/s²]

N_RANDOM = 24  # random states per property test (≥ 20)
REL_TOL_CLOSED_FORM = 1e-10
REL_TOL_FD = 1e-6
FD_STEP = 1e-6
POS_TOL_M = 0.01  # "within 1 cm"
FAST_S = 1.0  # bad input must fail within this time [s]

PUMA_Q_INITIAL = np.array([0.0, 0.0, 0.0, math.radians(90.0)])
PUMA_Q_FINAL = np.array([0.437, math.radians(90.0), math.radians(45.0), math.radians(-10.0)])


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / ‖b‖ (Frobenius), with b the reference."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def random_q_wheeled(rng: np.random.Generator) -> np.ndarray:
    return np.concatenate([rng.uniform(-3.0, 3.0, 2), rng.uniform(-math.pi, math.pi, 3)])


@pytest.fixture
def wheeled() -> Robot:
    return maxload.load_robot("wheeled-2link")


@pytest.fixture
def puma() -> Robot:
    return maxload.load_robot("puma-track")


# ------------------------------------------------------ Appendix closed forms
def appendix_mass_matrix(q: np.ndarray, mp: float) -> np.ndarray:
    """The Appendix's J11…J55 for q = [x_f, y_f, θ0, θ1, θ2] and payload mp [kg].

    Typed from the Appendix, with its two typos in J33 corrected: it lists
    m_p L1² twice where the second is m_p L2², and it writes H1 for I1 (also in
    J44).  J13 and J23 are as printed: deriving them from Eq. 34 with
    r_b = F − L0 (cos θ0, sin θ0) gives ∂ṙ_b/∂θ̇0 = L0 (sin θ0, −cos θ0), hence
    +m_b L0 sin θ0 in J13 and −m_b L0 cos θ0 in J23, the printed signs
    (test_appendix_matches_symbolic_derivation confirms this against sympy).
    """
    _, _, t0, t1, t2 = q
    s10, c10 = math.sin(t0 + t1), math.cos(t0 + t1)
    s210, c210 = math.sin(t0 + t1 + t2), math.cos(t0 + t1 + t2)
    c2 = math.cos(t2)
    a1 = mp * L2 + M2 * LC2
    a2 = mp * L1 * L2 + M2 * L1 * LC2
    a3 = mp * L1 + M2 * L1 + M1 * LC1

    J11 = J22 = MB + M1 + M2 + mp
    J12 = 0.0
    J13 = MB * L0 * math.sin(t0) - (mp * L1 + M2 * L1 + M1 * LC1) * s10 - a1 * s210
    J14 = -a3 * s10 - a1 * s210
    J15 = -a1 * s210
    J23 = -MB * L0 * math.cos(t0) + a3 * c10 + a1 * c210
    J24 = a3 * c10 + a1 * c210
    J25 = a1 * c210
    J33 = (
        MB * L0**2
        + M2 * LC2**2
        + M1 * LC1**2
        + M2 * L1**2
        + mp * L1**2
        + mp * L2**2  # printed: a second m_p L1²
        + 2 * a2 * c2
        + I1  # printed: H1
        + I2
        + IB
    )
    J34 = 2 * a2 * c2 + mp * L2**2 + M1 * LC1**2 + M2 * L1**2 + M2 * LC2**2 + mp * L1**2 + I2 + I1
    J35 = I2 + a2 * c2 + mp * L2**2 + M2 * LC2**2
    J44 = (
        2 * a2 * c2
        + I1  # printed: H1
        + I2
        + mp * L1**2
        + mp * L2**2
        + M2 * LC2**2
        + M1 * LC1**2
        + M2 * L1**2
    )
    J45 = M2 * LC2**2 + mp * L2**2 + I2 + a2 * c2
    J55 = I2 + mp * L2**2 + M2 * LC2**2
    return np.array(
        [
            [J11, J12, J13, J14, J15],
            [J12, J22, J23, J24, J25],
            [J13, J23, J33, J34, J35],
            [J14, J24, J34, J44, J45],
            [J15, J25, J35, J45, J55],
        ]
    )


# ------------------------------------- symbolic derivation from Eq. 34 and 35
def _derive_case1() -> tuple[Callable, Callable]:
    """M(q, m_p) and C(q, v, m_p) of Case 1 from the kinetic energy (Eq. 35).

    Positions from Eq. 34; M is the Hessian of K in the velocities; C by the
    Christoffel rule C_i = Σ_jk Γ_ijk v_j v_k,
    Γ_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i).
    """
    q = sp.symbols("x_f y_f theta0 theta1 theta2", real=True)
    v = sp.symbols("xd_f yd_f thetad0 thetad1 thetad2", real=True)
    mp = sp.Symbol("m_p", nonnegative=True)
    xf, yf, t0, t1, t2 = q
    t10, t210 = t0 + t1, t0 + t1 + t2
    l0, l1, l2 = sp.Rational(2, 5), sp.Rational(1, 2), sp.Rational(1, 2)
    lc1, lc2 = sp.Rational(1, 4), sp.Rational(1, 4)
    m1, m2, mb = sp.Integer(5), sp.Integer(3), sp.Integer(20)
    i1, i2, ib = sp.Rational(416, 1000), sp.Rational(625, 10000), sp.Rational(14833, 10000)

    r_b = sp.Matrix([xf - l0 * sp.cos(t0), yf - l0 * sp.sin(t0)])
    r_1 = sp.Matrix([xf + lc1 * sp.cos(t10), yf + lc1 * sp.sin(t10)])
    r_2 = sp.Matrix(
        [xf + l1 * sp.cos(t10) + lc2 * sp.cos(t210), yf + l1 * sp.sin(t10) + lc2 * sp.sin(t210)]
    )
    r_p = sp.Matrix(
        [xf + l1 * sp.cos(t10) + l2 * sp.cos(t210), yf + l1 * sp.sin(t10) + l2 * sp.sin(t210)]
    )
    qv = sp.Matrix(q)
    vv = sp.Matrix(v)

    def speed2(r: sp.Matrix) -> sp.Expr:
        rd = r.jacobian(qv) * vv
        return (rd.T * rd)[0, 0]

    w0, w1, w2 = v[2], v[2] + v[3], v[2] + v[3] + v[4]
    kinetic = sp.Rational(1, 2) * (
        mb * speed2(r_b) + m1 * speed2(r_1) + m2 * speed2(r_2) + mp * speed2(r_p)
    ) + sp.Rational(1, 2) * (ib * w0**2 + i1 * w1**2 + i2 * w2**2)
    M = sp.hessian(kinetic, v).applyfunc(sp.expand)
    n = len(q)
    dM = [M.diff(qk) for qk in q]  # dM[k][i, j] = ∂M_ij/∂q_k
    C = []
    for i in range(n):
        ci = sp.Integer(0)
        for j in range(n):
            for k in range(n):
                gamma = sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
                if gamma != 0:
                    ci += gamma * v[j] * v[k]
        C.append(ci)
    m_fun = sp.lambdify((q, mp), M, "numpy")
    c_fun = sp.lambdify((q, v, mp), sp.Matrix(C), "numpy")
    return m_fun, c_fun


SYM_MASS_MATRIX, SYM_CORIOLIS = _derive_case1()


# ------------------------------------------------------------- 1. CRBA vs J
def test_crba_matches_appendix_closed_form(wheeled: Robot) -> None:
    rng = np.random.default_rng(20090101)
    for _ in range(N_RANDOM):
        q = random_q_wheeled(rng)
        mp = rng.uniform(0.0, 30.0)
        wheeled = wheeled.at_payload(mp)
        J = appendix_mass_matrix(q, mp)
        M = wheeled.mass_matrix(q)
        assert rel_err(M, J) <= REL_TOL_CLOSED_FORM, (q, mp, M - J)


def test_crba_matches_appendix_at_zero_and_max_payload(wheeled: Robot) -> None:
    q = np.array([0.75, 0.2, 0.0, 1.554, 1.998])
    for mp in (0.0, 30.0):
        wheeled = wheeled.at_payload(mp)
        assert rel_err(wheeled.mass_matrix(q), appendix_mass_matrix(q, mp)) <= 1e-10


def test_appendix_mass_matrix_is_symmetric_positive_definite() -> None:
    rng = np.random.default_rng(7)
    for _ in range(N_RANDOM):
        q = random_q_wheeled(rng)
        J = appendix_mass_matrix(q, rng.uniform(0.0, 30.0))
        np.testing.assert_array_equal(J, J.T)
        assert np.linalg.eigvalsh(J).min() > 1e-6


def test_appendix_matches_symbolic_derivation() -> None:
    """The printed J13/J23 signs (and the corrected J33/J44) agree with Eq. 34/35."""
    rng = np.random.default_rng(11)
    for _ in range(N_RANDOM):
        q = random_q_wheeled(rng)
        mp = rng.uniform(0.0, 30.0)
        Msym = np.asarray(SYM_MASS_MATRIX(q, mp), dtype=float)
        assert rel_err(appendix_mass_matrix(q, mp), Msym) <= REL_TOL_CLOSED_FORM


def test_appendix_typos_would_be_detected(wheeled: Robot) -> None:
    """The J33 as printed, with H1 read as anything but I1 (here 0), is measurably wrong.

    The duplicated m_p L1² (for m_p L2²) is numerically harmless for this robot
    because L1 = L2 = 0.5 m; only the H1 typo changes the number (by I1 = 0.416).
    """
    q = np.array([0.3, -0.2, 0.4, 0.5, 0.6])
    mp = 10.0
    wheeled = wheeled.at_payload(mp)
    M = wheeled.mass_matrix(q)
    J = appendix_mass_matrix(q, mp)
    printed_j33 = J[2, 2] - mp * L2**2 + mp * L1**2 - I1
    assert abs(M[2, 2] - J[2, 2]) < 1e-10
    assert abs(M[2, 2] - printed_j33) > 0.1


# ---------------------------------------------- 2. Coriolis vs Christoffel
def test_gravity_is_zero_in_horizontal_plane(wheeled: Robot) -> None:
    rng = np.random.default_rng(3)
    for _ in range(N_RANDOM):
        wheeled = wheeled.at_payload(rng.uniform(0.0, 30.0))
        np.testing.assert_allclose(wheeled.gravity(random_q_wheeled(rng)), 0.0, atol=1e-12)


def test_coriolis_matches_christoffel_closed_form(wheeled: Robot) -> None:
    rng = np.random.default_rng(35)
    for _ in range(N_RANDOM):
        q = random_q_wheeled(rng)
        v = rng.uniform(-3.0, 3.0, 5)
        mp = rng.uniform(0.0, 30.0)
        wheeled = wheeled.at_payload(mp)
        c_ref = np.asarray(SYM_CORIOLIS(q, v, mp), dtype=float).ravel()
        assert np.linalg.norm(c_ref) > 1e-3
        assert rel_err(wheeled.nonlinear_effects(q, v), c_ref) <= REL_TOL_CLOSED_FORM
        assert rel_err(wheeled.rnea(q, v, np.zeros(5)), c_ref) <= REL_TOL_CLOSED_FORM


def test_coriolis_vanishes_at_rest(wheeled: Robot) -> None:
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    np.testing.assert_allclose(wheeled.nonlinear_effects(q, np.zeros(5)), 0.0, atol=1e-12)
    c = wheeled.nonlinear_effects(q, np.array([0.0, 0.0, 0.0, 1.0, 0.0]))
    assert np.linalg.norm(c) > 0.1


# ------------------------------------------ 3. RNEA derivatives vs finite diff
def _fd_rnea(robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> list[np.ndarray]:
    n = robot.nv
    out = []
    for which in range(3):
        D = np.empty((n, n))
        for i in range(n):
            e = np.zeros(n)
            e[i] = FD_STEP
            args_p = [q.copy(), v.copy(), a.copy()]
            args_m = [q.copy(), v.copy(), a.copy()]
            args_p[which] += e
            args_m[which] -= e
            D[:, i] = (robot.rnea(*args_p) - robot.rnea(*args_m)) / (2 * FD_STEP)
        out.append(D)
    return out


@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_rnea_derivatives_match_finite_differences(name: str) -> None:
    robot = maxload.load_robot(name)
    assert np.allclose(robot.gravity_vector, [0.0, 0.0, -G0])
    rng = np.random.default_rng(42)
    for _ in range(8):
        robot = robot.at_payload(rng.uniform(0.0, 30.0))
        q = np.concatenate(
            [rng.uniform(-1.0, 1.0, robot.n_base), rng.uniform(-math.pi, math.pi, robot.n_arm)]
        )
        v = rng.uniform(-2.0, 2.0, robot.nv)
        a = rng.uniform(-3.0, 3.0, robot.nv)
        dq, dv, M = robot.rnea_derivatives(q, v, a)
        fq, fv, fa = _fd_rnea(robot, q, v, a)
        for analytic, fd in ((dq, fq), (dv, fv), (M, fa)):
            assert np.linalg.norm(fd) > 1e-3
            assert rel_err(analytic, fd) <= REL_TOL_FD
        np.testing.assert_allclose(M, robot.mass_matrix(q), rtol=0, atol=1e-12)


# ------------------------------------------------- 4. Case 1 kinematics
@pytest.mark.parametrize(
    ("q", "tool"),
    [
        ((0.75, 0.2, 0.0, 1.554, 1.998), (0.3, 0.5)),
        ((1.6, 0.5, 0.304, -0.858, 1.09), (2.45, 0.5)),
    ],
)
def test_case1_boundary_angles_reach_end_effector_points(
    wheeled: Robot, q: tuple[float, ...], tool: tuple[float, float]
) -> None:
    p = wheeled.frame_position(np.array(q))
    assert p.shape == (3,)
    assert np.linalg.norm(p[:2] - np.array(tool)) < POS_TOL_M
    assert abs(p[2]) < 1e-12


def test_case1_forward_kinematics_closed_form(wheeled: Robot) -> None:
    rng = np.random.default_rng(34)
    for _ in range(N_RANDOM):
        q = random_q_wheeled(rng)
        xf, yf, t0, t1, t2 = q
        expected = [
            xf + L1 * math.cos(t0 + t1) + L2 * math.cos(t0 + t1 + t2),
            yf + L1 * math.sin(t0 + t1) + L2 * math.sin(t0 + t1 + t2),
            0.0,
        ]
        np.testing.assert_allclose(wheeled.frame_position(q), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_frame_jacobian_matches_finite_differences(name: str) -> None:
    robot = maxload.load_robot(name)
    rng = np.random.default_rng(40)
    for _ in range(N_RANDOM):
        q = rng.uniform(-math.pi, math.pi, robot.nq)
        J = robot.frame_jacobian(q)
        assert J.shape == (3, robot.nv)
        fd = np.empty_like(J)
        for i in range(robot.nq):
            e = np.zeros(robot.nq)
            e[i] = FD_STEP
            fd[:, i] = (robot.frame_position(q + e) - robot.frame_position(q - e)) / (2 * FD_STEP)
        assert rel_err(J, fd) <= REL_TOL_FD


# ----------------------------------------------------------- 5. PUMA (Case 2)
def test_puma_final_configuration_reaches_paper_point(puma: Robot) -> None:
    p = puma.frame_position(PUMA_Q_FINAL)
    assert np.linalg.norm(p - np.array([0.0, 1.2, 1.04])) < POS_TOL_M


def test_puma_initial_configuration_point(puma: Robot) -> None:
    # The paper states p0 = (0.5, 0, -0.1), but with the convention that puts the
    # final joint condition [90°, 45°, -10°] at its stated (0, 1.2, 1.04), the
    # initial one [0, 0, 90°] puts the tool at (0.5, 0, 0.9); (0.5, 0, -0.1)
    # needs θ3 = -90°, which under that sign would move the final point too.
    # The joint boundary conditions are authoritative (DESIGN.md).
    p = puma.frame_position(PUMA_Q_INITIAL)
    assert np.linalg.norm(p - np.array([0.5, 0.0, 0.9])) < POS_TOL_M
    assert np.linalg.norm(p - np.array([0.5, 0.0, -0.1])) > 0.5


def test_puma_gravity_holding_torques(puma: Robot) -> None:
    g_init = puma.gravity(PUMA_Q_INITIAL)
    # Joint 2 holds link 2 (10 kg at 0.25 m) and link 3 (5 kg, upright, at 0.5 m).
    expected_2 = (10.0 * 0.25 + 5.0 * 0.5) * G0
    assert g_init[2] == pytest.approx(expected_2, rel=1e-9)
    assert g_init[2] == pytest.approx(49.05, abs=1e-6)
    assert g_init[2] > 0  # it must push θ2 up
    assert g_init[0] == pytest.approx(0.0, abs=1e-9)  # the track is horizontal
    assert g_init[1] == pytest.approx(0.0, abs=1e-9)  # joint 1 is vertical
    assert g_init[3] == pytest.approx(0.0, abs=1e-9)  # link 3 upright

    g_final = puma.gravity(PUMA_Q_FINAL)
    expected_3 = 5.0 * G0 * 0.25 * math.cos(math.radians(35.0))
    assert g_final[3] == pytest.approx(expected_3, rel=1e-9)
    assert g_final[3] == pytest.approx(10.04, abs=0.01)
    # Joint 2 at the final configuration: link 2 at 45°, link 3 at 35° above horizontal.
    expected_2f = G0 * (
        10.0 * 0.25 * math.cos(math.radians(45.0))
        + 5.0 * (0.5 * math.cos(math.radians(45.0)) + 0.25 * math.cos(math.radians(35.0)))
    )
    assert g_final[2] == pytest.approx(expected_2f, rel=1e-9)

    puma.set_gravity((0.0, 0.0, 0.0))
    np.testing.assert_allclose(puma.gravity(PUMA_Q_INITIAL), 0.0, atol=1e-12)
    np.testing.assert_allclose(puma.gravity(PUMA_Q_FINAL), 0.0, atol=1e-12)


def test_puma_gravity_with_payload(puma: Robot) -> None:
    mp = 2.0
    g0 = puma.gravity(PUMA_Q_INITIAL)
    puma = puma.at_payload(mp)
    g = puma.gravity(PUMA_Q_INITIAL)
    # The payload sits at the tool, 0.5 m along x and 0.5 m up from joint 2: it adds
    # m_p g · 0.5 at joint 2 and nothing at joint 3 (vertical above it).
    assert g[2] - g0[2] == pytest.approx(mp * G0 * 0.5, rel=1e-9)
    assert g[3] == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------- 6. payload
def _inertia_params(robot: Robot) -> list[np.ndarray]:
    return [
        np.array(robot.model.inertias[j].toDynamicParameters()) for j in range(robot.model.njoints)
    ]


@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_at_payload_is_idempotent_and_reversible(name: str) -> None:
    robot = maxload.load_robot(name)
    fresh = maxload.load_robot(name)
    rng = np.random.default_rng(6)
    q = rng.uniform(-1.0, 1.0, robot.nq)
    original = _inertia_params(robot)
    m_orig = robot.mass_matrix(q)

    robot = robot.at_payload(7.5)
    once = _inertia_params(robot)
    m_once = robot.mass_matrix(q)
    robot = robot.at_payload(7.5)
    twice = _inertia_params(robot)
    m_twice = robot.mass_matrix(q)
    assert robot.payload == 7.5
    for a, b in zip(once, twice, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
    np.testing.assert_allclose(m_once, m_twice, rtol=0, atol=1e-14)
    assert not np.allclose(m_once, m_orig)  # the payload did change something

    robot = robot.at_payload(0.0)
    assert robot.payload == 0.0
    for a, b, c in zip(_inertia_params(robot), original, _inertia_params(fresh), strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(robot.mass_matrix(q), m_orig)


@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_payload_adds_point_mass_term(name: str) -> None:
    robot = maxload.load_robot(name)
    rng = np.random.default_rng(66)
    for _ in range(N_RANDOM):
        q = rng.uniform(-math.pi, math.pi, robot.nq)
        m = rng.uniform(0.5, 15.0)
        robot = robot.at_payload(0.0)
        m0 = robot.mass_matrix(q)
        Jp = robot.frame_jacobian(q)  # linear Jacobian of the payload point
        robot = robot.at_payload(m)
        dm1 = robot.mass_matrix(q) - m0
        robot = robot.at_payload(2 * m)
        dm2 = robot.mass_matrix(q) - m0
        point = m * Jp.T @ Jp
        assert rel_err(dm1, point) <= 1e-12
        assert rel_err(dm2, 2 * dm1) <= 1e-12


def test_payload_does_not_leak_between_instances() -> None:
    a = maxload.load_robot("wheeled-2link")
    b = maxload.load_robot("wheeled-2link")
    a = a.at_payload(10.0)
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.4])
    np.testing.assert_allclose(b.mass_matrix(q), appendix_mass_matrix(q, 0.0), rtol=1e-12)
    c = a.copy()
    assert c.payload == 10.0
    np.testing.assert_allclose(c.mass_matrix(q), appendix_mass_matrix(q, 10.0), rtol=1e-12)
    c = c.at_payload(0.0)
    np.testing.assert_allclose(c.mass_matrix(q), appendix_mass_matrix(q, 0.0), rtol=1e-12)
    np.testing.assert_allclose(a.mass_matrix(q), appendix_mass_matrix(q, 10.0), rtol=1e-12)


# ------------------------------------------------------------- 7. bad input
def raises_fast(exc_type: type[MaxloadError], fn: Callable, *args, **kwargs) -> MaxloadError:
    """Call fn, expect exc_type (a MaxloadError) within FAST_S seconds; return it."""
    t0 = time.perf_counter()
    with pytest.raises(exc_type) as info:
        fn(*args, **kwargs)
    elapsed = time.perf_counter() - t0
    assert elapsed < FAST_S, f"{exc_type.__name__} took {elapsed:.3f} s"
    assert isinstance(info.value, MaxloadError)
    assert type(info.value) is exc_type
    return info.value


def _wheeled_urdf_text() -> str:
    return (urdf_directory() / "wheeled_2link.urdf").read_text()


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "no_such_robot.urdf"
    err = raises_fast(RobotFileError, Robot.from_urdf, path)
    assert "no_such_robot.urdf" in str(err)
    assert "not found" in str(err)


def test_malformed_xml(tmp_path: Path) -> None:
    text = _wheeled_urdf_text()
    path = tmp_path / "truncated.urdf"
    path.write_text(text[: len(text) // 2])
    err = raises_fast(RobotFileError, Robot.from_urdf, path)
    assert "malformed XML" in str(err)
    assert "truncated.urdf" in str(err)


def test_unknown_base_joint() -> None:
    path = urdf_directory() / "wheeled_2link.urdf"
    err = raises_fast(UnknownNameError, Robot.from_urdf, path, base_joints=("base_x", "wheel_left"))
    msg = str(err)
    assert "wheel_left" in msg
    for existing in ("base_x", "base_yaw", "joint1", "joint2"):
        assert existing in msg
    assert err.kind == "joint"


def test_unknown_payload_frame() -> None:
    path = urdf_directory() / "puma_track.urdf"
    err = raises_fast(UnknownNameError, Robot.from_urdf, path, payload_frame="gripper")
    msg = str(err)
    assert "gripper" in msg
    assert "tool" in msg
    assert "link3" in msg
    assert err.kind == "frame"


def test_unknown_bundled_robot() -> None:
    err = raises_fast(UnknownNameError, maxload.load_robot, "puma-560")
    assert "wheeled-2link" in str(err)
    assert "puma-track" in str(err)


@pytest.mark.parametrize("mass", [-1.0, -1e-12, math.nan, math.inf, -math.inf, "heavy"])
def test_bad_payload(wheeled: Robot, mass: object) -> None:
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.4])
    before = wheeled.mass_matrix(q)
    err = raises_fast(InvalidValueError, wheeled.at_payload, mass)
    assert "payload" in str(err)
    assert err.field == "payload"
    assert wheeled.payload == 0.0
    np.testing.assert_array_equal(wheeled.mass_matrix(q), before)


def _billion_laughs() -> str:
    ents = ['<!ENTITY lol "lol">']
    prev = "lol"
    for i in range(2, 11):
        ents.append(f'<!ENTITY lol{i} "{("&" + prev + ";") * 10}">')
        prev = f"lol{i}"
    return (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [\n'
        + "\n".join(ents)
        + f'\n]>\n<robot name="bomb"><link name="&{prev};"/></robot>\n'
    )


def test_entity_expansion_bomb(tmp_path: Path) -> None:
    path = tmp_path / "bomb.urdf"
    path.write_text(_billion_laughs())
    err = raises_fast(RobotFileError, Robot.from_urdf, path)
    assert "ENTITY" in str(err) or "DOCTYPE" in str(err)
    err = raises_fast(RobotFileError, Robot.from_urdf_string, _billion_laughs())
    assert "ENTITY" in str(err) or "DOCTYPE" in str(err)


def test_entity_expansion_bomb_in_utf16(tmp_path: Path) -> None:
    # A UTF-16 file cannot hide a DOCTYPE from the byte-level guard: non-UTF-8 input
    # is refused before any parser sees it.  Whichever layer catches it, it is a
    # fast RobotFileError naming the file.
    text = _billion_laughs().replace('version="1.0"?>', 'version="1.0" encoding="UTF-16"?>')
    path = tmp_path / "bomb16.urdf"
    path.write_bytes(text.encode("utf-16"))
    err = raises_fast(RobotFileError, Robot.from_urdf, path)
    assert "bomb16.urdf" in str(err)


def test_bad_acceleration_shape(puma: Robot) -> None:
    q = np.zeros(puma.nq)
    for fn in (puma.rnea, puma.rnea_derivatives):
        try:
            fn(q, q, np.zeros(puma.nv - 1))
        except MaxloadError as exc:
            assert "a" in str(exc)
        except ValueError as exc:
            raise AssertionError(f"{fn.__name__}: not a MaxloadError: {type(exc)}") from exc
        else:
            raise AssertionError(f"{fn.__name__} accepted a wrong-shape acceleration")


def test_bad_q_and_v_shapes(puma: Robot) -> None:
    err = raises_fast(InvalidValueError, puma.mass_matrix, np.zeros(3))
    assert err.field == "q"
    assert "(4,)" in str(err)
    err = raises_fast(InvalidValueError, puma.nonlinear_effects, np.zeros(4), np.zeros(5))
    assert err.field == "v"


def test_root_is_not_robot(tmp_path: Path) -> None:
    path = tmp_path / "sdf.urdf"
    path.write_text('<?xml version="1.0"?>\n<sdf version="1.6"><link name="a"/></sdf>\n')
    err = raises_fast(RobotFileError, Robot.from_urdf, path)
    assert "<sdf>" in str(err)
    assert "<robot>" in str(err)


def test_continuous_joint_is_refused(tmp_path: Path) -> None:
    text = _wheeled_urdf_text()
    old = '<joint name="joint2" type="revolute">'
    assert old in text
    path = tmp_path / "continuous.urdf"
    path.write_text(text.replace(old, '<joint name="joint2" type="continuous">'))
    err = raises_fast(RobotFileError, Robot.from_urdf, path, base_joints=("base_x",))
    assert "continuous" in str(err)
    assert "joint2" in str(err)


def test_error_classes_are_maxload_errors() -> None:
    for cls in (RobotFileError, UnknownNameError, InvalidValueError):
        assert issubclass(cls, MaxloadError)
        assert issubclass(cls, ValueError)
    assert maxload.MaxloadError is MaxloadError


# ---------------------------------------------------------- 8. symmetry of M
@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_mass_matrix_symmetric_positive_definite(name: str) -> None:
    robot = maxload.load_robot(name)
    rng = np.random.default_rng(8)
    for _ in range(N_RANDOM):
        robot = robot.at_payload(rng.uniform(0.0, 30.0))
        q = rng.uniform(-math.pi, math.pi, robot.nq)
        M = robot.mass_matrix(q)
        assert M.shape == (robot.nv, robot.nv)
        np.testing.assert_array_equal(M, M.T)
        # The wrapper's M is Pinocchio's CRBA (whose upper triangle is authoritative).
        upper = pin.crba(robot.model, robot.data, q)
        np.testing.assert_array_equal(np.triu(M), np.triu(upper))
        assert np.linalg.eigvalsh(M).min() > 0.0
