"""Guesses of stiff problems graded into their boundary layers (maxload.indirect.mesh)."""

from __future__ import annotations

import os
import tomllib

import numpy as np
import pytest

import maxload
from maxload.indirect.bvp import initial_guess
from maxload.indirect.mesh import (
    LAYER_GROWTH,
    LAYER_INTERVAL,
    STIFF_INTERIOR_NODES,
    STIFF_PRODUCT,
    fastest_mode,
    grade_guess,
    layered_mesh,
)
from maxload.indirect.pmp import build_problem

SLOW = pytest.mark.skipif(
    os.environ.get("MAXLOAD_SLOW_TESTS") != "1", reason="slow: set MAXLOAD_SLOW_TESTS=1"
)


def test_layered_mesh_starts_at_the_layer_width_and_grows_geometrically() -> None:
    t = np.linspace(0.0, 2.0, 11)
    lam = 2000.0
    fine = layered_mesh(t, lam)
    assert fine[0] == 0.0 and fine[-1] == 2.0 and np.all(np.diff(fine) > 0)
    assert set(t) <= set(fine)  # the guess nodes exactly
    uniform = np.linspace(0.0, 2.0, STIFF_INTERIOR_NODES)
    assert np.max(np.min(np.abs(fine[:, None] - uniform), axis=0)) < 1e-12
    h = np.diff(fine)
    np.testing.assert_allclose(h[0], LAYER_INTERVAL / lam)
    np.testing.assert_allclose(h[-1], LAYER_INTERVAL / lam)
    np.testing.assert_allclose(h[1] / h[0], LAYER_GROWTH)
    # graded only near the ends: the middle keeps the uniform spacing
    mid = fine[(fine > 0.5) & (fine < 1.5)]
    np.testing.assert_allclose(np.diff(mid), 2.0 / (STIFF_INTERIOR_NODES - 1))


def test_the_paper_case_is_not_stiff_and_its_guess_is_left_alone() -> None:
    task = maxload.load_task("wheeled-2link")
    prob = build_problem(task, 10.0)
    guess = initial_guess(prob)
    jac_calls = prob.counters["jac"]
    lam = fastest_mode(prob, *guess)
    assert 0 < lam * prob.final_time < STIFF_PRODUCT / 2
    assert prob.counters["jac"] == jac_calls  # no solve counted
    t, y = grade_guess(prob, guess)
    assert t is guess[0] and y is guess[1]


def ur5_as_its_urdf_says() -> maxload.Task:
    """The bundled UR5 task with no reflected rotor inertia (its URDF alone): stiff."""
    from importlib import resources

    from maxload.task import task_from_dict

    text = resources.files("maxload.tasks").joinpath("ur5-track-gravity.toml").read_text()
    doc = tomllib.loads(text)
    doc["robot"]["armature"] = 0.0
    return task_from_dict(doc)


def test_a_real_arm_is_stiff_and_its_guess_is_graded() -> None:
    task = ur5_as_its_urdf_says()
    prob = build_problem(task, 5.0)
    guess = initial_guess(prob)
    lam = fastest_mode(prob, *guess)
    assert lam * prob.final_time > STIFF_PRODUCT
    t, y = grade_guess(prob, guess)
    assert t.size > guess[0].size and t[0] == 0.0 and t[-1] == prob.final_time
    assert t[1] - t[0] <= LAYER_INTERVAL / lam * (1 + 1e-9)
    # the guess's values kept at its own nodes (boundary states exact), linear in between
    at = np.searchsorted(t, guess[0])
    np.testing.assert_array_equal(y[:, at], guess[1])
    np.testing.assert_allclose(y[:, 1], [np.interp(t[1], guess[0], r) for r in guess[1]])
    # a graded guess is graded already
    again = grade_guess(prob, (t, y))
    assert again[0] is t


@SLOW
def test_ur5_converges_and_verifies_from_the_min_cost_guess() -> None:
    """From the 60-node min-cost direct guess: 523 nodes and 8 meshes before grading."""
    from maxload.direct.min_cost import solve_min_cost

    task = ur5_as_its_urdf_says()
    guess = solve_min_cost(task, 14.9, nodes=60)
    sol = maxload.solve_tpbvp(task, 14.9, guess=guess, continuation=False)
    assert sol.success and sol.nodes < 450
    assert maxload.verify(sol, task).passed
