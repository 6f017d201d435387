"""Design studies: the maximum payload at many final times, on any executor.

One point of a study (a task document and a final time) is the unit of work.
:func:`run_point` solves one point in whatever process it runs in: it rebuilds
the task from its document (the document travels, not a robot), re-times it,
runs :func:`~maxload.search.payload.max_payload` with the search rule given
explicitly, and returns a :class:`SweepRow`.  :func:`sweep` runs the points on
a :class:`concurrent.futures.Executor` (a process pool, a Dask
``client.get_executor()``, ...) or one after the other when there is none.

Where a point's result goes is the caller's choice: a *store* (any picklable
object with ``prepare(directory, task)`` returning a search callback, and
``write(directory, result, task)``; :class:`maxload.results.directory.ResultStore`
writes result directories) receives it.  The search layer itself writes no files.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from maxload.search.payload import PayloadResult, Probe
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Name of a point's result directory inside the study's: ``tf-<final time>``.
POINT_DIRECTORY = "tf-{final_time:.6g}"

#: Whether this process is solving a point now, and whether it was told to stop
#: (see :func:`worker_initializer`).
_solving = False
_stopped = False


def _on_interrupt(signum: int, frame: Any) -> None:
    global _stopped
    _stopped = True
    if _solving:
        raise KeyboardInterrupt


def worker_initializer() -> None:
    """Initializer of a worker process: Ctrl-C stops the point it solves, not the worker.

    Ctrl-C on a terminal reaches every process of the foreground group; a worker
    then abandons its running point and refuses the points already queued to it
    (the driver cancels the others), but does not die with a traceback while it
    waits for work.
    """
    import signal

    signal.signal(signal.SIGINT, _on_interrupt)


class PointStore(Protocol):
    """Where :func:`run_point` puts a point's result (picklable: it travels to workers)."""

    def prepare(
        self, directory: str, task: Task
    ) -> Callable[[Probe, tuple[float, float]], None] | None:
        """Make ``directory`` ready; return the search callback (a checkpoint) or None."""

    def write(self, directory: str, result: PayloadResult, task: Task) -> None:
        """Write the finished search into ``directory``."""


@dataclass(frozen=True)
class SweepPoint:
    """One point of a study: the task document at one final time, and the search rule.

    Attributes
    ----------
    document : dict
        The task document (:attr:`maxload.task.Task.document`).
    final_time : float [s]
    source : str
        Where the document came from (for messages).
    base_dir : str or None
        The directory relative paths of the document (its URDF) are resolved in.
    robust, certify : bool
        :func:`~maxload.search.payload.max_payload`'s rule (``certify`` only when robust).
    bracketing : str
        ``"auto"``, ``"fig1"`` or ``"direct"`` (:func:`maxload.search.payload.resolve_bracketing`).
    directory : str or None
        Where the store writes the point's result.
    """

    document: dict
    final_time: float
    source: str = "<sweep>"
    base_dir: str | None = None
    robust: bool = True
    certify: bool = True
    bracketing: str = "auto"
    directory: str | None = None

    def task(self) -> Task:
        """The task of this point: rebuilt from the document, at :attr:`final_time`."""
        from maxload.task import task_from_dict

        base = Path(self.base_dir) if self.base_dir else None
        task = task_from_dict(self.document, source=self.source, base_dir=base)
        return task.with_final_time(self.final_time)


@dataclass
class SweepRow:
    """The outcome of one point.

    Attributes
    ----------
    final_time : float [s]
    payload : float or None [kg]
        None when no payload is feasible (or the point failed).
    success : bool
    status : int or None
        :attr:`PayloadResult.status`; None when the point raised.
    message : str
    probes : int
        Probes the search made.
    time : float [s]
        Wall time of the point.
    directory : str or None
        The point's result directory (its name, relative to the study's).
    error : str or None
        ``"Type: message"`` when the point raised instead of finishing.
    retries : int
    direct_payload : float or None [kg]
        The direct method's limit, when the search solved it.
    certified : bool or None
    bracket : [float, float] or None [kg]
        The final (feasible, infeasible) bracket.
    """

    final_time: float
    payload: float | None = None
    success: bool = False
    status: int | None = None
    message: str = ""
    probes: int = 0
    time: float = 0.0
    directory: str | None = None
    error: str | None = None
    retries: int = 0
    direct_payload: float | None = None
    certified: bool | None = None
    bracket: list[float] | None = None
    extra: dict[str, Any] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("extra")
        if out["bracket"] is None:
            out.pop("bracket")  # rows written before brackets were recorded have none
        out.update(self.extra)
        return out

    @classmethod
    def from_dict(cls, d: dict) -> SweepRow:
        """A row from its JSON dict (unknown keys are kept in :attr:`extra`)."""
        known = {f.name for f in fields(cls)} - {"extra"}
        return cls(
            **{k: v for k, v in d.items() if k in known},
            extra={k: v for k, v in d.items() if k not in known},
        )


def points_of(
    task: Task,
    final_times: Iterable[float],
    *,
    robust: bool,
    certify: bool,
    bracketing: str,
    directory: str | None = None,
) -> list[SweepPoint]:
    """The points of a study of ``task`` at ``final_times`` [s].

    ``directory`` is the study's result directory: each point then gets
    ``directory/tf-<final time>`` (:data:`POINT_DIRECTORY`).
    """
    base_dir = None
    if task.source and Path(task.source).is_file():
        base_dir = str(Path(task.source).resolve().parent)
    return [
        SweepPoint(
            document=task.document,
            final_time=float(tf),
            source=task.source,
            base_dir=base_dir,
            robust=robust,
            certify=certify,
            bracketing=bracketing,
            directory=None
            if directory is None
            else str(Path(directory) / POINT_DIRECTORY.format(final_time=float(tf))),
        )
        for tf in final_times
    ]


def run_point(point: SweepPoint, store: PointStore | None = None) -> SweepRow:
    """The maximum payload at one point; never raises an ``Exception`` (it becomes ``error``).

    ``KeyboardInterrupt`` is not caught: an interrupted point is no row.
    """
    from maxload.search.payload import max_payload

    global _solving
    if _stopped:
        raise KeyboardInterrupt
    _solving = True
    started = time.perf_counter()
    row = SweepRow(
        final_time=float(point.final_time),
        directory=None if point.directory is None else Path(point.directory).name,
    )
    try:
        task = point.task()
        callback = None
        if store is not None and point.directory is not None:
            callback = store.prepare(point.directory, task)
        res = max_payload(
            task,
            callback=callback,
            robust=point.robust,
            certify=point.certify and point.robust,
            bracketing=point.bracketing,
        )
        if store is not None and point.directory is not None:
            store.write(point.directory, res, task)
        row.payload = float(res.payload) if res.success else None
        row.success = bool(res.success)
        row.status = int(res.status)
        row.message = res.message
        row.probes = len(res.history)
        row.retries = int(res.retries)
        row.direct_payload = res.direct_payload
        row.certified = res.certified
        row.bracket = [float(res.bracket[0]), float(res.bracket[1])]
    except Exception as exc:  # reported in the row, not raised across processes
        log.debug("sweep point t_f = %g s failed", point.final_time, exc_info=True)
        row.error = f"{type(exc).__name__}: {exc}"
        row.message = row.error
    finally:
        _solving = False
    row.time = time.perf_counter() - started
    return row


def sweep(
    points: Sequence[SweepPoint],
    *,
    executor: Executor | None = None,
    store: PointStore | None = None,
    on_row: Callable[[SweepRow], None] | None = None,
) -> list[SweepRow]:
    """Run every point; return the rows in the order they finished.

    Parameters
    ----------
    points
        The points (:func:`points_of`).
    executor
        Where the points run; one after the other in this process when None.
        The executor is not shut down here (its owner does that).
    store
        Where each point's result goes (see :class:`PointStore`).
    on_row
        Called in this process with each row as it arrives.

    On any exception (Ctrl-C included) the points not yet started are
    cancelled and the exception propagates; the rows so far went to ``on_row``.
    """
    rows: list[SweepRow] = []

    def arrived(row: SweepRow) -> None:
        rows.append(row)
        if on_row is not None:
            on_row(row)

    if executor is None:
        for point in points:
            arrived(run_point(point, store))
        return rows
    futures: list[Future] = []
    try:
        futures = [executor.submit(run_point, point, store) for point in points]
        for fut in as_completed(futures):
            arrived(fut.result())
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return rows


__all__ = [
    "POINT_DIRECTORY",
    "PointStore",
    "SweepPoint",
    "SweepRow",
    "points_of",
    "run_point",
    "sweep",
    "worker_initializer",
]
