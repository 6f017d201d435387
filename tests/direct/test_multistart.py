"""Multistart of the direct NLP (maxload.direct.multistart): k guesses, the best of k optima.

What is asserted, each with its reason:

* ``starts=1`` is the single solve of before, to the last bit (same guess, same IPOPT);
* the via configurations, hence the optima, are a function of the seed;
* the answer is the best converged optimum on the task's mesh, so it is at least
  every such optimum and at least the k = 1 answer (the straight line is one start);
* a process pool gives the serial answer exactly (every solve is the same job);
* bad input raises an :class:`InvalidValueError` naming the field.

The fast tests run ``puma-track`` on small meshes (20 nodes, screened on 10); the
slow one (``MAXLOAD_SLOW_TESTS=1``) the default meshes with 32 starts.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import maxload
from maxload.direct import multistart as ms
from maxload.direct.optima import direct_claim
from maxload.direct.solve import max_payload_direct
from maxload.errors import InvalidValueError

SLOW = os.environ.get("MAXLOAD_SLOW_TESTS") == "1"
#: Small meshes of the fast tests [1].
NODES, COARSE = 20, 10
#: Starts of the fast tests [1].
STARTS = 6


@pytest.fixture(scope="module")
def case2() -> maxload.Task:
    return maxload.load_task("puma-track")


@pytest.fixture(scope="module")
def serial(case2: maxload.Task) -> maxload.DirectResult:
    return ms.multistart_direct(case2, STARTS, NODES, coarse_nodes=COARSE)


def _optima(res: maxload.DirectResult) -> list[tuple]:
    return [(o.label, o.stage, o.payload, o.status, o.via) for o in res.multistart.optima]


def test_one_start_is_the_single_solve(case2: maxload.Task, serial) -> None:
    one = max_payload_direct(case2, NODES, starts=1)
    before = max_payload_direct(case2, NODES)
    assert one.multistart is None and one.starts == 1
    assert one.payload == before.payload
    np.testing.assert_array_equal(one.q, before.q)
    np.testing.assert_array_equal(one.u, before.u)
    # the multistart's straight line is that solve too
    straight = [o for o in serial.multistart.stage("fine") if o.label == ms.STRAIGHT]
    assert [o.payload for o in straight] == [before.payload]
    assert one.claim == "one local optimum of the direct NLP"


def test_best_of_k_is_at_least_every_optimum(case2: maxload.Task, serial) -> None:
    rec = serial.multistart
    assert rec.starts == STARTS and serial.starts == STARTS
    coarse, fine = rec.stage("coarse"), rec.stage("fine")
    assert len(coarse) == STARTS - 1  # every start but the straight line is screened
    assert [o.label for o in coarse][:2] == [ms.MIN_COST, "via 1"]
    assert 2 <= len(fine) <= 1 + ms.REFINE
    assert serial.success
    assert all(serial.payload >= o.payload for o in fine if o.success)
    assert serial.payload >= max_payload_direct(case2, NODES).payload
    assert serial.payload == max(rec.payloads("fine"))
    assert rec.spread("fine") == max(rec.payloads("fine")) - min(rec.payloads("fine"))
    assert serial.nodes == NODES
    assert serial.claim == f"the best of {STARTS} local optima of the direct NLP"
    summary = serial.summary()
    assert summary["starts"] == STARTS
    assert len(summary["multistart"]["optima"]) == len(rec.optima)


def test_the_seed_fixes_the_starts(case2: maxload.Task, serial) -> None:
    a = ms.via_configurations(case2, 8, seed=0)
    np.testing.assert_array_equal(a, ms.via_configurations(case2, 8, seed=0))
    np.testing.assert_array_equal(a[:5], ms.via_configurations(case2, 5, seed=0))
    assert not np.array_equal(a, ms.via_configurations(case2, 8, seed=1))
    lo, hi = ms.via_ranges(case2)
    assert np.all(a >= lo) and np.all(a <= hi)
    again = ms.multistart_direct(case2, STARTS, NODES, coarse_nodes=COARSE)
    assert _optima(again) == _optima(serial)


def test_a_process_pool_gives_the_serial_answer(case2: maxload.Task, serial) -> None:
    with ProcessPoolExecutor(2) as pool:
        par = ms.multistart_direct(case2, STARTS, NODES, coarse_nodes=COARSE, executor=pool)
    assert par.payload == serial.payload
    assert _optima(par) == _optima(serial)
    assert par.multistart.executor == "ProcessPoolExecutor"
    np.testing.assert_array_equal(par.q, serial.q)


def test_a_guess_is_one_start(case2: maxload.Task) -> None:
    first = max_payload_direct(case2, COARSE)
    res = ms.multistart_direct(case2, 2, NODES, coarse_nodes=COARSE, guesses=[first])
    labels = [o.label for o in res.multistart.optima]
    assert labels[0] == "guess 1" and ms.MIN_COST not in labels


def test_an_indirect_solution_is_a_guess() -> None:
    single = maxload.load_task("single-link")
    sol = maxload.solve_tpbvp(single, 1.0)
    assert sol.success
    res = ms.multistart_direct(single, 2, NODES, coarse_nodes=COARSE, guesses=[sol])
    coarse = res.multistart.stage("coarse")
    assert [o.label for o in coarse] == ["guess 1"] and coarse[0].success
    assert res.success and res.payload >= max_payload_direct(single, NODES).payload


def test_bad_input_is_a_clear_error(case2: maxload.Task) -> None:
    for bad in (0, -1, 2.5, True, "3", None):
        with pytest.raises(InvalidValueError, match="starts"):
            max_payload_direct(case2, NODES, starts=bad)
    first = max_payload_direct(case2, COARSE)
    with pytest.raises(InvalidValueError, match="starts: expected an integer ≥ 2"):
        max_payload_direct(case2, NODES, starts=1, guesses=[first])
    with pytest.raises(InvalidValueError, match="starts: expected an integer ≥ 3"):
        max_payload_direct(case2, NODES, starts=2, guesses=[first], warm_start=first)
    with pytest.raises(InvalidValueError, match="seed"):
        max_payload_direct(case2, NODES, starts=2, seed=-1)
    with pytest.raises(InvalidValueError, match="guesses"):
        ms.multistart_direct(case2, 2, NODES, guesses=[np.zeros(3)])
    with pytest.raises(InvalidValueError, match="direct_starts"):
        maxload.max_payload(case2, direct_starts=0)
    with pytest.raises(InvalidValueError, match="refine"):
        ms.multistart_direct(case2, 2, NODES, refine=0)
    # a task changed in code cannot travel to workers as its document
    changed = dataclasses.replace(case2, x0=case2.x0 + 0.1)
    # ... nor one whose NLP lost its joint limits in code (the workers would impose them)
    unlimited = dataclasses.replace(case2.direct, velocity_limits=False)
    free = dataclasses.replace(case2, direct=unlimited)
    with ProcessPoolExecutor(1) as pool:
        for task in (changed, free):
            with pytest.raises(InvalidValueError, match="task"):
                ms.multistart_direct(task, 2, NODES, executor=pool)


def test_a_certified_search_records_k_and_the_claim() -> None:
    from maxload.results.sections import SearchSection

    single = maxload.load_task("single-link")
    res = maxload.max_payload(single, direct_starts=3)
    assert res.certified and res.direct_starts >= 3  # the cold multistart, plus warm starts
    assert "local optima of the direct NLP" in res.gap_message
    sec = SearchSection.of(res).to_dict()
    assert sec["direct_starts"] == res.direct_starts
    assert sec["direct_claim"] == direct_claim(res.direct_starts)
    assert "direct_spread" in sec


def test_the_claim_wording() -> None:
    assert direct_claim(1) == "one local optimum of the direct NLP"
    assert direct_claim(5) == "the best of 5 local optima of the direct NLP"


@pytest.mark.skipif(not SLOW, reason="MAXLOAD_SLOW_TESTS=1: 32 starts on the default meshes")
def test_case2_multistart_finds_the_folding_basin(case2: maxload.Task) -> None:
    one = max_payload_direct(case2)
    res = max_payload_direct(case2, starts=32)
    # with the URDF's speed limits (the default) measured 19.68 kg against the straight
    # line's 18.76 kg: the arm folds on the way
    assert res.success and res.payload > one.payload + 0.5
    assert np.degrees(res.q[1].max()) > 90.0
    # without them (the paper's problem; the TPBVP imposes none) 20.17 kg
    unlimited = dataclasses.replace(case2.direct, position_limits=False, velocity_limits=False)
    free = max_payload_direct(dataclasses.replace(case2, direct=unlimited), starts=32)
    assert free.success and free.payload >= 20.0 > one.payload
    assert np.degrees(free.q[1].max()) > 90.0
