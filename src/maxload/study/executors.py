"""Where the points of a study run: this process, a process pool, or a Dask cluster.

Every executor is a :class:`concurrent.futures.Executor`.  A pool the study
makes itself (``workers=N``) is a :class:`ProcessPool`: spawned processes (each
rebuilds the robot from the task document it receives), rebuilt when one of
them dies.  A Dask ``distributed.Client`` is used through
``client.get_executor(pure=False)`` (every submission is a new task, so a point
run again is solved again, not looked up).  :func:`dask_local_cluster` starts a
``LocalCluster`` of worker processes on this machine, :func:`dask_client`
connects to a running scheduler (``dask scheduler`` and ``dask worker``, from
the ``distributed`` package, on any machines).  Dask is optional: without it,
both raise :class:`~maxload.errors.MissingDependencyError` naming the extra
``maxload[dask]``.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

from maxload.errors import InvalidValueError, MissingDependencyError
from maxload.search.sweep import worker_initializer

log = logging.getLogger(__name__)

#: The extra of maxload that installs Dask.
DASK_EXTRA = "dask"
#: How long connecting to a Dask scheduler may take [s].
CONNECT_TIMEOUT = 30.0


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes (they rebuild the task from its document)."""
    import multiprocessing

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidValueError("workers", workers, "a whole number of processes >= 1")
    # the workers start with ``python -c``: PYTHONSAFEPATH keeps the working directory off
    # their sys.path, so no file there is imported in place of a module
    os.environ["PYTHONSAFEPATH"] = "1"
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=worker_initializer,
    )


class ProcessPool:
    """A process pool a study owns: rebuilt when a worker dies, shut down at the end.

    Parameters
    ----------
    workers
        Processes [1].
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.current: ProcessPoolExecutor = process_pool(workers)
        self.rebuilt = 0

    def rebuild(self) -> ProcessPoolExecutor:
        """Shut the broken pool down and start a new one; return it."""
        self.current.shutdown(wait=False, cancel_futures=True)
        self.current = process_pool(self.workers)
        self.rebuilt += 1
        log.info("process pool rebuilt (%d workers)", self.workers)
        return self.current

    def shutdown(self) -> None:
        """Cancel the points not started and wait for the running ones."""
        self.current.shutdown(wait=True, cancel_futures=True)


def require_distributed(feature: str) -> Any:
    """The ``distributed`` module, or :class:`MissingDependencyError` naming ``maxload[dask]``."""
    try:
        import distributed
    except ImportError:
        raise MissingDependencyError(feature, "distributed", DASK_EXTRA) from None
    return distributed


def is_dask_client(obj: object) -> bool:
    """Whether ``obj`` is a ``distributed.Client`` (told without importing Dask)."""
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "get_executor")


def as_executor(obj: Any) -> Any:
    """An executor for the points: ``None`` (serial), any Executor, or a Dask Client.

    Raises
    ------
    InvalidValueError
        Anything without ``submit``.
    """
    if obj is None or isinstance(obj, Executor):
        return obj
    if is_dask_client(obj):
        return obj.get_executor(pure=False)
    if callable(getattr(obj, "submit", None)):  # an executor by its methods
        return obj
    raise InvalidValueError(
        "executor",
        type(obj).__name__,
        "None, a concurrent.futures.Executor or a Dask distributed.Client",
    )


def workers_alive(executor: Any) -> Callable[[], int | None] | None:
    """A probe of how many workers ``executor`` has now, or None when it cannot tell.

    Only a Dask executor (``client.get_executor()``) can: a process pool whose
    worker dies breaks and says so, a Dask cluster whose workers all died and were
    not restarted keeps its tasks pending.  The probe asks the scheduler (a few
    milliseconds); a scheduler that does not answer counts as unknown, not as no
    worker.
    """
    client = getattr(executor, "_client", None)
    if client is None or not callable(getattr(client, "scheduler_info", None)):
        return None

    def count() -> int | None:
        try:
            info = client.scheduler_info(n_workers=-1)
        except Exception:  # a lost connection: the futures themselves will say so
            log.debug("the Dask scheduler did not answer", exc_info=True)
            return None
        workers = info.get("workers") if isinstance(info, dict) else None
        return None if workers is None else len(workers)

    return count


@contextlib.contextmanager
def dask_local_cluster(workers: int, feature: str = "--dask") -> Iterator[Any]:
    """A Dask ``LocalCluster`` of ``workers`` one-thread processes and its Client.

    Its scheduler does not rerun the tasks of a worker that died
    (``distributed.scheduler.allowed-failures`` = 0): it reports them as
    ``KilledWorker`` at once, and :func:`maxload.search.sweep.sweep` runs each once
    more, alone, as it does on a process pool (Dask would charge a death to every
    task queued on the worker, not only to the one that killed it).  The cluster is
    closed on exit.
    """
    distributed = require_distributed(feature)
    import dask

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidValueError("workers", workers, "a whole number of processes >= 1")
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: never a clash with another cluster
            silence_logs=logging.ERROR,
        )
    try:
        client = distributed.Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def dask_client(address: str, feature: str = "--scheduler", timeout: float | None = None) -> Any:
    """A Client of the running Dask scheduler at ``address`` (``tcp://HOST:PORT``).

    ``timeout`` [s] bounds the connection (default :data:`CONNECT_TIMEOUT`).

    Raises
    ------
    MissingDependencyError
        Dask is not installed.
    InvalidValueError
        No scheduler answers at ``address``.
    """
    distributed = require_distributed(feature)
    try:
        return distributed.Client(address, timeout=CONNECT_TIMEOUT if timeout is None else timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InvalidValueError(
            "scheduler",
            address,
            f"the address of a running Dask scheduler, tcp://HOST:PORT (connecting failed: {exc})",
        ) from None


__all__ = [
    "CONNECT_TIMEOUT",
    "DASK_EXTRA",
    "ProcessPool",
    "as_executor",
    "dask_client",
    "dask_local_cluster",
    "is_dask_client",
    "process_pool",
    "require_distributed",
    "workers_alive",
]
