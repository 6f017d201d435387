"""The search's direct guesses start from the best of k local optima of the direct NLP.

By default k is a multistart (:data:`BASE_DRIVE_STARTS`) when the task bounds its base
drive inside the PMP, one start otherwise (:func:`default_direct_starts`).

With ``direct_starts`` = k > 1 the min-cost direct NLP a probe's ``"direct guess"`` is
built from starts from the motion of the best local optimum (its basin is the one the
direct limit claims); with k = 1 it starts from its quintic, as before.  Fake solvers
here; the search on puma-track itself (tens of seconds) runs with MAXLOAD_SLOW_TESTS=1.
"""

from __future__ import annotations

import os
from types import SimpleNamespace

import pytest

import maxload
import maxload.direct as direct_method
from maxload.errors import InvalidValueError
from maxload.search.direct_start import BASE_DRIVE_STARTS, default_direct_starts
from maxload.search.probe import MIN_COST_SOLVER, direct_guess
from maxload.search.proofs import DirectLimit
from maxload.task import with_base_constraint

SLOW = os.environ.get("MAXLOAD_SLOW_TESTS") != "1"


@pytest.fixture(scope="module")
def case2() -> maxload.Task:
    return maxload.load_task("puma-track")  # base drive bounded inside the PMP (default)


def _limit(task: maxload.Task, starts: int, best: object) -> DirectLimit:
    """A DirectLimit whose cold solve is done and whose best optimum is ``best``."""
    d = DirectLimit(task, starts=starts)
    d._cold_done = True
    d.result = best
    return d


@pytest.fixture
def min_cost(monkeypatch):
    """A fake min-cost NLP that records the warm start it was given."""
    calls: list[tuple[float, object]] = []

    def fake(task, payload, *args, warm_start=None, **kwargs):
        calls.append((payload, warm_start))
        return SimpleNamespace(success=True, payload=payload)

    monkeypatch.setattr(direct_method, MIN_COST_SOLVER, fake)
    return calls


def test_the_min_cost_guess_starts_from_the_best_of_k_optima(case2, min_cost) -> None:
    best = SimpleNamespace(payload=19.7, success=True, label="via 20")
    d = _limit(case2, 32, best)
    assert d.guess_start is best
    g = direct_guess(case2, 19.625, d)
    assert g is not None and g.payload == 19.625
    assert min_cost == [(19.625, best)]


def test_with_one_start_the_min_cost_guess_starts_from_its_quintic(case2, min_cost) -> None:
    d = _limit(case2, 1, SimpleNamespace(payload=18.76, success=True))
    assert d.guess_start is None
    direct_guess(case2, 18.625, d)
    assert min_cost == [(18.625, None)]


def test_the_default_k_is_a_multistart_only_with_the_base_drive_inside_the_pmp(case2) -> None:
    assert BASE_DRIVE_STARTS > 1
    assert default_direct_starts(case2) == BASE_DRIVE_STARTS
    assert default_direct_starts(with_base_constraint(case2, "post-check")) == 1
    assert default_direct_starts(maxload.load_task("wheeled-2link")) == 1  # no base drive


def test_the_search_resolves_and_checks_its_k(monkeypatch) -> None:
    """max_payload builds its DirectLimit with the default k, or the caller's; k ≥ 1."""
    import maxload.search.payload as payload_module

    seen: list[int] = []

    class Stop(Exception):
        pass

    def limit(task, starts=1, **kwargs):
        seen.append(starts)
        raise Stop

    monkeypatch.setattr(payload_module, "DirectLimit", limit)
    task = maxload.load_task("puma-track")
    for k in (None, 3):
        with pytest.raises(Stop):
            payload_module.max_payload(task, direct_starts=k)
    with pytest.raises(Stop):
        payload_module.max_payload(with_base_constraint(task, "post-check"))
    assert seen == [BASE_DRIVE_STARTS, 3, 1]
    with pytest.raises(InvalidValueError, match="direct_starts"):
        payload_module.max_payload(task, direct_starts=0)


@pytest.mark.skipif(SLOW, reason="a multistarted search on puma-track: set MAXLOAD_SLOW_TESTS=1")
def test_the_search_reaches_the_basin_of_the_best_optimum(case2) -> None:
    """k = 32: the first probe, just below the best optimum, is feasible from its direct guess."""
    res = maxload.max_payload(case2)  # the default k with the base drive inside the PMP
    k1 = maxload.max_payload_direct(case2).payload
    assert res.direct_starts >= BASE_DRIVE_STARTS and res.direct_payload > k1 + 0.5  # another basin
    first = res.history[0]
    assert first.feasible and first.attempts[0]["strategy"] == "direct guess"
    assert first.value > k1  # above anything the straight line's basin carries
    assert res.payload >= 0.98 * res.direct_payload
    # the TPBVP knows no joint speed limits, the NLP keeps them: when the answer leaves
    # one, the two methods answer different problems and the search says so
    assert res.certified or res.gap_cause == "joint limits"
    assert maxload.verify(res.solution, case2).passed


# ------------------------------------------------------------------ the retry budget
def test_the_retry_budget_follows_the_slowest_feasible_probe() -> None:
    from maxload.search.probe import RETRY_BUDGET_FACTOR, RETRY_BUDGET_MIN, retry_budget

    assert retry_budget([]) is None  # nothing converged yet: every retry runs
    assert retry_budget([1.0, 2.0]) == RETRY_BUDGET_MIN  # never below one solve_bvp limit
    assert retry_budget([5.0, 7.8, 4.9]) == pytest.approx(RETRY_BUDGET_FACTOR * 7.8)


def test_a_probe_over_its_budget_starts_no_further_retry(monkeypatch) -> None:
    """The retries run while the probe is within its budget, then stop: not converged."""
    from maxload.search import probe as probe_module
    from maxload.search.outcomes import NOT_CONVERGED

    clock = [0.0]
    calls: list[str] = []

    def single(task, payload, guess=None, *, final_time=None, continuation=True, strategy=""):
        calls.append(strategy)
        clock[0] += 30.0  # every solve takes 30 s
        return SimpleNamespace(
            success=False, payload=payload, message="fake", final_error=0.0, cost=1.0,
            nodes=10, iterations=1, attempts=[{}],
        )  # fmt: skip

    monkeypatch.setattr(probe_module, "solve_tpbvp", single)
    monkeypatch.setattr(probe_module, "infeasibility_proof", lambda *a, **k: "")
    monkeypatch.setattr(probe_module.time, "perf_counter", lambda: clock[0])
    task = SimpleNamespace(base_actuators=None, solver=SimpleNamespace(base_constraint="pmp"))
    retries = ("smoothed saturation", "fine mesh", "R continuation")
    guess = SimpleNamespace(success=True, payload=0.9, final_time=1.0)
    p, _sol, _ver = probe_module.evaluate_probe(task, 1.0, guess, retries=retries, budget=50.0)
    # 30 s (warm start) ≤ 50 s: one retry; 60 s > 50 s: no more
    assert calls == ["warm start", "smoothed saturation"]
    assert p.outcome == NOT_CONVERGED and "budget 50" in p.message
    clock[0] = 0.0
    calls.clear()
    p, _sol, _ver = probe_module.evaluate_probe(task, 1.0, guess, retries=retries)
    assert calls == ["warm start", *retries]  # no budget: every retry


def test_the_search_gives_each_probe_the_budget_of_its_feasible_probes(monkeypatch) -> None:
    import maxload.search.payload as payload_module
    from maxload.search.bracket import Fig1Bracket
    from maxload.search.outcomes import FEASIBLE, Probe
    from maxload.search.probe import RETRY_BUDGET_FACTOR

    budgets: list[float | None] = []

    def fake(task, mp, guess, *, budget=None, **kwargs):
        budgets.append(budget)
        p = Probe(value=mp, feasible=True, outcome=FEASIBLE, final_error=0.0, nodes=1,
                  iterations=1, time=12.0 if mp == 3.0 else 7.0)  # fmt: skip
        return p, SimpleNamespace(success=True, payload=mp), None

    monkeypatch.setattr(payload_module, "evaluate_probe", fake)
    bracket = Fig1Bracket(2.0, 1.0, 0.1)
    prober = payload_module._Prober(None, bracket, None, ("fine mesh",), True, None)
    for mp in (2.0, 3.0, 3.5):
        prober.at(mp)
    assert budgets == [None, RETRY_BUDGET_FACTOR * 7.0, RETRY_BUDGET_FACTOR * 12.0]
