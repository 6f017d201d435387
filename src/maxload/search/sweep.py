"""Design studies: the maximum payload (and the minimum time) at many points, on any executor.

One point of a study (a task document, its final time, the search rule) is the
unit of work.  :func:`run_point` solves one point in whatever process it runs
in: it rebuilds the task from its document (the document travels, not a robot),
runs :func:`~maxload.search.payload.max_payload` with the search rule given
explicitly, and, when asked, :func:`~maxload.search.min_time.min_time` at the
point's min-time payload, and returns a :class:`SweepRow`.  :func:`sweep` runs
the points on a :class:`concurrent.futures.Executor` (a process pool, a Dask
``client.get_executor()``, ...) or one after the other when there is none; a
worker process that dies costs only the point it solved, which is run once
more (see :func:`sweep`).

Where a point's result goes is the caller's choice: a *store* (any picklable
object with ``prepare(directory, task)`` returning a search callback, and
``write(directory, result, task)``; :class:`maxload.results.directory.ResultStore`
writes result directories) receives it.  The search layer itself writes no files.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, CancelledError, Executor, Future
from concurrent.futures import wait as wait_futures
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload.search.points import (
    MIN_TIME_DIRECTORY,
    POINT_DIRECTORY,
    WHAT,
    PointStore,
    SweepPoint,
    SweepRow,
    points_of,
    points_of_grid,
)

if TYPE_CHECKING:
    from maxload.search.payload import MinTimeResult, PayloadResult

log = logging.getLogger(__name__)

#: How often a point is run when the worker solving it dies [1]: once more.
ATTEMPTS = 2
#: Exceptions (by class name: Dask is optional) that say a point's worker died.
KILLED = ("KilledWorker",)
#: How long the driver waits for a point before it asks whether any worker is left [s].
POLL = 2.0
#: How long an executor may have no worker at all before its points are given up [s].
NO_WORKER_TIMEOUT = 120.0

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


def _nominal_time(point: SweepPoint) -> float:
    """The point's final time [s] before its task is built (0 when its document has none)."""
    if point.final_time is not None:
        return float(point.final_time)
    try:
        return float(point.document.get("final_time", 0.0))
    except (TypeError, ValueError):
        return 0.0


def _fill_max_payload(row: SweepRow, res: PayloadResult) -> None:
    row.payload = float(res.payload) if res.success else None
    row.success = bool(res.success)
    row.status = int(res.status)
    row.message = res.message
    row.probes = len(res.history)
    row.retries = int(res.retries)
    row.direct_payload = res.direct_payload
    row.certified = res.certified
    row.gap = res.gap
    row.bracket = [float(res.bracket[0]), float(res.bracket[1])]


def _fill_min_time(row: SweepRow, res: MinTimeResult, alone: bool) -> None:
    row.min_time = float(res.final_time) if res.success else None
    row.min_time_payload = float(res.payload)
    row.min_time_bracket = [float(res.bracket[0]), float(res.bracket[1])]
    row.min_time_status = int(res.status)
    if alone:  # only the minimum time was asked: it is the point's answer
        row.success = bool(res.success)
        row.status = int(res.status)
        row.message = res.message
        row.probes = len(res.history)


def run_point(point: SweepPoint, store: PointStore | None = None) -> SweepRow:
    """The answers at one point; never raises an ``Exception`` (it becomes ``error``).

    ``KeyboardInterrupt`` is not caught: an interrupted point is no row.
    """
    from maxload.search.min_time import min_time
    from maxload.search.payload import max_payload

    global _solving
    if _stopped:
        raise KeyboardInterrupt
    _solving = True
    started = time.perf_counter()
    label = point.label
    if label is None and point.directory is not None:
        label = Path(point.directory).name
    row = SweepRow(
        final_time=_nominal_time(point),
        directory=label,
        key=point.key or None,
        parameters=dict(point.parameters) or None,
    )
    try:
        task = point.task()
        row.final_time = float(task.final_time)
        writes = store is not None and point.directory is not None
        if "max_payload" in point.what:
            callback = store.prepare(point.directory, task) if writes else None
            res = max_payload(
                task,
                callback=callback,
                robust=point.robust,
                certify=point.certify and point.robust,
                bracketing=point.bracketing,
            )
            if writes:
                store.write(point.directory, res, task)
            _fill_max_payload(row, res)
        if "min_time" in point.what:
            if point.payload is None:
                raise ValueError("the minimum-time search needs the point's payload [kg]")
            mt = min_time(task, float(point.payload), robust=point.robust)
            if writes and hasattr(store, "write_min_time"):
                store.write_min_time(str(Path(point.directory) / MIN_TIME_DIRECTORY), mt, task)
            _fill_min_time(row, mt, alone="max_payload" not in point.what)
    except Exception as exc:  # reported in the row, not raised across processes
        log.debug("sweep point %s failed", point.key or point.final_time, exc_info=True)
        row.error = f"{type(exc).__name__}: {exc}"
        row.message = row.error
    finally:
        _solving = False
    row.time = time.perf_counter() - started
    return row


def lost_row(point: SweepPoint, why: str, attempts: int) -> SweepRow:
    """The row of a point that did not finish: its worker died, or it was never run."""
    label = point.label
    if label is None and point.directory is not None:
        label = Path(point.directory).name
    return SweepRow(
        final_time=_nominal_time(point),
        directory=label,
        error=why,
        message=why,
        key=point.key or None,
        parameters=dict(point.parameters) or None,
        attempts=attempts,
    )


def _width(executor: Executor) -> int | None:
    """How many points the executor runs at once, when it says (process and thread pools)."""
    n = getattr(executor, "_max_workers", None)
    return n if isinstance(n, int) and n > 0 else None


def sweep(
    points: Sequence[SweepPoint],
    *,
    executor: Executor | None = None,
    store: PointStore | None = None,
    on_row: Callable[[SweepRow], None] | None = None,
    rebuild: Callable[[], Executor] | None = None,
    run: Callable[[SweepPoint, PointStore | None], SweepRow] = run_point,
    workers_alive: Callable[[], int | None] | None = None,
    no_worker_timeout: float = NO_WORKER_TIMEOUT,
) -> list[SweepRow]:
    """Run every point; return the rows in the order they finished.

    Parameters
    ----------
    points
        The points (:func:`points_of`, :func:`points_of_grid`).
    executor
        Where the points run; one after the other in this process when None.
        The executor is not shut down here (its owner does that).
    store
        Where each point's result goes (see :class:`PointStore`).
    on_row
        Called in this process with each row as it arrives.
    rebuild
        Makes a new executor when this one breaks (a process pool whose worker
        died); the broken one is then the caller's to shut down.  None: the
        points lost with it are rows with an ``error``.
    run
        The work unit (:func:`run_point`; tests substitute one).
    workers_alive
        How many workers the executor has now (None: it cannot tell), asked
        every :data:`POLL` seconds while points run; a Dask cluster whose
        workers all died and were not replaced would otherwise keep its
        points pending for ever.  None: never asked.
    no_worker_timeout
        How long the executor may have no worker at all [s] before every point
        not finished is given up as an error row (``NoWorker: ...``, rerun by a
        resumed sweep) and the sweep returns.

    Notes
    -----
    On a pool that says how many workers it has (process and thread pools),
    at most that many points are submitted at a time, so the points lost when
    a worker dies are the ones running then.  A broken process pool loses every
    running point; each is charged one death and run again *alone* on the
    rebuilt pool, so a point that kills its worker a second time is identified
    exactly and becomes an error row (after :data:`ATTEMPTS` runs), while the
    others finish.  On Dask the scheduler reruns the tasks of a dead worker
    itself up to ``distributed.scheduler.allowed-failures`` times; when it gives
    up (``KilledWorker``, which also hits the points queued on that worker) the
    point is charged one death and run again alone, as above.  The LocalCluster
    of :func:`maxload.study.dask_local_cluster` allows no rerun, so this driver
    makes every retry and a killed worker costs exactly one extra run.

    On any other exception (Ctrl-C included) the points not yet finished are
    cancelled and the exception propagates; the rows so far went to ``on_row``.
    """
    rows: list[SweepRow] = []

    def arrived(row: SweepRow) -> None:
        rows.append(row)
        if on_row is not None:
            on_row(row)

    if executor is None:
        for point in points:
            arrived(run(point, store))
        return rows
    queue = deque(range(len(points)))
    alone: deque[int] = deque()  # points lost with a broken pool, run one at a time
    deaths = [0] * len(points)
    starts = [0] * len(points)
    window = _width(executor) or max(1, len(points))
    inflight: dict[Future, int] = {}
    workerless_since: float | None = None

    def submit(i: int) -> None:
        starts[i] += 1
        inflight[executor.submit(run, points[i], store)] = i

    try:
        while queue or alone or inflight:
            if alone:
                if not inflight:
                    submit(alone.popleft())
            else:
                while queue and len(inflight) < window:
                    submit(queue.popleft())
            timeout = None if workers_alive is None else POLL
            done, _ = wait_futures(list(inflight), timeout=timeout, return_when=FIRST_COMPLETED)
            if not done:  # only with a workers_alive probe: is anybody still working?
                if workers_alive() != 0:
                    workerless_since = None
                    continue
                now = time.monotonic()
                if workerless_since is None:
                    workerless_since = now
                    log.warning("the executor has no worker; waiting up to %g s", no_worker_timeout)
                if now - workerless_since < no_worker_timeout:
                    continue
                why = f"NoWorker: the executor had no worker for {no_worker_timeout:g} s"
                log.error("%s; %d point(s) given up", why, len(inflight) + len(alone) + len(queue))
                for fut in inflight:
                    fut.cancel()
                for i in [*inflight.values(), *alone, *queue]:
                    arrived(lost_row(points[i], why, starts[i]))
                inflight.clear()
                return rows
            workerless_since = None
            broken: list[int] = []
            for fut in done:
                i = inflight.pop(fut)
                try:
                    row = fut.result()
                except BrokenExecutor:
                    broken.append(i)
                    continue
                except CancelledError:
                    row = lost_row(points[i], "CancelledError: the point was cancelled", starts[i])
                except Exception as exc:  # a lost connection, an unpicklable row, ...
                    if type(exc).__name__ not in KILLED:
                        row = lost_row(points[i], f"{type(exc).__name__}: {exc}", starts[i])
                    else:  # Dask: the worker died under it (or under a point queued with it)
                        deaths[i] += 1
                        if deaths[i] < ATTEMPTS:
                            alone.append(i)
                            continue
                        why = f"WorkerDied: the worker solving this point died ({exc})"
                        row = lost_row(points[i], why, starts[i])
                row.attempts = starts[i]
                arrived(row)
            if not broken:
                continue
            lost = broken + list(inflight.values())  # a broken pool loses every running point
            inflight.clear()
            log.warning("a worker died; %d running point(s) lost", len(lost))
            if rebuild is None:
                why = "BrokenExecutor: a worker died and the executor cannot be rebuilt"
                for i in [*lost, *alone, *queue]:
                    arrived(lost_row(points[i], why, starts[i]))
                return rows
            executor = rebuild()
            for i in lost:
                deaths[i] += 1
                if deaths[i] >= ATTEMPTS:
                    why = f"WorkerDied: the worker solving this point died {deaths[i]} times"
                    arrived(lost_row(points[i], why, starts[i]))
                else:
                    alone.append(i)
    except BaseException:
        for fut in inflight:
            fut.cancel()
        raise
    return rows


__all__ = [
    "ATTEMPTS",
    "MIN_TIME_DIRECTORY",
    "NO_WORKER_TIMEOUT",
    "POINT_DIRECTORY",
    "WHAT",
    "PointStore",
    "SweepPoint",
    "SweepRow",
    "lost_row",
    "points_of",
    "points_of_grid",
    "run_point",
    "sweep",
    "worker_initializer",
]
