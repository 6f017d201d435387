"""A work unit for the worker-death tests: it kills its own worker process at chosen points.

Imported by name in pool workers (the test puts this directory on sys.path, which
spawned workers inherit); Dask workers get it pickled by value.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from maxload.search.points import SweepRow

#: How long a point that lives takes [s] (long enough for two to run at once).
WORK = 0.5


def fake_or_die(point, store=None) -> SweepRow:
    """SIGKILL this process on a ``die-always-*`` point, and on a ``die-once-*`` point the
    first time (a marker file in ``point.document["marks"]`` remembers it); any other
    point returns a row whose payload is its final time."""
    marks = Path(point.document["marks"])
    first = not (marks / point.key).exists()
    if point.key.startswith("die-always") or (point.key.startswith("die-once") and first):
        (marks / point.key).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(WORK)
    return SweepRow(
        final_time=float(point.final_time),
        payload=float(point.final_time),
        success=True,
        key=point.key,
    )
