"""Maximum-payload and minimum-time searches, against closed forms and the paper's cases.

The paper's figures (20.2 kg for Case 1, 12.6 kg and 14 kg for Case 2) are
references for REPRODUCTION.md, not targets: these tests assert what our own
numbers must satisfy (feasible at the reported payload, infeasible 2e above,
verification passed), not that they equal the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import maxload
from maxload.indirect.bvp import solve_tpbvp
from maxload.search.payload import evaluate_probe, max_payload, min_time
from maxload.task import with_base_constraint
from maxload.verification import verify

# single link: uniform rod m = 1 kg, L = 1 m, I_joint = 1/3 kg m^2, |u| <= 10 N m, quarter turn
I_LINK = 1.0 / 3.0
U_MAX = 10.0
DTHETA = math.pi / 2
LENGTH = 1.0


@pytest.fixture(scope="module")
def single():
    return maxload.load_task("single-link")


def test_single_link_max_payload_matches_closed_form(single) -> None:
    tf = single.final_time
    closed = (U_MAX * tf**2 / (4 * DTHETA) - I_LINK) / LENGTH**2
    res = max_payload(single, certify=False)
    assert res.success
    assert res.payload == pytest.approx(closed, rel=0.01)
    # a bang-bang optimum is the limit: the found payload cannot exceed it (beyond tolerance)
    assert res.payload <= closed * (1 + 1e-3)
    assert res.verification.passed


def test_single_link_min_time_matches_bang_bang(single) -> None:
    payload = 1.0
    closed = 2.0 * math.sqrt((I_LINK + payload * LENGTH**2) * DTHETA / U_MAX)
    res = min_time(single, payload)
    assert res.success
    assert res.final_time == pytest.approx(closed, rel=0.01)
    assert res.final_time >= closed * (1 - 1e-3)  # nothing beats bang-bang
    lo, hi = res.bracket[1], res.bracket[0]
    assert lo < hi and hi - lo <= 2 * single.search.time_accuracy + 1e-12


@pytest.fixture(scope="module")
def case1():
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def case1_result(case1):
    return max_payload(case1, certify=False)


def test_case1_maximum_is_feasible_and_2e_above_is_not(case1, case1_result) -> None:
    res = case1_result
    e = case1.search.accuracy
    assert res.success and res.status == 0
    assert res.payload > case1.search.payload_min
    lo, hi = res.bracket
    assert lo == res.payload and 0 < hi - lo < 2 * e + 1e-12
    assert res.solution.success and res.verification.passed
    # every feasible probe passed verification; the reported one is among them
    feasible = [p for p in res.history if p.feasible]
    assert all(p.verification["passed"] for p in feasible)
    assert max(p.value for p in feasible) == res.payload
    # the maximum + 2e, warm-started from the maximum's solution, is infeasible
    probe, _, _ = evaluate_probe(case1, res.payload + 2 * e, res.solution)
    assert not probe.feasible


def test_case1_history_follows_fig1(case1, case1_result) -> None:
    values = [p.value for p in case1_result.history]
    assert values[0] == case1.search.payload_min
    assert values[1] == case1.search.payload_min + case1.search.step
    assert all(p.time > 0 for p in case1_result.history)


@pytest.mark.parametrize("name", ["puma-track", "puma-track-w005"])
def test_case2_end_to_end_limited_by_the_base_drive(name) -> None:
    # the paper's rule: the base drive is checked after solving, not bounded in the PMP
    task = with_base_constraint(maxload.load_task(name), "post-check")
    res = max_payload(task, certify=False)
    assert res.success and res.verification.passed
    # above the bracket the base drive is what runs out (the paper's Fig. 12(d) reading)
    above = [p for p in res.history if not p.feasible and p.value == res.bracket[1]]
    assert above and above[-1].outcome == "base drive over its bound"
    assert res.solution.base_force.shape == (1, res.solution.nodes)
    assert max(p.base_bound_ratio for p in res.history if p.feasible) <= 1 + 1e-6


def test_case2_gravity_is_infeasible_naming_joints_2_and_3() -> None:
    task = maxload.load_task("puma-track-gravity")
    res = max_payload(task, certify=False)
    assert not res.success and res.status == 1
    assert np.isnan(res.payload)
    assert "joint2" in res.message and "joint3" in res.message
    by_joint = {(s["joint"], s["configuration"], s["payload"]): s for s in res.diagnosis.shortfalls}
    j2 = by_joint[("joint2", "initial", 0.0)]
    j3 = by_joint[("joint3", "final", 0.0)]
    assert j2["needed"] == pytest.approx(49.05, rel=1e-3) and j2["available"] == 30.0
    assert j3["needed"] == pytest.approx(10.04, rel=1e-3) and j3["available"] == 6.67


def test_infeasible_min_payload_gets_a_dynamic_diagnosis(case1) -> None:
    """Case 1 at an absurd payload: no static shortfall (horizontal), but motors run out."""
    res = max_payload(case1, payload_min=60.0, payload_max=80.0, certify=False)
    assert not res.success
    assert res.diagnosis.feasible_static
    assert any(s["source"].startswith("dynamic") for s in res.diagnosis.shortfalls)
    s = res.diagnosis.shortfalls[0]
    assert abs(s["needed"]) > abs(s["available"])


def test_history_replay_resumes_without_solving(single) -> None:
    full = max_payload(single, certify=False)
    k = 4
    calls = []
    resumed = max_payload(
        single, history=full.history[:k], callback=lambda p, b: calls.append(p), certify=False
    )
    assert resumed.payload == pytest.approx(full.payload)
    assert [p.value for p in resumed.history] == [p.value for p in full.history]
    assert len(calls) == len(full.history)


def test_min_time_solution_verifies(single) -> None:
    res = min_time(single, 0.5, final_time_max=1.2, accuracy=0.01)
    assert res.success
    t_task = single.with_final_time(res.final_time)
    assert verify(res.solution, t_task).passed
    sol = solve_tpbvp(single, 0.5, final_time=res.final_time * 0.9)
    # 10 % below the minimum time is not feasible
    assert not sol.success or not verify(sol, single.with_final_time(res.final_time * 0.9)).passed


#: Motor strength of the far-limit test: the single link's bound times this [1].
STRONG = 50.0
#: Most probes the growing jump may take to the strong link's limit (the printed rule, whose
#: jump stays at the first one until the first failure, needs one per 0.5 kg: about 160).
STRONG_PROBES = 30


def test_growing_jump_reaches_a_far_limit_in_few_probes(single) -> None:
    doc = {**single.document, "name": "single-link-strong"}
    doc["actuators"] = {"bound": [STRONG * U_MAX]}
    strong = maxload.task.task_from_dict(doc)
    closed = (STRONG * U_MAX * strong.final_time**2 / (4 * DTHETA) - I_LINK) / LENGTH**2
    res = max_payload(strong, certify=False)
    assert res.success and res.verification.passed
    assert res.payload == pytest.approx(closed, rel=0.01)
    assert len(res.history) <= STRONG_PROBES
    fig1_probes = (closed - strong.search.payload_min) / strong.search.step
    assert len(res.history) < fig1_probes / 4


#: Payload of the min-time labels test [kg]: the printed rule's bracket called 0.8125 s
#: infeasible there, although the TPBVP at 0.8125 s converges and verifies.
LABEL_PAYLOAD = 0.7
#: The final time of that test [s].
LABEL_TIME = 0.8125


def test_min_time_retries_and_proves_before_a_time_counts_as_infeasible(single) -> None:
    sol = solve_tpbvp(single, LABEL_PAYLOAD, final_time=LABEL_TIME)
    assert sol.success and verify(sol, single.with_final_time(LABEL_TIME)).passed
    res = min_time(single, LABEL_PAYLOAD)
    assert res.success and res.final_time <= LABEL_TIME
    closed = 2.0 * math.sqrt((I_LINK + LABEL_PAYLOAD * LENGTH**2) * DTHETA / U_MAX)
    assert res.final_time >= closed * (1 - 1e-3)  # nothing beats bang-bang
    best, failed = res.bracket
    assert best - failed <= single.search.time_accuracy + 1e-12
    for p in res.history:
        if str(p.outcome) == "infeasible":
            assert p.proof and p.value < closed  # a proof, and truly infeasible
    assert not any(p.value >= LABEL_TIME and not p.feasible for p in res.history)
