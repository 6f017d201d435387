"""Fig. 1 as a bracket-state object, driven by fake feasibility oracles (no solver).

Fig. 1's rule: start at m_p,min; while feasible, keep the payload as the best
and grow it by the jump; after a failure go back to the best and halve the
jump; stop when the jump is below the accuracy e.  The failure bounding the
bracket is tried once more from the best when it was warm-started from a
smaller payload (unless it is proved infeasible).  The expected sequences
below are worked out by hand from that rule.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from maxload.search.bracket import Fig1Bracket, grid_step
from maxload.search.outcomes import FEASIBLE, INFEASIBLE, NOT_CONVERGED, Probe

#: The fake robot's limit [kg].
LIMIT = 7.3
#: m_p,min, first jump and accuracy e of the fake searches [kg].
START, JUMP, E = 2.0, 4.0, 0.25


def oracle_for(
    bracket: Fig1Bracket, feasible: Callable[[float], bool], failure=NOT_CONVERGED
) -> tuple[Callable, list]:
    """A fake oracle warm-starting from the bracket's best; also logs (value, confirm)."""
    calls: list[tuple[float, bool]] = []

    def oracle(value: float, confirm: bool):
        calls.append((value, confirm))
        ok = feasible(value)
        probe = Probe(
            value=value,
            feasible=ok,
            outcome=FEASIBLE if ok else failure,
            final_error=0.0,
            nodes=0,
            iterations=0,
            time=0.0,
            warm_start=bracket.best,
        )
        return probe, f"solution at {value}", None

    return oracle, calls


def values(bracket: Fig1Bracket) -> list[float]:
    return [p.value for p in bracket.history]


def test_limit_is_bracketed_by_fig1s_rule() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, calls = oracle_for(b, lambda m: m <= LIMIT)
    b.run(oracle)
    # grow 2 → 6, fail 10, halve: 8 fails, 7, 7.5 fails, 7.25; confirm 7.5 from 7.25
    assert values(b) == [2.0, 6.0, 10.0, 8.0, 7.0, 7.5, 7.25, 7.5]
    assert [c for _, c in calls] == [False] * 7 + [True]
    assert b.bracket == (7.25, 7.5)
    assert b.best <= LIMIT < b.failed and b.failed - b.best < 2 * E
    assert b.solution == "solution at 7.25"
    assert b.jump < E and not b.at_ceiling and not b.bracket_proved
    assert b.done and b.next_trial() is None


def test_failure_from_the_best_is_not_confirmed() -> None:
    # accuracy 0.5: the last failure (7.5) was warm-started from the final best (7.0)
    b = Fig1Bracket(START, JUMP, 0.5, 50.0)
    oracle, calls = oracle_for(b, lambda m: m <= LIMIT)
    b.run(oracle)
    assert values(b) == [2.0, 6.0, 10.0, 8.0, 7.0, 7.5]
    assert not any(c for _, c in calls)
    assert b.bracket == (7.0, 7.5)


def test_proved_failures_end_the_search_without_confirmation() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, _ = oracle_for(b, lambda m: m <= LIMIT, failure=INFEASIBLE)
    b.run(oracle)
    assert values(b) == [2.0, 6.0, 10.0, 8.0, 7.0, 7.5, 7.25]
    assert b.bracket == (7.25, 7.5) and b.bracket_proved
    assert b.proved == {10.0, 8.0, 7.5}


def spurious_once(at: float) -> Callable[[float], bool]:
    """Feasible iff m ≤ LIMIT, except that the first probe at ``at`` fails."""
    seen: set[float] = set()

    def feasible(m: float) -> bool:
        first = m not in seen
        seen.add(m)
        return m <= LIMIT and not (m == at and first)

    return feasible


def test_a_solver_failure_is_overturned_by_the_confirmation() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, calls = oracle_for(b, spurious_once(6.0))
    b.run(oracle)
    # 6 fails once: halve below it up to 5.75, confirm 6 (now feasible), resume with 2e
    assert values(b) == [2.0, 6.0, 4.0, 5.0, 5.5, 5.75, 6.0, 6.5, 7.0, 7.5, 7.25, 7.5]
    assert [v for v, c in calls if c] == [6.0, 7.5]
    assert b.bracket == (7.25, 7.5)
    assert b.failures == {6.0: 2.0, 7.5: 7.25}  # the latest failure at a value is kept


def test_growth_doubles_the_jump_and_retries_a_stale_failure_at_once() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0, regrow=True)
    oracle, calls = oracle_for(b, spurious_once(6.0))
    b.run(oracle)
    # 6 fails (from 2), 4 feasible: the next trial 8 reaches the failure, which was warm-
    # started from below the best, so 6 is tried again from 4 (feasible); the jump doubles
    # to 8 → 14 fails, 10 and 8 fail, 7 feasible, 8 again from 7 fails, 7.5 fails, 7.25,
    # and 7.5 again from 7.25 (the bracket is then e wide)
    assert values(b) == [2.0, 6.0, 4.0, 6.0, 14.0, 10.0, 8.0, 7.0, 8.0, 7.5, 7.25, 7.5]
    assert [v for v, c in calls if c] == [6.0, 8.0, 7.5]
    assert b.bracket == (7.25, 7.5) and b.failed - b.best <= E


def test_ceiling_ends_the_search_feasible() -> None:
    b = Fig1Bracket(START, JUMP, E, 9.0)
    oracle, _ = oracle_for(b, lambda m: True)
    b.run(oracle)
    assert values(b) == [2.0, 6.0, 9.0]
    assert b.at_ceiling and b.bracket == (9.0, math.inf)
    assert b.next_trial() is None and b.to_confirm() is None


def test_infeasible_start_stops_at_once() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, _ = oracle_for(b, lambda m: m <= 1.0)
    b.run(oracle)
    assert values(b) == [START] and b.best is None
    assert math.isnan(b.bracket[0]) and b.bracket[1] == START


def test_listener_sees_every_probe_with_the_bracket() -> None:
    seen = []
    b = Fig1Bracket(START, JUMP, E, 50.0, listener=lambda p, br: seen.append((p.value, br)))
    oracle, _ = oracle_for(b, lambda m: m <= LIMIT)
    b.run(oracle)
    assert [v for v, _ in seen] == values(b)
    assert seen[0][1] == (2.0, math.inf) and seen[2][1] == (6.0, 10.0)
    assert seen[-1][1] == b.bracket


def test_stepping_by_hand() -> None:
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, _ = oracle_for(b, lambda m: m <= LIMIT)
    assert b.next_trial() is None  # nothing before the start is recorded
    assert b.probe(oracle, START)
    assert b.next_trial() == 6.0
    b.after_trial(6.0, b.probe(oracle, 6.0))
    trial = b.next_trial()
    assert trial == 10.0
    b.after_trial(trial, b.probe(oracle, trial))
    assert b.jump == 2.0 and b.next_trial() == 8.0


def test_grid_start_from_a_best_found_elsewhere() -> None:
    assert grid_step(4.0, 0.25) == 0.25 and grid_step(4.0, 0.3) == 0.5
    b = Fig1Bracket(START, JUMP, E, 50.0)
    oracle, _ = oracle_for(b, lambda m: m <= LIMIT)
    b.probe(oracle, 7.0)  # say, a direct-bracketing scout
    b.probe(oracle, 8.0)
    b.start_on_grid()
    assert b.jump == 0.5  # the grid step 0.25, doubled while 2 × jump < 8 − 7
    b.run(oracle, from_start=False)
    assert values(b) == [7.0, 8.0, 7.5, 7.25, 7.5]
    assert b.bracket == (7.25, 7.5)


def test_grid_start_without_a_failure_above_stays_finite() -> None:
    b = Fig1Bracket(START, JUMP, E, 9.0)
    oracle, _ = oracle_for(b, lambda m: m <= LIMIT)
    b.probe(oracle, 7.0)  # a feasible scout with nothing failed above it, below the ceiling
    b.start_on_grid()
    assert b.jump == 1.0  # doubled from 0.25 while twice it fits below the ceiling 9
    b.run(oracle, from_start=False)
    assert values(b) == [7.0, 8.0, 7.5, 7.25, 7.5]
    assert b.bracket == (7.25, 7.5)


@pytest.mark.parametrize(("limit", "start"), [(3.1, 2.0), (11.9, 2.0), (7.3, 0.5)])
def test_bracket_is_narrower_than_2e_around_any_limit(limit: float, start: float) -> None:
    b = Fig1Bracket(start, JUMP, E, 50.0)
    oracle, _ = oracle_for(b, lambda m: m <= limit)
    b.run(oracle)
    lo, hi = b.bracket
    assert lo <= limit < hi and 0 < hi - lo < 2 * E
    assert values(b)[:2] == [start, start + JUMP]
