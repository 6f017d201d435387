"""Tests of :mod:`maxload.model.actuators`: the DC-motor speed–torque bounds of Eq. 24 and 51.

``U⁺ = K₁ − K₂ q̇``, ``U⁻ = −K₁ − K₂ q̇`` with ``K₂ = τ_s / ω_s``.  Reference
numbers are the paper's Table III (Case 2) and Eq. 51 (Case 1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from maxload.errors import InvalidValueError, MaxloadError
from maxload.model.actuators import DCMotorBounds

# Table III (Case 2): stall torque τ_s [N·m or N], no-load speed ω_s [rad/s or m/s], and the
# printed k₂ (rounded to two decimals in the paper).
TABLE_III = {
    "base": (40.62, 6.6, 6.15),
    "joint1": (10.0, 5.71, 1.75),
    "joint2": (30.0, 6.41, 4.68),
    "joint3": (6.67, 4.6, 1.45),
}
PRINTED_DIGITS_TOL = 0.005 + 1e-9  # the paper rounds k₂ to 0.01

# Eq. 51 (Case 1)
CASE1_K1 = np.array([34.67, 12.21])
CASE1_K2 = np.array([6.45, 2.4])


# ------------------------------------------------------------------ construction
def test_from_k1_k2_stores_float_vectors() -> None:
    b = DCMotorBounds([34.67, 12.21], [6.45, 2.4])
    assert b.n == 2
    assert b.k1.dtype == float and b.k2.dtype == float
    np.testing.assert_array_equal(b.k1, CASE1_K1)
    np.testing.assert_array_equal(b.k2, CASE1_K2)
    # no-load speeds ω_s = k₁ / k₂ (Case 1: 5.375 and 5.0875 rad/s)
    np.testing.assert_allclose(b.no_load_speed, [34.67 / 6.45, 12.21 / 2.4], rtol=1e-15)
    assert b.to_dict() == {"k1": [34.67, 12.21], "k2": [6.45, 2.4]}


@pytest.mark.parametrize("joint", list(TABLE_III))
def test_from_stall_reproduces_table_iii(joint: str) -> None:
    stall, speed, printed_k2 = TABLE_III[joint]
    b = DCMotorBounds.from_stall([stall], [speed])
    assert b.k1[0] == stall
    assert b.k2[0] == pytest.approx(stall / speed, rel=1e-15)
    assert abs(b.k2[0] - printed_k2) <= PRINTED_DIGITS_TOL, (joint, b.k2[0], printed_k2)
    assert b.no_load_speed[0] == pytest.approx(speed, rel=1e-14)


def test_from_stall_vectorised_table_iii() -> None:
    stall = [v[0] for v in TABLE_III.values()]
    speed = [v[1] for v in TABLE_III.values()]
    printed = np.array([v[2] for v in TABLE_III.values()])
    b = DCMotorBounds.from_stall(stall, speed)
    assert b.n == 4
    # base 40.62 / 6.6 = 6.1545..., joint 1 10 / 5.71 = 1.7513..., ...
    assert b.k2[0] == pytest.approx(6.1545454545, abs=1e-9)
    assert b.k2[1] == pytest.approx(1.7513134851, abs=1e-9)
    np.testing.assert_allclose(b.k2, printed, atol=PRINTED_DIGITS_TOL, rtol=0)


def test_constant_bounds_have_zero_slope() -> None:
    b = DCMotorBounds.constant([10.0, 3.0])
    np.testing.assert_array_equal(b.k2, [0.0, 0.0])
    assert np.all(np.isinf(b.no_load_speed))
    rng = np.random.default_rng(24)
    v = rng.uniform(-50.0, 50.0, (2, 7))
    np.testing.assert_array_equal(b.upper(v), np.broadcast_to([[10.0], [3.0]], (2, 7)))
    np.testing.assert_array_equal(b.lower(v), np.broadcast_to([[-10.0], [-3.0]], (2, 7)))


def test_mixed_constant_and_sloped_no_load_speed() -> None:
    b = DCMotorBounds([2.0, 4.0], [0.0, 2.0])
    w = b.no_load_speed
    assert math.isinf(w[0]) and w[1] == pytest.approx(2.0)


# ------------------------------------------------------------------ evaluation
def test_upper_lower_single_vector() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    v = np.array([1.5, -2.0])
    up, lo = b.upper(v), b.lower(v)
    assert up.shape == lo.shape == (2,)
    # U⁺ = k₁ − k₂ v, U⁻ = −k₁ − k₂ v, computed by hand for each joint
    assert up[0] == pytest.approx(34.67 - 6.45 * 1.5)
    assert up[1] == pytest.approx(12.21 + 2.4 * 2.0)
    assert lo[0] == pytest.approx(-34.67 - 6.45 * 1.5)
    assert lo[1] == pytest.approx(-12.21 + 2.4 * 2.0)
    np.testing.assert_allclose(up - lo, 2 * CASE1_K1, rtol=1e-15)


def test_upper_lower_node_stack_matches_columnwise() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    rng = np.random.default_rng(51)
    v = rng.uniform(-6.0, 6.0, (2, 11))
    up, lo = b.upper(v), b.lower(v)
    assert up.shape == lo.shape == (2, 11)
    for k in range(11):
        np.testing.assert_allclose(up[:, k], CASE1_K1 - CASE1_K2 * v[:, k], rtol=1e-15)
        np.testing.assert_allclose(lo[:, k], -CASE1_K1 - CASE1_K2 * v[:, k], rtol=1e-15)
        np.testing.assert_array_equal(up[:, k], b.upper(v[:, k]))


def test_bounds_vanish_at_no_load_speed() -> None:
    """At ω = ω_s the motor can no longer push forward: U⁺(ω_s) = 0, U⁻(−ω_s) = 0."""
    b = DCMotorBounds.from_stall([10.0, 30.0], [5.71, 6.41])
    ws = b.no_load_speed
    np.testing.assert_allclose(b.upper(ws), 0.0, atol=1e-12)
    np.testing.assert_allclose(b.lower(-ws), 0.0, atol=1e-12)
    np.testing.assert_allclose(b.upper(np.zeros(2)), [10.0, 30.0])


def test_violation() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    v = np.array([1.0, -1.0])
    up, lo = b.upper(v), b.lower(v)
    # inside: zero; above U⁺ by 10 % of k₁; below U⁻ by 20 % of k₁
    inside = 0.5 * (up + lo)
    np.testing.assert_array_equal(b.violation(inside, v), [0.0, 0.0])
    np.testing.assert_array_equal(b.violation(up, v), [0.0, 0.0])
    over = up + 0.1 * CASE1_K1
    under = lo - 0.2 * CASE1_K1
    np.testing.assert_allclose(b.violation(over, v), [0.1, 0.1], rtol=1e-12)
    np.testing.assert_allclose(b.violation(under, v), [0.2, 0.2], rtol=1e-12)
    mixed = np.array([over[0], under[1]])
    np.testing.assert_allclose(b.violation(mixed, v), [0.1, 0.2], rtol=1e-12)


def test_violation_node_stack() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    rng = np.random.default_rng(52)
    v = rng.uniform(-3.0, 3.0, (2, 9))
    u = rng.uniform(-60.0, 60.0, (2, 9))
    viol = b.violation(u, v)
    assert viol.shape == (2, 9)
    expected = np.maximum.reduce(
        [u - b.upper(v), b.lower(v) - u, np.zeros_like(u)]
    ) / CASE1_K1.reshape(2, 1)
    np.testing.assert_allclose(viol, expected, rtol=1e-15)
    assert np.any(viol > 0) and np.any(viol == 0)


# ------------------------------------------------------------------ bad input
def _expect(field: str, fn, *args) -> InvalidValueError:
    with pytest.raises(InvalidValueError) as info:
        fn(*args)
    err = info.value
    assert isinstance(err, MaxloadError)
    assert err.field == field
    assert str(err).startswith(f"{field}:")
    return err


@pytest.mark.parametrize(
    ("k1", "k2", "field"),
    [
        ([-1.0, 2.0], [0.1, 0.1], "k1"),  # negative stall torque
        ([0.0, 2.0], [0.1, 0.1], "k1"),  # zero stall torque
        ([1.0, 2.0], [-0.1, 0.1], "k2"),  # negative slope
        ([math.nan, 2.0], [0.1, 0.1], "k1"),
        ([1.0, 2.0], [0.1, math.inf], "k2"),
        ([1.0, 2.0], [0.1, math.nan], "k2"),
        ([[1.0, 2.0]], [0.1, 0.1], "k1"),  # 2-D
        ([1.0, 2.0], [0.1, 0.1, 0.1], "k2"),  # wrong length
        ([1.0, 2.0], [0.1], "k2"),
        ([1.0, 2.0], [[0.1, 0.1]], "k2"),
    ],
)
def test_bad_k1_k2(k1, k2, field: str) -> None:
    err = _expect(field, DCMotorBounds, k1, k2)
    assert "expected" in str(err)


def test_bad_k1_message_says_what_is_expected() -> None:
    err = _expect("k1", DCMotorBounds, [-3.0], [0.0])
    assert "> 0" in str(err)
    err = _expect("k2", DCMotorBounds, [3.0], [-1.0])
    assert "≥ 0" in str(err)
    err = _expect("k2", DCMotorBounds, [3.0, 1.0], [1.0])
    assert "(2,)" in str(err)


@pytest.mark.parametrize(
    ("stall", "speed", "field"),
    [
        ([10.0, 30.0], [5.71, 0.0], "no_load_speed"),
        ([10.0, 30.0], [5.71, -6.41], "no_load_speed"),
        ([10.0, 30.0], [5.71], "no_load_speed"),
        ([10.0, 30.0], [5.71, math.nan], "no_load_speed"),
        ([10.0, math.inf], [5.71, 6.41], "stall_torque"),
        ([[10.0, 30.0]], [5.71, 6.41], "stall_torque"),
    ],
)
def test_bad_from_stall(stall, speed, field: str) -> None:
    _expect(field, DCMotorBounds.from_stall, stall, speed)


@pytest.mark.parametrize("bound", [[math.nan], [[1.0, 2.0]], [1.0, math.inf]])
def test_bad_constant(bound) -> None:
    _expect("bound", DCMotorBounds.constant, bound)


@pytest.mark.parametrize(
    ("fn", "args", "field"),
    [
        (DCMotorBounds.from_stall, ([10.0, -30.0], [5.71, 6.41]), "stall_torque"),
        (DCMotorBounds.from_stall, ([0.0, 30.0], [5.71, 6.41]), "stall_torque"),
        (DCMotorBounds.constant, ([-1.0, 2.0],), "bound"),
        (DCMotorBounds.constant, ([0.0],), "bound"),
    ],
)
def test_nonpositive_stall_torque_names_the_argument(fn, args, field: str) -> None:
    _expect(field, fn, *args)


def test_nonpositive_stall_torque_is_rejected() -> None:
    """Whatever the field name, non-positive stall torques and bounds are refused."""
    for fn, args in (
        (DCMotorBounds.from_stall, ([10.0, -30.0], [5.71, 6.41])),
        (DCMotorBounds.constant, ([0.0],)),
    ):
        with pytest.raises(InvalidValueError):
            fn(*args)


def test_bounds_are_frozen() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    with pytest.raises(AttributeError):
        b.k1 = np.ones(2)  # type: ignore[misc]


@pytest.mark.parametrize("method", ["upper", "lower"])
def test_wrong_velocity_shape_names_v(method: str) -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    _expect("v", getattr(b, method), np.zeros(3))


def test_violation_checks_shapes() -> None:
    b = DCMotorBounds(CASE1_K1, CASE1_K2)
    _expect("v", b.violation, np.zeros(2), np.zeros(3))
    _expect("u", b.violation, np.zeros((3, 4)), np.zeros((2, 4)))
    _expect("v", b.violation, np.zeros((2, 4)), np.zeros((2, 5)))
    _expect("v", b.violation, np.zeros((2, 2)), np.zeros(2))  # (n,) v with (n, N) u is ambiguous
    _expect("v", b.upper, [["a", "b"]])
    np.testing.assert_array_equal(b.violation([0.0, 0.0], [0.0, 0.0]), [0.0, 0.0])
