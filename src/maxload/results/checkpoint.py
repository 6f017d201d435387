"""The search checkpoint ``probes.json``: rewritten after every probe, read back to resume.

``maxload solve --resume`` replays the probes of an interrupted search from it
(:func:`read_probes`); :class:`SearchCheckpoint` is the search callback that
keeps it current.  A checkpoint records the task document it was made with, so
a resume with another task (or a changed task file) is refused.

Next to it, ``best_mesh.npz`` holds the mesh of the best feasible solution so
far (solve_bvp's t, y and y', y in the solver's scaling; :func:`write_best_mesh`,
rewritten whenever the best changes): a resumed search rebuilds that solution
from it and warm-starts its next probes exactly as the interrupted search would
have, instead of from a cold solve at the best payload (which converges to
another solution and can end the resumed search lower).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload._files import dumps, write_json, write_npz
from maxload.errors import ResultFileError
from maxload.results.names import BEST_MESH_FILE, PROBES_FILE, PROBES_SCHEMA
from maxload.results.summary import TaskRecord, now, probe_from_dict, probe_to_dict

if TYPE_CHECKING:
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import Probe
    from maxload.task import Task

#: Arrays of ``best_mesh.npz``: payload [kg], t_f [s], solve_bvp's x [s], y and yp (solver
#: scaling), its rms residuals and iteration count.
BEST_MESH_KEYS = ("payload", "final_time", "x", "y", "yp", "rms_residuals", "niter")


def read_json(path: Path) -> Any:
    """The JSON of ``path``; ResultFileError naming the file when unreadable or corrupt."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{path}: cannot read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultFileError(f"{path}: corrupt JSON ({exc})") from None


def _normalised(doc: Any) -> Any:
    return json.loads(dumps(doc))


def write_probes(
    directory: str | os.PathLike[str],
    probes: Sequence[Probe],
    task: Task,
    *,
    kind: str = "max-payload",
    bracket: tuple[float, float] | None = None,
    payload: float | None = None,
) -> Path:
    """Write the search checkpoint ``probes.json`` atomically.

    Parameters
    ----------
    probes
        The probes made so far, in order.
    kind
        ``"max-payload"`` or ``"min-time"``.
    bracket
        The current (feasible, infeasible) bracket [kg or s].
    payload
        The fixed payload of a minimum-time search [kg].
    """
    rec = {
        "schema": PROBES_SCHEMA,
        "kind": kind,
        "updated": now(),
        "bracket": bracket,
        "payload": payload,
        "probes": [probe_to_dict(p) for p in probes],
        **TaskRecord.of(task).to_fields(),
    }
    return write_json(Path(directory) / PROBES_FILE, rec)


def read_probes(directory: str | os.PathLike[str], task: Task | None = None) -> list[Probe] | None:
    """Read ``probes.json`` of a directory (``None`` when there is none).

    Parameters
    ----------
    task
        When given, the checkpoint must belong to this task (same task document).

    Raises
    ------
    ResultFileError
        A corrupt checkpoint, or one made with another task.
    """
    path = Path(directory) / PROBES_FILE
    if not path.is_file():
        return None
    rec = read_json(path)
    if not isinstance(rec, dict) or rec.get("schema") != PROBES_SCHEMA:
        raise ResultFileError(f"{path}: not a maxload search checkpoint")
    probes = rec.get("probes")
    if not isinstance(probes, list):
        raise ResultFileError(f"{path}: 'probes' must be a list")
    if task is not None and _normalised(rec.get("task_document")) != _normalised(task.document):
        name = (rec.get("task") or {}).get("name", "?")
        raise ResultFileError(
            f"{path} is a search of another task ({name!r}, or the task file changed); "
            "start a fresh search without --resume, or choose another directory"
        )
    return [probe_from_dict(p, str(path)) for p in probes]


def write_best_mesh(directory: str | os.PathLike[str], solution: TPBVPResult) -> Path | None:
    """Write the mesh of a search's best solution to ``best_mesh.npz`` (atomically).

    Parameters
    ----------
    solution
        The best feasible TPBVP solution; None is written when it has no
        solve_bvp result (nothing to warm-start from).

    Returns
    -------
    Path or None
        The file written.
    """
    raw = getattr(solution, "raw", None)
    if raw is None or getattr(raw, "yp", None) is None:
        return None
    rms = getattr(raw, "rms_residuals", None)
    arrays = {
        "payload": np.float64(solution.payload),
        "final_time": np.float64(solution.final_time),
        "x": np.asarray(raw.x, dtype=float),
        "y": np.asarray(raw.y, dtype=float),
        "yp": np.asarray(raw.yp, dtype=float),
        "rms_residuals": np.asarray([] if rms is None else rms, dtype=float),
        "niter": np.int64(getattr(raw, "niter", 0)),
    }
    return write_npz(Path(directory) / BEST_MESH_FILE, arrays)


def read_best_mesh(directory: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The best solution's mesh of a checkpoint (:data:`BEST_MESH_KEYS`), or None.

    None when the directory has no ``best_mesh.npz`` (a checkpoint written
    before it existed, or before the first feasible probe).

    Raises
    ------
    ResultFileError
        The file is corrupt or lacks an array.
    """
    path = Path(directory) / BEST_MESH_FILE
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in BEST_MESH_KEYS}
    except (OSError, ValueError, KeyError) as exc:
        raise ResultFileError(f"{path}: not a best-solution mesh ({exc})") from None
    data["payload"] = float(data["payload"])
    data["final_time"] = float(data["final_time"])
    data["niter"] = int(data["niter"])
    return data


class SearchCheckpoint:
    """A search callback that rewrites ``probes.json`` after every probe.

    Pass it (or a function calling it) as ``callback`` to
    :func:`~maxload.search.payload.max_payload` or :func:`~maxload.search.payload.min_time`.

    Parameters
    ----------
    directory
        The result directory.
    task
        The task searched (recorded so a resume can check it).
    kind
        ``"max-payload"`` or ``"min-time"``.
    payload
        The fixed payload of a minimum-time search [kg].

    Attributes
    ----------
    probes : list of Probe
        The probes seen so far.
    bracket : (float, float)
        The last bracket reported [kg or s].
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        task: Task,
        *,
        kind: str = "max-payload",
        payload: float | None = None,
    ) -> None:
        self.directory = Path(directory)
        self.task = task
        self.kind = kind
        self.payload = payload
        self.probes: list[Probe] = []
        self.bracket: tuple[float, float] = (math.nan, math.inf)

    def __call__(self, probe: Probe, bracket: tuple[float, float]) -> None:
        self.probes.append(probe)
        self.bracket = (float(bracket[0]), float(bracket[1]))
        write_probes(
            self.directory,
            self.probes,
            self.task,
            kind=self.kind,
            bracket=self.bracket,
            payload=self.payload,
        )

    def best(self, solution: TPBVPResult) -> None:
        """Record a new best solution's mesh (``on_best`` of the search)."""
        write_best_mesh(self.directory, solution)

    def __repr__(self) -> str:
        return f"SearchCheckpoint({str(self.directory)!r}, {len(self.probes)} probes)"


__all__ = [
    "BEST_MESH_KEYS",
    "SearchCheckpoint",
    "probe_from_dict",
    "probe_to_dict",
    "read_best_mesh",
    "read_json",
    "read_probes",
    "write_best_mesh",
    "write_probes",
]
