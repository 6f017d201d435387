"""Tests of :func:`maxload.sweep`: rows, files, resume, Ctrl-C, min-time, bad input first.

Cheap points: the single link at final times where the direct bracketing needs two
probes (about a second each), uncertified unless the test is about the certificate.
"""

from __future__ import annotations

import csv
import json
import math
import shutil

import pytest

import maxload
from maxload.errors import InvalidValueError, ResultFileError, TaskError
from maxload.results.directory import load_result
from maxload.study import SweepInterrupted, SweepResult
from maxload.task import load_task, task_from_dict

TASK = "single-link"
FAST = {"certify": False, "bracketing": "direct"}
#: Final times whose direct bracketing agrees with Fig. 1 at once (2 probes) [s].
CHEAP = [0.9, 1.0]


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


@pytest.fixture(scope="module")
def done(task, tmp_path_factory):
    """One small sweep with a result directory, shared by the tests that only read it."""
    out = tmp_path_factory.mktemp("sweep") / "out"
    grid = {"cost.R": [[1e-4], [2e-4]]}
    return maxload.sweep(task, final_times=CHEAP, grid=grid, out=out, **FAST), out


def test_rows_carry_parameters_answers_and_directories(done):
    result, out = done
    assert isinstance(result, SweepResult) and result.success and result.status == "complete"
    assert len(result) == result.points == 4
    assert result.parameters == ["final_time", "cost.R"]
    assert [r.parameters["final_time"] for r in result] == [0.9, 0.9, 1.0, 1.0]
    for r in result:
        assert r.payload > 0 and r.bracket[0] == r.payload < r.bracket[1]
        assert r.attempts == 1 and r.error is None and r.status == 0
        assert r.directory == f"points/{r.key}"
        saved = load_result(out / r.directory)  # each point is a result directory of its own
        assert saved.kind == "max-payload" and saved.payload == r.payload
        assert saved.final_time == pytest.approx(r.final_time)
    by_tf = {r.final_time: r.payload for r in result if r.parameters["cost.R"] == [1e-4]}
    assert by_tf[0.9] < by_tf[1.0]  # more time, more payload


def test_csv_and_summary_hold_every_row(done):
    result, out = done
    with open(out / "sweep.csv", newline="") as fh:
        lines = list(csv.DictReader(fh))
    assert [ln["key"] for ln in lines] == [r.key for r in result]
    assert json.loads(lines[1]["cost.R"]) == [2e-4]
    assert [float(ln["payload"]) for ln in lines] == [r.payload for r in result]
    assert [float(ln["bracket_high"]) for ln in lines] == [r.bracket[1] for r in result]
    back = SweepResult.read(out)
    assert back.status == "complete" and back.parameters == result.parameters
    assert [r.payload for r in back] == result.payloads
    assert (out / "payload_map.png").is_file()  # two parameters vary: a heat map
    copy = out.parent / "again.csv"
    assert result.to_csv(copy).read_text() == (out / "sweep.csv").read_text()


def test_resume_keeps_finished_points_and_reruns_missing_and_failed(task, done, tmp_path):
    first, src = done
    out = tmp_path / "r"
    shutil.copytree(src, out)
    shutil.rmtree(out / first[1].directory)  # a point whose directory is gone
    summary = json.loads((out / "summary.json").read_text())
    summary["rows"][0]["error"] = "RuntimeError: made to fail"  # a point that failed
    (out / "summary.json").write_text(json.dumps(summary))
    grid = {"cost.R": [[1e-4], [2e-4]]}
    again = maxload.sweep(task, final_times=CHEAP, grid=grid, out=out, resume=True, **FAST)
    assert again.reused == 2 and len(again) == 4 and again.success
    assert again.payloads == first.payloads and [r.key for r in again] == [r.key for r in first]
    kept = {r.key for r in again if r.time == next(f.time for f in first if f.key == r.key)}
    assert kept == {first[2].key, first[3].key}  # the two finished points were not solved again
    third = maxload.sweep(task, final_times=CHEAP, grid=grid, out=out, resume=True, **FAST)
    assert third.reused == 4 and third.payloads == first.payloads
    with pytest.raises(ResultFileError, match="another task document, search rule"):
        maxload.sweep(task, final_times=CHEAP, grid=grid, out=out, resume=True, certify=False)


def test_ctrl_c_leaves_a_valid_partial_sweep_that_resume_completes(task, tmp_path):
    out = tmp_path / "c"

    def stop(row):
        raise KeyboardInterrupt  # Ctrl-C as the first row arrives

    with pytest.raises(SweepInterrupted) as exc:
        maxload.sweep(task, final_times=CHEAP, out=out, on_row=stop, **FAST)
    partial = exc.value.result
    assert isinstance(exc.value, KeyboardInterrupt) and len(partial) == 1
    saved = SweepResult.read(out)
    assert saved.status == "interrupted" and len(saved) == 1 and saved.points == 2
    assert len((out / "sweep.csv").read_text().splitlines()) == 2  # header and one row
    rest = maxload.sweep(task, final_times=CHEAP, out=out, resume=True, **FAST)
    assert rest.reused == 1 and rest.success and len(rest) == 2


def test_min_time_at_each_point_brackets_the_closed_form(tmp_path):
    """The single link's bang-bang optimum t* = 2 sqrt(I Δθ / u_max), I = 1/3 + m_p [kg m²]."""
    doc = load_task(TASK).document
    doc["search"].update(time_accuracy=0.03, time_step=0.2, final_time_max=0.9)
    cheap = task_from_dict(doc, source="cheap-min-time")
    payload = 0.5
    res = maxload.sweep(
        cheap,
        grid={"actuators.scale": [1.0, 2.0]},
        what=["min_time"],
        payload=payload,
        out=tmp_path / "m",
    )
    assert res.success and "min_time" in res.columns() and "min_time_high" in res.columns()
    u_max = doc["actuators"]["bound"][0]
    quarter = doc["boundary"]["qf"][0]
    for r, scale in zip(res, (1.0, 2.0), strict=True):
        t_star = 2 * math.sqrt((1 / 3 + payload) * quarter / (scale * u_max))
        lo, hi = r.min_time_bracket
        assert r.payload is None and r.min_time_payload == payload
        assert r.min_time == lo and hi < lo and lo - hi <= 0.03 + 1e-12
        assert lo >= t_star * (1 - 5e-3) and hi <= t_star * (1 + 5e-3), (r.min_time_bracket, t_star)
        assert load_result(tmp_path / "m" / r.directory / "min-time").kind == "min-time"


def test_bad_input_fails_before_any_work(task, tmp_path):
    out = tmp_path / "never"
    with pytest.raises(TaskError, match="sweep point"):
        maxload.sweep(task, grid={"cost.R": [[1e-4], [0.0]]}, out=out)
    assert not out.exists()
    with pytest.raises(InvalidValueError, match="payload"):
        maxload.sweep(task, final_times=[1.0], what=["min_time"])
    with pytest.raises(InvalidValueError, match="what"):
        maxload.sweep(task, final_times=[1.0], what=["fastest"])
    with pytest.raises(InvalidValueError, match="workers"):
        maxload.sweep(task, final_times=[1.0], workers=0)
    with pytest.raises(InvalidValueError, match="executor"):
        maxload.sweep(task, final_times=[1.0], executor="dask")
    with pytest.raises(InvalidValueError, match="bracketing"):
        maxload.sweep(task, final_times=[1.0], bracketing="bisect")


def test_top_level_names():
    assert maxload.sweep is maxload.study.sweep
    for name in ("sweep", "SweepResult", "SweepInterrupted"):
        assert name in maxload.__all__
