"""Tests of the typed record :class:`maxload.results.summary.Summary` and saved solutions.

``data/v1`` holds result directories written by the code before the typed
record existed (single-link: ``solve --method both``, ``tpbvp``, ``solve
--method direct``, an interrupted search, ``min-time``, ``sweep``): they must
still read, and write back unchanged.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from maxload.results import load_result
from maxload.results.directory import write_result
from maxload.results.sections import DirectSection, SearchSection, Versions
from maxload.results.summary import Summary
from maxload.trajectory import Trajectory
from maxload.verification import verify

DATA = Path(__file__).resolve().parent / "data" / "v1"
RUNS = ("both", "tpbvp", "direct", "interrupted", "mintime", "sweep")
#: Versions a summary of this version records besides the old ones.
NEW_VERSIONS = {"casadi", "example-robot-data", "yourdfpy"}
#: The mesh's interpolant at the saved points equals the saved states [rad, rad/s].
SAME_STATE = 1e-12


def old(run: str) -> dict:
    return json.loads((DATA / run / "summary.json").read_text())


@pytest.mark.parametrize("run", RUNS)
def test_old_summaries_read_and_write_back_unchanged(run):
    d = old(run)
    again = Summary.from_dict(d).to_dict()
    for key, value in d.items():
        if key == "versions":
            assert again[key] == {**value, **dict.fromkeys(NEW_VERSIONS)}
        else:
            assert again[key] == value, key
    assert set(again) == set(d)


def test_old_summary_sections_are_typed():
    s = Summary.from_dict(old("both"))
    assert isinstance(s.search, SearchSection) and s.search.bracket_proved
    assert isinstance(s.direct, DirectSection) and s.direct.nodes == 30
    assert s.comparison.gap_percent == pytest.approx(
        100 * (s.direct.payload - s.payload) / s.direct.payload
    )
    assert s.task.name == "single-link" and s.probes[0].value == 0.1
    assert s.timings.search > 0 and s.verification.passed
    rows = Summary.from_dict(old("sweep")).rows
    assert [r.final_time for r in rows] == [0.9, 1.0] and rows[0].directory == "tf-0.9"


def test_versions_name_every_library():
    v = Versions.current().to_dict()
    assert set(v) >= {"maxload", "pinocchio", "numpy", "scipy", "matplotlib", "python"}
    assert set(v) >= NEW_VERSIONS
    assert v["casadi"] and v["pinocchio"]


def test_old_result_directory_loads_without_solving(tmp_path):
    shutil.copytree(DATA / "tpbvp", tmp_path / "r")
    saved = load_result(tmp_path / "r")
    sol = saved.solution()
    assert isinstance(sol, Trajectory) and sol.kind == "indirect"
    assert sol.duration == saved.final_time and sol.m == 1
    y = sol(sol.t)
    assert np.max(np.abs(y[:1] - sol.q)) < SAME_STATE
    assert np.max(np.abs(y[1:] - sol.v)) < SAME_STATE
    assert sol.torque(0.5).shape == (1,) and sol.torque(sol.t).shape == sol.u.shape
    task = saved.task()
    assert task.name == "single-link" and task.final_time == saved.final_time
    assert verify(sol, task).passed


def test_direct_result_is_a_trajectory(tmp_path):
    shutil.copytree(DATA / "direct", tmp_path / "d")
    sol = load_result(tmp_path / "d").solution()
    assert sol.kind == "direct" and isinstance(sol, Trajectory)
    np.testing.assert_allclose(sol.state(sol.t)[:1], sol.q, atol=SAME_STATE)
    np.testing.assert_allclose(sol.torque(sol.t), sol.u, atol=SAME_STATE)


def test_task_comes_from_the_stored_record_not_the_bundled_name(tmp_path):
    """A result whose task is named like a bundled one keeps its own document."""
    shutil.copytree(DATA / "tpbvp", tmp_path / "r")
    path = tmp_path / "r" / "summary.json"
    d = json.loads(path.read_text())
    d["task_document"]["actuators"] = {"k1": [12.5], "k2": [0.0]}
    path.write_text(json.dumps(d))
    task = load_result(tmp_path / "r").task()
    assert task.name == "single-link"
    assert task.actuators.to_dict()["k1"] == [12.5]


def test_saved_result_repr_is_short(tmp_path):
    shutil.copytree(DATA / "both", tmp_path / "b")
    saved = load_result(tmp_path / "b")
    text = repr(saved)
    assert len(text) < 200 and "1.25625 kg" in text and "max-payload: complete" in text
    assert len(repr(saved.solution())) < 200
    assert saved.direct_trajectory().kind == "direct"


def test_written_summary_is_the_record(tmp_path):
    from maxload.indirect.bvp import solve_tpbvp
    from maxload.task import load_task

    task = load_task("single-link")
    sol = solve_tpbvp(task, 0.5)
    summary = write_result(tmp_path, sol, task, verification=verify(sol, task))
    assert isinstance(summary, Summary) and summary.status == "complete"
    back = load_result(tmp_path)
    assert back.record.to_dict() == summary.to_dict()
    np.testing.assert_array_equal(back.solution().q, sol.q)


def test_summary_repr_is_short():
    text = repr(Summary.from_dict(old("both")))
    assert len(text) < 200 and "m_p = 1.25625 kg" in text and "16 probes" in text
