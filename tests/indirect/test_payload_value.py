"""The payload is a value: problems at different payloads live side by side, solvers leave
the task's robot as they found it."""

from __future__ import annotations

import numpy as np
import pytest

import maxload
from maxload.direct.solve import max_payload_direct
from maxload.indirect.bvp import initial_guess, solve_tpbvp
from maxload.indirect.pmp import build_problem
from maxload.verification import verify, verify_direct

#: The two payloads evaluated interleaved [kg].
LIGHT, HEAVY = 5.0, 20.0


@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


def _nodes(problem) -> tuple[np.ndarray, np.ndarray]:
    """A mesh and a state–costate with nonzero costates (so that the torques saturate)."""
    t, y = initial_guess(problem, nodes=31)
    rng = np.random.default_rng(7)
    m = problem.m
    y[2 * m :] = rng.normal(scale=20.0, size=(2 * m, t.size))
    return t, y


def test_problems_at_two_payloads_evaluate_interleaved_as_alone(case1) -> None:
    """rhs and jac of a 5 kg and a 20 kg problem, called alternately, are those of each alone."""
    t, y = _nodes(build_problem(case1, LIGHT))
    alone = {}
    for payload in (LIGHT, HEAVY):
        prob = build_problem(case1, payload)
        alone[payload] = (prob.rhs(t, y), prob.jac(t, y), prob.rhs(t, 0.5 * y))
    light, heavy = build_problem(case1, LIGHT), build_problem(case1, HEAVY)
    got: dict[float, list[np.ndarray]] = {LIGHT: [], HEAVY: []}
    for evaluate in ("rhs", "jac"):
        for payload, prob in ((LIGHT, light), (HEAVY, heavy)):
            got[payload].append(getattr(prob, evaluate)(t, y))
    for payload, prob in ((HEAVY, heavy), (LIGHT, light)):
        got[payload].append(prob.rhs(t, 0.5 * y))
    assert not np.array_equal(alone[LIGHT][0], alone[HEAVY][0])  # the payload matters
    for payload in (LIGHT, HEAVY):
        for value, want in zip(got[payload], alone[payload], strict=True):
            np.testing.assert_array_equal(value, want)
    assert light.payload == LIGHT and heavy.payload == HEAVY


def _robot_state(task: maxload.Task) -> tuple[float, list[np.ndarray]]:
    """The task robot's payload [kg] and every body's inertia (mass, lever, rotational)."""
    model = task.robot.model
    inertias = [
        np.concatenate([[inertia.mass], np.ravel(inertia.lever), np.ravel(inertia.inertia)])
        for inertia in model.inertias
    ]
    return float(task.robot.payload), inertias


def _assert_unchanged(task: maxload.Task, before) -> None:
    payload, inertias = _robot_state(task)
    assert payload == before[0]
    for now, then in zip(inertias, before[1], strict=True):
        np.testing.assert_array_equal(now, then)


def test_the_indirect_method_leaves_the_task_robot_alone(case1) -> None:
    before = _robot_state(case1)
    result = solve_tpbvp(case1, 10.0)
    _assert_unchanged(case1, before)
    assert result.success and result.payload == 10.0
    assert verify(result, case1).passed
    _assert_unchanged(case1, before)


def test_the_direct_method_leaves_the_task_robot_alone() -> None:
    task = maxload.load_task("single-link")
    before = _robot_state(task)
    result = max_payload_direct(task, 21)
    _assert_unchanged(task, before)
    assert result.success and result.payload > 0.0
    verify_direct(result, task)
    _assert_unchanged(task, before)
