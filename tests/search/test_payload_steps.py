"""The probe's payload-steps retry: a homotopy in m_p from the best solution.

With a fake solver whose warm start converges only within a reach of the guess's
payload (no dynamics): the steps halve after a failure, go on from every converged
step, stop at a quarter of the way, and are tried only from a converged solution
below at the task's t_f, and not after a verification failure.  On Case 1 the
answer reached in steps is the TPBVP's solution at that payload (the same cost as
a direct warm start from the same guess, when that converges too).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import maxload
from maxload.indirect.bvp import solve_tpbvp
from maxload.search import probe as probe_module
from maxload.search.outcomes import FEASIBLE, NOT_CONVERGED, VERIFICATION_FAILED
from maxload.search.probe import (
    MULTI_ARC,
    PAYLOAD_STEPS,
    RETRY_STRATEGIES,
    evaluate_probe,
    payload_steps,
    payload_steps_apply,
)
from support.fakes import fake_result


@pytest.fixture
def reach(monkeypatch):
    """A warm start converges when the payload is within ``state.reach`` of its guess's."""
    state = SimpleNamespace(reach=0.3, calls=[], unverified=False)

    def single(task, payload, guess=None, *, final_time=None, continuation=True, strategy=""):
        state.calls.append(round(float(payload), 6))
        ok = guess is not None and abs(payload - guess.payload) <= state.reach + 1e-12
        return fake_result(ok, payload)

    def check(task, payload, sol, final_time):
        if sol.success and state.unverified:
            return VERIFICATION_FAILED, "fake", None, None
        return (FEASIBLE if sol.success else NOT_CONVERGED), "fake", None, None

    monkeypatch.setattr(probe_module, "solve_tpbvp", single)
    monkeypatch.setattr(probe_module, "solve_multiarc", lambda *a, **k: fake_result(False, a[1]))
    monkeypatch.setattr(probe_module, "check_solution", check)
    monkeypatch.setattr(probe_module, "infeasibility_proof", lambda *a, **k: "")
    return state


def _task():
    return SimpleNamespace(base_actuators=None, solver=SimpleNamespace(base_constraint="pmp"))


def test_the_payload_steps_come_first_among_the_retries():
    assert RETRY_STRATEGIES[0] == PAYLOAD_STEPS and MULTI_ARC in RETRY_STRATEGIES


def test_a_failed_step_is_halved_and_the_walk_goes_on_from_each_converged_step(reach):
    sol, tried = payload_steps(_task(), 1.0, fake_result(True, 0.0))
    assert sol.success and sol.payload == 1.0
    # 0.5 is out of reach (0.3), its half 0.25 is not, then steps of 0.25 to the end
    assert tried == [0.5, 0.25, 0.5, 0.75, 1.0]


def test_the_walk_stops_at_a_quarter_of_the_way(reach):
    reach.reach = 0.1
    sol, tried = payload_steps(_task(), 1.0, fake_result(True, 0.0))
    assert not sol.success and tried == [0.5, 0.25]


def test_a_probe_rescued_by_the_steps_records_them(reach):
    p, sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.5), retries=RETRY_STRATEGIES)
    assert p.feasible and sol.payload == 1.0
    assert [a["strategy"] for a in p.attempts] == ["warm start", PAYLOAD_STEPS]
    assert p.attempts[1]["payloads"] == [0.75, 1.0]
    assert p.attempts[1]["solve_bvp_calls"] == 2
    assert reach.calls == [1.0, 0.75, 1.0]  # the warm start, then the two steps


def test_failed_steps_go_on_to_the_other_retries(reach):
    reach.reach = 0.01
    p, _sol, _ver = evaluate_probe(_task(), 1.0, fake_result(True, 0.5), retries=RETRY_STRATEGIES)
    assert not p.feasible
    assert [a["strategy"] for a in p.attempts][:3] == ["warm start", PAYLOAD_STEPS, MULTI_ARC]


@pytest.mark.parametrize(
    ("guess", "payload", "final_time", "applies"),
    [
        (fake_result(True, 0.5), 1.0, None, True),
        (None, 1.0, None, False),  # a cold start: nothing to step from
        (fake_result(False, 0.5), 1.0, None, False),  # not converged
        (fake_result(True, 1.5), 1.0, None, False),  # from above: the search steps up
        (fake_result(True, 0.5), 1.0, 2.0, False),  # another t_f: the minimum-time search
    ],
)
def test_where_the_steps_apply(guess, payload, final_time, applies):
    assert payload_steps_apply(guess, payload, final_time) is applies


def test_no_steps_after_a_verification_failure(reach):
    reach.unverified = True  # converges, fails the replay: refined on a finer mesh instead
    p, _sol, _ver = evaluate_probe(_task(), 0.6, fake_result(True, 0.5), retries=RETRY_STRATEGIES)
    assert PAYLOAD_STEPS not in [a["strategy"] for a in p.attempts]


def test_steps_on_case_1_reach_the_tpbvp_solution_at_that_payload():
    task = maxload.load_task("wheeled-2link")
    start = solve_tpbvp(task, 20.0)
    assert start.success
    stepped, tried = payload_steps(task, 21.0, start)
    direct = solve_tpbvp(task, 21.0, guess=start, continuation=False)
    assert stepped.success and direct.success and tried[-1] == 21.0
    assert stepped.payload == pytest.approx(21.0)
    # one optimum, two paths to it: the same cost (Eq. 26) and final state
    assert stepped.cost == pytest.approx(direct.cost, rel=1e-3)
    assert np.allclose(stepped.raw.y[:, -1], direct.raw.y[:, -1], atol=1e-6)


def test_a_direct_guess_attempt_records_its_nlp_mesh(reach, monkeypatch):
    guess = SimpleNamespace(nodes=542, payload=1.0)
    monkeypatch.setattr(probe_module, "direct_guess", lambda task, payload, direct: guess)
    p, _sol, _ver = evaluate_probe(_task(), 1.0, None, first="direct guess", direct=object())
    assert p.feasible and p.attempts[0]["strategy"] == "direct guess"
    assert p.attempts[0]["guess_nodes"] == 542
