"""The direct answer that replays: torque smoothing, joint limits as state bounds, replay segments.

Tolerances, each with its reason:

* smoothing on Case 1: the limit within 0.2 % of the unsmoothed one (the bound the
  option promises, ε Φ* with Φ* ≈ 0.024 measured, i.e. 2e-5; measured drop 6e-7);
* derivatives of the smoothed objective: as the constraint derivatives in
  ``test_direct.py`` (central differences, step 1e-6);
* joint limits: the bounded positions within 1e-6 rad of the limit (IPOPT's bound
  handling keeps iterates inside the bounds; the NLP tolerance is 1e-8).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import maxload
from maxload.direct.limits import joint_limit_bounds
from maxload.direct.objective import torque_smoothness
from maxload.direct.solve import max_payload_direct
from maxload.direct.transcription import DEFAULT_TORQUE_SMOOTHING, DirectTranscription
from maxload.errors import InvalidValueError, TaskError
from maxload.replay import SEGMENT_GROWTH, expm_stack
from maxload.task import DirectSettings, task_from_toml
from maxload.verification import FINAL_ERROR_TOLERANCE, verify_direct

SLOW = pytest.mark.skipif(
    os.environ.get("MAXLOAD_SLOW_TESTS") != "1", reason="slow; set MAXLOAD_SLOW_TESTS=1"
)
#: Largest relative drop of a limit by the default smoothing [1] (the option's promise).
SMOOTHING_DROP = 2e-3
#: Slack of a position bound at the solution [rad].
LIMIT_SLACK = 1e-6


@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


def _dense(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((n, n))
    np.add.at(out, (rows, cols), vals)
    return out + np.triu(out, 1).T


@pytest.mark.parametrize(
    ("name", "method", "kind"),
    [
        ("wheeled-2link", "trapezoidal", "rate"),
        ("puma-track", "hermite-simpson", "rate"),
        ("wheeled-2link", "hermite-simpson", "effort"),
    ],
)
def test_smoothed_objective_derivatives_match_finite_differences(
    name: str, method: str, kind: str
) -> None:
    """Gradient of −m_p (1 − ε Φ), and the Hessian of λ_f f + λᵀ g, on a random point."""
    task = maxload.load_task(name)
    prob = DirectTranscription(task, 5, method, torque_smoothing=0.1, smoothing=kind)
    rng = np.random.default_rng(3)
    w = prob.initial_guess() + 0.3 * rng.standard_normal(prob.n_w)
    w[0] = 3.0
    f, grad = prob.objective_gradient(w)
    assert f == pytest.approx(prob.objective_value(w), abs=1e-12)
    eps = 1e-6
    eye = np.eye(prob.n_w)
    fd = [
        (prob.objective_value(w + eps * e) - prob.objective_value(w - eps * e)) / (2 * eps)
        for e in eye
    ]
    np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-7)
    lam = rng.standard_normal(prob.n_g)

    def lagrangian_gradient(x: np.ndarray) -> np.ndarray:
        _, jac = prob.jacobian(x)
        J = np.zeros((prob.n_g, prob.n_w))
        np.add.at(J, (prob.jac_rows, prob.jac_cols), jac)
        return lam @ J + prob.objective_gradient(x)[1]

    H = _dense(prob.hess_rows, prob.hess_cols, prob.hessian(w, lam, 1.0), prob.n_w)
    assert np.all(prob.hess_rows <= prob.hess_cols)
    H_fd = np.array(
        [
            (lagrangian_gradient(w + eps * e) - lagrangian_gradient(w - eps * e)) / (2 * eps)
            for e in eye
        ]
    ).T
    np.testing.assert_allclose(H, H_fd, rtol=0, atol=1e-5 * np.abs(H_fd).max())
    # the smoothing term alone (no constraint multipliers) is not zero, and is matched too
    H_s = _dense(prob.hess_rows, prob.hess_cols, prob.hessian(w, np.zeros(prob.n_g), 1.0), prob.n_w)
    H_s_fd = np.array(
        [
            (prob.objective_gradient(w + eps * e)[1] - prob.objective_gradient(w - eps * e)[1])
            / (2 * eps)
            for e in eye
        ]
    ).T
    assert np.abs(H_s).max() > 1e-3
    np.testing.assert_allclose(H_s, H_s_fd, rtol=0, atol=1e-6 * np.abs(H_s_fd).max())


def test_torque_smoothness_measures_chatter() -> None:
    k1 = np.array([2.0])
    chatter = np.array([[2.0, -2.0] * 5])
    assert torque_smoothness(chatter, k1) == pytest.approx(4.0)
    one_switch = np.array([[2.0] * 5 + [-2.0] * 5])
    assert torque_smoothness(one_switch, k1) == pytest.approx(4.0 / 9)
    assert torque_smoothness(one_switch, k1, "effort") == pytest.approx(1.0)


def test_smoothing_lowers_the_case1_limit_by_at_most_0_2_percent(case1: maxload.Task) -> None:
    plain = max_payload_direct(case1, 100, torque_smoothing=0.0)
    smooth = max_payload_direct(case1, 100)
    assert plain.success and smooth.success
    assert smooth.torque_smoothing == DEFAULT_TORQUE_SMOOTHING > 0
    assert plain.torque_smoothing == 0.0
    assert smooth.payload <= plain.payload * (1 + 1e-6)
    assert smooth.payload >= plain.payload * (1 - SMOOTHING_DROP)
    # the option's bound: the drop is at most ε Φ of the plain solution
    assert (
        plain.payload - smooth.payload
        <= DEFAULT_TORQUE_SMOOTHING * plain.smoothness * plain.payload + 1e-6
    )
    assert smooth.smoothness <= plain.smoothness + 1e-9
    summary = smooth.summary()
    assert summary["torque_smoothing"] == DEFAULT_TORQUE_SMOOTHING
    assert summary["smoothing"] == "rate"
    assert summary["joint_limits"]["position_limits"] is True
    assert summary["active_limits"] == []


def test_bad_smoothing_is_refused(case1: maxload.Task) -> None:
    with pytest.raises(InvalidValueError, match="torque_smoothing"):
        DirectTranscription(case1, 5, torque_smoothing=-1.0)
    with pytest.raises(InvalidValueError, match="torque_smoothing"):
        DirectTranscription(case1, 5, torque_smoothing=float("nan"))
    with pytest.raises(InvalidValueError, match="torque_smoothing"):
        DirectTranscription(case1, 5, objective="cost", payload=1.0, torque_smoothing=0.1)
    with pytest.raises(InvalidValueError, match="smoothing"):
        DirectTranscription(case1, 5, smoothing="jerk")


def _tightened(lower: float) -> maxload.Task:
    """Case 1 with its first arm joint's lower limit replaced by ``lower`` [rad] (``[limits]``)."""
    from importlib import resources

    text = resources.files("maxload.tasks").joinpath("wheeled-2link.toml").read_text("utf-8")
    return task_from_toml(text + f"\n[limits]\nlower = {{ joint1 = {lower} }}\n")


def test_a_position_limit_bounds_the_direct_motion(case1: maxload.Task) -> None:
    """Case 1's first joint swings down to −1.65 rad; with its lower limit at −1.2 rad the
    direct solution stays above it, carries no more, and says the limit is active."""
    lower = -1.2
    free = max_payload_direct(case1, 40)
    assert free.success
    assert free.q[0].min() < lower - 0.1  # the unconstrained motion violates the limit
    tight = _tightened(lower)
    bounded = max_payload_direct(tight, 40)
    assert bounded.success, bounded.message
    assert bounded.q[0].min() >= lower - LIMIT_SLACK
    assert bounded.payload <= free.payload + 1e-6
    assert bounded.limits_active
    active = bounded.active_limits
    assert {
        "joint": tight.robot.arm_joints[0],
        "kind": "position",
        "side": "lower",
    }.items() <= active[0].items()
    assert free.active_limits == []
    # the task option turns the bounds off: the motion and payload of the free problem again
    off = dataclasses.replace(tight, direct=DirectSettings(position_limits=False))
    again = max_payload_direct(off, 40)
    assert again.joint_limits["position_limits"] is False
    assert again.q[0].min() < lower - 0.1
    assert again.payload == pytest.approx(free.payload, rel=1e-6)


def test_joint_limit_bounds_follow_the_urdf_and_the_task() -> None:
    task = maxload.load_task("ur5-track-gravity")
    limits = joint_limit_bounds(task)
    model, robot = task.robot.model, task.robot
    np.testing.assert_array_equal(limits.position[0], model.lowerPositionLimit[robot.arm_q])
    np.testing.assert_array_equal(limits.velocity[1], model.velocityLimit[robot.arm_v])
    assert limits.bounded["velocity"] == list(robot.arm_joints)
    # a [limits] override of the task replaces the URDF's value in the NLP's bounds too
    assert joint_limit_bounds(_tightened(-1.2)).position[0][0] == -1.2
    off = joint_limit_bounds(
        dataclasses.replace(
            task, direct=DirectSettings(position_limits=False, velocity_limits=False)
        )
    )
    assert np.all(np.isinf(off.position[0])) and np.all(np.isinf(off.velocity[1]))
    # the boundary states stay fixed; the interior points get the bounds
    prob = DirectTranscription(task, 5)
    np.testing.assert_array_equal(prob.lbw[prob.iq[0]], task.x0[: task.m])
    np.testing.assert_array_equal(prob.lbw[prob.iq[2]], limits.position[0])
    np.testing.assert_array_equal(prob.ubw[prob.iv[2]], limits.velocity[1])


_TOML = """
name = "t"
final_time = 1.0
[robot]
name = "wheeled-2link"
[base_motion]
type = "differential-drive"
start = [0.75, 0.2]
end = [1.6, 0.5]
offset = 0.4
[boundary]
q0 = [1.554, 1.998]
qf = [-0.858, 1.09]
[cost]
R = [1e-5, 1e-5]
"""


def test_the_direct_table_of_a_task() -> None:
    assert task_from_toml(_TOML).direct == DirectSettings(True, True)
    task = task_from_toml(_TOML + "[direct]\nposition_limits = false\n")
    assert task.direct == DirectSettings(position_limits=False, velocity_limits=True)
    with pytest.raises(TaskError, match="direct"):
        task_from_toml(_TOML + "[direct]\nlimits = false\n")
    with pytest.raises(TaskError, match="velocity_limits"):
        task_from_toml(_TOML + "[direct]\nvelocity_limits = 1\n")


def test_expm_stack_is_the_matrix_exponential() -> None:
    from scipy.linalg import expm

    rng = np.random.default_rng(5)
    A = rng.standard_normal((6, 5, 5)) * np.array([0.01, 0.3, 1.0, 3.0, 10.0, 30.0])[:, None, None]
    E = expm_stack(A)
    for a, e in zip(A, E, strict=True):
        ref = expm(a)
        np.testing.assert_allclose(e, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_case1_replay_is_one_segment_and_matches_its_prediction(case1: maxload.Task) -> None:
    """Case 1 grows by ~12 < SEGMENT_GROWTH over its motion: the judged error is the replay
    from x₀, and Eq. 1 of maxload.replay (defects × linearised growth) predicts it."""
    res = max_payload_direct(case1, 100)
    check = verify_direct(res, case1)
    assert check.segments == 1
    assert 1.0 < check.growth < SEGMENT_GROWTH
    assert check.segment_error == check.final_error
    assert check.predicted_error == pytest.approx(check.final_error, rel=0.05)
    assert check.passed, check.message
    assert set(check.to_dict()) >= {"segment_error", "growth", "predicted_error", "segments"}


#: An inverted pendulum: the single link with gravity 30 m/s² in its plane, swung from
#: upright (unstable, λ ≈ 5/s) over to the other side in 3 s.
_PENDULUM = """
name = "inverted-pendulum"
final_time = 3.0
[robot]
name = "single-link"
gravity = [-30.0, 0.0, 0.0]
[boundary]
q0 = [0.0]
qf = [3.14159]
[actuators]
bound = [10.0]
[cost]
R = [1e-4]
[search]
payload_min = 0.0
"""


def test_an_unstable_arm_replays_by_segments_not_from_x0() -> None:
    """Open-loop growth ~1.6e4: the replay from x₀ misses x_f by ~2e-2 (the old criterion
    fails) exactly as the defects times the growth predict, while every segment of growth
    ≤ SEGMENT_GROWTH ends within the tolerance; a torque 1 % off fails the segments."""
    task = task_from_toml(_PENDULUM)
    res = max_payload_direct(task, 80, method="hermite-simpson")
    assert res.success, res.message
    check = verify_direct(res, task)
    assert check.growth > 10 * SEGMENT_GROWTH
    assert check.segments >= 2
    assert check.final_error > FINAL_ERROR_TOLERANCE  # the plain replay from x₀ fails
    assert check.predicted_error == pytest.approx(check.final_error, rel=0.1)
    assert check.segment_error <= FINAL_ERROR_TOLERANCE
    assert check.passed, check.message
    wrong = dataclasses.replace(res, u=res.u * 1.01)
    assert not verify_direct(wrong, task).passed


@SLOW
def test_ur5_direct_limit_replays() -> None:
    """The UR5 on its track with gravity: main's direct answer (trapezoidal, 100 nodes, no
    smoothing, no joint limits) replays to ~58 rad/s off; with the joint limits, the
    smoothing and Hermite–Simpson on 200 nodes every replay segment ends within 1e-3
    (measured 6.0e-4; from x₀ 1.2e-3 against a growth of 2.4e4)."""
    task = maxload.load_task("ur5-track-gravity")
    bare = dataclasses.replace(task, direct=DirectSettings(False, False))
    before = max_payload_direct(bare, 100, torque_smoothing=0.0)
    assert before.success
    assert verify_direct(before, bare).final_error > 1.0
    after = max_payload_direct(task, 200, method="hermite-simpson")
    assert after.success, after.message
    assert after.limits_active
    check = verify_direct(after, task)
    assert check.passed, check.message
    assert after.payload <= before.payload
