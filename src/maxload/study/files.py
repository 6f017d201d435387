"""The result directory of a study: ``points/``, ``sweep.csv`` and ``summary.json``.

Layout of ``OUT``::

    OUT/summary.json        the study (kind "sweep"): its rows, grid and rule
    OUT/sweep.csv           the same rows as CSV (SweepResult.to_csv)
    OUT/points/<key>/       each point's own result directory (kind "max-payload"),
    OUT/points/<key>/min-time/   and its minimum-time result when asked for
    OUT/payload_vs_*.png|svg, OUT/payload_map.png|svg   the figures

``summary.json`` and ``sweep.csv`` are rewritten (atomically) each time a point
finishes, so a study stopped at any moment (Ctrl-C, a killed driver) leaves a
valid partial sweep.  Resuming reads the rows of ``summary.json``: a point whose
row finished (feasible or not) and whose directory holds its ``summary.json``
is kept; a failed, lost or missing one is run again.  A study is resumed only
with the same task document, search rule and answers (their digest is stored).
"""

from __future__ import annotations

import contextlib
import logging
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload.errors import ResultFileError
from maxload.results.checkpoint import SearchCheckpoint, read_json
from maxload.results.directory import (
    lock_directory,
    prepare_directory,
    release_lock,
    write_result,
    write_summary,
)
from maxload.results.names import COMPLETE, INFEASIBLE, SUMMARY_FILE
from maxload.results.summary import Summary
from maxload.search.points import MIN_TIME_DIRECTORY, SweepRow

if TYPE_CHECKING:
    from maxload.search.payload import MinTimeResult, PayloadResult
    from maxload.study.result import SweepResult
    from maxload.task import Task

log = logging.getLogger(__name__)

#: The points' directories inside a study's.
POINTS_DIRECTORY = "points"
#: The rows as CSV.
SWEEP_CSV = "sweep.csv"
#: Statuses of a finished point's ``summary.json``.
FINISHED = (COMPLETE, INFEASIBLE)


@dataclass(frozen=True)
class PointDirectories:
    """The store of the points (:class:`~maxload.search.points.PointStore`), run in workers.

    Each point's directory is a result directory of its own.  Its lock is let go
    as soon as it is prepared: the study's directory, locked by the driver,
    already keeps other runs out, and a worker solving many points would
    otherwise hold a file open for each.
    """

    def prepare(self, directory: str, task: Task) -> SearchCheckpoint:
        prepare_directory(directory, task, "max-payload")
        release_lock(directory)
        return SearchCheckpoint(directory, task)

    def write(self, directory: str, result: PayloadResult, task: Task) -> None:
        write_result(directory, result, task)

    def write_min_time(self, directory: str, result: MinTimeResult, task: Task) -> None:
        prepare_directory(directory, task, "min-time")
        release_lock(directory)
        write_result(directory, result, task)


def _finished_on_disk(out: Path, row: SweepRow, what: Sequence[str]) -> bool:
    """Whether a row finished and its point's result directories say so."""
    if row.error is not None or not row.directory:
        return False
    paths = []
    if "max_payload" in what:
        paths.append(out / row.directory / SUMMARY_FILE)
    if "min_time" in what:
        paths.append(out / row.directory / MIN_TIME_DIRECTORY / SUMMARY_FILE)
    try:
        return all(read_json(p).get("status") in FINISHED for p in paths)
    except Exception:  # missing or unreadable: run the point again
        return False


class SweepFiles:
    """The driver's side of a study's directory (module docstring).

    Parameters
    ----------
    out
        The study's directory.
    task
        The study's task.
    meta
        What identifies the study beyond its points (``digest``, ``grid``,
        ``parameters``, ``what``, the rule); written into ``summary.json``.
    final_times : [s]
        The final times of the study's points.
    command
        The command line, recorded in the summary.
    """

    def __init__(
        self,
        out: str | Path,
        task: Task,
        meta: dict[str, Any],
        final_times: Sequence[float],
        command: Sequence[str] | None,
    ) -> None:
        self.out = Path(out)
        self.task = task
        self.meta = meta
        self.final_times = sorted({float(t) for t in final_times})
        self.command = None if command is None else list(command)

    @property
    def points(self) -> Path:
        return self.out / POINTS_DIRECTORY

    def start(self, *, resume: bool, force: bool) -> dict[str, SweepRow]:
        """Prepare and lock the directory; return the finished rows to keep, by key.

        Raises
        ------
        ResultFileError
            The directory cannot hold the study (see
            :func:`~maxload.results.directory.prepare_directory`), or ``resume``
            finds a study of another task document, rule or answers there.
        """
        kept: dict[str, SweepRow] = {}
        if resume and (self.out / SUMMARY_FILE).is_file():
            lock_directory(self.out)
            kept = self._previous()
        prepare_directory(
            self.out,
            self.task,
            "sweep",
            resume=resume,
            command=self.command,
            stale=[SWEEP_CSV],
            force=force,
        )
        if not resume and self.points.is_dir():  # never mix the points of two runs
            shutil.rmtree(self.points)
        self.points.mkdir(exist_ok=True)
        return kept

    def _previous(self) -> dict[str, SweepRow]:
        path = self.out / SUMMARY_FILE
        try:
            old = Summary.from_dict(read_json(path), str(path))
        except ResultFileError:
            raise
        except Exception as exc:
            raise ResultFileError(f"{path}: cannot resume from it ({exc})") from None
        if old.kind != "sweep":
            raise ResultFileError(
                f"{self.out} holds a {old.kind} result, not a sweep; choose another --out"
            )
        if old.extra.get("digest") != self.meta["digest"]:
            raise ResultFileError(
                f"{self.out} holds a sweep of another task document, search rule or answers; "
                "run without resume to start over, or choose another --out"
            )
        kept = {}
        for row in old.rows or ():
            if row.key and _finished_on_disk(self.out, row, self.meta["what"]):
                kept[row.key] = row
        log.info("resuming %s: %d finished points kept", self.out, len(kept))
        return kept

    def update(self, result: SweepResult, status: str, total: float | None = None) -> None:
        """Write ``sweep.csv`` then ``summary.json`` for the rows so far."""
        result.to_csv(self.out / SWEEP_CSV)
        rows = result.rows
        summary = Summary.of_sweep(
            self.task,
            rows,
            self.final_times,
            status=status,
            timings=None if total is None else {"total": total},
            command=self.command,
        )
        feasible = sum(r.payload is not None for r in rows)
        tail = "" if status == COMPLETE else f" ({len(rows)} done, {status})"
        summary.message = f"{feasible} of {result.points} points feasible{tail}"
        summary.extra.update(self.meta)
        summary.extra["points"] = result.points
        write_summary(self.out, summary)

    def close(self) -> None:
        """Let the directory's lock go."""
        with contextlib.suppress(OSError):
            release_lock(self.out)


__all__ = ["FINISHED", "POINTS_DIRECTORY", "SWEEP_CSV", "PointDirectories", "SweepFiles"]
