"""Tests of a sweep on an executor that has no worker left: it ends, it does not hang.

A Dask cluster whose workers all died and were not restarted (or that never had
one) keeps its tasks pending; the driver asks how many workers there are while it
waits, and after ``no_worker_timeout`` seconds without any the points not finished
become error rows and the sweep returns.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest

import maxload
import maxload.search.sweep as driver
from maxload.errors import InvalidValueError
from maxload.search.points import SweepPoint, SweepRow
from maxload.search.sweep import sweep
from maxload.study import dask_local_cluster
from maxload.study.executors import as_executor, workers_alive


def _points(n):
    return [SweepPoint(document={}, final_time=float(i + 1), key=f"p{i}") for i in range(n)]


def _row(point):
    return SweepRow(
        final_time=point.final_time, payload=point.final_time, success=True, key=point.key
    )


@pytest.fixture()
def quick_poll(monkeypatch):
    monkeypatch.setattr(driver, "POLL", 0.02)


def test_points_are_given_up_when_the_executor_has_no_worker(quick_poll):
    release = threading.Event()

    def stuck(point, store=None):  # a point that never finishes: its worker is gone
        release.wait(10)
        return _row(point)

    pool = ThreadPoolExecutor(max_workers=1)
    try:
        t0 = time.monotonic()
        rows = sweep(
            _points(3), executor=pool, run=stuck, workers_alive=lambda: 0, no_worker_timeout=0.2
        )
        waited = time.monotonic() - t0
    finally:
        release.set()
        pool.shutdown(wait=True)
    assert sorted(r.key for r in rows) == ["p0", "p1", "p2"]
    assert all(r.error and r.error.startswith("NoWorker") and not r.success for r in rows)
    assert "0.2 s" in rows[0].error
    # the running point counts as started once, the queued ones never ran
    assert {r.key: r.attempts for r in rows} == {"p0": 1, "p1": 0, "p2": 0}
    assert 0.2 <= waited < 5


def test_slow_points_are_awaited_while_a_worker_is_alive(quick_poll):
    def slow(point, store=None):
        time.sleep(0.15)
        return _row(point)

    calls = []

    def alive():
        calls.append(1)
        return 1

    with ThreadPoolExecutor(max_workers=1) as pool:
        rows = sweep(
            _points(3), executor=pool, run=slow, workers_alive=alive, no_worker_timeout=0.05
        )
    assert all(r.error is None and r.success for r in rows) and len(rows) == 3
    assert calls  # it did ask, and a live worker kept it waiting past the timeout


def test_a_worker_that_comes_back_resets_the_clock(quick_poll):
    answers = iter([0, 0, 1] + [0] * 3 + [1] * 1000)

    def slow(point, store=None):
        time.sleep(0.3)
        return _row(point)

    with ThreadPoolExecutor(max_workers=1) as pool:
        rows = sweep(
            _points(1),
            executor=pool,
            run=slow,
            workers_alive=lambda: next(answers),
            no_worker_timeout=0.1,
        )
    # 0.04 s and then 0.06 s without a worker, each shorter than the timeout
    assert [r.error for r in rows] == [None]


def test_an_unknown_count_is_not_no_worker(quick_poll):
    def slow(point, store=None):
        time.sleep(0.2)
        return _row(point)

    with ThreadPoolExecutor(max_workers=1) as pool:
        rows = sweep(
            _points(2), executor=pool, run=slow, workers_alive=lambda: None, no_worker_timeout=0.01
        )
    assert all(r.error is None for r in rows)


def test_only_a_dask_executor_has_a_probe():
    with ProcessPoolExecutor(max_workers=1) as pool:
        assert workers_alive(pool) is None
    assert workers_alive(None) is None


def test_a_dask_cluster_without_workers_ends_the_sweep(monkeypatch, tmp_path):
    pytest.importorskip("distributed")
    monkeypatch.setattr(driver, "POLL", 0.2)
    with dask_local_cluster(1) as client:
        probe = workers_alive(as_executor(client))
        assert probe is not None and probe() == 1
        client.cluster.scale(0)
        deadline = time.monotonic() + 30
        while client.scheduler_info()["workers"] and time.monotonic() < deadline:
            time.sleep(0.1)
        assert probe() == 0
        result = maxload.sweep(
            "single-link",
            final_times=[1.0, 1.1],
            executor=client,
            out=tmp_path / "s",
            certify=False,
            bracketing="direct",
            figures=False,
            no_worker_timeout=1.0,
        )
    assert [r.error.split(":")[0] for r in result] == ["NoWorker", "NoWorker"]
    assert not result.success
    # the partial study on disk is resumable: both points are failed, not finished
    again = maxload.SweepResult.read(tmp_path / "s")
    assert len(again) == 2 and all(r.error for r in again)


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), "60", True])
def test_a_bad_no_worker_timeout_is_refused(bad):
    with pytest.raises(InvalidValueError, match="no_worker_timeout"):
        maxload.sweep("single-link", final_times=[1.0], no_worker_timeout=bad)
