"""The points and rows of a design study (:mod:`maxload.search.sweep` runs them).

A :class:`SweepPoint` is one unit of work: a task document (grid values set), its
final time, the search rule, the answers asked for and where its result goes.
A :class:`SweepRow` is what came out of it, as one flat record (it is a row of
``sweep.csv`` and of a sweep's ``summary.json``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from maxload.search.grid import GridPoint
    from maxload.search.payload import PayloadResult, Probe
    from maxload.task import Task

#: Name of a point's result directory inside the study's: ``tf-<final time>``.
POINT_DIRECTORY = "tf-{final_time:.6g}"
#: The answers a point can carry.
WHAT = ("max_payload", "min_time")
#: Directory of a point's minimum-time result, inside the point's directory.
MIN_TIME_DIRECTORY = "min-time"


class PointStore(Protocol):
    """Where :func:`~maxload.search.sweep.run_point` puts a point's result (picklable).

    It travels to the workers with the points.

    A store may also offer ``write_min_time(directory, result, task)``; the
    minimum-time result of a point is then written into
    ``directory/`` :data:`MIN_TIME_DIRECTORY`.
    """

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
        The task document (:attr:`maxload.task.Task.document`), grid values set.
    final_time : float or None [s]
        Re-times the task; None: the document's ``final_time``.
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
    key : str
        The point's name in its study (:func:`maxload.search.grid.point_key`).
    parameters : dict
        TOML path -> value of this point (the grid's coordinates).
    what : tuple of str
        The answers to compute, from :data:`WHAT`.
    payload : float or None [kg]
        The payload of the minimum-time search (needed when ``"min_time"`` is asked).
    label : str or None
        What the row records as its directory (default: the directory's name).
    """

    document: dict
    final_time: float | None = None
    source: str = "<sweep>"
    base_dir: str | None = None
    robust: bool = True
    certify: bool = True
    bracketing: str = "auto"
    directory: str | None = None
    key: str = ""
    parameters: dict = field(default_factory=dict)
    what: tuple[str, ...] = ("max_payload",)
    payload: float | None = None
    label: str | None = None

    def task(self) -> Task:
        """The task of this point: rebuilt from the document, at :attr:`final_time`."""
        from maxload.task import task_from_dict

        base = Path(self.base_dir) if self.base_dir else None
        task = task_from_dict(self.document, source=self.source, base_dir=base)
        if self.final_time is None:
            return task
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
        Wall time of the point (of its last attempt).
    directory : str or None
        The point's result directory (relative to the study's).
    error : str or None
        ``"Type: message"`` when the point raised (or its worker died) instead of finishing.
    retries : int
        Retries of the search's probes (solver retries, not attempts of the point).
    direct_payload : float or None [kg]
        The direct method's limit, when the search solved it.
    certified : bool or None
    bracket : [float, float] or None [kg]
        The final (feasible, infeasible) bracket.
    key : str or None
        The point's name in its study.
    parameters : dict or None
        TOML path -> value of the point.
    attempts : int
        Times the point was started (2 when its first worker died); left out of the
        JSON when 1.
    gap : float or None [kg]
        Direct limit − payload after certification.
    min_time : float or None [s]
        The smallest feasible final time at :attr:`min_time_payload` (asked for only).
    min_time_payload : float or None [kg]
    min_time_bracket : [float, float] or None [s]
        (smallest feasible, largest failed) final time.
    min_time_status : int or None
        :attr:`MinTimeResult.status`.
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
    key: str | None = None
    parameters: dict | None = None
    attempts: int = 1
    gap: float | None = None
    min_time: float | None = None
    min_time_payload: float | None = None
    min_time_bracket: list[float] | None = None
    min_time_status: int | None = None
    extra: dict[str, Any] = field(default_factory=dict, repr=False)

    #: Fields left out of the JSON when None (rows written before they existed have none).
    OPTIONAL = (
        "bracket",
        "key",
        "parameters",
        "gap",
        "min_time",
        "min_time_payload",
        "min_time_bracket",
        "min_time_status",
    )

    @property
    def finished(self) -> bool:
        """The point ran to its end (feasible or not); False when it raised or was lost."""
        return self.error is None

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("extra")
        for name in self.OPTIONAL:
            if out[name] is None:
                out.pop(name)
        if out["attempts"] == 1:  # the usual case, as rows written before attempts existed
            out.pop("attempts")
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


def _base_dir(task: Task) -> str | None:
    if task.source and Path(task.source).is_file():
        return str(Path(task.source).resolve().parent)
    return None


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
    base_dir = _base_dir(task)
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
            key=POINT_DIRECTORY.format(final_time=float(tf)),
            parameters={"final_time": float(tf)},
        )
        for tf in final_times
    ]


def points_of_grid(
    task: Task,
    grid_points: Sequence[GridPoint],
    *,
    robust: bool,
    certify: bool,
    bracketing: str,
    what: Sequence[str] = ("max_payload",),
    payload: float | None = None,
    directory: str | None = None,
    subdirectory: str = "points",
) -> list[SweepPoint]:
    """The points of a study from its validated grid (:func:`maxload.search.grid.expand_grid`).

    ``directory`` is the study's result directory: each point then gets
    ``directory/subdirectory/<key>``, recorded in its row as ``subdirectory/<key>``.
    """
    base_dir = _base_dir(task)
    out = []
    for gp in grid_points:
        label = f"{subdirectory}/{gp.key}" if subdirectory else gp.key
        out.append(
            SweepPoint(
                document=gp.document,
                final_time=None,
                source=task.source,  # the file: its directory stays the point's base
                base_dir=base_dir,
                robust=robust,
                certify=certify,
                bracketing=bracketing,
                directory=None if directory is None else str(Path(directory) / label),
                key=gp.key,
                parameters=dict(gp.parameters),
                what=tuple(what),
                payload=payload,
                label=label if directory is not None else None,
            )
        )
    return out


__all__ = [
    "MIN_TIME_DIRECTORY",
    "POINT_DIRECTORY",
    "WHAT",
    "PointStore",
    "SweepPoint",
    "SweepRow",
    "points_of",
    "points_of_grid",
]
