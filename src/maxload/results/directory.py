"""Result directories: prepared, written, read back.

A *result directory* holds one run of maxload (names in :mod:`maxload.results.names`):

``summary.json``
    The run's :class:`~maxload.results.summary.Summary`: what was asked and what
    came out, with the task document itself, so the directory is
    self-contained.  It is written last: a directory is a result once its
    ``summary.json`` is.
``trajectory.npz``
    The solution (:mod:`maxload.results.npz`): a TPBVP solution with its solve_bvp
    mesh, or, for kind ``"direct"``, the collocation solution.
``direct_trajectory.npz``
    The direct method's solution beside the indirect one (``maxload solve --method both``).
``probes.json``
    The search checkpoint (:mod:`maxload.results.checkpoint`).
``robot.urdf``
    The URDF of the robot the run used, its meshes named so that it works from
    any directory (:func:`~maxload.model.portable.portable_urdf`:
    ``package://`` names of example-robot-data, absolute paths otherwise).
    :meth:`SavedResult.task` builds the robot from this copy whenever it is
    there, so a result moved or copied elsewhere verifies, plots and plays back
    after the original URDF is gone, with the robot it was solved with.
figures and ``playback.html``
    Written by :mod:`maxload.show`.

Every file is written atomically (:mod:`maxload._files`), so a reader sees the
old file or the new one, never half of one.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload._files import write_json, write_npz, write_text
from maxload.errors import ResultFileError
from maxload.results.checkpoint import SearchCheckpoint, read_json, write_probes
from maxload.results.names import (
    DIRECT_TRAJECTORY_FILE,
    LOCK_FILE,
    PLAYBACK_FILE,
    PROBES_FILE,
    ROBOT_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
    figure_files,
)
from maxload.results.npz import SavedDirectTrajectory, SavedTrajectory, trajectory_arrays
from maxload.results.sections import DirectSection, Timings, task_at
from maxload.results.summary import Summary

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult, PayloadResult, Probe
    from maxload.task import Task

log = logging.getLogger(__name__)


def is_result_directory(directory: str | os.PathLike[str]) -> bool:
    """Whether a directory holds a ``summary.json`` or ``probes.json`` of maxload."""
    d = Path(directory)
    return (d / SUMMARY_FILE).is_file() or (d / PROBES_FILE).is_file()


#: Lock files this process holds, by resolved directory (released by :func:`release_locks`).
_locks: dict[Path, int] = {}


def _cannot_write(d: Path, exc: OSError) -> ResultFileError:
    why = exc.strerror or type(exc).__name__
    return ResultFileError(f"{d}: cannot write the result directory ({why})")


def lock_directory(directory: str | os.PathLike[str]) -> Path:
    """Take the lock file of ``directory`` for this process (a no-op when it holds it).

    The lock (an ``flock`` on :data:`~maxload.results.names.LOCK_FILE`) is held
    until :func:`release_locks` or the end of the process, so two runs never
    write into one directory.

    Raises
    ------
    ResultFileError
        Another process holds the lock, or the lock file cannot be written.
    """
    d = Path(directory)
    key = d.resolve()
    if key in _locks:
        return d
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return d
    try:
        fd = os.open(d / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise _cannot_write(d, exc) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise ResultFileError(
            f"{d} is in use by another maxload run (its lock {LOCK_FILE} is held); "
            "wait for it to end or choose another --out"
        ) from None
    _locks[key] = fd
    return d


def release_lock(directory: str | os.PathLike[str]) -> None:
    """Release the lock of ``directory`` when this process holds it (a no-op otherwise)."""
    fd = _locks.pop(Path(directory).resolve(), None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


def release_locks() -> None:
    """Release every result-directory lock this process holds."""
    while _locks:
        _key, fd = _locks.popitem()
        with contextlib.suppress(OSError):
            os.close(fd)


def _other_task(d: Path, task: Task) -> str | None:
    """What ``d`` holds when it is the finished result of another task (None otherwise)."""
    path = d / SUMMARY_FILE
    if not path.is_file():
        return None
    try:
        record = Summary.from_dict(read_json(path), str(path))
    except Exception:  # an unreadable summary is no other task's result to protect
        return None
    if record.task_name == task.name:
        return None
    return f"a {record.kind} result of task {record.task_name!r} (status {record.status!r})"


def prepare_directory(
    directory: str | os.PathLike[str],
    task: Task,
    kind: str,
    *,
    resume: bool = False,
    command: Sequence[str] | None = None,
    stale: Sequence[str] = (),
    force: bool = False,
) -> Path:
    """Make ``directory`` ready for a new run, lock it and mark it ``"running"``.

    A missing directory is created; an existing one must be empty or a
    maxload result directory, and a result of another task is replaced only
    with ``force``.  The directory is locked (:func:`lock_directory`).  The
    files of an earlier run (its trajectories, figures, playback, the names in
    ``stale``, and the checkpoint unless ``resume``) are removed so the
    directory never mixes two runs.

    Raises
    ------
    ResultFileError
        ``directory`` is empty, a file, unwritable, in use by another run, a
        non-empty directory that is not a maxload result, or (without
        ``force``) another task's result.
    """
    if not str(directory):
        raise ResultFileError("the result directory is an empty path; name a directory")
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise ResultFileError(f"{d} exists and is not a directory")
    if d.is_dir() and any(p.name != LOCK_FILE for p in d.iterdir()) and not is_result_directory(d):
        raise ResultFileError(
            f"{d} is not empty and not a maxload result directory; choose another --out"
        )
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _cannot_write(d, exc) from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise ResultFileError(f"{d}: cannot write the result directory (permission denied)")
    lock_directory(d)
    other = None if force else _other_task(d, task)
    if other is not None:
        raise ResultFileError(
            f"{d} holds {other}; use --force to replace it, or choose another --out"
        )
    old = [
        TRAJECTORY_FILE,
        DIRECT_TRAJECTORY_FILE,
        PLAYBACK_FILE,
        ROBOT_FILE,
        *figure_files(),
        *stale,
    ]
    if not resume:
        old.append(PROBES_FILE)
    for name in old:
        with contextlib.suppress(FileNotFoundError):
            (d / name).unlink()
    write_robot_file(d, task)
    write_summary(d, Summary.running(task, kind, command))
    return d


def write_robot_file(directory: str | os.PathLike[str], task: Task) -> Path | None:
    """Write the copy of the task's robot URDF (``robot.urdf``); return its path.

    The meshes are renamed to work from any directory
    (:func:`~maxload.model.portable.portable_urdf`).  A robot without URDF text
    (built from a Pinocchio model) has no copy: None, and an old copy is removed.
    """
    from maxload.model.portable import portable_urdf

    path = Path(directory) / ROBOT_FILE
    robot = task.robot
    if not robot.urdf_xml:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        return None
    where = None if robot.urdf_path is None else Path(robot.urdf_path).resolve().parent
    return write_text(path, portable_urdf(robot.urdf_xml, where))


def write_summary(directory: str | os.PathLike[str], summary: Summary) -> Path:
    """Write ``summary.json`` atomically; return its path."""
    return write_json(Path(directory) / SUMMARY_FILE, summary.to_dict())


def _write_trajectory(path: Path, solution: Any, task: Task) -> None:
    if solution is not None:
        write_npz(path, trajectory_arrays(solution, task))
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def write_result(
    directory: str | os.PathLike[str],
    result: PayloadResult | MinTimeResult | TPBVPResult,
    task: Task,
    *,
    verification: Any = None,
    timings: Timings | dict | None = None,
    command: Sequence[str] | None = None,
    direct: DirectResult | None = None,
    direct_verification: Any = None,
    direct_timings: Timings | dict | None = None,
) -> Summary:
    """Write a finished run into ``directory``: trajectories, checkpoint, then summary.

    ``summary.json`` is written last, so a directory whose summary says
    ``"complete"`` has all its files.  ``direct`` is the direct method run
    beside a maximum-payload search (its solution goes to
    ``direct_trajectory.npz``, its section and the comparison into the summary).
    """
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    write_robot_file(d, task)
    sol = result if isinstance(result, TPBVPResult) else result.solution
    _write_trajectory(d / TRAJECTORY_FILE, sol, task)
    section = None
    if direct is not None:
        solved = direct if direct.success else None
        _write_trajectory(d / DIRECT_TRAJECTORY_FILE, solved, task)
        section = DirectSection.of(
            direct,
            direct_verification,
            timings=direct_timings,
            trajectory=DIRECT_TRAJECTORY_FILE if solved is not None else None,
        )
    if not isinstance(result, TPBVPResult):
        kind = "min-time" if isinstance(result, MinTimeResult) else "max-payload"
        write_probes(
            d,
            result.history,
            task,
            kind=kind,
            bracket=tuple(result.bracket),
            payload=result.payload if kind == "min-time" else None,
        )
    summary = Summary.of_result(
        result,
        task,
        verification=verification,
        timings=timings,
        command=command,
        direct=section,
    )
    write_summary(d, summary)
    log.info("wrote result %s (%s)", d, summary.status)
    return summary


def write_direct_result(
    directory: str | os.PathLike[str],
    result: DirectResult,
    task: Task,
    *,
    verification: Any = None,
    timings: Timings | dict | None = None,
    command: Sequence[str] | None = None,
) -> Summary:
    """Write a direct-method run into ``directory``: trajectory (when solved), then summary."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    write_robot_file(d, task)
    _write_trajectory(d / TRAJECTORY_FILE, result if result.success else None, task)
    summary = Summary.of_direct(
        result, task, verification=verification, timings=timings, command=command
    )
    write_summary(d, summary)
    log.info("wrote direct result %s (%s)", d, summary.status)
    return summary


def write_interrupted(
    directory: str | os.PathLike[str],
    task: Task,
    probes: Sequence[Probe],
    bracket: tuple[float, float],
    **kwargs: Any,
) -> Summary:
    """Write the summary of a search stopped before its end (see :meth:`Summary.interrupted`)."""
    summary = Summary.interrupted(task, probes, bracket, **kwargs)
    write_robot_file(directory, task)
    write_summary(directory, summary)
    return summary


@dataclass(frozen=True)
class ResultStore:
    """Result directories for the points of a study (:func:`maxload.search.sweep.sweep`).

    Picklable and stateless, so it travels to worker processes with the points.
    """

    def prepare(self, directory: str, task: Task) -> SearchCheckpoint:
        prepare_directory(directory, task, "max-payload")
        return SearchCheckpoint(directory, task)

    def write(self, directory: str, result: PayloadResult, task: Task) -> None:
        write_result(directory, result, task)


def describe_files(directory: str | os.PathLike[str]) -> list[Path]:
    """The files of a result directory (no temporary files), sorted."""
    d = Path(directory)
    return sorted(p for p in d.iterdir() if p.is_file() and not p.name.startswith("."))


# ------------------------------------------------------------------ reading
@dataclass(repr=False)
class SavedResult:
    """A result directory read by :func:`load_result`.

    Attributes
    ----------
    path : Path
    record : Summary
        The typed contents of ``summary.json``.
    """

    path: Path
    record: Summary
    _trajectory: SavedTrajectory | SavedDirectTrajectory | None = field(default=None)

    def __repr__(self) -> str:
        head = f"SavedResult({str(self.path)!r}, {self.kind}: {self.status}"
        if not math.isnan(self.payload):
            head += f", m_p = {self.payload:.6g} kg"
        if not math.isnan(self.final_time):
            head += f", t_f = {self.final_time:.6g} s"
        return head + f", task {self.task_name!r})"

    @property
    def summary(self) -> dict:
        """``summary.json`` as a dict (:attr:`record` is the typed form)."""
        return self.record.to_dict()

    @property
    def kind(self) -> str:
        """``"max-payload"``, ``"tpbvp"``, ``"min-time"``, ``"sweep"`` or ``"direct"``."""
        return self.record.kind

    @property
    def status(self) -> str:
        """``"complete"``, ``"infeasible"``, ``"running"`` or ``"interrupted"``."""
        return self.record.status

    @property
    def payload(self) -> float:
        """The payload [kg] (NaN when none)."""
        p = self.record.payload
        return math.nan if p is None else float(p)

    @property
    def final_time(self) -> float:
        """The final time [s] (NaN when none)."""
        t = self.record.final_time
        return math.nan if t is None else float(t)

    @property
    def task_name(self) -> str:
        return self.record.task_name

    @property
    def has_trajectory(self) -> bool:
        """Whether the run saved a solution."""
        return bool(self.record.trajectory)

    @property
    def probes(self) -> list[Probe]:
        """The probes of the search, in order."""
        return list(self.record.probes)

    def require_trajectory(self) -> None:
        """Raise ResultFileError, saying why, when the result holds no solution."""
        if self.has_trajectory:
            return
        if self.kind == "sweep":
            subs = [r.directory for r in self.record.rows or () if r.directory]
            hint = f"; use one of its final-time results: {', '.join(subs)}" if subs else ""
            raise ResultFileError(f"{self.path} is a sweep and holds no single trajectory{hint}")
        raise ResultFileError(
            f"{self.path} holds no trajectory (status {self.status!r}: {self.record.message})"
        )

    def require_tpbvp(self) -> None:
        """Raise ResultFileError unless the result holds a TPBVP solution (with its mesh)."""
        if self.kind == "direct":
            raise ResultFileError(
                f"{self.path} is a direct-method result: a collocation solution with no "
                "TPBVP mesh (its open-loop replay is the 'verification' of "
                f"its {SUMMARY_FILE}; 'maxload plot' draws it)"
            )
        self.require_trajectory()

    def solution(self, task: Task | None = None) -> SavedTrajectory | SavedDirectTrajectory:
        """The saved solution as a :class:`~maxload.trajectory.Trajectory` (read once).

        Nothing is solved: a TPBVP solution evaluates solve_bvp's interpolant
        rebuilt from the stored mesh, a direct one interpolates its collocation
        points.  ``task`` is accepted for older callers and not used.

        Raises
        ------
        ResultFileError
            No trajectory in this result, or a corrupt file.
        """
        del task
        self.require_trajectory()
        if self._trajectory is None:
            path = self.path / str(self.record.trajectory)
            cls = SavedDirectTrajectory if self.kind == "direct" else SavedTrajectory
            traj = cls.load(path, self.task_name)
            traj.info = dict(self.record.solution or {})
            self._trajectory = traj
        return self._trajectory

    def trajectory(self) -> SavedTrajectory:
        """The saved TPBVP solution (see :meth:`solution`).

        Raises
        ------
        ResultFileError
            A direct result, no trajectory, or a corrupt file.
        """
        self.require_tpbvp()
        return self.solution()  # type: ignore[return-value]

    def direct_trajectory(self) -> SavedDirectTrajectory:
        """The saved solution of a ``"direct"`` result, or the direct one beside a search.

        Raises
        ------
        ResultFileError
            Neither a direct result nor a search with a direct solution, or a corrupt file.
        """
        if self.kind == "direct":
            self.require_trajectory()
            return self.solution()  # type: ignore[return-value]
        sec = self.record.direct
        if sec is None or not sec.trajectory:
            raise ResultFileError(f"{self.path} is not a direct-method result ({self.kind})")
        traj = SavedDirectTrajectory.load(self.path / sec.trajectory, self.task_name)
        traj.info = dict(sec.solution or {})
        return traj

    def task(self) -> Task:
        """The task of the run, rebuilt from the stored task record, at the run's final time.

        The robot comes from the directory's ``robot.urdf`` when it is there (always for
        results written by this version), else from the task document
        (:meth:`~maxload.results.sections.TaskRecord.task`).
        """
        task = self.record.task.task(str(self.path), self.path)
        tf = self.record.final_time
        if self.has_trajectory:
            tf = self.solution().final_time
        return task if tf is None else task_at(task, float(tf))


def load_result(directory: str | os.PathLike[str]) -> SavedResult:
    """Read a result directory.

    Raises
    ------
    ResultFileError
        The path is not a directory, or holds no readable maxload ``summary.json``.
    """
    d = Path(directory)
    if not d.exists():
        raise ResultFileError(f"{d}: no such result directory")
    if not d.is_dir():
        raise ResultFileError(f"{d} is not a result directory (it is a file)")
    path = d / SUMMARY_FILE
    if not path.is_file():
        raise ResultFileError(f"{d} is not a maxload result directory (no {SUMMARY_FILE})")
    return SavedResult(d, Summary.from_dict(read_json(path), str(path)))


__all__ = [
    "ResultStore",
    "SavedResult",
    "describe_files",
    "is_result_directory",
    "load_result",
    "lock_directory",
    "prepare_directory",
    "release_lock",
    "release_locks",
    "write_direct_result",
    "write_interrupted",
    "write_result",
    "write_robot_file",
    "write_summary",
]
