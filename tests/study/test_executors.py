"""Tests of the executors of a sweep: the same answers everywhere, and workers that die.

The same small sweep runs serially, on 2 processes and on a real Dask
``LocalCluster`` of 2 worker processes, and gives identical payloads and
brackets.  Worker deaths are real: the work unit of :mod:`_killer` SIGKILLs its
own process, in a process pool and in a Dask worker; the driver must lose only
that point, run it once more, and finish the others.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

import maxload
from maxload.errors import MissingDependencyError
from maxload.search.points import SweepPoint
from maxload.search.sweep import ATTEMPTS, sweep
from maxload.study import ProcessPool, dask_local_cluster
from maxload.study.executors import as_executor, require_distributed
from maxload.task import load_task

HERE = Path(__file__).resolve().parent
TASK = "single-link"
FAST = {"certify": False, "bracketing": "direct"}
#: Final times whose direct bracketing agrees with Fig. 1 at once (2 probes) [s].
CHEAP = [0.9, 1.0, 1.1]


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    with dask_local_cluster(2) as client:
        yield client


def answers(result):
    return [(r.key, r.payload, r.bracket, r.status) for r in result]


def test_same_answers_serially_on_two_processes_and_on_dask(cluster):
    task = load_task(TASK)
    serial = maxload.sweep(task, final_times=CHEAP, **FAST)
    pooled = maxload.sweep(task, final_times=CHEAP, workers=2, **FAST)
    dasked = maxload.sweep(task, final_times=CHEAP, executor=cluster, **FAST)
    assert serial.success and pooled.success and dasked.success
    assert all(r.payload > 0 for r in serial)
    assert answers(pooled) == answers(serial)
    assert answers(dasked) == answers(serial)
    # the executor form of the client is accepted as it is
    again = maxload.sweep(task, final_times=CHEAP[:1], executor=cluster.get_executor(), **FAST)
    assert answers(again) == answers(serial)[:1]


def _points(keys, marks):
    return [
        SweepPoint(document={"marks": str(marks)}, final_time=float(i + 1), key=k)
        for i, k in enumerate(keys)
    ]


@pytest.fixture()
def killer(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))  # spawned pool workers inherit sys.path
    import _killer

    return _killer


def test_a_dead_worker_costs_only_its_point_which_is_retried_once(killer, tmp_path):
    keys = ["ok-1", "die-once-2", "ok-3", "ok-4", "ok-5"]
    pool = ProcessPool(2)
    try:
        rows = sweep(
            _points(keys, tmp_path),
            executor=pool.current,
            rebuild=pool.rebuild,
            run=killer.fake_or_die,
        )
    finally:
        pool.shutdown()
    by_key = {r.key: r for r in rows}
    assert sorted(by_key) == sorted(keys) and len(rows) == len(keys)
    assert all(r.error is None and r.payload == r.final_time for r in rows)
    assert by_key["die-once-2"].attempts == 2 and pool.rebuilt == 1
    assert sum(r.attempts > 1 for r in rows) <= 2  # at most the point running beside it too


def test_a_point_that_kills_every_worker_is_an_error_row(killer, tmp_path):
    keys = ["ok-1", "die-always-2", "ok-3"]
    pool = ProcessPool(2)
    try:
        rows = sweep(
            _points(keys, tmp_path),
            executor=pool.current,
            rebuild=pool.rebuild,
            run=killer.fake_or_die,
        )
    finally:
        pool.shutdown()
    by_key = {r.key: r for r in rows}
    assert sorted(by_key) == sorted(keys)
    bad = by_key["die-always-2"]
    assert bad.error.startswith("WorkerDied") and bad.attempts == ATTEMPTS
    assert bad.payload is None and not bad.success
    assert all(by_key[k].error is None and by_key[k].payload > 0 for k in ("ok-1", "ok-3"))


def test_without_a_rebuild_the_lost_points_are_error_rows(killer, tmp_path):
    keys = ["die-once-1", "ok-2", "ok-3"]
    pool = ProcessPool(2)
    try:
        rows = sweep(_points(keys, tmp_path), executor=pool.current, run=killer.fake_or_die)
    finally:
        pool.shutdown()
    assert sorted(r.key for r in rows) == sorted(keys)
    assert {r.key for r in rows if r.error} >= {"die-once-1"}
    assert all("BrokenExecutor" in r.error for r in rows if r.error)


@pytest.mark.skipif(
    os.environ.get("MAXLOAD_SLOW_TESTS") != "1",
    reason="slow (two worker restarts: 20-110 s) and at the mercy of Dask's nanny restarting a "
    "SIGKILLed worker, which it once did not in a loaded full run; test_no_worker.py covers a "
    "cluster left without workers. Set MAXLOAD_SLOW_TESTS=1",
)
@pytest.mark.timeout(240)
def test_dask_killed_worker_costs_only_its_point(killer, tmp_path):
    pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(killer)  # Dask workers cannot import it by name
    try:
        with dask_local_cluster(2) as own:  # a cluster of its own: its workers get killed
            points = _points(["ok-1", "die-once-2", "die-always-3"], tmp_path)
            rows = sweep(points, executor=as_executor(own), run=killer.fake_or_die)
    finally:
        cloudpickle.unregister_pickle_by_value(killer)
    by_key = {r.key: r for r in rows}
    assert sorted(by_key) == ["die-always-3", "die-once-2", "ok-1"]
    assert by_key["ok-1"].error is None and by_key["ok-1"].payload == 1.0
    assert by_key["die-once-2"].error is None and by_key["die-once-2"].payload == 2.0
    assert by_key["die-once-2"].attempts == 2
    bad = by_key["die-always-3"]
    assert bad.error.startswith("WorkerDied") and bad.attempts == ATTEMPTS


def test_without_dask_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(MissingDependencyError, match=r"--dask .*'distributed'.*maxload\[dask\]"):
        require_distributed("--dask")
    with pytest.raises(MissingDependencyError, match=r"maxload\[dask\]"):
        with dask_local_cluster(2):
            pass
