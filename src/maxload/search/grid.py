"""The grid of a design study: task fields named by their TOML path, and scale factors.

A grid maps TOML paths of the task document to the values to try::

    {"cost.W2": [[0.2, 0.2, 0.2], [0.05, 0.05, 0.05]],
     "actuators.k1": [[30.0, 10.0], [40.0, 14.0]],
     "actuators.scale": [0.8, 1.0, 1.2]}

A path ``"a.b.c"`` sets ``document["a"]["b"]["c"]`` (tables are created when
missing), so any field of a task file can be swept: ``final_time``,
``search.accuracy``, ``base_motion.end``, ``boundary.qf``, ...  Two paths are not
fields but *scale factors* (:data:`SCALES`): ``actuators.scale`` and
``base_actuators.scale`` multiply the motor lines of that table, both K₁ and K₂
of U± = ±K₁ − K₂ q̇ (Eq. 24), so the stall torque scales and the no-load speed
stays: the same motor family, s times stronger.  They act on the bounds the point
resolves (the task's table after the grid's other fields are set, or the URDF's
limits when it has none), and the point's document then carries the scaled
``k1``/``k2``.

The points are the Cartesian product of the final times (when given) and the
grid's values, in that order (the final time varies slowest).  Every point's
document is validated by :func:`~maxload.task.task_from_dict`, exactly as a task
file is, before any work starts: a bad point raises the
:class:`~maxload.errors.TaskError` of the task loader, its source naming the
point.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.errors import InvalidValueError, TaskError

if TYPE_CHECKING:
    from maxload.task import Task

#: The final time's path in a task document (and its column in a study).
FINAL_TIME = "final_time"
#: Scale factors a grid accepts: path -> the table whose motor lines it multiplies.
SCALES = {"actuators.scale": "actuators", "base_actuators.scale": "base_actuators"}
#: Most points one study holds.
MAX_POINTS = 10_000
#: Longest point key [characters] before its tail becomes a digest.
MAX_KEY_LENGTH = 80
_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)*$")
#: Short names of the parameters in point keys.
_SHORT = {FINAL_TIME: "tf"}


@dataclass(frozen=True)
class GridPoint:
    """One point of a study, validated.

    Attributes
    ----------
    key : str
        A name unique in the study and stable across runs (the point's directory).
    parameters : dict
        TOML path -> value of this point (the final time under ``"final_time"``).
    document : dict
        The task document of the point (grid values set, scales applied).
    final_time : float [s]
    """

    key: str
    parameters: dict
    document: dict
    final_time: float


def base_dir_of(task: Task) -> Path | None:
    """The directory a task file's relative paths (its URDF) are resolved in; None if bundled."""
    if task.source and Path(task.source).is_file():
        return Path(task.source).resolve().parent
    return None


def plain(value: Any) -> Any:
    """A grid value as TOML-like data: numpy arrays and scalars become lists and numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    return value


def check_grid(grid: Mapping[str, Iterable[Any]] | None) -> dict[str, list]:
    """The grid as path -> list of values, checked for shape (not yet against the task).

    Raises
    ------
    InvalidValueError
        Not a mapping, a path that is not dotted names, no values, repeated values, or a
        scale that is not a positive finite number.
    """
    if grid is None:
        return {}
    if not isinstance(grid, Mapping):
        raise InvalidValueError(
            "grid", type(grid).__name__, "a mapping of TOML paths to lists of values"
        )
    out: dict[str, list] = {}
    for path, values in grid.items():
        where = f"grid[{path!r}]"
        if not isinstance(path, str) or not _PATH.match(path):
            raise InvalidValueError(
                "grid", path, "TOML paths of task fields such as 'cost.W2' or 'actuators.scale'"
            )
        if isinstance(values, str | bytes | Mapping) or not isinstance(
            values, Iterable | np.ndarray
        ):
            raise InvalidValueError(where, values, "a list of the values to try")
        vals = [plain(v) for v in values]
        if not vals:
            raise InvalidValueError(where, vals, "at least one value")
        seen = [json.dumps(v, sort_keys=True) for v in vals]
        if len(set(seen)) != len(seen):
            raise InvalidValueError(where, vals, "distinct values (a point is solved once)")
        if path in SCALES:
            for v in vals:
                ok = isinstance(v, int | float) and not isinstance(v, bool)
                if not ok or not math.isfinite(v) or v <= 0:
                    raise InvalidValueError(where, v, "positive finite scale factors [1]")
        out[path] = vals
    return out


def _set(document: dict, path: str, value: Any, source: str) -> None:
    """Set ``document[a][b]...`` for the path ``a.b...``, creating missing tables."""
    parts = path.split(".")
    node = document
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            above = ".".join(parts[: depth + 1])
            raise TaskError(path, f"{above} is a value, not a table, in the task", source)
        node = child
    node[parts[-1]] = copy.deepcopy(value)


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int | float):
        return f"{value:.6g}"
    if isinstance(value, str) and re.fullmatch(r"[A-Za-z0-9._+-]{1,24}", value):
        return value
    return digest(value)[:8]


def digest(value: Any) -> str:
    """A hex digest of JSON-like data (keys sorted)."""
    text = json.dumps(plain(value), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def point_key(parameters: Mapping[str, Any]) -> str:
    """The key of a point: ``tf-1.2_actuators.scale-0.8_cost.W2-3f9a1c0d`` (a safe path name).

    Numbers are written with 6 significant digits, lists and long strings as a
    digest of their value; a key longer than :data:`MAX_KEY_LENGTH` ends in the
    digest of every parameter.  With no parameters the key is ``"task"``.
    """
    from maxload.task import safe_path_name

    if not parameters:
        return "task"
    text = "_".join(f"{_SHORT.get(p, p)}-{_text(v)}" for p, v in parameters.items())
    key = safe_path_name(text)
    if len(key) > MAX_KEY_LENGTH or key != text:
        key = f"{key[: MAX_KEY_LENGTH - 9]}-{digest(parameters)[:8]}"
    return key


def _scale(doc: dict, table: str, factor: float, base: Path | None, source: str) -> None:
    """Replace ``doc[table]`` by the point's resolved motor lines times ``factor``."""
    from maxload.task import task_from_dict

    task = task_from_dict(doc, source=source, base_dir=base)
    bounds = task.actuators if table == "actuators" else task.base_actuators
    if bounds is None:
        raise TaskError(f"{table}.scale", f"the task has no [{table}] table to scale", source)
    doc[table] = {
        "k1": (factor * np.asarray(bounds.k1, dtype=float)).tolist(),
        "k2": (factor * np.asarray(bounds.k2, dtype=float)).tolist(),
    }


def expand_grid(
    task: Task,
    final_times: Sequence[float] | None = None,
    grid: Mapping[str, Iterable[Any]] | None = None,
    *,
    base_dir: Path | None = None,
) -> list[GridPoint]:
    """The validated points of a study of ``task``: final times × grid values.

    Parameters
    ----------
    task
        The task whose document every point starts from.
    final_times : [s]
        The final times (the parameter ``"final_time"``); None: only the grid's.
    grid
        TOML path -> values (module docstring).
    base_dir
        Where the document's relative paths (a URDF) are resolved (default:
        :func:`base_dir_of` the task).

    Raises
    ------
    InvalidValueError
        A malformed grid (:func:`check_grid`), ``final_time`` both in ``final_times``
        and in the grid, repeated final times, or more than :data:`MAX_POINTS` points.
    TaskError
        A point whose document is not a valid task; the message names the point.
    """
    from maxload.task import task_from_dict

    if base_dir is None:
        base_dir = base_dir_of(task)
    axes = check_grid(grid)
    if final_times is not None:
        if FINAL_TIME in axes:
            raise InvalidValueError(
                "grid['final_time']", axes[FINAL_TIME], "final times in final_times= or the grid"
            )
        tfs = [float(t) for t in final_times]
        if not tfs:
            raise InvalidValueError("final_times", tfs, "at least one final time [s]")
        if len(set(tfs)) != len(tfs):
            raise InvalidValueError("final_times", tfs, "distinct final times [s]")
        axes = {FINAL_TIME: tfs, **axes}
    count = math.prod(len(v) for v in axes.values())
    if count > MAX_POINTS:
        raise InvalidValueError("grid", f"{count} points", f"at most {MAX_POINTS} points")
    paths = list(axes)
    points: list[GridPoint] = []
    for combo in itertools.product(*(axes[p] for p in paths)):
        params = dict(zip(paths, combo, strict=True))
        key = point_key(params)
        shown = ", ".join(f"{p} = {json.dumps(v)}" for p, v in params.items()) or "the task"
        source = f"{task.source or task.name} [sweep point {shown}]"
        doc = copy.deepcopy(task.document)
        for path, value in params.items():
            if path not in SCALES:
                _set(doc, path, value, source)
        for path, value in params.items():
            if path in SCALES:
                _scale(doc, SCALES[path], float(value), base_dir, source)
        point_task = task_from_dict(doc, source=source, base_dir=base_dir)
        points.append(GridPoint(key, params, doc, float(point_task.final_time)))
    keys = [p.key for p in points]
    if len(set(keys)) != len(keys):  # values equal to 6 digits: the digest tells them apart
        points = [
            GridPoint(
                f"{p.key[: MAX_KEY_LENGTH - 9]}-{digest(p.parameters)[:8]}",
                p.parameters,
                p.document,
                p.final_time,
            )
            if keys.count(p.key) > 1
            else p
            for p in points
        ]
    return points


__all__ = [
    "FINAL_TIME",
    "MAX_KEY_LENGTH",
    "MAX_POINTS",
    "SCALES",
    "GridPoint",
    "base_dir_of",
    "check_grid",
    "digest",
    "expand_grid",
    "plain",
    "point_key",
]
