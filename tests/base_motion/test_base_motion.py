"""Tests of :mod:`maxload.base_motion`: prescribed base motion and the augmented Jacobian.

Paper §2.1 (Eq. 1–6) and §5.1 (Eq. 37–40).  The references are independent of
the code under test: the quintic's closed-form derivatives, finite differences,
the paper's own Euler scheme (Eq. 39), a closed-form solution of the heading
ODE along a straight line, and the closed-form kinematics of the two-link arm.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import maxload
from maxload.base_motion import (
    CallableBaseMotion,
    DifferentialDrive,
    IKBranch,
    NoBaseMotion,
    QuinticTrack,
    augmented_jacobian,
    full_configuration,
    inverse_kinematics,
    joint_accelerations,
    joint_velocities,
    quintic,
    wrap_angle,
)
from maxload.errors import InvalidValueError, SingularConfigurationError
from maxload.model.robot import Robot

# Case 1 (§5.1)
CASE1_START = (0.75, 0.2)
CASE1_END = (1.6, 0.5)
CASE1_TF = 1.9  # [s]
L0 = 0.4  # [m]
L1 = L2 = 0.5  # [m]
AXES_XY = (0, 1)
# Our heading integration gives θ0(1.9) = 0.303313 rad; the paper prints 0.304 rad, which is
# what its own Euler scheme (Eq. 39) gives with a sample time h ≈ 0.01 s (0.30399).
THETA0_FINAL = 0.3033
THETA0_PAPER = 0.304
EQ40_INITIAL = (1.554, 1.998)  # θ1(0), θ2(0) [rad]
EQ40_FINAL = (-0.858, 1.09)  # θ1(tf), θ2(tf) [rad]
EQ40_TOL = 0.02  # [rad]
TOOL_INITIAL = (0.3, 0.5)
TOOL_FINAL = (2.45, 0.5)

# Case 2 (§5.2): the track
TRACK_END = 0.437  # [m]
TRACK_TF = 2.4  # [s]

FD_STEP_T = 1e-6  # [s]
REL_TOL_FD = 1e-6


def case1_motion() -> DifferentialDrive:
    return DifferentialDrive(CASE1_START, CASE1_END, CASE1_TF, offset=L0, heading=0.0)


@pytest.fixture(scope="module")
def motion() -> DifferentialDrive:
    return case1_motion()


@pytest.fixture
def wheeled() -> Robot:
    return maxload.load_robot("wheeled-2link")


def rel_err(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


# ----------------------------------------------------------------- quintic
def test_quintic_boundary_values() -> None:
    for T in (0.5, 1.9, 2.4):
        s, ds, dds = quintic(np.array([0.0, T]), T)
        np.testing.assert_allclose(s, [0.0, 1.0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(ds, [0.0, 0.0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dds, [0.0, 0.0], rtol=0, atol=1e-15)
        s_mid, ds_mid, dds_mid = quintic(T / 2, T)
        assert float(s_mid) == pytest.approx(0.5)
        assert float(ds_mid) == pytest.approx(1.875 / T)  # the quintic's peak rate
        assert float(dds_mid) == pytest.approx(0.0, abs=1e-12)


def test_quintic_derivatives_match_finite_differences() -> None:
    T = 1.9
    rng = np.random.default_rng(5)
    t = rng.uniform(0.01, T - 0.01, 50)
    h = FD_STEP_T
    s_p, ds_p, _ = quintic(t + h, T)
    s_m, ds_m, _ = quintic(t - h, T)
    _, ds, dds = quintic(t, T)
    np.testing.assert_allclose(ds, (s_p - s_m) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(dds, (ds_p - ds_m) / (2 * h), rtol=1e-6, atol=1e-8)
    assert np.all(np.diff(quintic(np.sort(t), T)[0]) > 0)  # monotone


def test_quintic_is_held_outside_the_interval() -> None:
    s, ds, dds = quintic(np.array([-1.0, 5.0]), 2.0)
    np.testing.assert_array_equal(s, [0.0, 1.0])
    np.testing.assert_array_equal(ds, [0.0, 0.0])
    np.testing.assert_array_equal(dds, [0.0, 0.0])


# --------------------------------------------------- differential drive (Case 1)
def test_case1_final_heading(motion: DifferentialDrive) -> None:
    q, _, _ = motion(CASE1_TF)
    theta_final = float(q[2])
    print(f"theta0(1.9) = {theta_final:.6f} rad (paper: {THETA0_PAPER} rad)")
    assert abs(theta_final - THETA0_FINAL) < 1e-3
    assert abs(theta_final - THETA0_PAPER) < 1e-3
    assert motion.final_heading == pytest.approx(theta_final, abs=1e-12)
    np.testing.assert_allclose(q[:2], CASE1_END, rtol=0, atol=1e-15)
    q0, v0, a0 = motion(0.0)
    np.testing.assert_allclose(q0, [*CASE1_START, 0.0], atol=1e-15)
    np.testing.assert_allclose(v0, 0.0, atol=1e-15)
    np.testing.assert_allclose(a0, 0.0, atol=1e-15)  # rest-to-rest: θ̈0(0) = 0 as well


def heading_closed_form(s: np.ndarray, start, end, offset: float, heading: float) -> np.ndarray:
    """θ0 along a straight line of F, in closed form.

    With (ẋ, ẏ) = |d| ṡ (cos φ, sin φ), Eq. 37 reads θ̇ = |d| ṡ sin(φ − θ) / L0, so
    α = φ − θ obeys dα/ds = −(|d| / L0) sin α, whose solution is
    tan(α/2) = tan(α0/2) exp(−|d| s / L0).
    """
    d = np.asarray(end, float) - np.asarray(start, float)
    phi = math.atan2(d[1], d[0])
    dist = math.hypot(d[0], d[1])
    return phi - 2.0 * np.arctan(math.tan((phi - heading) / 2) * np.exp(-dist * s / offset))


@pytest.mark.parametrize(
    ("start", "end", "duration", "offset", "heading"),
    [
        (CASE1_START, CASE1_END, CASE1_TF, L0, 0.0),
        ((0.0, 0.0), (-1.0, 2.0), 3.0, 0.25, 0.7),
        ((1.0, -1.0), (1.5, -3.0), 0.8, 1.2, -2.5),
    ],
)
def test_heading_matches_closed_form(start, end, duration, offset, heading) -> None:
    m = DifferentialDrive(start, end, duration, offset=offset, heading=heading)
    t = np.linspace(0.0, duration, 41)
    q, _, _ = m(t)
    s, _, _ = quintic(t, duration)
    expected = heading_closed_form(s, start, end, offset, heading)
    np.testing.assert_allclose(q[2], expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("offset", [0.01, 1e-3, 1e-6, 1e-9])
@pytest.mark.parametrize("heading", [0.0, 2.5, -2.0, 3.1])
def test_stiff_heading_matches_closed_form(offset: float, heading: float) -> None:
    """A small L0 makes the heading ODE stiff (rate |d| / L0): no hang, still accurate,
    also inside the thin layer near s = 0 where the base turns onto the line."""
    start = time.perf_counter()
    m = DifferentialDrive(CASE1_START, CASE1_END, CASE1_TF, offset=offset, heading=heading)
    assert time.perf_counter() - start < 2.0
    s = np.concatenate([np.geomspace(1e-14, 1.0, 4001), np.linspace(0.0, 1.0, 401)])
    t = CASE1_TF * np.array([_quintic_inverse(x) for x in s])
    q, v, _ = m(t)
    expected = heading_closed_form(quintic(t, CASE1_TF)[0], CASE1_START, CASE1_END, offset, heading)
    np.testing.assert_allclose(wrap_angle(q[2] - expected), 0.0, rtol=0, atol=1e-9)
    residual = v[0] * np.sin(q[2]) - v[1] * np.cos(q[2]) + offset * v[2]  # Eq. 37
    assert np.max(np.abs(residual)) <= 1e-10


def _quintic_inverse(s: float) -> float:
    """τ with 10τ³ − 15τ⁴ + 6τ⁵ = s (bisection)."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid**3 * (10.0 - 15.0 * mid + 6.0 * mid**2) < s:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_rolling_constraint_holds_on_a_grid(motion: DifferentialDrive) -> None:
    t = np.linspace(0.0, CASE1_TF, 201)
    q, v, _ = motion(t)
    assert q.shape == v.shape == (3, 201)
    th = q[2]
    residual = v[0] * np.sin(th) - v[1] * np.cos(th) + L0 * v[2]  # Eq. 37
    assert np.max(np.abs(residual)) <= 1e-10
    assert np.max(np.abs(v[2])) > 0.1  # the base does turn


def test_heading_rate_and_acceleration_match_finite_differences(motion) -> None:
    rng = np.random.default_rng(37)
    t = rng.uniform(0.02, CASE1_TF - 0.02, 40)
    h = 1e-5
    qp, vp, _ = motion(t + h)
    qm, vm, _ = motion(t - h)
    _, v, a = motion(t)
    # the dense output of the integration has an error of ~1e-12 rad, so the step is larger
    np.testing.assert_allclose(v[2], (qp[2] - qm[2]) / (2 * h), rtol=0, atol=1e-6)
    np.testing.assert_allclose(a[2], (vp[2] - vm[2]) / (2 * h), rtol=0, atol=1e-6)
    # x_f, y_f rows are the quintic along the segment
    np.testing.assert_allclose(v[:2], (qp[:2] - qm[:2]) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(a[:2], (vp[:2] - vm[:2]) / (2 * h), rtol=1e-6, atol=1e-8)
    assert np.max(np.abs(a[2])) > 0.1


def _euler_heading(h: float) -> float:
    """The paper's scheme (Eq. 39): θ0,k+1 = θ0,k + h θ̇0,k, written out independently."""
    dx, dy = CASE1_END[0] - CASE1_START[0], CASE1_END[1] - CASE1_START[1]
    n = round(CASE1_TF / h)
    th = 0.0
    for k in range(n):
        tau = k * h / CASE1_TF
        sdot = 30.0 * tau**2 * (1.0 - tau) ** 2 / CASE1_TF
        th += h * (dy * sdot * math.cos(th) - dx * sdot * math.sin(th)) / L0
    return th


def test_paper_euler_scheme_converges_to_our_heading(motion: DifferentialDrive) -> None:
    final = motion.final_heading
    fine = _euler_heading(1e-5)
    assert abs(fine - final) < 1e-4
    # first-order convergence: ten times smaller step, about ten times smaller error
    e3 = abs(_euler_heading(1e-3) - final)
    e4 = abs(_euler_heading(1e-4) - final)
    assert 5.0 < e3 / e4 < 20.0
    # and the paper's printed 0.304 rad is what its scheme gives with h = 0.01 s
    assert abs(_euler_heading(1e-2) - THETA0_PAPER) < 5e-4


def test_final_heading_is_independent_of_the_duration(motion: DifferentialDrive) -> None:
    """dθ/ds depends only on the path, so re-timing the motion keeps θ0 at its end."""
    slow = motion.with_duration(3.7)
    assert isinstance(slow, DifferentialDrive)
    assert slow.duration == 3.7
    assert slow.final_heading == pytest.approx(motion.final_heading, abs=1e-9)
    # velocities scale with 1/duration at corresponding times
    _, v_fast, a_fast = motion(0.3 * CASE1_TF)
    _, v_slow, a_slow = slow(0.3 * 3.7)
    np.testing.assert_allclose(v_slow, v_fast * CASE1_TF / 3.7, rtol=1e-8)
    np.testing.assert_allclose(a_slow, a_fast * (CASE1_TF / 3.7) ** 2, rtol=1e-7)


def test_case1_start_of_0_25_contradicts_eq40(wheeled: Robot) -> None:
    """The text's base start (0.75, 0.25) does not give Eq. 40 nor θ0(1.9) = 0.304."""
    m = DifferentialDrive((0.75, 0.25), CASE1_END, CASE1_TF, offset=L0)
    assert abs(m.final_heading - THETA0_PAPER) > 0.03
    q = inverse_kinematics(
        wheeled, [0.75, 0.25, 0.0], TOOL_INITIAL, AXES_XY, IKBranch({"joint2": 1})
    )
    assert np.max(np.abs(q - EQ40_INITIAL)) > EQ40_TOL


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(start=(0.0, 0.0, 0.0), end=(1.0, 0.0), duration=1.0), "base_motion.start"),
        (dict(start=(0.0, 0.0), end=(1.0, math.nan), duration=1.0), "base_motion.end"),
        (dict(start=(0.0, 0.0), end=(1.0, 0.0), duration=0.0), "duration"),
        (dict(start=(0.0, 0.0), end=(1.0, 0.0), duration=-1.0), "duration"),
        (dict(start=(0.0, 0.0), end=(1.0, 0.0), duration=1.0, offset=0.0), "base_motion.offset"),
        (dict(start=(0.0, 0.0), end=(1.0, 0.0), duration=1.0, offset=-0.4), "base_motion.offset"),
    ],
)
def test_bad_differential_drive(kwargs: dict, field: str) -> None:
    with pytest.raises(InvalidValueError) as info:
        DifferentialDrive(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(offset=1e-10), "base_motion.offset"),  # |d| / L0 = 9e9 > 1e9
        (dict(offset="abc"), "base_motion.offset"),
        (dict(heading=math.inf), "base_motion.heading"),
        (dict(duration=1e-300), "duration"),
        (dict(duration=1e308), "duration"),
        (dict(start=(1e308, 0.0), end=(-1e308, 0.0)), "base_motion.offset"),
    ],
)
def test_differential_drive_out_of_range(kwargs: dict, field: str) -> None:
    args = dict(start=CASE1_START, end=CASE1_END, duration=CASE1_TF, offset=L0) | kwargs
    with pytest.raises(InvalidValueError) as info:
        DifferentialDrive(**args)
    assert info.value.field == field


def test_with_duration_reuses_the_heading(motion: DifferentialDrive) -> None:
    slow = motion.with_duration(3.7)
    assert slow.final_heading == motion.final_heading
    np.testing.assert_array_equal(slow(0.4 * 3.7)[0], motion(0.4 * CASE1_TF)[0])
    assert motion.duration == CASE1_TF
    with pytest.raises(InvalidValueError):
        motion.with_duration(0.0)


# ------------------------------------------------------------ track (Case 2)
def test_quintic_track_case2() -> None:
    m = QuinticTrack([0.0], [TRACK_END], TRACK_TF)
    assert m.n == 1
    q, v, a = m(0.0)
    assert q.shape == v.shape == a.shape == (1,)
    np.testing.assert_allclose([q[0], v[0], a[0]], 0.0, atol=1e-15)
    q, v, a = m(TRACK_TF)
    assert q[0] == pytest.approx(TRACK_END, abs=1e-15)
    assert abs(v[0]) < 1e-15 and abs(a[0]) < 1e-15
    q, v, a = m(TRACK_TF / 2)
    assert q[0] == pytest.approx(TRACK_END / 2)
    assert v[0] == pytest.approx(1.875 * TRACK_END / TRACK_TF)
    t = np.linspace(0.0, TRACK_TF, 17)
    Q, V, A = m(t)
    assert Q.shape == V.shape == A.shape == (1, 17)
    s, ds, dds = quintic(t, TRACK_TF)
    np.testing.assert_allclose(Q[0], TRACK_END * s, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(V[0], TRACK_END * ds, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(A[0], TRACK_END * dds, rtol=1e-15, atol=1e-15)
    assert m.describe()["end"] == [TRACK_END]


def test_quintic_track_with_duration_and_vector() -> None:
    m = QuinticTrack([0.0, 1.0], [2.0, -1.0], 2.0)
    q, v, a = m(np.array([0.5, 1.0]))
    assert q.shape == (2, 2)
    np.testing.assert_allclose(q[:, 1], [1.0, 0.0])
    slow = m.with_duration(4.0)
    qs, vs, as_ = slow(np.array([1.0, 2.0]))
    np.testing.assert_allclose(qs, q, rtol=1e-15)
    np.testing.assert_allclose(vs, v / 2, rtol=1e-15)
    np.testing.assert_allclose(as_, a / 4, rtol=1e-15)


def test_quintic_track_bad_shapes() -> None:
    with pytest.raises(InvalidValueError) as info:
        QuinticTrack([0.0], [1.0, 2.0], 1.0)
    assert info.value.field == "base_motion.end"
    with pytest.raises(InvalidValueError) as info:
        QuinticTrack([0.0], [1.0], math.inf)
    assert info.value.field == "duration"


def test_no_base_motion_shapes() -> None:
    m = NoBaseMotion(2.0)
    q, v, a = m(np.linspace(0, 2, 5))
    assert q.shape == v.shape == a.shape == (0, 5)
    assert m.with_duration(3.0).duration == 3.0


# ---------------------------------------------------------- user-supplied motion
OMEGA = 1.3


def _user_motion(t: float):
    return (
        [math.sin(OMEGA * t), t**3],
        [OMEGA * math.cos(OMEGA * t), 3 * t**2],
        [-(OMEGA**2) * math.sin(OMEGA * t), 6 * t],
    )


def test_callable_base_motion() -> None:
    m = CallableBaseMotion(_user_motion, 2, 2.0)
    q, v, a = m(0.7)
    assert q.shape == v.shape == a.shape == (2,)
    for got, ref in zip((q, v, a), _user_motion(0.7), strict=True):
        np.testing.assert_allclose(got, ref, rtol=1e-15)
    t = np.array([[0.1, 0.4, 0.9], [1.1, 1.5, 2.0]])
    Q, V, A = m(t)
    assert Q.shape == V.shape == A.shape == (2, 2, 3)
    for idx in np.ndindex(t.shape):
        ref = _user_motion(float(t[idx]))
        np.testing.assert_allclose(Q[(slice(None), *idx)], ref[0], rtol=1e-15)
        np.testing.assert_allclose(V[(slice(None), *idx)], ref[1], rtol=1e-15)
        np.testing.assert_allclose(A[(slice(None), *idx)], ref[2], rtol=1e-15)


def test_callable_base_motion_with_duration_scales_derivatives() -> None:
    m = CallableBaseMotion(_user_motion, 2, 2.0)
    slow = m.with_duration(5.0)  # the same path, 2.5 times slower
    assert slow.duration == 5.0 and slow.n == 2
    rng = np.random.default_rng(9)
    t = rng.uniform(0.05, 4.95, 12)
    q, v, a = slow(t)
    q_ref, v_ref, a_ref = m(t * 2.0 / 5.0)
    np.testing.assert_allclose(q, q_ref, rtol=1e-14)
    np.testing.assert_allclose(v, v_ref * 0.4, rtol=1e-14)
    np.testing.assert_allclose(a, a_ref * 0.16, rtol=1e-14)
    # self-consistency of the re-timed motion: v = dq/dt, a = dv/dt
    h = 1e-6
    qp, vp, _ = slow(t + h)
    qm, vm, _ = slow(t - h)
    np.testing.assert_allclose(v, (qp - qm) / (2 * h), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(a, (vp - vm) / (2 * h), rtol=1e-6, atol=1e-8)
    # the end of the path is reached at the new final time
    np.testing.assert_allclose(slow(5.0)[0], m(2.0)[0], rtol=1e-14)


def test_callable_base_motion_bad_return() -> None:
    with pytest.raises(InvalidValueError) as info:
        CallableBaseMotion(_user_motion, 3, 1.0)
    assert info.value.field == "base_motion.function"
    with pytest.raises(InvalidValueError):
        CallableBaseMotion(lambda t: ([0.0], [0.0]), 1, 1.0)
    with pytest.raises(InvalidValueError) as info:
        CallableBaseMotion(_user_motion, 2, -1.0)
    assert info.value.field == "duration"


# ----------------------------------------------------- augmented Jacobian (Eq. 4)
def closed_form_tool(q: np.ndarray) -> np.ndarray:
    _, _, t0, t1, t2 = q
    xf, yf = q[0], q[1]
    return np.array(
        [
            xf + L1 * math.cos(t0 + t1) + L2 * math.cos(t0 + t1 + t2),
            yf + L1 * math.sin(t0 + t1) + L2 * math.sin(t0 + t1 + t2),
        ]
    )


def closed_form_augmented_jacobian(q: np.ndarray) -> np.ndarray:
    """[J; J_z; J_c] of Eq. 4 for Case 1, from the two-link kinematics by hand."""
    _, _, t0, t1, t2 = q
    s10, c10 = math.sin(t0 + t1), math.cos(t0 + t1)
    s210, c210 = math.sin(t0 + t1 + t2), math.cos(t0 + t1 + t2)
    jx = [1.0, 0.0, -L1 * s10 - L2 * s210, -L1 * s10 - L2 * s210, -L2 * s210]
    jy = [0.0, 1.0, L1 * c10 + L2 * c210, L1 * c10 + L2 * c210, L2 * c210]
    return np.array(
        [
            jx,
            jy,
            [1.0, 0.0, 0.0, 0.0, 0.0],  # x_f = X_1z
            [0.0, 1.0, 0.0, 0.0, 0.0],  # y_f = X_2z
            [math.sin(t0), -math.cos(t0), L0, 0.0, 0.0],  # Eq. 37
        ]
    )


def random_q(rng: np.random.Generator) -> np.ndarray:
    q = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-math.pi, math.pi, 3)])
    # keep away from the stretched-arm singularity sin θ2 = 0
    q[4] = math.copysign(rng.uniform(0.3, math.pi - 0.3), rng.uniform(-1, 1))
    return q


def constrained_velocity(q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random q̇ with θ̇0 chosen so the rolling constraint (Eq. 37) holds."""
    xd, yd, t1d, t2d = rng.uniform(-1.5, 1.5, 4)
    th = q[2]
    t0d = (yd * math.cos(th) - xd * math.sin(th)) / L0
    return np.array([xd, yd, t0d, t1d, t2d])


def test_augmented_jacobian_matches_closed_form(wheeled: Robot, motion) -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = random_q(rng)
        Ja = augmented_jacobian(wheeled, q, AXES_XY, motion)
        assert Ja.shape == (5, 5)
        np.testing.assert_allclose(Ja, closed_form_augmented_jacobian(q), rtol=0, atol=1e-12)
        # det J_a = ± L0 L1 L2 sin θ2: singular exactly when the arm is stretched or folded
        assert abs(np.linalg.det(Ja)) == pytest.approx(L0 * L1 * L2 * abs(math.sin(q[4])))


def test_joint_velocities_reproduce_task_velocities(wheeled: Robot, motion) -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = random_q(rng)
        qd = constrained_velocity(q, rng)
        # tool velocity from the closed-form kinematics, by central differences along q̇
        h = 1e-6
        X_dot = (closed_form_tool(q + h * qd) - closed_form_tool(q - h * qd)) / (2 * h)
        Ja = augmented_jacobian(wheeled, q, AXES_XY, motion)
        rhs = np.concatenate([X_dot, qd[:2], [0.0]])  # [Ẋ; ẋ_f, ẏ_f; 0]
        assert rel_err(Ja @ qd, rhs) <= 1e-8
        solved = joint_velocities(wheeled, q, X_dot, qd[:2], AXES_XY, motion)
        assert rel_err(solved, qd) <= 1e-8


def test_joint_accelerations_satisfy_differentiated_eq4(wheeled: Robot, motion) -> None:
    """J_a q̈ + J̇_a q̇ = [Ẍ; Ẍ_z; 0] with J̇_a q̇ by a time difference along q(τ)."""
    rng = np.random.default_rng(6)
    for _ in range(20):
        q = random_q(rng)
        qd = constrained_velocity(q, rng)
        X_ddot = rng.uniform(-2.0, 2.0, 2)
        base_acc = rng.uniform(-2.0, 2.0, 2)
        qdd = joint_accelerations(wheeled, q, qd, X_ddot, base_acc, AXES_XY, motion)
        assert qdd.shape == (5,)

        def task_velocity(tau: float, q=q, qd=qd, qdd=qdd) -> np.ndarray:
            qt = q + tau * qd + 0.5 * tau**2 * qdd
            return closed_form_augmented_jacobian(qt) @ (qd + tau * qdd)

        h = 1e-5
        deriv = (task_velocity(h) - task_velocity(-h)) / (2 * h)
        expected = np.concatenate([X_ddot, base_acc, [0.0]])
        np.testing.assert_allclose(deriv, expected, rtol=0, atol=1e-7 * (1 + np.abs(qdd).max()))


def test_joint_accelerations_along_the_case1_motion(wheeled: Robot, motion) -> None:
    """Along the prescribed base motion the base rows of q̈ are the motion's a_r."""
    rng = np.random.default_rng(7)
    for t in rng.uniform(0.1, CASE1_TF - 0.1, 8):
        qr, vr, ar = motion(t)
        q = full_configuration(wheeled, qr, [rng.uniform(-2, 2), rng.uniform(0.4, 2.5)])
        qd = np.concatenate([vr, rng.uniform(-1, 1, 2)])
        Ja = closed_form_augmented_jacobian(q)
        task_vel = (Ja @ qd)[:2]
        assert abs((Ja @ qd)[4]) < 1e-12  # the base motion satisfies Eq. 37
        qd_solved = joint_velocities(wheeled, q, task_vel, vr[:2], AXES_XY, motion)
        np.testing.assert_allclose(qd_solved, qd, rtol=0, atol=1e-10)
        X_ddot = rng.uniform(-1, 1, 2)
        qdd = joint_accelerations(wheeled, q, qd, X_ddot, ar[:2], AXES_XY, motion)
        np.testing.assert_allclose(qdd[:3], ar, rtol=0, atol=1e-9)


def test_singular_configuration_raises(wheeled: Robot, motion) -> None:
    q = np.array([0.75, 0.2, 0.0, 1.0, 0.0])  # θ2 = 0: the arm is stretched
    assert abs(np.linalg.det(closed_form_augmented_jacobian(q))) < 1e-15
    with pytest.raises(SingularConfigurationError) as info:
        joint_velocities(wheeled, q, [0.1, 0.0], [0.0, 0.0], AXES_XY, motion)
    msg = str(info.value)
    assert "q = [" in msg
    assert "0.75" in msg and "0.2" in msg
    assert isinstance(info.value, maxload.MaxloadError)
    with pytest.raises(SingularConfigurationError, match="singular"):
        joint_accelerations(wheeled, q, np.zeros(5), [0.0, 0.0], [0.0, 0.0], AXES_XY, motion)
    # folded back (θ2 = π) is singular too; a bent arm is not
    q_folded = q.copy()
    q_folded[4] = math.pi
    with pytest.raises(SingularConfigurationError):
        joint_velocities(wheeled, q_folded, [0.1, 0.0], [0.0, 0.0], AXES_XY, motion)
    q_bent = q.copy()
    q_bent[4] = 0.5
    assert np.all(
        np.isfinite(joint_velocities(wheeled, q_bent, [0.1, 0.0], [0.0, 0.0], AXES_XY, motion))
    )


def test_augmented_jacobian_wrong_axes(wheeled: Robot, motion) -> None:
    q = np.array([0.0, 0.0, 0.0, 0.5, 0.5])
    with pytest.raises(InvalidValueError) as info:
        augmented_jacobian(wheeled, q, (0, 1, 2), motion)
    assert info.value.field == "axes"


def test_augmented_jacobian_holonomic_track() -> None:
    """PUMA on a track: J_z selects the track coordinate; no J_c row."""
    puma = maxload.load_robot("puma-track")
    m = QuinticTrack([0.0], [TRACK_END], TRACK_TF)
    rng = np.random.default_rng(8)
    q = rng.uniform(-1.0, 1.0, 4)
    Ja = augmented_jacobian(puma, q, (0, 1, 2), m)
    assert Ja.shape == (4, 4)
    np.testing.assert_array_equal(Ja[3], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(Ja[:3], puma.frame_jacobian(q), rtol=0, atol=1e-15)


# ------------------------------------------------------ inverse kinematics (Eq. 40)
def test_ik_initial_point_eq40(wheeled: Robot) -> None:
    q_base = np.array([*CASE1_START, 0.0])
    q = inverse_kinematics(wheeled, q_base, TOOL_INITIAL, AXES_XY, IKBranch({"joint2": 1}))
    assert np.max(np.abs(q - EQ40_INITIAL)) < EQ40_TOL, q
    p = wheeled.frame_position(full_configuration(wheeled, q_base, q))
    np.testing.assert_allclose(p[:2], TOOL_INITIAL, rtol=0, atol=1e-10)


def test_ik_final_point_eq40(wheeled: Robot, motion) -> None:
    q_base = np.array([*CASE1_END, motion.final_heading])
    q = inverse_kinematics(wheeled, q_base, TOOL_FINAL, AXES_XY, IKBranch({"joint2": 1}))
    assert np.max(np.abs(q - EQ40_FINAL)) < EQ40_TOL, q
    p = wheeled.frame_position(full_configuration(wheeled, q_base, q))
    np.testing.assert_allclose(p[:2], TOOL_FINAL, rtol=0, atol=1e-10)


@pytest.mark.parametrize("which", ["initial", "final"])
def test_ik_other_branch(wheeled: Robot, motion, which: str) -> None:
    if which == "initial":
        q_base, tool = np.array([*CASE1_START, 0.0]), TOOL_INITIAL
    else:
        q_base, tool = np.array([*CASE1_END, motion.final_heading]), TOOL_FINAL
    up = inverse_kinematics(wheeled, q_base, tool, AXES_XY, IKBranch({"joint2": 1}))
    down = inverse_kinematics(wheeled, q_base, tool, AXES_XY, IKBranch({"joint2": -1}))
    assert up[1] > 0 and down[1] < 0
    assert down[1] == pytest.approx(-up[1], abs=1e-8)  # mirror images: |θ2| is the same
    for sol in (up, down):
        p = wheeled.frame_position(full_configuration(wheeled, q_base, sol))
        np.testing.assert_allclose(p[:2], tool, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(wrap_angle(down), down)


def test_ik_unreachable_point(wheeled: Robot) -> None:
    q_base = np.array([*CASE1_START, 0.0])
    with pytest.raises(InvalidValueError) as info:
        inverse_kinematics(wheeled, q_base, (0.75 + 1.2, 0.2), AXES_XY)  # 1.2 m > L1 + L2
    assert info.value.field == "tool point"
    assert "reach" in str(info.value)


def test_ik_empty_branch_and_bad_target(wheeled: Robot) -> None:
    q_base = np.array([*CASE1_START, 0.0])
    # both solutions: (1.554, 1.998) and (−2.73, −1.998); none has θ1 > 0 and θ2 < 0
    with pytest.raises(InvalidValueError) as info:
        inverse_kinematics(
            wheeled, q_base, TOOL_INITIAL, AXES_XY, IKBranch({"joint1": 1, "joint2": -1})
        )
    assert info.value.field == "branch"
    with pytest.raises(InvalidValueError) as info:
        inverse_kinematics(wheeled, q_base, (0.3, 0.5, 0.0), AXES_XY)
    assert info.value.field == "target"


def test_ik_branch_with_unknown_joint(wheeled: Robot) -> None:
    with pytest.raises(maxload.MaxloadError) as info:
        inverse_kinematics(
            wheeled, [*CASE1_START, 0.0], TOOL_INITIAL, AXES_XY, IKBranch({"elbow": 1})
        )
    assert "elbow" in str(info.value) and "joint2" in str(info.value)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda r, m: augmented_jacobian(r, [0.0] * 4, AXES_XY, m), "q"),
        (lambda r, m: augmented_jacobian(r, [0.0] * 5, ("x", "y"), m), "axes"),
        (
            lambda r, m: joint_velocities(r, [0.7, 0.2, 0, 1, 1], [0.1], [0, 0], AXES_XY, m),
            "tool_velocity",
        ),
        (
            lambda r, m: joint_velocities(r, [0.7, 0.2, 0, 1, 1], [0.1, 0], [0], AXES_XY, m),
            "base_velocity",
        ),
        (
            lambda r, m: joint_accelerations(
                r, [0.7, 0.2, 0, 1, 1], [0] * 4, [0, 0], [0, 0], AXES_XY, m
            ),
            "qdot",
        ),
        (
            lambda r, m: joint_accelerations(
                r, [0.7, 0.2, 0, 1, 1], [0] * 5, [0, 0], [0, math.nan], AXES_XY, m
            ),
            "base_acceleration",
        ),
    ],
)
def test_jacobian_arguments_of_the_wrong_shape(wheeled: Robot, motion, call, field: str) -> None:
    with pytest.raises(InvalidValueError) as info:
        call(wheeled, motion)
    assert info.value.field == field


def test_joint_velocities_and_accelerations_accept_sequences(wheeled: Robot, motion) -> None:
    q = [0.75, 0.2, 0.0, 1.0, 1.0]
    qd = [0.0, 0.0, 0.0, 0.1, 0.2]
    ref_v = joint_velocities(wheeled, np.array(q), [0.1, 0.0], [0.0, 0.0], AXES_XY, motion)
    ref_a = joint_accelerations(
        wheeled, np.array(q), np.array(qd), [0.1, 0.0], [0.0, 0.0], AXES_XY, motion
    )
    np.testing.assert_array_equal(
        joint_velocities(wheeled, q, [0.1, 0.0], [0.0, 0.0], AXES_XY, motion), ref_v
    )
    np.testing.assert_array_equal(
        joint_accelerations(wheeled, q, qd, [0.1, 0.0], [0.0, 0.0], AXES_XY, motion), ref_a
    )
