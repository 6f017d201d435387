"""The sections of a run's record (:class:`maxload.results.summary.Summary`) and their codec.

One dataclass is the schema: :meth:`Summary.to_dict` writes it, :meth:`Summary.from_dict`
reads it back (files written before a field existed read with that field
``None``; keys this version does not know are kept and written back unchanged).
Its sections are records of their own: the task (:class:`TaskRecord`), the
package versions, the timings, the open-loop verification, the search
(:class:`SearchSection`), the direct method (:class:`DirectSection`) and the
comparison of the two methods (:class:`Comparison`).

JSON holds no NaN or infinity: a missing or unbounded number is ``null``.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from maxload._files import jsonable
from maxload.direct.optima import direct_claim
from maxload.errors import ResultFileError
from maxload.results.names import (
    COMPLETE,
    INFEASIBLE,
    PROBES_FILE,
    ROBOT_FILE,
    SUMMARY_FILE,
)
from maxload.task import task_at

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.model.robot import Robot
    from maxload.search.payload import PayloadResult, Probe
    from maxload.task import Task

#: ``result_status`` of a search stopped before its end.
INTERRUPTED_STATUS = 3
#: The distributions whose versions a summary records, by their key in ``versions``.
VERSIONED = (
    "pinocchio",
    "numpy",
    "scipy",
    "matplotlib",
    "casadi",
    "example-robot-data",
    "yourdfpy",
)


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def finite(x: float | None) -> float | None:
    """``x`` as a float, or None when it is None, NaN or infinite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# ------------------------------------------------------------------ probes
def probe_to_dict(probe: Probe) -> dict:
    """JSON-friendly dict of a probe.

    ``cost`` (Eq. 26's J) is written only when it was computed (finite), so a probe
    read from a file written before it existed writes back unchanged.
    """
    d = probe.to_dict()
    cost = d.get("cost")
    if cost is None or not math.isfinite(cost):
        d.pop("cost", None)
    return jsonable(d)


def probe_from_dict(d: Any, where: str = PROBES_FILE) -> Probe:
    """A :class:`~maxload.search.payload.Probe` from its dict (unknown keys are ignored).

    ``null`` in a float field (a non-finite number when written) reads back as NaN.

    Raises
    ------
    ResultFileError
        Not a dict, or a required field missing.
    """
    from maxload.search.payload import Probe

    if not isinstance(d, dict):
        raise ResultFileError(f"{where}: a probe must be a JSON object, got {d!r}")
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(Probe):
        if f.name not in d:
            required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            if required:
                raise ResultFileError(f"{where}: probe field {f.name!r} missing")
            continue
        val = d[f.name]
        if f.type in ("float", float) and val is None:
            val = math.nan
        kwargs[f.name] = val
    if not isinstance(kwargs["value"], int | float) or not math.isfinite(kwargs["value"]):
        raise ResultFileError(f"{where}: probe value must be a finite number, got {d['value']!r}")
    return Probe(**kwargs)


# ------------------------------------------------------------------ records
@dataclass
class Record:
    """A section of a summary: typed fields, plus the keys this version does not know.

    ``to_dict`` writes the fields (sections through their own ``to_dict``; fields
    listed in ``OPTIONAL`` only when set), then the unknown keys; ``from_dict``
    reads what it knows and keeps the rest in :attr:`extra`.
    """

    #: Fields left out of the JSON when None.
    OPTIONAL: ClassVar[tuple[str, ...]] = ()
    #: JSON keys that differ from the field names.
    KEYS: ClassVar[dict[str, str]] = {}
    #: Fields that are sections: field name -> record class.
    SECTIONS: ClassVar[dict[str, type[Record]]] = {}

    extra: dict[str, Any] = field(default_factory=dict, kw_only=True, repr=False)

    def to_dict(self) -> dict:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "extra":
                continue
            val = getattr(self, f.name)
            if val is None and f.name in self.OPTIONAL:
                continue
            out[self.KEYS.get(f.name, f.name)] = _plain(val)
        out.update(self.extra)
        return jsonable(out)

    @classmethod
    def from_dict(cls, d: Any, where: str = SUMMARY_FILE, **given: Any) -> Any:
        """The record of a JSON dict (``given``: fields set by the caller)."""
        if d is None:
            return None
        if not isinstance(d, dict):
            raise ResultFileError(f"{where}: a {cls.__name__} must be a JSON object, got {d!r}")
        kwargs: dict[str, Any] = {}
        rest = dict(d)
        for f in dataclasses.fields(cls):
            key = cls.KEYS.get(f.name, f.name)
            if f.name == "extra" or key not in rest:
                continue
            val = rest.pop(key)
            section = cls.SECTIONS.get(f.name)
            kwargs[f.name] = section.from_dict(val, where) if section else val
        try:
            return cls(**kwargs, **given, extra=rest)
        except TypeError as exc:
            raise ResultFileError(f"{where}: corrupt {cls.__name__} ({exc})") from None


def _plain(val: Any) -> Any:
    if hasattr(val, "to_dict"):
        return val.to_dict()
    if isinstance(val, list):
        return [_plain(v) for v in val]
    return val


@dataclass
class Versions(Record):
    """The versions of the package and of what it ran on."""

    KEYS: ClassVar[dict[str, str]] = {"example_robot_data": "example-robot-data"}

    maxload: str | None = None
    pinocchio: str | None = None
    numpy: str | None = None
    scipy: str | None = None
    matplotlib: str | None = None
    casadi: str | None = None
    example_robot_data: str | None = None
    yourdfpy: str | None = None
    python: str | None = None

    @classmethod
    def current(cls) -> Versions:
        """The versions installed now (None for a distribution that is not)."""
        from importlib import metadata

        from maxload._version import __version__

        found: dict[str, str | None] = {}
        for name in VERSIONED:
            try:
                found[name.replace("-", "_")] = metadata.version(name)
            except metadata.PackageNotFoundError:
                found[name.replace("-", "_")] = None
        if found["pinocchio"] is None:  # the distribution is called ``pin``
            try:
                found["pinocchio"] = metadata.version("pin")
            except metadata.PackageNotFoundError:  # pragma: no cover - a dependency
                pass
        return cls(maxload=__version__, python=platform.python_version(), **found)


@dataclass
class Timings(Record):
    """Wall times of a run [s]; a phase that did not run is None (and not written)."""

    OPTIONAL: ClassVar[tuple[str, ...]] = ("total", "search", "probes", "solve", "verification")

    total: float | None = None
    search: float | None = None
    probes: float | None = None
    solve: float | None = None
    verification: float | None = None

    @classmethod
    def of(cls, timings: Timings | dict | None) -> Timings:
        """Timings from a record, a dict of phase -> seconds, or nothing."""
        if isinstance(timings, Timings):
            return dataclasses.replace(timings, extra=dict(timings.extra))
        return cls.from_dict(dict(timings or {}))

    def setdefault(self, phase: str, seconds: float) -> None:
        """Record ``seconds`` for ``phase`` unless it is set already."""
        if getattr(self, phase) is None:
            setattr(self, phase, float(seconds))


@dataclass
class VerificationRecord(Record):
    """The open-loop replay of a solution (:class:`maxload.verification.Verification`).

    ``final_error`` is the largest final-state error [rad, rad/s, m, m/s]; the
    bound violations and grid size are kept as written in :attr:`extra`.
    """

    passed: bool = False
    final_error: float | None = None
    message: str = ""

    @classmethod
    def of(cls, verification: Any) -> VerificationRecord | None:
        return None if verification is None else cls.from_dict(verification.to_dict())


@dataclass
class TaskRecord:
    """What a result needs to rebuild its task: description, document, base directory, robot.

    Written flat into the summary as ``task`` (:meth:`maxload.task.Task.describe`),
    ``task_document``, ``task_base_dir`` and ``task_robot``.  ``robot`` names the
    copy of the robot's URDF kept in the result directory
    (:data:`~maxload.results.names.ROBOT_FILE`, written by
    :mod:`maxload.results.directory`) with the payload frame and base joints that
    make a :class:`~maxload.model.robot.Robot` of it; None when the robot has no
    URDF text (a result written before the copy existed reads so too).
    """

    described: dict
    document: dict | None
    base_dir: str | None = None
    robot: dict | None = None

    @property
    def name(self) -> str:
        return str(self.described.get("name", ""))

    @property
    def description(self) -> str:
        return str(self.described.get("description", ""))

    @classmethod
    def of(cls, task: Task) -> TaskRecord:
        base_dir = None
        if task.source and Path(task.source).is_file():
            base_dir = str(Path(task.source).resolve().parent)
        robot = None
        if task.robot.urdf_xml:
            robot = {
                "urdf": ROBOT_FILE,
                "name": task.robot.name,
                "payload_frame": task.robot.payload_frame,
                "base_joints": list(task.robot.base_joints),
            }
        return cls(task.describe(), task.document, base_dir, robot)

    def to_fields(self) -> dict:
        out = {
            "task": self.described,
            "task_document": self.document,
            "task_base_dir": self.base_dir,
        }
        if self.robot is not None:
            out["task_robot"] = self.robot
        return out

    @classmethod
    def from_fields(cls, d: dict, where: str = SUMMARY_FILE) -> TaskRecord:
        described = d.get("task")
        if not isinstance(described, dict):
            raise ResultFileError(f"{where}: corrupt summary ('task' must be an object)")
        doc = d.get("task_document")
        robot = d.get("task_robot")
        if robot is not None and not (
            isinstance(robot, dict) and isinstance(robot.get("urdf"), str)
        ):
            raise ResultFileError(f"{where}: corrupt summary ('task_robot' must name its urdf)")
        return cls(described, doc if isinstance(doc, dict) else None, d.get("task_base_dir"), robot)

    def stored_robot_file(self, directory: str | Path | None) -> Path | None:
        """The result's copy of the robot's URDF in ``directory``, when it is there."""
        if directory is None or self.robot is None:
            return None
        path = Path(directory) / Path(self.robot["urdf"]).name  # never outside the directory
        return path if path.is_file() else None

    def task(self, where: str = "result", directory: str | Path | None = None) -> Task:
        """Rebuild the task from the stored document (never from a bundled task's name).

        When ``directory`` (the result directory) holds the copy of the robot's
        URDF (:meth:`stored_robot_file`), the robot is built from that copy and
        the document's ``[robot]`` table is only checked: the result reproduces
        with the robot it was solved with, wherever it is moved and whether or
        not the original URDF (or a bundled URDF of a later version) still exists.
        Without the copy the robot is loaded as the document names it.

        Raises
        ------
        ResultFileError
            The record holds no task document, or the stored URDF does not load.
        TaskError
            The document no longer loads (e.g. its URDF moved and no copy is kept).
        """
        from maxload.task import task_from_dict

        if self.document is None:
            raise ResultFileError(f"{where}: no task document in {SUMMARY_FILE}")
        source = self.described.get("source") or "<result>"
        base = Path(self.base_dir) if self.base_dir else None
        return task_from_dict(
            self.document, source=source, base_dir=base, robot=self._stored_robot(directory)
        )

    def _stored_robot(self, directory: str | Path | None) -> Robot | None:
        from maxload.errors import MaxloadError
        from maxload.model.robot import Robot

        path = self.stored_robot_file(directory)
        if path is None:
            return None
        info = self.robot or {}
        try:
            return Robot.from_urdf(
                path,
                payload_frame=str(info.get("payload_frame", "tool")),
                base_joints=list(info.get("base_joints", [])),
                name=info.get("name"),
            )
        except MaxloadError as exc:
            raise ResultFileError(f"{path}: the result's robot does not load ({exc})") from None


@dataclass
class SearchSection(Record):
    """How a maximum-payload search went: its rule, retries, proofs and certification.

    ``rule`` (``"robust"``/``"plain"``), ``retries`` (attempts after the first
    over all probes), ``outcomes`` (probes per outcome), ``bracket_proved``
    (the bracket's upper end is proved infeasible), and the certification by
    the direct method: ``direct_payload`` [kg] (the best of ``direct_starts`` local
    optima of the direct NLP, ``direct_claim`` in words, their spread
    ``direct_spread`` [kg]), ``certified`` (None when not asked), ``gap`` [kg],
    ``gap_relative`` [1], ``gap_cause`` and ``gap_message``.
    """

    OPTIONAL: ClassVar[tuple[str, ...]] = ("direct_starts", "direct_claim", "direct_spread")

    rule: str = "robust"
    retries: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)
    bracket_proved: bool = False
    direct_payload: float | None = None
    direct_starts: int | None = None
    direct_claim: str | None = None
    direct_spread: float | None = None
    certified: bool | None = None
    gap: float | None = None
    gap_relative: float | None = None
    gap_cause: str | None = None
    gap_message: str = ""

    @classmethod
    def of(cls, result: PayloadResult) -> SearchSection:
        outcomes: dict[str, int] = {}
        for p in result.history:
            key = str(getattr(p.outcome, "value", p.outcome))
            outcomes[key] = outcomes.get(key, 0) + 1
        return cls(
            rule=result.rule,
            retries=int(result.retries),
            outcomes=outcomes,
            bracket_proved=bool(result.bracket_proved),
            direct_payload=finite(result.direct_payload),
            direct_starts=result.direct_starts,
            direct_claim=None if not result.direct_starts else direct_claim(result.direct_starts),
            direct_spread=finite(result.direct_spread),
            certified=result.certified,
            gap=finite(result.gap),
            gap_relative=finite(result.gap_relative),
            gap_cause=result.gap_cause,
            gap_message=result.gap_message,
        )


@dataclass
class DirectSection(Record):
    """The outcome of the direct method (:func:`~maxload.direct.nlp.max_payload_direct`).

    ``success`` is the NLP's convergence and, when verified, the replay's
    passing; ``payload`` [kg] is None when IPOPT did not converge (its last
    iterate is no answer); ``solution`` is :meth:`DirectResult.summary`.
    """

    SECTIONS: ClassVar[dict[str, type[Record]]] = {
        "verification": VerificationRecord,
        "timings": Timings,
    }

    success: bool = False
    status: str = INFEASIBLE
    result_status: int | None = None
    message: str = ""
    method: str = ""
    nodes: int = 0
    payload: float | None = None
    final_time: float | None = None
    solution: dict | None = None
    verification: VerificationRecord | None = None
    timings: Timings = field(default_factory=Timings)
    trajectory: str | None = None

    @classmethod
    def of(
        cls,
        result: DirectResult,
        verification: Any = None,
        *,
        timings: Timings | dict | None = None,
        trajectory: str | None = None,
    ) -> DirectSection:
        ok = bool(result.success) and (verification is None or bool(verification.passed))
        if not result.success:
            message = f"NLP not solved: {result.message}"
        elif not ok:
            message = f"verification failed: {verification.message}"
        else:
            message = f"NLP solved: {result.message}"
        t = Timings.of(timings)
        t.setdefault("solve", result.solve_time)
        return cls(
            success=ok,
            status=COMPLETE if ok else INFEASIBLE,
            result_status=int(result.status),
            message=message,
            method=result.method,
            nodes=int(result.nodes),
            payload=finite(result.payload) if result.success else None,
            final_time=finite(result.final_time),
            solution=jsonable(result.summary()),
            verification=VerificationRecord.of(verification),
            timings=t,
            trajectory=trajectory,
        )


@dataclass
class Comparison(Record):
    """The two methods' payloads [kg] and the gap (direct − indirect) / direct [%]."""

    indirect_payload: float | None = None
    direct_payload: float | None = None
    gap_percent: float | None = None

    @classmethod
    def of(cls, indirect: float | None, direct: float | None) -> Comparison:
        gap = None
        if indirect is not None and direct is not None and direct != 0:
            gap = 100.0 * (direct - indirect) / direct
        return cls(indirect, direct, gap)


__all__ = [
    "INTERRUPTED_STATUS",
    "Comparison",
    "DirectSection",
    "Record",
    "SearchSection",
    "TaskRecord",
    "Timings",
    "VerificationRecord",
    "Versions",
    "finite",
    "now",
    "probe_from_dict",
    "probe_to_dict",
    "task_at",
]
