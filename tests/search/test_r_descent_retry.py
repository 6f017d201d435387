"""The probe's R-descent retry: its direct guess at a raised R, and when it is tried.

A stand-in TPBVP (no dynamics) that converges only by the R descent shows the wiring:
direct bracketing's way down (``single``) retries a failed direct guess with it and with
nothing else; a probe above the direct maximum (``single`` without it) does not.  The
guess itself is the min-cost NLP of the task with R raised, solved on Case 1.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import pytest

import maxload
from maxload.direct import solve_min_cost_guess
from maxload.indirect.continuation import R_DESCENT_START
from maxload.search import probe as probe_module
from maxload.search.outcomes import FEASIBLE, NOT_CONVERGED
from maxload.search.probe import (
    R_DESCENT,
    RETRY_STRATEGIES,
    descent_guess,
    evaluate_probe,
    min_cost_applies,
)
from maxload.task import with_base_constraint
from support.fakes import fake_result


@pytest.fixture
def solves(monkeypatch) -> list[tuple[str, float]]:
    """Each stand-in TPBVP solve: its strategy and r_factor; only the R descent converges."""
    made: list[tuple[str, float]] = []

    def solve_tpbvp(task, payload, guess=None, *, strategy="warm start", r_factor=1.0, **kw):
        made.append((strategy, r_factor))
        return fake_result(strategy == R_DESCENT, payload)

    def check_solution(task, payload, sol, final_time):
        return (FEASIBLE, "ok", None, None) if sol.success else (NOT_CONVERGED, "no", None, None)

    monkeypatch.setattr(probe_module, "solve_tpbvp", solve_tpbvp)
    monkeypatch.setattr(probe_module, "check_solution", check_solution)
    monkeypatch.setattr(probe_module, "direct_guess", lambda task, mp, d: SimpleNamespace(nodes=5))
    monkeypatch.setattr(probe_module, "descent_guess", lambda task, mp, d: SimpleNamespace(nodes=7))
    monkeypatch.setattr(probe_module, "min_cost_applies", lambda task: True)
    return made


def _probe(retries, single=True):
    return evaluate_probe(
        SimpleNamespace(),
        9.5,
        None,
        retries=retries,
        direct=SimpleNamespace(),
        first="direct guess",
        single=single,
        prove=False,
    )[0]


def test_the_way_down_retries_a_failed_direct_guess_with_the_r_descent(solves) -> None:
    assert RETRY_STRATEGIES[-1] == R_DESCENT
    probe = _probe(("fine mesh", R_DESCENT))
    assert probe.outcome == FEASIBLE
    # the way down's direct guess is one solve_bvp run from it (no R-continuation)
    assert solves == [("warm start", 1.0), (R_DESCENT, R_DESCENT_START)]
    assert [a["strategy"] for a in probe.attempts] == ["direct guess", R_DESCENT]
    assert probe.attempts[1]["guess_nodes"] == 7  # the raised-R NLP's mesh


def test_without_the_r_descent_among_its_retries_a_single_probe_stops(solves) -> None:
    probe = _probe(("fine mesh",))
    assert probe.outcome == NOT_CONVERGED and solves == [("warm start", 1.0)]


def test_a_robust_probe_tries_the_r_descent_last(solves) -> None:
    probe = _probe(("fine mesh", R_DESCENT), single=False)
    assert probe.outcome == FEASIBLE
    assert solves == [("direct guess", 1.0), ("fine mesh", 1.0), (R_DESCENT, R_DESCENT_START)]


def test_descent_guess_is_the_raised_r_min_cost_nlp() -> None:
    task = maxload.load_task("wheeled-2link")
    direct = SimpleNamespace(guess_start=None)
    g = descent_guess(task, 10.0, direct)
    ref = solve_min_cost_guess(dataclasses.replace(task, R=task.R * R_DESCENT_START), 10.0)
    assert g is not None and g.success
    assert abs(g.cost - ref.cost) <= 1e-9 * ref.cost  # the same NLP
    assert g.cost > solve_min_cost_guess(task, 10.0).cost  # R raised: every torque costs more
    assert descent_guess(task, 10.0, None) is None  # no direct method


def test_descent_guess_needs_the_nlp_and_the_tpbvp_to_be_one_problem() -> None:
    # the paper's post-check of the base drive: the NLP bounds it and the TPBVP does not
    task = with_base_constraint(maxload.load_task("puma-track"), "post-check")
    assert task.base_actuators is not None
    assert not min_cost_applies(task)
    assert descent_guess(task, 5.0, SimpleNamespace(guess_start=None)) is None
    assert min_cost_applies(maxload.load_task("puma-track"))  # the bound inside the PMP
