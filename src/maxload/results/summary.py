"""The typed record of a run: :class:`Summary` ↔ ``summary.json`` (schema ``maxload-result/1``).

One dataclass is the schema: :meth:`Summary.to_dict` writes it, :meth:`Summary.from_dict`
reads it back (files written before a field existed read with that field
``None``; keys this version does not know are kept and written back unchanged).
Its sections are records of their own (:mod:`maxload.results.sections`): the task
(:class:`TaskRecord`), the package versions, the timings, the open-loop
verification, the search (:class:`SearchSection`), the direct method
(:class:`DirectSection`) and the comparison of the two methods (:class:`Comparison`).

JSON holds no NaN or infinity: a missing or unbounded number is ``null``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from maxload._files import jsonable
from maxload.errors import ResultFileError
from maxload.results.names import (
    COMPLETE,
    INFEASIBLE,
    INTERRUPTED,
    KINDS,
    RUNNING,
    SCHEMA,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
)
from maxload.results.sections import (
    INTERRUPTED_STATUS,
    Comparison,
    DirectSection,
    Record,
    SearchSection,
    TaskRecord,
    Timings,
    VerificationRecord,
    Versions,
    finite,
    now,
    probe_from_dict,
    probe_to_dict,
    task_at,
)
from maxload.search.sweep import SweepRow

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult, PayloadResult, Probe
    from maxload.task import Task


# ------------------------------------------------------------------ the summary
@dataclass
class Summary(Record):
    """What a run asked and what came out: the schema of ``summary.json``.

    Attributes
    ----------
    kind : str
        One of :data:`~maxload.results.names.KINDS`.
    status : str
        ``"complete"``, ``"infeasible"``, ``"running"`` or ``"interrupted"``.
    task : TaskRecord
    payload : float or None [kg]
    final_time : float or None [s]
    bracket : [float, float] or None [kg, or s for min-time]
    probes : list of Probe
    verification, search, direct, comparison : sections or None
    solution : dict or None
        The solver's own summary (``TPBVPResult.summary()``, ``DirectResult.summary()``).
    diagnosis : dict or None
        Why the task is infeasible (:class:`~maxload.search.payload.Diagnosis`).
    timings : Timings
    trajectory : str or None
        The file of the solution in the directory.
    method, nodes
        The direct scheme (kind ``"direct"`` only).
    final_times, rows
        The study (kind ``"sweep"`` only).
    """

    OPTIONAL: ClassVar[tuple[str, ...]] = (
        "method",
        "nodes",
        "final_times",
        "rows",
        "search",
        "direct",
        "comparison",
    )
    SECTIONS: ClassVar[dict[str, type[Record]]] = {
        "versions": Versions,
        "verification": VerificationRecord,
        "search": SearchSection,
        "timings": Timings,
        "direct": DirectSection,
        "comparison": Comparison,
    }

    kind: str
    status: str
    task: TaskRecord
    created: str = field(default_factory=now)
    command: list[str] | None = None
    versions: Versions = field(default_factory=Versions.current)
    success: bool = False
    result_status: int | None = None
    message: str = ""
    method: str | None = None
    nodes: int | None = None
    payload: float | None = None
    final_time: float | None = None
    final_times: list[float] | None = None
    rows: list[SweepRow] | None = None
    bracket: list[float] | None = None
    probes: list[Probe] = field(default_factory=list)
    verification: VerificationRecord | None = None
    diagnosis: dict | None = None
    search: SearchSection | None = None
    solution: dict | None = None
    timings: Timings = field(default_factory=Timings)
    trajectory: str | None = None
    direct: DirectSection | None = None
    comparison: Comparison | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: expected one of {KINDS}, got {self.kind!r}")

    def __repr__(self) -> str:
        parts = [f"{self.kind}: {self.status}", f"task {self.task.name!r}"]
        if self.payload is not None:
            parts.append(f"m_p = {self.payload:.6g} kg")
        if self.final_time is not None:
            parts.append(f"t_f = {self.final_time:.6g} s")
        if self.bracket:
            parts.append(f"bracket [{self.bracket[0]:.6g}, {self.bracket[1]:.6g}]")
        parts.append(f"{len(self.probes)} probes")
        return f"Summary({', '.join(parts)})"

    @property
    def task_name(self) -> str:
        return self.task.name

    @property
    def unit(self) -> str:
        """The unit of the searched quantity: ``"s"`` for min-time, else ``"kg"``."""
        return "s" if self.kind == "min-time" else "kg"

    def to_dict(self) -> dict:
        head = {
            "schema": SCHEMA,
            "kind": self.kind,
            "status": self.status,
            "created": self.created,
            "command": self.command,
            **self.task.to_fields(),
        }
        body = super().to_dict()
        for key in ("kind", "status", "created", "command", "task"):
            body.pop(key, None)
        body["probes"] = [probe_to_dict(p) for p in self.probes]
        return jsonable({**head, **body})

    @classmethod
    def from_dict(cls, d: Any, where: str = SUMMARY_FILE) -> Summary:
        """Read a summary dict (as written by any version of schema ``maxload-result/1``).

        Raises
        ------
        ResultFileError
            Another schema, a missing ``kind``/``status``/``task``, an unknown kind,
            or a corrupt section.
        """
        if not isinstance(d, dict) or d.get("schema") != SCHEMA:
            raise ResultFileError(
                f"{where} is not a maxload result summary (schema {SCHEMA!r} expected)"
            )
        for key in ("kind", "status", "task"):
            if key not in d:
                raise ResultFileError(f"{where}: corrupt summary (no {key!r})")
        if d["kind"] not in KINDS:
            raise ResultFileError(f"{where}: unknown result kind {d['kind']!r}")
        probes = d.get("probes", [])
        if not isinstance(probes, list):
            raise ResultFileError(f"{where}: corrupt summary ('probes' must be a list)")
        rows = d.get("rows")
        rest = {k: v for k, v in d.items() if k not in ("schema", "probes", "rows")}
        for key in ("task", "task_document", "task_base_dir", "task_robot"):
            rest.pop(key, None)
        return super().from_dict(
            rest,
            where,
            task=TaskRecord.from_fields(d, where),
            probes=[probe_from_dict(p, where) for p in probes],
            rows=None if rows is None else [SweepRow.from_dict(r) for r in rows],
        )

    # ------------------------------------------------------------ builders
    @classmethod
    def start(
        cls, task: Task, kind: str, status: str, command: Sequence[str] | None = None, **kw: Any
    ) -> Summary:
        """A summary of ``task`` with nothing found yet."""
        return cls(
            kind=kind,
            status=status,
            task=TaskRecord.of(task),
            command=None if command is None else list(command),
            **kw,
        )

    @classmethod
    def running(cls, task: Task, kind: str, command: Sequence[str] | None = None) -> Summary:
        """The summary of a run in progress (status ``"running"``)."""
        return cls.start(
            task, kind, RUNNING, command, message="running", final_time=task.final_time
        )

    @classmethod
    def interrupted(
        cls,
        task: Task,
        probes: Sequence[Probe],
        bracket: tuple[float, float],
        *,
        kind: str = "max-payload",
        message: str = "",
        timings: Timings | dict | None = None,
        command: Sequence[str] | None = None,
    ) -> Summary:
        """A search stopped before its end: no payload; the bracket so far [kg or s]."""
        return cls.start(
            task,
            kind,
            INTERRUPTED,
            command,
            result_status=INTERRUPTED_STATUS,
            message=message or f"interrupted after {len(probes)} probes",
            final_time=task.final_time,
            bracket=[float(bracket[0]), float(bracket[1])],
            probes=list(probes),
            timings=Timings.of(timings),
        )

    @classmethod
    def of_result(
        cls,
        result: PayloadResult | MinTimeResult | TPBVPResult,
        task: Task,
        *,
        verification: Any = None,
        timings: Timings | dict | None = None,
        command: Sequence[str] | None = None,
        has_trajectory: bool | None = None,
        direct: DirectSection | None = None,
    ) -> Summary:
        """The summary of a finished search or TPBVP solve.

        ``verification`` is a TPBVP solve's replay (a search carries its own);
        ``direct`` the direct method run beside the search (``solve --method
        both``), which adds the :class:`Comparison`.
        """
        from maxload.indirect.bvp import TPBVPResult
        from maxload.search.payload import PayloadResult

        t = Timings.of(timings)
        if isinstance(result, TPBVPResult):
            sol = result
            ok = bool(sol.success) and (verification is None or bool(verification.passed))
            failed_replay = verification is not None and sol.success and not verification.passed
            out = cls.start(
                task,
                "tpbvp",
                COMPLETE if ok else INFEASIBLE,
                command,
                success=ok,
                result_status=int(sol.status),
                message=f"verification failed: {verification.message}"
                if failed_replay
                else sol.message,
                payload=float(sol.payload),
                final_time=float(sol.final_time),
                verification=VerificationRecord.of(verification),
            )
            t.setdefault("solve", sol.solve_time)
        else:
            sol = result.solution
            is_payload = isinstance(result, PayloadResult)
            diag = getattr(result, "diagnosis", None)
            if is_payload:
                tf = sol.final_time if sol is not None else task.final_time
            else:
                tf = result.final_time
            out = cls.start(
                task,
                "max-payload" if is_payload else "min-time",
                COMPLETE if result.success else INFEASIBLE,
                command,
                success=bool(result.success),
                result_status=int(result.status),
                message=result.message,
                payload=finite(result.payload),
                final_time=finite(tf),
                bracket=[float(x) for x in result.bracket],
                probes=list(result.history),
                verification=VerificationRecord.of(result.verification),
                diagnosis=None if diag is None else jsonable(diag.to_dict()),
                search=SearchSection.of(result) if is_payload else None,
            )
            t.setdefault("search", result.time)
            t.setdefault("probes", sum(p.time for p in result.history))
            if direct is not None:
                out.direct = direct
                out.comparison = Comparison.of(
                    float(result.payload) if result.success else None, direct.payload
                )
        out.solution = None if sol is None else jsonable(sol.summary())
        out.timings = t
        keep = sol is not None if has_trajectory is None else has_trajectory
        out.trajectory = TRAJECTORY_FILE if keep else None
        return out

    @classmethod
    def of_direct(
        cls,
        result: DirectResult,
        task: Task,
        *,
        verification: Any = None,
        timings: Timings | dict | None = None,
        command: Sequence[str] | None = None,
        has_trajectory: bool | None = None,
    ) -> Summary:
        """The summary of a direct-method run (kind ``"direct"``)."""
        keep = bool(result.success) if has_trajectory is None else has_trajectory
        sec = DirectSection.of(
            result, verification, timings=timings, trajectory=TRAJECTORY_FILE if keep else None
        )
        return cls.start(
            task,
            "direct",
            sec.status,
            command,
            success=sec.success,
            result_status=sec.result_status,
            message=sec.message,
            method=sec.method,
            nodes=sec.nodes,
            payload=sec.payload,
            final_time=sec.final_time,
            solution=sec.solution,
            verification=sec.verification,
            timings=sec.timings,
            trajectory=sec.trajectory,
        )

    @classmethod
    def of_sweep(
        cls,
        task: Task,
        rows: Sequence[SweepRow],
        final_times: Sequence[float],
        *,
        status: str = COMPLETE,
        timings: Timings | dict | None = None,
        command: Sequence[str] | None = None,
    ) -> Summary:
        """A time study: the maximum payload at each final time done (rows sorted by t_f)."""
        rows = sorted(rows, key=lambda r: r.final_time)
        feasible = [r for r in rows if r.payload is not None]
        tail = "" if status == COMPLETE else f" ({len(rows)} done, {status})"
        return cls.start(
            task,
            "sweep",
            status,
            command,
            success=status == COMPLETE and bool(feasible),
            result_status=0 if feasible else 1,
            message=f"{len(feasible)} of {len(final_times)} final times feasible{tail}",
            final_times=[float(x) for x in final_times],
            rows=list(rows),
            timings=Timings.of(timings),
        )


__all__ = [
    "INTERRUPTED_STATUS",
    "Comparison",
    "DirectSection",
    "Record",
    "SearchSection",
    "Summary",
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
