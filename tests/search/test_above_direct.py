"""Where the search spends its retries once the direct limit is known.

With a stand-in direct limit D = 10 kg (proof bound 10.5 kg) and a stand-in probe
(no dynamics): a payload above the bound is infeasible by proof and is not solved; one
between D and the bound gets the warm start alone (and the mesh refinement of a
verification failure); one below D near the best gets every retry, and so
does a payload above D in certification's resumed search.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from maxload.search import payload as payload_module
from maxload.search.bracket import Fig1Bracket
from maxload.search.outcomes import FEASIBLE, INFEASIBLE, Probe
from maxload.search.payload import _Prober
from maxload.search.probe import RETRY_STRATEGIES
from support.fakes import fake_result

#: The stand-in direct maximum and its proof bound [kg].
DIRECT, BOUND = 10.0, 10.5


@pytest.fixture
def calls(monkeypatch) -> list[tuple[float, tuple[str, ...], bool]]:
    """Each probe solved: its payload, the retries it was allowed, and ``single``."""
    made: list[tuple[float, tuple[str, ...], bool]] = []

    def evaluate_probe(task, mp, warm, *, retries=(), single=False, **kwargs):
        made.append((float(mp), tuple(retries), bool(single)))
        probe = Probe(
            value=float(mp),
            feasible=True,
            outcome=FEASIBLE,
            final_error=0.0,
            nodes=10,
            iterations=1,
            time=0.0,
            message="fake",
        )
        return probe, fake_result(True, mp), None

    monkeypatch.setattr(payload_module, "evaluate_probe", evaluate_probe)
    monkeypatch.setattr(
        payload_module, "infeasibility_proof", lambda task, mp, direct: f"direct: {mp} > {BOUND}"
    )
    return made


def _prober(best: float = 10.0) -> _Prober:
    """A robust search's oracle with e = 0.1 kg whose best feasible payload is ``best``."""
    direct = SimpleNamespace(result=object(), payload=DIRECT, bound=BOUND)
    bracket = Fig1Bracket(0.5, 1.0, 0.1, 100.0, regrow=True)
    bracket.best, bracket.solution = best, fake_result(True, best)
    return _Prober(SimpleNamespace(), bracket, direct, RETRY_STRATEGIES, True, None)


def test_above_the_proof_bound_is_proved_without_solving(calls) -> None:
    probe, sol, _ver = _prober().evaluate(10.75)
    assert calls == []  # not solved
    assert probe.outcome == INFEASIBLE and probe.proof and probe.nodes == 0 and sol is None


def test_above_the_direct_maximum_only_the_warm_start(calls) -> None:
    _prober().evaluate(10.125)
    assert calls == [(10.125, ("fine mesh",), True)]  # refined only after a verification failure


def test_below_the_direct_maximum_near_the_best_every_retry(calls) -> None:
    _prober(best=9.9).evaluate(9.95)
    assert calls == [(9.95, RETRY_STRATEGIES, False)]


def test_the_resumed_search_keeps_its_retries_above_the_direct_maximum(calls) -> None:
    _prober().evaluate(10.125, resumed=True)
    assert calls == [(10.125, RETRY_STRATEGIES, False)]


def test_without_a_direct_limit_nothing_changes(calls) -> None:
    prober = _prober()
    prober.direct = SimpleNamespace(result=None, payload=None, bound=float("inf"))
    prober.evaluate(10.125)  # less than 2e above the best: every retry, as before
    assert calls == [(10.125, RETRY_STRATEGIES, False)]


def test_the_way_down_keeps_the_r_descent(calls) -> None:
    # direct bracketing's scouts below the direct maximum: the refinement of a
    # verification failure and the R descent, nothing else
    _prober().evaluate(9.5, scout=True, first="direct guess")
    assert calls == [(9.5, ("fine mesh", "R descent"), True)]
