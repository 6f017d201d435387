"""Design studies: :func:`sweep` over final times and task fields, on any executor.

:mod:`~maxload.study.api` (:func:`sweep`), :mod:`~maxload.study.result`
(:class:`SweepResult` and its CSV), :mod:`~maxload.study.files` (the study's
result directory: ``points/``, ``sweep.csv``, ``summary.json``, resuming) and
:mod:`~maxload.study.executors` (process pools and Dask).  The points and the
driver that runs them are in :mod:`maxload.search` (``grid``, ``points``,
``sweep``); this layer adds the files, the executors and the public API.
"""

from maxload.study.api import sweep
from maxload.study.executors import (
    DASK_EXTRA,
    ProcessPool,
    as_executor,
    dask_client,
    dask_local_cluster,
    process_pool,
)
from maxload.study.result import SweepInterrupted, SweepResult

__all__ = [
    "DASK_EXTRA",
    "ProcessPool",
    "SweepInterrupted",
    "SweepResult",
    "as_executor",
    "dask_client",
    "dask_local_cluster",
    "process_pool",
    "sweep",
]
