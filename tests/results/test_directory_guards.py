"""Result directories refuse what would lose data: another task's result, a second writer.

The library side of tests/cli/test_robustness.py's cases 15, 17 and 18
(:func:`maxload.results.directory.prepare_directory`, :func:`lock_directory`).
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from maxload.errors import ResultFileError
from maxload.results.directory import lock_directory, prepare_directory, release_locks
from maxload.results.names import LOCK_FILE, SUMMARY_FILE
from maxload.task import load_task


@pytest.fixture(autouse=True)
def _release():
    yield
    release_locks()


def test_another_tasks_result_needs_force(tmp_path):
    single, wheeled = load_task("single-link"), load_task("wheeled-2link")
    out = tmp_path / "res"
    prepare_directory(out, single, "tpbvp")
    release_locks()
    before = (out / SUMMARY_FILE).read_bytes()
    with pytest.raises(ResultFileError, match=r"single-link.*--force"):
        prepare_directory(out, wheeled, "tpbvp")
    assert (out / SUMMARY_FILE).read_bytes() == before
    prepare_directory(out, wheeled, "tpbvp", force=True)
    assert b"wheeled-2link" in (out / SUMMARY_FILE).read_bytes()


def test_the_same_process_may_prepare_twice(tmp_path):
    task = load_task("single-link")
    prepare_directory(tmp_path / "res", task, "tpbvp")
    prepare_directory(tmp_path / "res", task, "tpbvp")


def test_a_directory_locked_elsewhere_is_refused(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT)  # another open file: another writer
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ResultFileError, match="in use"):
            lock_directory(out)
    finally:
        os.close(fd)
    lock_directory(out)


@pytest.mark.parametrize("where", ["", "/proc/maxload-res"])
def test_unwritable_or_empty_directories_are_refused(where):
    with pytest.raises(ResultFileError):
        prepare_directory(Path(where) if where else "", load_task("single-link"), "tpbvp")
