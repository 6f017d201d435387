"""``maxload.sweep``: a design study over final times and task fields, on any executor."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from maxload.errors import InvalidValueError
from maxload.results.names import COMPLETE, INTERRUPTED, RUNNING
from maxload.search.grid import check_grid, digest, expand_grid
from maxload.search.payload import BRACKETINGS
from maxload.search.points import WHAT, SweepRow, points_of_grid
from maxload.search.sweep import NO_WORKER_TIMEOUT
from maxload.search.sweep import sweep as run_points
from maxload.study.executors import ProcessPool, as_executor, workers_alive
from maxload.study.files import POINTS_DIRECTORY, PointDirectories, SweepFiles
from maxload.study.result import SweepInterrupted, SweepResult, ordered
from maxload.task import Task, load_task

log = logging.getLogger(__name__)


def _check_what(what: str | Iterable[str]) -> tuple[str, ...]:
    items = (what,) if isinstance(what, str) else tuple(what)
    if not items or any(w not in WHAT for w in items) or len(set(items)) != len(items):
        raise InvalidValueError("what", list(items), f"distinct answers from {list(WHAT)}")
    return tuple(w for w in WHAT if w in items)


def _check_rule(robust: bool, certify: bool, bracketing: str) -> None:
    if bracketing not in BRACKETINGS:
        raise InvalidValueError("bracketing", bracketing, f"one of {list(BRACKETINGS)}")
    if bracketing == "direct" and not robust:
        raise InvalidValueError("bracketing", bracketing, "'fig1' with robust=False")


def _check_payload(payload: float | None, what: tuple[str, ...]) -> float | None:
    if "min_time" not in what:
        return None
    ok = isinstance(payload, int | float) and not isinstance(payload, bool)
    if not ok or not payload >= 0 or payload == float("inf"):
        raise InvalidValueError(
            "payload", payload, "the payload of the minimum-time search, a number >= 0 [kg]"
        )
    return float(payload)


def sweep(
    task: Task | str | Path,
    final_times: Sequence[float] | None = None,
    grid: Mapping[str, Iterable[Any]] | None = None,
    executor: Any = None,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    what: str | Iterable[str] = ("max_payload",),
    payload: float | None = None,
    robust: bool = True,
    certify: bool = True,
    bracketing: str = "auto",
    resume: bool = False,
    force: bool = False,
    figures: bool = True,
    on_row: Callable[[SweepRow], None] | None = None,
    command: Sequence[str] | None = None,
    no_worker_timeout: float = NO_WORKER_TIMEOUT,
) -> SweepResult:
    """A design study: the maximum payload (and the minimum time) at every point of a grid.

    The points are the Cartesian product of ``final_times`` and the ``grid``'s
    values (:mod:`maxload.search.grid`); each is validated as a task file is
    before any work starts.  Each point is one unit of work: its task document
    travels to the worker, which rebuilds the robot and runs
    :func:`~maxload.search.payload.max_payload` (the Fig. 1 search, §4.2) and,
    when asked, :func:`~maxload.search.min_time.min_time` (§5.3).

    Parameters
    ----------
    task
        A task, a bundled task name or a task file.
    final_times : [s]
        Final times to study (the parameter ``"final_time"``); None: the task's
        (or the grid's ``final_time``).
    grid
        TOML path -> values, e.g. ``{"cost.W2": [[0.2, 0.2], [0.05, 0.05]],
        "actuators.scale": [0.8, 1.0, 1.2]}``.
    executor
        Where the points run: None (this process, one after the other, unless
        ``workers``), any :class:`concurrent.futures.Executor`, or a Dask
        ``distributed.Client`` (or its ``get_executor()``).  Not shut down here.
    out
        The study's result directory (:mod:`maxload.study.files`): each point's
        own result directory under ``out/points/``, ``sweep.csv`` and
        ``summary.json`` rewritten as points finish, the figures at the end.
    workers
        Run on a process pool of this many processes on this machine (made,
        rebuilt if a worker dies, and shut down here); not with ``executor``.
    what
        ``"max_payload"`` and/or ``"min_time"``.
    payload : float [kg]
        The payload of the minimum-time search (required with ``"min_time"``).
    robust, certify, bracketing
        The rule of :func:`~maxload.search.payload.max_payload` (``certify`` only
        when robust).
    resume
        With ``out``: keep the points an earlier run of the same study finished,
        run the failed and missing ones.
    force
        Replace another task's result in ``out``.
    figures
        Write the figures into ``out`` (:mod:`maxload.show.sweep_figures`).
    on_row
        Called in this process with each row as it arrives.
    command
        The command line recorded in ``summary.json``.
    no_worker_timeout : [s]
        On a Dask cluster: how long it may have no worker at all (every worker
        died and none was restarted, or none ever joined) before the points not
        finished become error rows ``NoWorker: ...`` and the sweep returns
        (``resume`` reruns them).

    Returns
    -------
    SweepResult
        One row per point, in the order of the product.  A point that raised or
        whose worker died twice is a row with ``error`` (not an exception).

    Raises
    ------
    InvalidValueError, TaskError
        A bad argument or grid, or a point that is not a valid task (before any work).
    ResultFileError
        ``out`` cannot hold the study, or ``resume`` finds another study there.
    SweepInterrupted
        Ctrl-C (a ``KeyboardInterrupt``): the pending points were cancelled;
        ``out`` holds a valid partial sweep, and the exception the partial result.
    """
    started = time.perf_counter()
    if not isinstance(task, Task):
        task = load_task(task)
    what = _check_what(what)
    _check_rule(robust, certify, bracketing)
    payload = _check_payload(payload, what)
    if workers is not None and (
        not isinstance(workers, int) or isinstance(workers, bool) or workers < 1
    ):
        raise InvalidValueError("workers", workers, "a whole number of processes >= 1")
    if workers is not None and executor is not None:
        raise InvalidValueError("workers", workers, "None when an executor is given")
    if (
        isinstance(no_worker_timeout, bool)
        or not isinstance(no_worker_timeout, (int, float))
        or not no_worker_timeout > 0
    ):
        raise InvalidValueError("no_worker_timeout", no_worker_timeout, "a time > 0 [s]")
    axes = check_grid(grid)
    grid_points = expand_grid(task, final_times, axes)
    parameters = list(grid_points[0].parameters) if grid_points else []
    certify = certify and robust
    rule = {"robust": robust, "certify": certify, "bracketing": bracketing}
    meta = {
        "digest": digest({"task": task.document, "rule": rule, "what": what, "payload": payload})[
            :16
        ],
        "grid": axes,
        "parameters": parameters,
        "what": list(what),
        "min_time_payload": payload,
        "rule": rule,
    }
    files = None
    kept: dict[str, SweepRow] = {}
    if out is not None:
        files = SweepFiles(out, task, meta, [p.final_time for p in grid_points], command)
        kept = files.start(resume=resume, force=force)
    points = points_of_grid(
        task,
        grid_points,
        **rule,
        what=what,
        payload=payload,
        directory=None if out is None else str(out),
        subdirectory=POINTS_DIRECTORY,
    )
    keys = [p.key for p in points]
    done: dict[str, SweepRow] = {k: r for k, r in kept.items() if k in set(keys)}
    result = SweepResult(
        rows=ordered(list(done.values()), keys),
        task_name=task.name,
        parameters=parameters,
        what=what,
        status=RUNNING,
        points=len(points),
        directory=None if out is None else Path(out),
        reused=len(done),
    )

    def arrived(row: SweepRow) -> None:
        done[str(row.key)] = row
        result.rows = ordered(list(done.values()), keys)
        if files is not None:
            files.update(result, RUNNING)
        if on_row is not None:
            on_row(row)

    todo = [p for p in points if p.key not in done]
    if done:
        log.info("%d of %d points kept from the earlier run", len(done), len(points))
    pool = ProcessPool(workers) if workers is not None and workers > 1 and todo else None
    ex = pool.current if pool is not None else as_executor(executor)
    store = PointDirectories() if out is not None else None
    status = COMPLETE
    try:
        if files is not None:
            files.update(result, RUNNING)
        run_points(
            todo,
            executor=ex,
            store=store,
            on_row=arrived,
            rebuild=None if pool is None else pool.rebuild,
            workers_alive=workers_alive(ex),
            no_worker_timeout=float(no_worker_timeout),
        )
    except KeyboardInterrupt:
        status = INTERRUPTED
    finally:
        if pool is not None:
            pool.shutdown()
    result.status = status
    result.time = time.perf_counter() - started
    if files is not None:
        files.update(result, status, total=result.time)
        if figures and result.rows:
            from maxload.show.sweep_figures import write_sweep_figures

            result.figures = write_sweep_figures(result.rows, parameters, files.out, task.name)
        files.close()
    if status == INTERRUPTED:
        raise SweepInterrupted(result)
    return result


__all__ = ["sweep"]
