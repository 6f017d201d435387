"""Tests of :mod:`maxload.results.report` (the dictionary interface): result directories,
atomic writes, checkpoints, resume.

Everything runs in-process on the cheap ``single-link`` task.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from maxload.errors import ResultFileError
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.results import report
from maxload.search.payload import Probe, max_payload
from maxload.task import load_task
from maxload.verification import verify

TASK = "single-link"
PAYLOAD = 0.5  # [kg]
SAME_SOLUTION = 1e-8  # a re-solve from the saved mesh matches the saved one [rad, rad/s]


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


@pytest.fixture(scope="module")
def solution(task) -> TPBVPResult:
    sol = solve_tpbvp(task, PAYLOAD)
    assert sol.success
    return sol


@pytest.fixture(scope="module")
def search(task):
    # Fig. 1 from m_p,min: a search long enough to interrupt (direct bracketing needs 2 probes)
    res = max_payload(task, bracketing="fig1")
    assert res.success
    return res


def temp_files(directory: Path) -> list[Path]:
    return [p for p in Path(directory).iterdir() if p.name.endswith(".tmp")]


# --------------------------------------------------------------- atomic files
def test_atomic_writer_replaces_and_leaves_no_temp(tmp_path):
    target = tmp_path / "a.json"
    report.write_json(target, {"x": 1})
    report.write_json(target, {"x": 2})
    assert json.loads(target.read_text()) == {"x": 2}
    assert temp_files(tmp_path) == []


@pytest.mark.parametrize("exc", [RuntimeError("disk full"), KeyboardInterrupt()])
def test_atomic_writer_failure_in_body_keeps_old_file(tmp_path, exc):
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(type(exc)), report.atomic_writer(target, "w") as fh:
        fh.write("half of the new con")
        raise exc
    assert target.read_text() == "old"
    assert temp_files(tmp_path) == []


def test_failed_replace_keeps_old_json_and_npz(tmp_path, monkeypatch):
    js, npz = tmp_path / "s.json", tmp_path / "t.npz"
    report.write_json(js, {"v": "old"})
    report.write_npz(npz, {"a": np.arange(3.0)})

    def boom(src, dst):
        raise OSError("simulated failure of os.replace")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="simulated"):
        report.write_json(js, {"v": "new"})
    with pytest.raises(OSError, match="simulated"):
        report.write_npz(npz, {"a": np.zeros(5)})
    monkeypatch.undo()
    assert json.loads(js.read_text()) == {"v": "old"}
    with np.load(npz) as d:
        np.testing.assert_array_equal(d["a"], np.arange(3.0))
    assert temp_files(tmp_path) == []


def test_failed_result_write_leaves_previous_result_readable(tmp_path, task, solution, monkeypatch):
    report.write_result(tmp_path, solution, task)
    before = (tmp_path / report.SUMMARY_FILE).read_text()
    real = os.replace

    def fail_on_summary(src, dst):
        if Path(dst).name == report.SUMMARY_FILE:
            raise OSError("simulated crash while committing the summary")
        real(src, dst)

    monkeypatch.setattr(os, "replace", fail_on_summary)
    with pytest.raises(OSError, match="simulated"):
        report.write_result(tmp_path, solution, task)
    monkeypatch.undo()
    assert (tmp_path / report.SUMMARY_FILE).read_text() == before
    assert temp_files(tmp_path) == []
    assert report.load_result(tmp_path).status == "complete"


def test_json_has_no_nan_or_infinity(tmp_path):
    path = report.write_json(tmp_path / "x.json", {"a": math.nan, "b": [1.0, math.inf], "c": 2})
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [1.0, None], "c": 2}


# ------------------------------------------------------------ result files
def test_tpbvp_result_round_trip(tmp_path, task, solution):
    ver = verify(solution, task)
    report.prepare_directory(tmp_path, task, "tpbvp")
    summary = report.write_result(tmp_path, solution, task, verification=ver)
    assert summary["status"] == "complete" and summary["success"]
    saved = report.load_result(tmp_path)
    assert saved.kind == "tpbvp"
    assert saved.payload == PAYLOAD
    assert set(saved.summary["versions"]) >= {"maxload", "pinocchio", "numpy", "scipy", "python"}
    assert saved.summary["task"]["name"] == TASK
    assert saved.summary["verification"]["passed"] is True
    traj = saved.trajectory()
    for key in ("t", "q", "v", "u", "costate", "upper", "lower", "base_force"):
        np.testing.assert_array_equal(getattr(traj, key), getattr(solution, key))
    np.testing.assert_array_equal(traj.mesh_t, solution.raw.x)
    np.testing.assert_array_equal(traj.mesh_y, solution.raw.y)
    assert traj.arm_joints == task.robot.arm_joints
    assert temp_files(tmp_path) == []


def test_saved_solution_is_reconstructed(tmp_path, task, solution):
    report.write_result(tmp_path, solution, task)
    saved = report.load_result(tmp_path)
    again = saved.solution()
    assert again.success
    assert again.q.shape == solution.q.shape
    assert np.max(np.abs(again.q - solution.q)) < SAME_SOLUTION
    assert np.max(np.abs(again.v - solution.v)) < SAME_SOLUTION
    assert verify(again, saved.task()).passed


def test_search_result_has_probes_bracket_and_timings(tmp_path, task, search):
    summary = report.write_result(tmp_path, search, task, timings={"total": 1.0})
    assert summary["kind"] == "max-payload"
    assert summary["payload"] == pytest.approx(search.payload)
    assert summary["bracket"] == pytest.approx(list(search.bracket))
    assert len(summary["probes"]) == len(search.history)
    assert summary["timings"]["total"] == 1.0 and summary["timings"]["search"] > 0
    saved = report.load_result(tmp_path)
    assert [p.value for p in saved.probes] == [p.value for p in search.history]
    on_disk = report.read_probes(tmp_path, task)
    assert [p.to_dict() for p in on_disk] == [
        report.probe_from_dict(report.probe_to_dict(p)).to_dict() for p in search.history
    ]


def test_probe_round_trip_keeps_nan():
    p = Probe(1.5, False, "not converged", math.nan, 10, 3, 0.1, message="x")
    back = report.probe_from_dict(json.loads(report.dumps(report.probe_to_dict(p))))
    assert math.isnan(back.final_error)
    assert (back.value, back.feasible, back.outcome, back.nodes) == (
        1.5,
        False,
        "not converged",
        10,
    )


def test_probe_from_dict_names_missing_field():
    with pytest.raises(ResultFileError, match="'feasible'"):
        report.probe_from_dict({"value": 1.0})


# ---------------------------------------------------------------- load_result
def test_load_result_rejects_what_is_not_a_result(tmp_path):
    with pytest.raises(ResultFileError, match="no such result directory"):
        report.load_result(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ResultFileError, match="is a file"):
        report.load_result(tmp_path / "file")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ResultFileError, match="not a maxload result directory"):
        report.load_result(empty)
    (empty / report.SUMMARY_FILE).write_text("{ not json")
    with pytest.raises(ResultFileError, match="corrupt JSON"):
        report.load_result(empty)
    (empty / report.SUMMARY_FILE).write_text('{"schema": "something else"}')
    with pytest.raises(ResultFileError, match="schema"):
        report.load_result(empty)


def test_corrupt_trajectory_is_reported(tmp_path, task, solution):
    report.write_result(tmp_path, solution, task)
    (tmp_path / report.TRAJECTORY_FILE).write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(ResultFileError, match="corrupt trajectory"):
        report.load_result(tmp_path).trajectory()
    (tmp_path / report.TRAJECTORY_FILE).unlink()
    with pytest.raises(ResultFileError, match="missing"):
        report.load_result(tmp_path).trajectory()


def test_prepare_directory_refuses_foreign_directory(tmp_path, task):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ResultFileError, match="not a maxload result directory"):
        report.prepare_directory(tmp_path, task, "max-payload")
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_prepare_directory_removes_stale_files(tmp_path, task, solution):
    report.write_result(tmp_path, solution, task)
    (tmp_path / "angles.png").write_bytes(b"old figure")
    report.prepare_directory(tmp_path, task, "tpbvp")
    assert not (tmp_path / report.TRAJECTORY_FILE).exists()
    assert not (tmp_path / "angles.png").exists()
    assert report.load_result(tmp_path).status == "running"


# -------------------------------------------------------- checkpoint & resume
def test_interrupted_search_resumes_to_the_same_result(tmp_path, task, search):
    stop_after = 4

    class Stop(KeyboardInterrupt):
        pass

    checkpoint = report.SearchCheckpoint(tmp_path, task)

    def callback(probe, bracket):
        checkpoint(probe, bracket)
        if len(checkpoint.probes) >= stop_after:
            raise Stop

    report.prepare_directory(tmp_path, task, "max-payload")
    with pytest.raises(Stop):
        max_payload(task, callback=callback, bracketing="fig1")
    report.write_json(
        tmp_path / report.SUMMARY_FILE,
        report.interrupted_summary(task, checkpoint.probes, checkpoint.bracket),
    )
    partial = report.load_result(tmp_path)
    assert partial.status == "interrupted" and partial.payload != partial.payload  # NaN
    assert len(partial.probes) == stop_after
    assert temp_files(tmp_path) == []

    history = report.read_probes(tmp_path, task)
    assert len(history) == stop_after
    solved: list[Probe] = []

    def count_new(probe, bracket):
        if not any(probe is h for h in history):
            solved.append(probe)

    resumed = max_payload(task, history=history, callback=count_new, bracketing="fig1")
    assert resumed.payload == search.payload
    assert [p.value for p in resumed.history] == [p.value for p in search.history]
    assert [p.feasible for p in resumed.history] == [p.feasible for p in search.history]
    assert len(solved) == len(search.history) - stop_after  # finished probes were not redone


def test_checkpoint_of_another_task_is_refused(tmp_path, task, search):
    report.write_probes(tmp_path, search.history[:2], task)
    other = load_task("wheeled-2link")
    with pytest.raises(ResultFileError, match="another task"):
        report.read_probes(tmp_path, other)
