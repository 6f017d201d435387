"""The probe's multi-arc retry: when it is tried, and what it rescues.

With fake solvers (no dynamics): the ``"multi-arc"`` retry comes only after a failed
single-arc warm start, from the best solution (the warm start), never in the plain
Fig. 1 test (no retries), never without a warm start, and never under the base-drive
bound inside the PMP.  On ``wheeled-2link`` (direct limit 23.9 kg): warm-started
from the converged solution at 23.85 kg, the single-arc TPBVP at 23.9 kg diverges
(status 6) and the multi-arc TPBVP converges, and the probe passes ``verify``; the
single-arc warm start from that multi-arc solution converges, and a checkpoint of its
mesh rebuilds a solution that passes again.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import maxload
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import solve_tpbvp
from maxload.results.checkpoint import read_best_mesh, write_best_mesh
from maxload.search import probe as probe_module
from maxload.search.outcomes import FEASIBLE, NOT_CONVERGED, VERIFICATION_FAILED
from maxload.search.probe import (
    MULTI_ARC,
    PAYLOAD_STEPS,
    RETRY_STRATEGIES,
    check_solution,
    evaluate_probe,
)
from maxload.search.resume import solution_from_mesh
from support.fakes import fake_result

#: The retries without the payload steps that come before the multi-arc one
#: (tests/search/test_payload_steps.py): the multi-arc retry's place among the rest.
RETRIES = tuple(r for r in RETRY_STRATEGIES if r != PAYLOAD_STEPS)


@pytest.fixture
def fake(monkeypatch):
    """Fake single- and multi-arc solvers; ``calls`` lists (solver, strategy)."""
    state = SimpleNamespace(calls=[], single_ok=set(), multi_ok=True, unverified=set())

    def single(task, payload, guess=None, *, final_time=None, continuation=True, strategy=""):
        state.calls.append(("single", strategy))
        r = fake_result(strategy in state.single_ok | state.unverified, payload)
        r.unverified = strategy in state.unverified
        return r

    def multi(task, payload, guess, **kwargs):
        state.calls.append(("multi", guess))
        return fake_result(state.multi_ok, payload)

    def check(task, payload, sol, final_time):
        if getattr(sol, "unverified", False):
            return VERIFICATION_FAILED, "fake", None, None
        return (FEASIBLE if sol.success else NOT_CONVERGED), "fake", None, None

    monkeypatch.setattr(probe_module, "solve_tpbvp", single)
    monkeypatch.setattr(probe_module, "solve_multiarc", multi)
    monkeypatch.setattr(probe_module, "check_solution", check)
    monkeypatch.setattr(probe_module, "infeasibility_proof", lambda *a, **k: "")
    monkeypatch.setattr(probe_module, "direct_guess", lambda *a: fake_result(True))
    return state


def _task(base_constraint: str = "post-check", base: bool = False):
    return SimpleNamespace(
        base_actuators=object() if base else None,
        solver=SimpleNamespace(base_constraint=base_constraint),
    )


def test_multi_arc_comes_right_after_a_failed_warm_start_from_the_best(fake) -> None:
    best = fake_result(True, 0.9)
    p, _sol, _ver = evaluate_probe(_task(), 1.0, best, retries=RETRIES)
    assert RETRY_STRATEGIES[:2] == (PAYLOAD_STEPS, MULTI_ARC)
    assert p.feasible
    assert [a["strategy"] for a in p.attempts] == ["warm start", MULTI_ARC]
    assert fake.calls == [("single", "warm start"), ("multi", best)]
    assert set(p.attempts[1]) >= {"strategy", "status", "nodes", "time"}


def test_no_multi_arc_when_the_warm_start_succeeds(fake) -> None:
    fake.single_ok = {"warm start"}
    p, _sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.9), retries=RETRIES)
    assert p.feasible and fake.calls == [("single", "warm start")]


def test_no_multi_arc_in_the_plain_rule(fake) -> None:
    p, _sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.9), retries=())
    assert not p.feasible and fake.calls == [("single", "warm start")]


def test_a_failed_multi_arc_goes_on_to_the_single_arc_retries(fake) -> None:
    fake.multi_ok = False
    fake.single_ok = {"smoothed saturation"}
    p, _sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.9), retries=RETRIES)
    assert p.feasible
    assert [a["strategy"] for a in p.attempts] == ["warm start", MULTI_ARC, "smoothed saturation"]


def test_an_unverified_multi_arc_solution_is_refined_next(fake, monkeypatch) -> None:
    fake.multi_ok = True
    fake.single_ok = {"fine mesh"}
    real_multi = probe_module.solve_multiarc

    def unverified(*args, **kwargs):
        r = real_multi(*args, **kwargs)
        r.unverified = True
        return r

    monkeypatch.setattr(probe_module, "solve_multiarc", unverified)
    p, _sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.9), retries=RETRIES)
    assert p.feasible
    assert [a["strategy"] for a in p.attempts] == ["warm start", MULTI_ARC, "fine mesh"]


@pytest.mark.parametrize(
    ("task", "guess", "final_time"),
    [
        (_task("pmp", base=True), fake_result(True, 0.9), None),  # base bound inside the PMP
        (_task(), None, None),  # cold start: no best solution
        (_task(), fake_result(True, 0.9), 2.0),  # another t_f (minimum-time search)
    ],
)
def test_no_multi_arc_where_it_does_not_apply(fake, task, guess, final_time) -> None:
    evaluate_probe(task, 1.0, guess, final_time, retries=(MULTI_ARC, "fine mesh"))
    assert all(solver == "single" for solver, _ in fake.calls)
    assert ("single", "fine mesh") in fake.calls


def test_the_plain_search_passes_no_retries(monkeypatch) -> None:
    # max_payload(robust=False) is ``--plain``: its prober gets no retry strategies
    seen = {}

    class Stop(Exception):
        pass

    def prober(task, bracket, direct, strategies, robust, history, best_mesh=None):
        seen["strategies"] = strategies
        raise Stop

    from maxload.search import payload as payload_module

    monkeypatch.setattr(payload_module, "_Prober", prober)
    monkeypatch.setattr(payload_module, "static_shortfalls", lambda task, mp: [])
    with pytest.raises(Stop):
        payload_module.max_payload(maxload.load_task("single-link"), robust=False, certify=False)
    assert seen["strategies"] == ()


@pytest.mark.parametrize("unverified", [False, True])
def test_a_scout_refines_a_verification_failure_and_retries_nothing_else(fake, unverified) -> None:
    # direct bracketing's way down: one direct-guess solve; only a converged solution
    # that failed verification is refined on a finer mesh
    fake.unverified = {"warm start"} if unverified else set()
    direct = SimpleNamespace()
    p, _sol, _ver = evaluate_probe(
        _task(),
        1.0,
        fake_result(True, 0.9),
        retries=("fine mesh",),
        direct=direct,
        first="direct guess",
        single=True,
    )
    assert fake.calls[0] == ("single", "warm start")  # the single solve of the direct guess
    assert fake.calls[1:] == ([("single", "fine mesh")] if unverified else [])
    assert p.attempts[0]["strategy"] == "direct guess"


def test_unknown_retry_is_refused() -> None:
    with pytest.raises(InvalidValueError, match="retries"):
        evaluate_probe(_task(), 1.0, None, retries=("multi arc",))


def test_multi_arc_rescues_wheeled_2link_at_its_direct_limit(tmp_path) -> None:
    task = maxload.load_task("wheeled-2link")
    best = solve_tpbvp(task, 23.85)
    assert best.success
    single = solve_tpbvp(task, 23.9, guess=best, continuation=False)
    assert not single.success  # the premise: the single-arc warm start fails here
    p, sol, ver = evaluate_probe(task, 23.9, best, retries=RETRIES)
    assert p.feasible, p.message
    assert [a["strategy"] for a in p.attempts][:2] == ["warm start", MULTI_ARC]
    assert p.attempts[1]["status"] == FEASIBLE
    assert ver.passed and maxload.verify(sol, task).passed
    # the next probe warm-starts from the multi-arc solution (its mesh and PPoly)
    again = solve_tpbvp(task, 23.9, guess=sol, continuation=False)
    assert again.success
    # and a checkpoint's best mesh of it rebuilds a solution that passes again
    write_best_mesh(tmp_path, sol)
    rebuilt = solution_from_mesh(task, read_best_mesh(tmp_path))
    assert check_solution(task, 23.9, rebuilt, None)[0] == FEASIBLE
