"""The R descent (maxload.indirect.continuation): thinning, adaptive steps, the solution reached.

Tolerances: from the min-cost direct guess at 10 R, the descent on Case 1 at 20 kg and on
the single link at 1.2 kg ends on the extremal the direct guess at the task's R converges
to, its J within 1e-6 relative (measured 3e-8 and 1e-15; solve_bvp's tolerance 1e-3 bounds
the collocation residual, not J, but both runs end on meshes that resolve the same
solution).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import maxload
from maxload.direct import solve_min_cost_guess
from maxload.indirect import continuation
from maxload.indirect.bvp import STRATEGIES, solve_tpbvp
from maxload.indirect.continuation import (
    R_DESCENT_GUESS_NODES,
    R_DESCENT_RATIO,
    R_DESCENT_SMALLEST_RATIO,
    r_descent,
    thin_guess,
)
from maxload.indirect.pmp import build_problem

#: J of the descent's solution against the direct guess's at the task's R [1].
COST_RTOL = 1e-6


def test_thin_guess_keeps_nodes_values_and_the_last_node() -> None:
    t = np.linspace(0.0, 2.0, 1001) ** 2  # a graded mesh
    y = np.vstack([np.sin(t), np.cos(t)])
    tt, yy = thin_guess(t, y, 300)
    assert tt.size <= 301 and tt[0] == t[0] and tt[-1] == t[-1]
    idx = np.searchsorted(t, tt)
    np.testing.assert_array_equal(t[idx], tt)
    np.testing.assert_array_equal(y[:, idx], yy)  # the solution's own values, not interpolated
    # the density profile is kept: every k-th node
    assert np.all(np.diff(idx[:-1]) == math.ceil(t.size / 300))
    small_t, small_y = thin_guess(t[:50], y[:, :50], 300)
    np.testing.assert_array_equal(small_t, t[:50])
    np.testing.assert_array_equal(small_y, y[:, :50])


class _Res:
    """A stand-in for solve_bvp's result: the guess handed back."""

    def __init__(self, t, y) -> None:
        self.x, self.y = np.asarray(t), np.asarray(y)


def _descent(fails):
    """r_descent on Case 1's problem with a stub solve that fails where ``fails(f)``."""
    problem = build_problem(maxload.load_task("wheeled-2link"), 10.0)
    calls: list[tuple[float, float, int]] = []

    def attempt(prob, t, y, stage, factor, nodes=0):
        assert stage == "R descent"
        calls.append((factor, float(np.mean(np.diag(prob.R))), t.size))
        return _Res(t, y), not fails(factor)

    t = np.linspace(0.0, problem.final_time, 2000)
    y = np.zeros((4 * problem.m, t.size))
    res, ok = r_descent(problem, (t, y), 10.0, attempt, max_nodes=5000)
    return problem, calls, res, ok


def test_r_descent_steps_down_to_the_task_r_on_thinned_meshes() -> None:
    problem, calls, _res, ok = _descent(lambda f: False)
    assert ok
    factors = [c[0] for c in calls]
    assert factors[0] == 10.0 and factors[-1] == 1.0
    ratios = np.array(factors[:-1]) / np.array(factors[1:])
    assert np.all(ratios <= R_DESCENT_RATIO * (1 + 1e-12)) and np.all(ratios > 1.0)
    s = float(np.mean(np.diag(problem.R)))
    np.testing.assert_allclose([c[1] for c in calls], s * np.array(factors), rtol=1e-12)
    # the first stage on the guess's own mesh, every later one on a thinned mesh
    assert calls[0][2] == 2000
    assert all(c[2] <= R_DESCENT_GUESS_NODES + 1 for c in calls[1:])


def test_r_descent_adapts_its_step_and_gives_up() -> None:
    # every stage below R x 5 fails: after a failure the step ratio is square-rooted, after
    # a success it grows by R_DESCENT_GROWTH (capped), until it falls below the smallest
    _problem, calls, _res, ok = _descent(lambda f: f < 5.0)
    assert not ok
    here, ratio = 10.0, R_DESCENT_RATIO
    for factor, _s, _n in calls[1:]:
        np.testing.assert_allclose(here / factor, ratio, rtol=1e-12)
        if factor >= 5.0:  # converged
            here, ratio = factor, min(ratio * continuation.R_DESCENT_GROWTH, R_DESCENT_RATIO)
        else:
            ratio = math.sqrt(ratio)
    assert ratio < R_DESCENT_SMALLEST_RATIO <= ratio**2
    assert 5.0 <= here < 10.0  # it got part of the way
    # the first stage failing ends it at once
    _problem, calls, _res, ok = _descent(lambda f: f == 10.0)
    assert not ok and len(calls) == 1


@pytest.mark.parametrize(("name", "payload"), [("wheeled-2link", 20.0), ("single-link", 1.2)])
def test_r_descent_reaches_the_task_solution(name: str, payload: float) -> None:
    assert "R descent" in STRATEGIES
    task = maxload.load_task(name)
    start = continuation.R_DESCENT_START
    raised = solve_min_cost_guess(dataclasses.replace(task, R=task.R * start), payload)
    sol = solve_tpbvp(task, payload, raised, strategy="R descent", r_factor=start)
    ref = solve_tpbvp(task, payload, solve_min_cost_guess(task, payload), strategy="direct guess")
    assert sol.success and ref.success
    factors = [a["R_factor"] for a in sol.attempts]
    assert factors[0] == start and factors[-1] == 1.0 and len(factors) > 2
    assert all(a["strategy"] == "R descent" for a in sol.attempts)
    assert abs(sol.cost - ref.cost) <= COST_RTOL * abs(ref.cost)
    # the raised problem's optimum costs more (R weighs the same torques more)
    assert raised.cost > sol.cost


def test_raised_problem_is_the_task_with_r_raised() -> None:
    # the UR5 task keeps its joint limits as a barrier whose weight is set relative to R
    task = maxload.load_task("ur5-track-gravity")
    problem = build_problem(task, 10.0)
    assert problem.limit_penalty is not None
    mine = continuation.raised_problem(problem, 10.0)
    theirs = build_problem(dataclasses.replace(task, R=task.R * 10.0), 10.0)
    np.testing.assert_allclose(mine.R, theirs.R, rtol=1e-15)
    np.testing.assert_allclose(mine.limit_penalty.weight, theirs.limit_penalty.weight, rtol=1e-12)
    assert mine.limit_penalty.weight == pytest.approx(10.0 * problem.limit_penalty.weight)
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, problem.final_time, 5)
    y = rng.normal(size=(4 * problem.m, t.size))
    np.testing.assert_allclose(mine.rhs(t, y), theirs.rhs(t, y), rtol=1e-10, atol=1e-10)
    plain = build_problem(maxload.load_task("single-link"), 1.0)  # no barrier: R alone
    doubled = continuation.raised_problem(plain, 2.0)
    assert plain.limit_penalty is None and doubled.limit_penalty is None
    np.testing.assert_array_equal(doubled.R, 2.0 * plain.R)
