"""Joint position and speed limits: read from the URDF or the task, checked along the answer,
and (indirect method) a penalty in the cost.

The single link turns a quarter turn Δθ = π/2 in T = 1 s.  At a payload whose torque
never reaches its bound (0.5 kg: |u| ≤ 7.9 N m < 10 N m), the minimum-energy motion
(W₁ = W₂ = 0) is the rest-to-rest cubic, whose peak speed is 1.5 Δθ / T = 2.356 rad/s at
T/2; at the direct method's maximum payload the motion is bang-bang, peak 2 Δθ / T = π rad/s.
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest

from maxload.errors import TaskError
from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.limits import LimitPenalty, task_penalty
from maxload.model.joint_limits import JointLimits, limit_violations
from maxload.task import load_task, task_from_toml
from maxload.verification import verify

DTHETA, T = math.pi / 2, 1.0
#: Peak speed of the rest-to-rest cubic [rad/s].
CUBIC_PEAK = 1.5 * DTHETA / T
#: The tightened speed limit [rad/s], between the mean speed π/2 and the cubic's peak.
TIGHT_SPEED = 2.0


def single_link(limits: str = "") -> object:
    text = resources.files("maxload.tasks").joinpath("single-link.toml").read_text("utf-8")
    return task_from_toml(text + "\n" + limits, source="single-link-limits")


def test_urdf_limits_and_their_sources():
    task = load_task("ur5-track-gravity")
    described = task.describe()["limits"]
    assert described["indirect"] == "penalty"  # the task's [limits] indirect
    elbow = described["joints"]["elbow_joint"]
    assert elbow["position_source"] == "urdf" and elbow["velocity_source"] == "urdf"
    model = task.robot.model
    j = model.joints[model.getJointId("elbow_joint")]
    assert elbow["upper"] == pytest.approx(model.upperPositionLimit[j.idx_q])
    assert elbow["velocity"] == pytest.approx(model.velocityLimit[j.idx_v])
    assert set(task.describe()["actuator_sources"].values()) == {"urdf"}


def test_task_values_replace_the_urdf_and_say_so():
    task = single_link("[limits]\nupper = { joint1 = 1.8 }\nvelocity = { joint1 = 3.0 }\n")
    joint = task.describe()["limits"]["joints"]["joint1"]
    assert joint["upper"] == 1.8 and joint["position_source"] == "task"
    assert joint["velocity"] == 3.0 and joint["velocity_source"] == "task"
    assert joint["lower"] is not None and joint["lower"] < 0


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ("upper = { joint9 = 1.0 }", "limits.upper"),
        ("velocity = { joint1 = -1.0 }", "limits.velocity"),
        ("lower = { joint1 = 2.0 }\nupper = { joint1 = 1.9 }", "limits.lower"),
        ('indirect = "barrier"', "limits.indirect"),
        ("penalty_margin = 0.7", "limits.penalty_margin"),
        ("speed = 1.0", "limits.speed"),
    ],
)
def test_bad_limit_tables_name_the_field(table, field):
    with pytest.raises(TaskError, match=field.replace(".", r"\.")):
        single_link("[limits]\n" + table + "\n")


def test_a_boundary_state_beyond_a_task_limit_is_refused():
    with pytest.raises(TaskError, match=r"boundary\.qf.*joint1.*task limits"):
        single_link("[limits]\nupper = { joint1 = 1.0 }\n")


def test_worst_violation_per_joint_with_its_time_and_side():
    limits = JointLimits(
        joints=("a", "b"),
        lower=np.array([-1.0, -np.inf]),
        upper=np.array([1.0, np.inf]),
        velocity=np.array([np.inf, 2.0]),
        position_sources=("task", "none"),
        velocity_sources=("none", "urdf"),
    )
    t = np.linspace(0.0, 1.0, 11)
    q = np.vstack([1.2 * np.cos(np.pi * t), 100.0 * t])  # a: −1.2 at t = 1 (lower side)
    v = np.vstack([np.zeros(11), -3.0 * np.sin(np.pi * t)])  # b: −3 at t = 0.5
    found = limit_violations(limits, t, q, v)
    assert [(f.joint, f.quantity) for f in found] == [("a", "position"), ("b", "velocity")]
    a, b = found
    assert a.amount == pytest.approx(0.2) and a.time == 0.0 and a.limit == 1.0
    assert a.source == "task" and a.value == pytest.approx(1.2)
    assert b.amount == pytest.approx(1.0) and b.time == pytest.approx(0.5)
    assert b.limit == -2.0 and b.source == "urdf"
    assert limit_violations(limits, t, 0.5 * np.ones((2, 11)) * [[1], [0]], 0 * v) == []


def test_tpbvp_answer_beyond_a_tightened_speed_is_reported():
    task = single_link(f"[limits]\nvelocity = {{ joint1 = {TIGHT_SPEED} }}\n")
    sol = solve_tpbvp(task, 0.5)
    assert sol.success
    ver = verify(sol, task)
    assert ver.passed and not ver.limits_respected
    (worst,) = ver.joint_limits
    assert worst.joint == "joint1" and worst.quantity == "velocity"
    assert worst.amount == pytest.approx(CUBIC_PEAK - TIGHT_SPEED, abs=1e-3)
    assert worst.time == pytest.approx(T / 2, abs=0.02)
    assert worst.source == "task"
    record = ver.to_dict()
    assert record["limits_respected"] is False
    assert record["joint_limits"][0]["joint"] == "joint1"
    assert "joint limits left: joint1 velocity" in ver.message


def test_direct_answer_beyond_a_tightened_speed_is_reported():
    from maxload.direct import max_payload_direct
    from maxload.verification import verify_direct

    # the direct NLP bounds the speed by default (maxload.direct.limits); without the bound
    # its answer goes beyond the tightened speed, and the verification reports it
    limits = f"[limits]\nvelocity = {{ joint1 = {TIGHT_SPEED} }}\n"
    task = single_link(limits + "[direct]\nvelocity_limits = false\n")
    res = max_payload_direct(task, nodes=40)
    assert res.success
    (worst,) = verify_direct(res, task).joint_limits
    assert worst.joint == "joint1" and worst.quantity == "velocity"
    # bang-bang: peak 2 Δθ / T at T/2, within the discretisation of 40 nodes
    assert worst.amount == pytest.approx(2 * DTHETA / T - TIGHT_SPEED, rel=0.05)
    bounded = single_link(limits)
    held = max_payload_direct(bounded, nodes=40)
    assert held.success and held.limits_active
    assert np.max(np.abs(held.v)) <= TIGHT_SPEED + 1e-6
    assert held.payload <= res.payload


def test_penalty_moves_the_solution_inside_the_limit():
    check = single_link(f"[limits]\nvelocity = {{ joint1 = {TIGHT_SPEED} }}\n")
    penalty = single_link(
        f'[limits]\nindirect = "penalty"\nvelocity = {{ joint1 = {TIGHT_SPEED} }}\n'
    )
    assert task_penalty(check) is None and task_penalty(penalty) is not None
    free = solve_tpbvp(check, 0.5)
    held = solve_tpbvp(penalty, 0.5)
    assert free.success and held.success
    assert np.max(np.abs(free.v)) == pytest.approx(CUBIC_PEAK, abs=1e-3)
    ver = verify(held, penalty)
    assert ver.passed and ver.limits_respected, ver.message
    assert np.max(np.abs(held.v)) <= TIGHT_SPEED
    # the penalty costs energy: a flatter speed profile needs harder acceleration
    assert held.cost > free.cost


def test_penalty_gradient_and_hessian_match_finite_differences():
    rng = np.random.default_rng(7)
    m, n = 3, 50
    pen = LimitPenalty(
        lower=np.array([-1.0, -2.0, -np.inf]),
        upper=np.array([1.0, 0.5, np.inf]),
        velocity=np.array([2.0, np.inf, 1.0]),
        weight=0.7,
        margin=0.2,
    )
    q = rng.uniform(-2.2, 2.2, (m, n))
    v = rng.uniform(-2.5, 2.5, (m, n))
    gq, gv = pen.gradient(q, v)
    hq, hv = pen.hessian(q, v)
    h = 1e-6
    for i in range(m):
        dq = np.zeros((m, 1))
        dq[i] = h
        fd = (pen.cost(q + dq, v) - pen.cost(q - dq, v)) / (2 * h)
        np.testing.assert_allclose(gq[i], fd, rtol=1e-5, atol=1e-6)
        fd = (pen.cost(q, v + dq) - pen.cost(q, v - dq)) / (2 * h)
        np.testing.assert_allclose(gv[i], fd, rtol=1e-5, atol=1e-6)
        fd = (pen.gradient(q + dq, v)[0][i] - pen.gradient(q - dq, v)[0][i]) / (2 * h)
        np.testing.assert_allclose(hq[i], fd, rtol=1e-4, atol=1e-4)
        fd = (pen.gradient(q, v + dq)[1][i] - pen.gradient(q, v - dq)[1][i]) / (2 * h)
        np.testing.assert_allclose(hv[i], fd, rtol=1e-4, atol=1e-4)
    # zero well inside, w on a limit, nothing for a joint without limits
    inside = pen.cost(np.zeros((m, 1)), np.zeros((m, 1)))
    assert inside[0] == 0.0
    on = pen.cost(np.array([[1.0], [0.0], [50.0]]), np.zeros((m, 1)))
    assert on[0] == pytest.approx(0.7)


def test_the_summary_says_where_each_bound_came_from():
    from maxload.cli.render import bounds_row

    task = load_task("ur5-track-gravity")
    text = dict([bounds_row(task.describe())])["bounds"]
    assert "torque lines urdf (all 6)" in text and "ranges urdf (all 6)" in text
    assert "limits in the indirect method: a penalty" in text
    assert "rotor inertia 0.1 kg·m² on every arm joint" in text
    assert task.describe()["armature"] == {j: 0.1 for j in task.robot.arm_joints}
    assert "rotor inertia" not in dict([bounds_row(single_link().describe())])["bounds"]
    assert (
        "limits in the indirect method: checked"
        in dict([bounds_row(single_link().describe())])["bounds"]
    )
    tight = single_link('[limits]\nindirect = "penalty"\nvelocity = { joint1 = 3.0 }\n')
    text = dict([bounds_row(tight.describe())])["bounds"]
    assert "speed limits task (all 1)" in text and "a penalty" in text
    described = load_task("puma-track").describe()
    assert described["base_actuator_sources"] == {"track": "task"}
    assert "base drive task (all 1)" in dict([bounds_row(described)])["bounds"]
