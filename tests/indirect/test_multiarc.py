"""Multi-arc TPBVP (solve_multiarc): agreement with the single-arc solve, switching
conditions, the structure check, malformed structures, the block Jacobian."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import _bvp

import maxload
from maxload.direct.min_cost import solve_min_cost
from maxload.errors import InvalidValueError
from maxload.indirect import blockjac
from maxload.indirect.arc_problem import MultiArcProblem
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.multiarc import solve_multiarc
from maxload.indirect.pmp import build_problem
from maxload.indirect.status import TPBVPStatus
from maxload.indirect.switching import (
    FREE,
    LOWER,
    UPPER,
    SwitchingStructure,
    free_control,
    switching_structure,
)
from maxload.verification import verify

#: Case 1 payload where both solves converge, within 2 % of the direct limit [kg].
PAYLOAD = 23.6


@pytest.fixture(scope="module")
def case1():
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def problem(case1):
    return build_problem(case1, PAYLOAD)


@pytest.fixture(scope="module")
def min_cost(case1):
    return solve_min_cost(case1, PAYLOAD, nodes=40)


@pytest.fixture(scope="module")
def single(case1, min_cost) -> TPBVPResult:
    return solve_tpbvp(case1, PAYLOAD, guess=min_cost)


@pytest.fixture(scope="module")
def multi(case1, min_cost) -> TPBVPResult:
    return solve_multiarc(case1, PAYLOAD, min_cost)


def test_multiarc_agrees_with_single_arc(case1, problem, single, multi) -> None:
    assert single.success and multi.success
    assert type(multi) is TPBVPResult and multi.status is TPBVPStatus.CONVERGED
    assert multi.final_error <= case1.accuracy.epsilon
    assert abs(multi.cost - single.cost) <= 1e-4 * abs(single.cost)
    # the single-arc solution's crossings of the bounds against the solved switch times
    seen = switching_structure(single, problem)
    solved = multi.raw.structure
    assert seen.modes == solved.modes
    x = single.raw.x
    for ts, tm in zip(seen.switches, solved.switches, strict=True):
        for a, b in zip(ts, tm, strict=True):
            i = int(np.clip(np.searchsorted(x, a), 1, x.size - 1))
            h = max(x[i] - x[i - 1], x[min(i + 1, x.size - 1)] - x[i])  # local mesh step
            assert abs(a - b) <= h, (a, b, h)
    # the states agree along the motion
    t = np.linspace(0.0, problem.final_time, 201)
    np.testing.assert_allclose(multi(t), single(t), atol=5e-3)


def test_switching_conditions_hold(problem, multi) -> None:
    structure = multi.raw.structure
    t = structure.times
    assert t.size == multi.raw.switch_times.size > 0
    law = free_control(problem, multi.raw.sol, t)  # on the physical-time interpolant
    k = np.arange(t.size)
    j = structure.switch_joint
    bound = np.where(structure.bound_side > 0, law.upper[j, k], law.lower[j, k])
    gap = np.abs(law.u_free[j, k] - bound) / problem.bounds.k1[j]
    assert np.all(gap < 1e-8), gap
    # x and ψ continuous across the switches: the stacked arcs' ends meet
    stacked = multi.raw.stacked
    n = 4 * problem.m
    A = t.size + 1
    Y = stacked.y
    ends = Y[: (A - 1) * n, -1]
    starts = Y[n:, 0]
    np.testing.assert_allclose(starts, ends, atol=1e-9)
    # on every arc the torque is Eq. 32's clip: the structure holds (status 0)
    tt = np.linspace(0.0, problem.final_time, 400)
    law = free_control(problem, multi.raw.sol, tt)
    np.testing.assert_allclose(multi.torque(tt), law.u, rtol=1e-12, atol=1e-9)


def test_multiarc_result_verifies(case1, multi) -> None:
    v = verify(multi, case1)
    assert v.passed, v.message
    assert multi.attempts and all(a["strategy"] == "multi-arc" for a in multi.attempts)
    assert multi.nodes == multi.raw.x.size and np.all(np.diff(multi.t) > 0)
    # the result files rebuild the interpolant from the nodes and their derivatives
    from maxload.results.npz import hermite_spline

    raw = multi.raw
    t = np.linspace(0.0, multi.final_time, 333)
    scale = np.abs(raw.y).max(axis=1, keepdims=True)
    rebuilt = hermite_spline(raw.x, raw.y, raw.yp)(t)
    np.testing.assert_allclose(rebuilt / scale, raw.sol(t) / scale, atol=1e-9)


def test_structure_check_reports_a_wrong_mode(problem, multi) -> None:
    s = multi.raw.structure
    # joint 0 starts on U⁻ at this payload; claim U⁺ for its first arc instead
    assert s.modes[0][0] == LOWER
    wrong = SwitchingStructure(s.final_time, ((UPPER, *s.modes[0][1:]), s.modes[1]), s.switches)
    detail = MultiArcProblem(problem, wrong).violation(multi.raw)
    assert detail is not None and "joint 0" in detail and "U⁺" in detail
    assert MultiArcProblem(problem, s).violation(multi.raw) is None


def test_a_structure_that_fails_is_a_status(case1, single, monkeypatch) -> None:
    detail = "joint 1's unclipped torque is 0.1 K₁ beyond a bound at t = 1 s"
    calls = []

    def fails(self, sol):
        calls.append(self.structure)
        return detail

    monkeypatch.setattr(MultiArcProblem, "violation", fails)
    r = solve_multiarc(case1, PAYLOAD, single, restructures=0)
    assert not r.success and r.status is TPBVPStatus.WRONG_STRUCTURE
    assert r.message == TPBVPStatus.WRONG_STRUCTURE.describe(detail=detail)
    assert len(calls) == 1  # checked once, after the last tolerance stage
    # with a restructure, the solve is repeated on the structure read off the solution
    calls.clear()
    r = solve_multiarc(case1, PAYLOAD, single, restructures=1)
    assert not r.success and len(calls) == 2
    assert r.attempts[-1]["stage"].startswith("structure 1")


def test_multiarc_jacobians_match_finite_differences(problem, min_cost) -> None:
    structure = switching_structure(min_cost, problem)
    prob = MultiArcProblem(problem, structure)
    from maxload.indirect.multiarc import _guess_function

    s, Y, p = prob.initial(_guess_function(min_cost, problem), 4)
    f0 = prob.rhs(s, Y, p)
    dY, dp = prob.jac(s, Y, p)
    rng = np.random.default_rng(7)
    for c in rng.choice(Y.shape[0], 12, replace=False):
        h = 1e-6 * max(1.0, float(np.abs(Y[c]).max()))
        Yp = Y.copy()
        Yp[c] += h
        fd = (prob.rhs(s, Yp, p) - f0) / h
        np.testing.assert_allclose(dY[:, c], fd, rtol=1e-4, atol=1e-4 * np.abs(dY).max())
    for k in range(p.size):
        pp = p.copy()
        pp[k] += 1e-7
        fd = (prob.rhs(s, Y, pp) - f0) / 1e-7
        np.testing.assert_allclose(dp[:, k], fd, rtol=1e-4, atol=1e-5 * np.abs(dp).max())
    ya, yb = Y[:, 0], Y[:, -1]
    b0 = prob.bc(ya, yb, p)
    assert b0.shape == (Y.shape[0] + p.size,)
    _dya, dyb, dbp = prob.bc_jac(ya, yb, p)
    for c in rng.choice(yb.size, 12, replace=False):
        y2 = yb.copy()
        y2[c] += 1e-7 * max(1.0, abs(yb[c]))
        fd = (prob.bc(ya, y2, p) - b0) / (y2[c] - yb[c])
        np.testing.assert_allclose(dyb[:, c], fd, rtol=1e-4, atol=1e-5)
    for k in range(p.size):
        pp = p.copy()
        pp[k] += 1e-7
        np.testing.assert_allclose(dbp[:, k], (prob.bc(ya, yb, pp) - b0) / 1e-7, atol=1e-5)


def test_block_jacobian_is_scipys_matrix() -> None:
    rng = np.random.default_rng(3)
    A, b, m, k = 3, 4, 6, 2
    n = A * b
    blocks = rng.normal(size=(A, b, b, m))
    mid = rng.normal(size=(A, b, b, m - 1))
    dense = np.zeros((n, n, m))
    dense_mid = np.zeros((n, n, m - 1))
    for a in range(A):
        dense[a * b : (a + 1) * b, a * b : (a + 1) * b] = blocks[a]
        dense_mid[a * b : (a + 1) * b, a * b : (a + 1) * b] = mid[a]
    h = rng.uniform(0.05, 0.2, m - 1)
    dp, dpm = rng.normal(size=(n, k, m)), rng.normal(size=(n, k, m - 1))
    dya, dyb, dbp = (
        rng.normal(size=(n + k, n)),
        rng.normal(size=(n + k, n)),
        rng.normal(size=(n + k, k)),
    )
    ours = blockjac.block_global_jac(n, m, k, h, blocks, mid, dp, dpm, dya, dyb, dbp)
    i, j = _bvp.compute_jac_indices(n, m, k)
    args = (h, dense, dense_mid, dp, dpm, dya, dyb, dbp)
    # scipy updates its df_dp_middle argument in place: each call gets its own copies
    theirs = _bvp.construct_global_jac(n, m, k, i, j, *(np.copy(a) for a in args))
    np.testing.assert_allclose(ours.toarray(), theirs.toarray(), rtol=1e-13, atol=1e-13)
    # outside the context, scipy's own function runs (dense input accepted)
    with blockjac.block_jacobian(b):
        pass
    again = _bvp.construct_global_jac(n, m, k, i, j, *(np.copy(a) for a in args))
    assert (again != theirs).nnz == 0


def _direct(u: np.ndarray, k1: np.ndarray, tf: float) -> SimpleNamespace:
    """A stand-in direct solution: torques against constant bounds ±K₁ on a uniform grid."""
    t = np.linspace(0.0, tf, u.shape[1])
    bound = np.broadcast_to(k1, u.shape)
    return SimpleNamespace(kind="direct", t=t, u=u, upper=bound, lower=-bound, final_time=tf)


def test_structure_from_a_direct_solution(problem) -> None:
    k1 = problem.bounds.k1[:, None]
    # joint 0 jumps U⁺ → U⁻ between two points: a free arc is put between;
    # joint 1 is free but for its lone last point on U⁺, which joins its neighbour
    u = np.array([[1, 1, 1, -1, -1, -1, -1], [0, 0, 0, 0, 0, 0, 1]], float) * k1
    d = _direct(u, k1, problem.final_time)
    s = switching_structure(d, problem)
    assert s.modes == ((UPPER, FREE, LOWER), (FREE,))
    t = d.t
    assert t[2] < s.switches[0][0] < s.switches[0][1] < t[3]
    assert s.times.size == 2 and s.arc_modes.shape == (3, 2)
    np.testing.assert_array_equal(s.bound_side, [UPPER, LOWER])


def test_switch_estimates_stay_inside_the_motion() -> None:
    from maxload.indirect.switching import MIN_SEPARATION, _separate

    tf = 1.9
    # estimates on 0 and t_f (clipped to the end points' interval) and two joints at 1.0
    switches = [[0.0, 1.0, 1.9], [1.0, 1.9]]
    _separate(switches, tf)
    t = np.sort(np.concatenate(switches))
    assert t[0] > 0.0 and t[-1] < tf and np.all(np.diff(t) >= MIN_SEPARATION * tf)
    assert all(np.all(np.diff(s) > 0) for s in switches)
    SwitchingStructure(tf, ((1, 0, 1, 0), (0, -1, 0)), tuple(map(tuple, switches)))


@pytest.mark.parametrize(
    ("modes", "switches", "field"),
    [
        (((1, 1), (0,)), ((0.5,), ()), "structure.modes[0]"),  # same mode twice
        (((1, -1), (0,)), ((0.5,), ()), "structure.modes[0]"),  # opposite bounds, no free arc
        (((1, 0, -1), (0,)), ((0.5,), ()), "structure.switches[0]"),  # one time for two switches
        (((1, 0), (0,)), ((2.5,), ()), "structure.switches[0]"),  # after t_f
        (((1, 0, 1), (0,)), ((0.6, 0.4), ()), "structure.switches[0]"),  # not increasing
        (((1, 0), (0, 1)), ((0.5,), (0.5,)), "structure.switches"),  # two joints at once
        (((2, 0), (0,)), ((0.5,), ()), "structure.modes[0]"),  # no such mode
        (((1, 0),), ((0.5,), (0.7,)), "structure.switches"),  # sequences per joint differ
    ],
)
def test_malformed_structure_is_a_clear_error(modes, switches, field) -> None:
    with pytest.raises(InvalidValueError) as err:
        SwitchingStructure(1.9, modes, switches)
    assert err.value.field == field


def test_structure_for_the_wrong_problem_is_a_clear_error(case1, problem, min_cost) -> None:
    three = SwitchingStructure(1.9, ((1,), (1,), (0,)), ((), (), ()))
    with pytest.raises(InvalidValueError, match="structure: expected modes of 2 joints"):
        MultiArcProblem(problem, three)
    other = SwitchingStructure(1.0, ((1,), (1,)), ((), ()))
    with pytest.raises(InvalidValueError, match=r"structure\.final_time"):
        MultiArcProblem(problem, other)
    with pytest.raises(InvalidValueError, match="guess"):
        solve_multiarc(
            case1, PAYLOAD, "not a guess", structure=switching_structure(min_cost, problem)
        )


def test_vanished_arcs_are_merged() -> None:
    s = SwitchingStructure(1.9, ((1, 0, 1, 0), (0,)), ((0.5, 0.8, 1.2), ()))
    # joint 0's free arc between 0.5 and 0.8 collapsed: its two U⁺ arcs join
    merged = s.merged(np.array([0.7, 0.6, 1.2]))
    assert merged is not None and merged.modes == ((1, 0), (0,)) and merged.switches[0] == (1.2,)
    assert s.merged(s.times) is None  # nothing vanished
    t = SwitchingStructure(1.9, ((1, 0, -1),), ((0.5, 0.8),))
    assert t.merged(np.array([0.8, 0.5])) is None  # a free arc between opposite bounds
