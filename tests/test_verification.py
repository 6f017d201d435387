"""Open-loop verification of TPBVP solutions."""

from __future__ import annotations

import numpy as np
import pytest

import maxload
from maxload.bvp import solve_tpbvp
from maxload.verification import FINAL_ERROR_TOLERANCE, verify


@pytest.fixture(scope="module")
def case1():
    return maxload.load_task("wheeled-2link")


def test_case1_10kg_passes_verification(case1) -> None:
    r = solve_tpbvp(case1, 10.0)
    v = verify(r, case1)
    assert v.passed, v.message
    assert v.final_error < 1e-4
    assert v.bound_violation <= 1e-6
    np.testing.assert_allclose(v.final_state, case1.xf, atol=FINAL_ERROR_TOLERANCE)
    assert v.to_dict()["passed"] is True


def test_verification_detects_a_wrong_solution(case1) -> None:
    """A solution applied to a heavier robot than it was computed for misses the target."""
    r = solve_tpbvp(case1, 10.0)
    r.payload = 14.0  # verify re-simulates at the result's payload
    v = verify(r, case1)
    assert not v.passed
    assert v.final_error > FINAL_ERROR_TOLERANCE


def test_single_link_verifies(tmp_path) -> None:
    task = maxload.load_task("single-link")
    r = solve_tpbvp(task, 1.0)
    v = verify(r, task)
    assert v.passed, v.message
    assert v.final_error < 1e-4
