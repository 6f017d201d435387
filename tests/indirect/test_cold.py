"""The cold-start ladder (maxload.indirect.cold): order, records, and each rung converging.

Tolerances: each rung, alone, on Case 1 at 10 kg converges to the extremal the plain cold
start finds, its J within 1e-4 relative (solve_bvp's tolerance 1e-3 on the collocation
residual; measured below 1e-5).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import maxload
from maxload.indirect import cold
from maxload.indirect.bvp import initial_guess, solve_problem, solve_tpbvp
from maxload.indirect.mesh import SOLVE_TIME_LIMIT, _run
from maxload.indirect.pmp import build_problem
from maxload.indirect.status import TPBVPStatus

PAYLOAD = 10.0
#: J of a rung's solution against the plain cold start's [1].
COST_RTOL = 1e-4

#: The ladder in the order of the mechanics test below (staged tolerances first).
STAGED_FIRST = (
    "staged tolerance",
    "min-cost direct",
    "gravity homotopy",
    "payload homotopy",
    "smoothed saturation",
    "R descent",
)


@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def reference(case1) -> maxload.TPBVPResult:
    sol = solve_tpbvp(case1, PAYLOAD)
    assert sol.success and len(sol.attempts) == 1  # the first attempt, as before the ladder
    return sol


def _fake_solve(log: list, succeed: set):
    class Res:  # a "solution" equal to the guess it was given, shaped like solve_bvp's
        def __init__(self, t, y):
            self.x, self.y, self.sol = np.asarray(t), np.asarray(y), None

    def solve(prob, t, y, name, stage, tol=None):
        log.append((name, stage, tol))
        return Res(t, y), (name, stage) in succeed

    return solve


def test_rungs_in_order_until_one_converges(case1) -> None:
    problem = build_problem(case1, PAYLOAD)
    calls: list = []
    solve = _fake_solve(
        calls,
        {("payload homotopy", f"{PAYLOAD:.6g} kg")}
        | {("payload homotopy", f"{f * PAYLOAD:.6g} kg") for f in cold.PAYLOAD_STEPS}
        | {("gravity homotopy", "x 0")},
    )
    attempts: list = []
    saved = dict(cold.COLD_GUESS_PROVIDERS)
    cold.COLD_GUESS_PROVIDERS["min-cost direct"] = lambda *a: (None, {"status": 2})
    try:
        _res, ok = cold.cold_ladder(
            case1,
            problem,
            PAYLOAD,
            initial_guess(problem),
            solve,
            1e-3,
            attempts,
            smoothed=lambda t, y: pytest.fail("the smoothed rung comes after a success"),
            rungs=STAGED_FIRST,
        )
    finally:
        cold.COLD_GUESS_PROVIDERS.clear()
        cold.COLD_GUESS_PROVIDERS.update(saved)
    assert ok
    names = [c[0] for c in calls]
    assert names[:1] == ["staged tolerance"] and calls[0][2] == cold.STAGED_TOLERANCES[0]
    # staged fails at its first tolerance; the NLP failed (recorded, no solve); gravity
    # converges at 0 and fails at the next step; the payload homotopy climbs to the end
    assert [a["strategy"] for a in attempts] == ["min-cost direct"]
    assert names[1:3] == ["gravity homotopy", "gravity homotopy"]
    assert names[3:] == ["payload homotopy"] * len(cold.PAYLOAD_STEPS)


def test_the_min_cost_guess_is_the_first_rung() -> None:
    assert cold.RUNGS[0] == "min-cost direct"
    assert set(cold.RUNGS) == set(STAGED_FIRST)


def test_every_rung_alone_reaches_the_same_extremal(case1, reference) -> None:
    problem = build_problem(case1, PAYLOAD)

    def solve(prob, t, y, name, stage, tol=None, factor=1.0, nodes=None):
        res = _run(prob, t, y, tol or 1e-3, nodes or 1000, True, SOLVE_TIME_LIMIT)
        return res, res.status == TPBVPStatus.CONVERGED

    for rung in cold.RUNGS:

        def smoothed(t, y):
            res, _ = solve_problem(problem, (t, y), strategy="smoothed saturation")
            return res, res.status == TPBVPStatus.CONVERGED

        res, ok = cold.cold_ladder(
            case1,
            problem,
            PAYLOAD,
            initial_guess(problem),
            solve,
            1e-3,
            [],
            smoothed,
            rungs=(rung,),
        )
        assert ok, rung
        sol = maxload.indirect.bvp.package_result(case1, problem, res, [], PAYLOAD, 0.0)
        assert abs(sol.cost - reference.cost) <= COST_RTOL * reference.cost, rung


def test_a_failed_cold_start_records_the_ladder(case1) -> None:
    """A first attempt that fails (a mesh too small for it) climbs the ladder, recorded."""
    problem = build_problem(case1, PAYLOAD)
    ladder = functools.partial(
        cold.cold_ladder, case1, problem, PAYLOAD, rungs=("min-cost direct",)
    )
    _res, attempts = solve_problem(problem, None, max_nodes=30, ladder=ladder)
    assert attempts[0]["stage"] == "cold start" and not attempts[0]["success"]
    assert attempts[1]["strategy"] == "min-cost direct" and attempts[1]["stage"] == "direct NLP"
    assert {"status", "success", "nodes", "time"} <= set(attempts[1])
    assert all("tol" in a for a in attempts if a["stage"] != "direct NLP")


def test_the_r_descent_rung_is_recorded_stage_by_stage(case1, monkeypatch) -> None:
    """The last rung: the raised-R NLP, then each stage of R on the way down, recorded."""
    monkeypatch.setattr(cold, "R_DESCENT_START", 2.0)  # four stages instead of ten
    problem = build_problem(case1, PAYLOAD)
    ladder = functools.partial(cold.cold_ladder, case1, problem, PAYLOAD, rungs=("R descent",))
    res, attempts = solve_problem(problem, None, max_nodes=30, ladder=ladder)
    assert cold.RUNGS[-1] == "R descent"
    assert attempts[1]["strategy"] == "R descent" and attempts[1]["stage"] == "direct NLP"
    assert attempts[1]["success"]
    stages = attempts[2:]
    assert all(a["strategy"] == "R descent" for a in stages)
    factors = [a["R_factor"] for a in stages]
    assert factors[0] == 2.0 and factors[-1] == 1.0 and len(factors) > 2
    assert stages[-1]["success"] and res.status == TPBVPStatus.CONVERGED
    assert stages[-1]["nodes"] > 30  # a stage may build more than the first attempt's mesh


def test_the_r_descent_rung_skips_its_nlp_after_the_first_rung_s_failed(case1) -> None:
    """Raising R changes the cost, not the constraints: no second NLP after a failed one."""
    problem = build_problem(case1, PAYLOAD)
    asked: list = []

    def provider(task, payload, final_time):
        asked.append(float(task.R[0, 0]))
        return None, {"status": 2, "success": False}

    def climb(rungs):
        solve, none = _fake_solve([], set()), (lambda t, y: (None, False))
        quintic = initial_guess(problem)
        return cold.cold_ladder(case1, problem, PAYLOAD, quintic, solve, 1e-3, [], none, rungs)

    saved = dict(cold.COLD_GUESS_PROVIDERS)
    cold.COLD_GUESS_PROVIDERS["min-cost direct"] = provider
    try:
        _res, ok = climb(("min-cost direct", "R descent"))
        assert not ok and asked == [float(case1.R[0, 0])]  # the task's R only
        asked.clear()
        climb(("R descent",))  # alone, the rung solves its own NLP at 10 R
        assert asked == [pytest.approx(cold.R_DESCENT_START * float(case1.R[0, 0]))]
    finally:
        cold.COLD_GUESS_PROVIDERS.clear()
        cold.COLD_GUESS_PROVIDERS.update(saved)
