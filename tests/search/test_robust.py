"""Robust maximum-payload search: retries, proofs, certification.

The plain Fig. 1 rule takes the first solver failure as the limit.  On
``wheeled-3link-strong`` (a three-link arm whose motors are strong relative to
its links) it stops far below the direct method's limit; the robust search
reaches it.  On the paper's cases the robust search must not lose payload
(plain search: 23.875 kg for Case 1, 14.875 kg for Case 2), and on Case 2
certification must name the structural cause of the gap to the direct limit
(the base drive is a constraint of the NLP but only a check of the TPBVP).

Tolerances, each with its reason:

* the robust result within :data:`~maxload.search.payload.CERTIFY_GAP` (2 %) of the
  direct limit: the robust search's target (measured: 0.4 % at e = 0.25 kg);
* the plain result at least 10 % below the direct limit (measured: 19 %);
* Case 1 and Case 2 robust results ≥ the plain ones minus 1e-9 kg (same
  probes up to the bracket).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import maxload
from maxload.direct.warm_start import guess_from_direct
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import (
    STRATEGIES,
    TPBVPResult,
    refine_guess,
    solution_control,
    solve_problem,
    solve_tpbvp,
)
from maxload.indirect.pmp import build_problem
from maxload.results.report import probe_from_dict, probe_to_dict
from maxload.search.payload import (
    BASE_OVER,
    CERTIFY_GAP,
    FEASIBLE,
    INFEASIBLE,
    NOT_CONVERGED,
    VERIFICATION_FAILED,
    DirectLimit,
    evaluate_probe,
    infeasibility_proof,
    max_payload,
    static_proof,
    static_shortfalls,
)
from maxload.search.probe import PROBE_STRATEGIES
from maxload.task import with_base_constraint

#: Plain Fig. 1 results of the paper's cases (tests/test_search.py, REPRODUCTION.md) [kg].
PLAIN_CASE1 = 23.875
PLAIN_CASE2 = 14.875
#: Search accuracy e on wheeled-3link-strong in these tests [kg] (the task's is 0.1 kg).
E_STRONG = 0.25
OUTCOMES = {FEASIBLE, NOT_CONVERGED, VERIFICATION_FAILED, BASE_OVER, INFEASIBLE}
ATTEMPT_KEYS = {"strategy", "status", "nodes", "time", "solve_bvp_calls", "message"}


@pytest.fixture(scope="module")
def strong() -> maxload.Task:
    return maxload.load_task("wheeled-3link-strong")


@pytest.fixture(scope="module")
def strong_plain(strong: maxload.Task) -> maxload.PayloadResult:
    return max_payload(strong, accuracy=E_STRONG, robust=False, certify=False)


@pytest.fixture(scope="module")
def strong_robust(strong: maxload.Task) -> maxload.PayloadResult:
    # the robust Fig. 1 rule from m_p,min (its retries are what these tests check)
    return max_payload(strong, accuracy=E_STRONG, certify=True, bracketing="fig1")


# ------------------------------------------------------------- the strong arm
def test_plain_rule_stops_at_an_unproven_failure_and_robust_search_reaches_the_direct_limit(
    strong_plain: maxload.PayloadResult, strong_robust: maxload.PayloadResult
) -> None:
    # Since the replay is judged in segments of bounded growth (this arm's growth over t_f
    # is 455-1415), the plain rule no longer stops at 21.75 kg on replay failures of correct
    # solutions; it still stops at the first failure, which proves nothing.
    direct = strong_robust.direct_payload
    assert direct is not None and direct > 25.0
    assert strong_plain.success and strong_plain.payload <= direct
    # the plain search stopped at a failure that proves nothing: a solver or replay failure
    top = [p for p in strong_plain.history if p.value == strong_plain.bracket[1]]
    assert top and top[-1].outcome in (NOT_CONVERGED, VERIFICATION_FAILED)
    assert not any(p.proof for p in strong_plain.history)
    assert strong_robust.success
    assert strong_robust.payload >= (1.0 - CERTIFY_GAP) * direct
    assert strong_robust.payload >= strong_plain.payload - E_STRONG
    lo, hi = strong_robust.bracket
    assert lo == strong_robust.payload and 0 < hi - lo < 2 * E_STRONG + 1e-9
    assert strong_robust.bracket_proved  # the upper end exceeds the direct limit


def test_robust_result_passes_verification(
    strong: maxload.Task, strong_robust: maxload.PayloadResult
) -> None:
    assert strong_robust.verification.passed
    check = maxload.verify(strong_robust.solution, strong)
    assert check.passed, check.message
    assert all(p.verification["passed"] for p in strong_robust.history if p.feasible)


def test_every_attempt_is_logged(strong_robust: maxload.PayloadResult) -> None:
    history = strong_robust.history
    assert {p.outcome for p in history} <= OUTCOMES
    for p in history:
        if not p.attempts:  # above the direct limit's proof bound: proved, not solved
            assert p.outcome == INFEASIBLE and p.proof and p.nodes == 0
            continue
        assert all(ATTEMPT_KEYS <= set(a) for a in p.attempts)
        assert p.attempts[0]["strategy"] in ("warm start", "cold start")
        assert all(a["strategy"] in (*PROBE_STRATEGIES, "cold start") for a in p.attempts)
        assert p.time >= sum(a["time"] for a in p.attempts) - 1e-9
    # some probe failed its first attempt and was rescued by a retry
    rescued = [p for p in history if p.feasible and p.attempts[0]["status"] != FEASIBLE]
    assert rescued and strong_robust.retries >= len(rescued)
    # "infeasible" only with a proof, and only above the direct limit
    for p in history:
        if p.outcome == INFEASIBLE:
            assert p.proof.startswith("direct method") and p.value > strong_robust.direct_payload
        else:
            assert p.proof == ""


def test_strong_arm_is_certified(strong_robust: maxload.PayloadResult) -> None:
    assert strong_robust.certified is True
    assert strong_robust.gap_cause is None
    assert abs(strong_robust.gap_relative) <= CERTIFY_GAP
    assert strong_robust.gap == pytest.approx(strong_robust.direct_payload - strong_robust.payload)
    assert "certified" in strong_robust.message


# ------------------------------------------------------------- paper's cases
def test_case1_does_not_drop() -> None:
    task = maxload.load_task("wheeled-2link")
    res = max_payload(task, certify=False)
    assert res.success and res.payload >= PLAIN_CASE1 - 1e-9
    assert res.verification.passed
    # above the bracket the direct method proves infeasibility: no retries are spent there
    assert res.bracket_proved and res.direct_payload == pytest.approx(23.9, abs=0.05)
    assert res.retries == 0


def test_case2_gap_is_the_base_drive() -> None:
    # the paper's rule: the base drive is checked after solving, not bounded in the PMP
    task = with_base_constraint(maxload.load_task("puma-track"), "post-check")
    # the certified Fig. 1 search, whose resumed probes above its result are checked below
    res = max_payload(task, certify=True, bracketing="fig1")
    assert res.success and res.payload >= PLAIN_CASE2 - 1e-9
    assert res.verification.passed
    assert res.direct_payload == pytest.approx(18.76, abs=0.05)
    assert res.gap_relative > 0.2 and res.certified is False
    assert res.gap_cause == "base drive"
    assert "base drive" in res.gap_message and "base drive" in res.message
    # the resumed probes converged, were tried from the direct solution too, and failed only
    # the base-drive check
    above = [p for p in res.history if p.value > res.payload and p.value <= res.direct_payload]
    assert above and all(p.outcome == BASE_OVER for p in above)
    assert any(a["strategy"] == "direct guess" for p in above for a in p.attempts)
    assert all(p.base_bound_ratio > 1.0 for p in above)


# ------------------------------------------------------------- outcomes
def test_infeasible_only_when_proved() -> None:
    single = maxload.load_task("single-link")
    closed = (10.0 / (4 * math.pi / 2) - 1.0 / 3.0) / 1.0  # (u t_f² / (4 Δθ) − I) / L²
    direct = DirectLimit(single)
    warm = solve_tpbvp(single, 1.0)
    probe, _, _ = evaluate_probe(single, 1.6, warm, retries=STRATEGIES[1:], direct=direct)
    assert probe.outcome == INFEASIBLE and not probe.feasible
    assert "direct method" in probe.proof and len(probe.attempts) == 1
    assert direct.estimate == pytest.approx(closed, rel=1e-3)
    assert direct.bound < 1.6
    # without retries (the plain rule) the same failure is only "not converged"
    plain, _, _ = evaluate_probe(single, 1.6, warm)
    assert plain.outcome in (NOT_CONVERGED, VERIFICATION_FAILED) and plain.proof == ""
    # a static shortfall (an arm that cannot hold a boundary configuration at rest) is
    # reported, but it is no proof: the boundary torque M a + g can use an acceleration
    gravity = maxload.load_task("puma-track-gravity")
    assert static_proof(static_shortfalls(gravity, 2.0)).startswith("static: joint2")
    assert infeasibility_proof(gravity, 2.0, None) == ""


def test_probe_attempts_survive_the_result_files() -> None:
    single = maxload.load_task("single-link")
    probe, _, _ = evaluate_probe(single, 0.5, None, retries=STRATEGIES[1:])
    back = probe_from_dict(probe_to_dict(probe))
    assert back.attempts == probe.to_dict()["attempts"]
    assert back.retries == probe.retries == 0


# ------------------------------------------------------------- strategies
@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def case1_9kg(case1: maxload.Task) -> TPBVPResult:
    return solve_tpbvp(case1, 9.0)


@pytest.mark.parametrize("strategy", STRATEGIES[:4])
def test_each_strategy_solves_a_warm_started_problem(
    case1: maxload.Task, case1_9kg: TPBVPResult, strategy: str
) -> None:
    ref = solve_tpbvp(case1, 10.0, case1_9kg)
    sol = solve_tpbvp(case1, 10.0, case1_9kg, strategy=strategy)
    assert sol.success, sol.message
    assert {a["strategy"] for a in sol.attempts} == {strategy}
    assert maxload.verify(sol, case1).passed
    np.testing.assert_allclose(sol(ref.t)[:4], ref(ref.t)[:4], atol=2e-3)
    if strategy == "smoothed saturation":
        stages = [a["sharpness"] for a in sol.attempts]
        assert stages[-1] is None and all(np.diff(stages[:-1]) > 0)
    if strategy == "R continuation":
        assert [a["R_factor"] for a in sol.attempts][-1] == 1.0


def test_guess_from_direct_reconstructs_the_costates(
    case1: maxload.Task, case1_9kg: TPBVPResult
) -> None:
    """States and torques of a TPBVP solution give back its costates (ψ₂ exact off the bounds)."""

    class Trajectory:  # the interface guess_from_direct reads from a DirectResult
        final_time = case1.final_time

        def state(self, t: np.ndarray) -> np.ndarray:
            return case1_9kg.raw.sol(t)[:4]

        def torque(self, t: np.ndarray) -> np.ndarray:
            return solution_control(case1, case1_9kg, t)

    problem = build_problem(case1, 9.0)
    t, y = guess_from_direct(problem, Trajectory(), nodes=400)
    exact = case1_9kg.raw.sol(t)  # y = [q, v, ψ₁, ψ₂] (solver scaling), m = 2
    u = solution_control(case1, case1_9kg, t)
    lo, up = case1.actuators.lower(exact[2:4]), case1.actuators.upper(exact[2:4])
    # where no torque is on a bound (ψ₂ couples the joints through Z)
    free = np.all((u > lo + 1e-6) & (u < up - 1e-6), axis=0)
    assert free.mean() > 0.2
    np.testing.assert_allclose(y[6:, free], exact[6:, free], rtol=1e-6, atol=1e-6)
    # ψ₁ from the costate equation with a finite-difference ψ̇₂: close, not exact (at nodes
    # whose neighbours are off the bounds too)
    inner = free & np.roll(free, 1) & np.roll(free, -1)
    inner[[0, -1]] = False
    err = np.abs(y[4:6, inner] - exact[4:6, inner]).max()
    assert err < 0.05 * np.abs(exact[4:6, inner]).max()
    sol = solve_tpbvp(case1, 9.0, (t, y), continuation=False)
    assert sol.success


def test_direct_guess_near_the_limit(case1: maxload.Task) -> None:
    direct = DirectLimit(case1)
    at = direct.at(23.5)
    assert at is not None and at.payload == pytest.approx(23.5, abs=1e-6)
    sol = solve_tpbvp(case1, 23.5, at, strategy="direct guess")
    assert sol.success and maxload.verify(sol, case1).passed


def test_bad_strategy_and_time_limit(case1: maxload.Task) -> None:
    with pytest.raises(InvalidValueError, match="strategy"):
        solve_tpbvp(case1, 5.0, strategy="bisection")
    with pytest.raises(InvalidValueError, match="retries"):
        evaluate_probe(case1, 5.0, None, retries=("prayer",))
    res, attempts = solve_problem(build_problem(case1, 5.0), time_limit=1e-9, continuation=False)
    assert res.status == 5 and attempts[0]["status"] == 5


def test_refined_guess_has_no_degenerate_intervals() -> None:
    t = np.array([0.0, 0.1, 0.30000000000000004, 0.95, 1.9])
    y = np.vstack([t, t**2])
    tf, yf = refine_guess((t, y), split=2, nodes=20)
    assert tf[0] == 0.0 and tf[-1] == 1.9
    assert np.min(np.diff(tf)) > 1e-6
    np.testing.assert_allclose(yf[0], tf)


# ------------------------------------------------------------- direct bracketing
def test_direct_bracketing_finds_the_fig1_bracket_of_case1(case1: maxload.Task) -> None:
    """Two probes instead of Fig. 1's twelve, the same bracket [23.875, 24.0) (plain rule)."""
    res = max_payload(case1, bracketing="direct", certify=False)
    assert res.success and res.bracket == (PLAIN_CASE1, PLAIN_CASE1 + 0.125)
    assert res.verification.passed and maxload.verify(res.solution, case1).passed
    first, above = res.history
    assert first.feasible and first.attempts[0]["strategy"] == "direct guess"
    # the grid point above the direct bound is infeasible by proof, without a solve
    assert above.outcome == INFEASIBLE and above.attempts == [] and above.nodes == 0
    assert above.proof.startswith("direct method") and res.bracket_proved


def test_direct_bracketing_walks_down_on_case2() -> None:
    """On puma-track the direct limit is out of the TPBVP's reach (the base drive).

    The search walks down Fig. 1's grid from the direct limit in doubling steps while the
    probes fail (converged motions over the base drive's bound, or, each scout being one
    solve from its direct guess, not converged), then bisects: the plain result again.
    """
    task = with_base_constraint(maxload.load_task("puma-track"), "post-check")
    res = max_payload(task, bracketing="direct", certify=False)
    assert res.success and res.payload == PLAIN_CASE2 and res.verification.passed
    first = res.history[0]
    assert first.outcome in (BASE_OVER, NOT_CONVERGED) and first.value > 18.0
    scouts = [p for p in res.history if p.attempts[0]["strategy"] == "direct guess"]
    assert all(p.outcome in (BASE_OVER, NOT_CONVERGED) for p in scouts[:-1])
    assert all(len(p.attempts) == 1 for p in scouts)  # one solve each
    assert scouts[-1].feasible and scouts[-1].value < PLAIN_CASE2
    # 2, 4, 8, ... grid steps (h = 0.125 kg) below the first probe
    steps = [(first.value - p.value) / 0.125 for p in scouts[1:]]
    np.testing.assert_allclose(steps, 2.0 ** np.arange(1, len(scouts)))
    assert all(a["strategy"] != "cold start" for p in res.history for a in p.attempts)
    # the bracket's upper end failed from the reported solution
    top = [p for p in res.history if p.value == res.bracket[1]]
    assert top[-1].warm_start == res.payload and top[-1].outcome == BASE_OVER


def test_bracketing_arguments(case1: maxload.Task) -> None:
    with pytest.raises(InvalidValueError, match="bracketing"):
        max_payload(case1, bracketing="golden")
    with pytest.raises(InvalidValueError, match="bracketing"):
        max_payload(case1, bracketing="direct", robust=False)
    with pytest.raises(InvalidValueError, match="first"):
        evaluate_probe(case1, 5.0, None, first="proof")
