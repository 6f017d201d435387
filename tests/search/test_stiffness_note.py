"""The stiffness clause of a "solver" gap: λ·t_f and the arm's lightest inertia.

Case 1 at 10 kg is not stiff (λ·t_f ≈ 10²): no clause.  The same solution judged for
the task with R ten thousand times smaller (the fast mode grows as R^-1/2) is: the
clause names λ·t_f, the smallest arm inertia and its joint, and the task key that
adds a reflected motor inertia.
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources

import pytest

from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.mesh import STIFF_PRODUCT
from maxload.search.proofs import stiffness_note
from maxload.task import load_task, task_from_dict


@pytest.fixture(scope="module")
def case1_solution():
    task = load_task("wheeled-2link")
    sol = solve_tpbvp(task, 10.0)
    assert sol.success
    return task, sol


def test_not_stiff_gives_no_clause(case1_solution):
    task, sol = case1_solution
    assert stiffness_note(task, sol) == ""
    assert stiffness_note(task, None) == ""


def test_small_r_is_stiff_and_the_clause_names_the_light_joint(case1_solution):
    task, sol = case1_solution
    text = resources.files("maxload.tasks").joinpath("wheeled-2link.toml").read_text("utf-8")
    doc = tomllib.loads(text)
    doc["cost"]["R"] = [r * 1e-4 for r in doc["cost"]["R"]]
    stiff = task_from_dict(doc)
    note = stiffness_note(stiff, sol)
    match = re.search(r"λ·t_f = ([0-9.e+]+)\)", note)
    assert match and float(match.group(1)) > STIFF_PRODUCT
    assert "[robot] armature" in note
    assert any(f"mostly {j}" in note for j in task.robot.arm_joints)


def test_with_an_armature_stated_the_clause_does_not_ask_for_one(case1_solution):
    _task, sol = case1_solution
    text = resources.files("maxload.tasks").joinpath("wheeled-2link.toml").read_text("utf-8")
    doc = tomllib.loads(text)
    doc["cost"]["R"] = [r * 1e-4 for r in doc["cost"]["R"]]
    doc["robot"]["armature"] = 1e-3  # small against the links: still stiff
    note = stiffness_note(task_from_dict(doc), sol)
    assert "λ·t_f" in note and "[robot] armature" not in note
    assert "rotor inertia the task states, up to 0.001 kg·m²" in note
