"""Tests of :mod:`maxload.search.sweep`: one point, and the driver serial or on an executor."""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor

import pytest

from maxload.results.directory import ResultStore, load_result
from maxload.search.sweep import SweepPoint, SweepRow, points_of, run_point, sweep
from maxload.task import load_task

TASK = "single-link"
RULE = {"robust": True, "certify": False, "bracketing": "fig1"}


@pytest.fixture(scope="module")
def task():
    return load_task(TASK)


def test_point_carries_the_document_and_rebuilds_the_task(task):
    (point,) = points_of(task, [0.9], **RULE)
    assert point.document == task.document and point.final_time == 0.9
    assert point.task().final_time == 0.9 and point.task().name == TASK


def test_run_point_writes_its_directory(task, tmp_path):
    (point,) = points_of(task, [1.0], **RULE, directory=str(tmp_path))
    row = run_point(point, ResultStore())
    assert row.success and row.payload > 0 and row.error is None
    assert row.bracket[0] == row.payload < row.bracket[1]
    assert row.directory == "tf-1" and load_result(tmp_path / "tf-1").payload == row.payload
    assert SweepRow.from_dict(row.to_dict()) == row


def test_serial_and_executor_give_the_same_rows(task):
    points = points_of(task, [0.8, 1.0], **RULE)
    serial = sweep(points)
    seen: list[SweepRow] = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        pooled = sweep(points, executor=pool, on_row=seen.append)
    assert seen == pooled
    by_tf = {r.final_time: r.payload for r in pooled}
    assert by_tf == {r.final_time: r.payload for r in serial}


def test_a_failing_point_is_a_row_not_an_exception(task):
    (point,) = points_of(task, [1.0], **RULE)
    bad = type(point)(document={"name": "broken"}, final_time=1.0)
    row = run_point(bad)
    assert not row.success and row.error and row.payload is None


class _Interrupting:
    """An executor whose second future raises KeyboardInterrupt; it records cancellations."""

    def __init__(self) -> None:
        self.futures: list[Future] = []

    def submit(self, fn, *args):
        fut: Future = Future()
        if len(self.futures) == 1:
            fut.set_exception(KeyboardInterrupt())
        self.futures.append(fut)
        return fut


def test_ctrl_c_cancels_the_pending_points(task):
    ex = _Interrupting()
    with pytest.raises(KeyboardInterrupt):
        sweep(points_of(task, [0.8, 0.9, 1.0], **RULE), executor=ex)  # type: ignore[arg-type]
    assert ex.futures[0].cancelled() and ex.futures[2].cancelled()


def test_a_stopped_worker_refuses_the_points_queued_to_it(task, monkeypatch):
    """Ctrl-C in a worker between points: the points already queued to it do not start."""
    import signal

    from maxload.search import sweep as module

    monkeypatch.setattr(module, "_stopped", False)
    module._on_interrupt(signal.SIGINT, None)  # while idle: only remembered
    (point,) = points_of(task, [1.0], **RULE)
    with pytest.raises(KeyboardInterrupt):
        run_point(point)


class KilledWorker(Exception):
    """Named as Dask's: the worker running the task died."""


class _Killing:
    """An executor that runs each call at once, except that the points in ``kill`` (by
    key) fail with KilledWorker on their first ``kill[key]`` submissions; it records
    the keys submitted."""

    def __init__(self, kill: dict[str, int]) -> None:
        self.kill = dict(kill)
        self.submitted: list[str] = []

    def submit(self, fn, point, store):
        fut: Future = Future()
        self.submitted.append(point.key)
        if self.kill.get(point.key, 0) > 0:
            self.kill[point.key] -= 1
            fut.set_exception(KilledWorker(f"worker died running {point.key}"))
        else:
            fut.set_result(fn(point, store))
        return fut


def _fake(point, store=None) -> SweepRow:
    return SweepRow(final_time=point.final_time, payload=point.final_time, key=point.key)


def test_killed_worker_points_run_again_alone_and_twice_killed_is_an_error():
    points = [
        SweepPoint(document={}, final_time=tf, key=k)
        for tf, k in zip([1.0, 2.0, 3.0], ["ok", "once", "always"], strict=True)
    ]
    ex = _Killing({"once": 1, "always": 99})
    rows = {r.key: r for r in sweep(points, executor=ex, run=_fake)}  # type: ignore[arg-type]
    assert rows["ok"].error is None and rows["ok"].attempts == 1
    assert rows["once"].error is None and rows["once"].attempts == 2 and rows["once"].payload == 2
    assert rows["always"].error.startswith("WorkerDied") and rows["always"].attempts == 2
    assert ex.submitted.count("always") == 2  # run once more, then given up
