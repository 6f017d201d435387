"""The answer of a design study: :class:`SweepResult`, one row per point, and its CSV."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from maxload._files import write_text
from maxload.search.grid import FINAL_TIME
from maxload.search.points import SweepRow

#: Columns of ``sweep.csv`` after the point's key and parameters (units in the docs).
CSV_COLUMNS = (
    "final_time",
    "payload",
    "bracket_low",
    "bracket_high",
    "success",
    "status",
    "message",
    "certified",
    "gap",
    "direct_payload",
    "probes",
    "retries",
    "attempts",
    "time",
    "directory",
    "error",
)
#: Columns added when the minimum time was asked for.
MIN_TIME_COLUMNS = (
    "min_time_payload",
    "min_time",
    "min_time_low",
    "min_time_high",
    "min_time_status",
)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, list | dict):
        return json.dumps(value)
    return str(value)


@dataclass
class SweepResult:
    """The rows of a study, one per point, in the order of its points.

    Attributes
    ----------
    rows : list of SweepRow
        One per point done (all of them unless ``status`` is ``"interrupted"``).
    task_name : str
    parameters : list of str
        The TOML paths the grid varies (``"final_time"`` for the final times), in
        the order of the product (the first varies slowest).
    what : tuple of str
        The answers asked for (``"max_payload"``, ``"min_time"``).
    status : str
        ``"complete"``, ``"interrupted"`` or ``"running"``.
    points : int
        Points in the study (rows to expect).
    directory : Path or None
        The study's result directory (``out=``).
    time : float [s]
        Wall time of the run.
    figures : list of Path
        Figures written into the directory.
    reused : int
        Points taken from an earlier run (``resume=True``).
    """

    rows: list[SweepRow]
    task_name: str
    parameters: list[str]
    what: tuple[str, ...] = ("max_payload",)
    status: str = "complete"
    points: int = 0
    directory: Path | None = None
    time: float = 0.0
    figures: list[Path] = field(default_factory=list)
    reused: int = 0

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[SweepRow]:
        return iter(self.rows)

    def __getitem__(self, i: int) -> SweepRow:
        return self.rows[i]

    def __repr__(self) -> str:
        ok = sum(r.payload is not None for r in self.rows)
        return (
            f"SweepResult({self.task_name!r}, {self.status}: {len(self.rows)} of {self.points} "
            f"points, {ok} feasible, {len(self.failed)} failed, parameters {self.parameters})"
        )

    @property
    def success(self) -> bool:
        """Every point finished (none raised or was lost) and the study is complete."""
        return self.status == "complete" and len(self.rows) == self.points and not self.failed

    @property
    def failed(self) -> list[SweepRow]:
        """The rows of the points that raised or whose worker died."""
        return [r for r in self.rows if r.error is not None]

    @property
    def payloads(self) -> list[float | None]:
        """The maximum payload of each row [kg] (None: none feasible, or failed)."""
        return [r.payload for r in self.rows]

    def columns(self) -> list[str]:
        """The CSV's columns: key, the parameters (but the final time), then :data:`CSV_COLUMNS`."""
        params = [p for p in self.parameters if p != FINAL_TIME]
        tail = list(MIN_TIME_COLUMNS) if "min_time" in self.what else []
        return ["key", *params, *CSV_COLUMNS, *tail]

    def records(self) -> list[dict[str, object]]:
        """The rows as flat dicts, by :meth:`columns` (lists stay lists)."""
        out = []
        for r in self.rows:
            params = r.parameters or {}
            b = r.bracket or [None, None]
            mb = r.min_time_bracket or [None, None]
            rec: dict[str, object] = {"key": r.key}
            rec.update({p: params.get(p) for p in self.parameters if p != FINAL_TIME})
            rec.update(
                final_time=r.final_time,
                payload=r.payload,
                bracket_low=b[0],
                bracket_high=b[1],
                success=r.success,
                status=r.status,
                message=r.message,
                certified=r.certified,
                gap=r.gap,
                direct_payload=r.direct_payload,
                probes=r.probes,
                retries=r.retries,
                attempts=r.attempts,
                time=r.time,
                directory=r.directory,
                error=r.error,
                min_time_payload=r.min_time_payload,
                min_time=r.min_time,
                min_time_low=mb[0],
                min_time_high=mb[1],
                min_time_status=r.min_time_status,
            )
            out.append({c: rec.get(c) for c in self.columns()})
        return out

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the rows as CSV (written atomically); return the path.

        One line per point; list values (a weight vector) are JSON; an empty cell
        is None (no feasible payload, no bracket).
        """
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        cols = self.columns()
        writer.writerow(cols)
        for rec in self.records():
            writer.writerow([_cell(rec[c]) for c in cols])
        return write_text(Path(path), buf.getvalue())

    @classmethod
    def read(cls, directory: str | os.PathLike[str]) -> SweepResult:
        """The study saved in ``directory`` (its ``summary.json``), finished or not.

        Raises
        ------
        ResultFileError
            No sweep there.
        """
        from maxload.errors import ResultFileError
        from maxload.results.directory import load_result

        saved = load_result(directory)
        if saved.kind != "sweep":
            raise ResultFileError(f"{saved.path} holds a {saved.kind} result, not a sweep")
        rec = saved.record
        rows = list(rec.rows or [])
        extra = rec.extra
        params = extra.get("parameters") or ([FINAL_TIME] if rows else [])
        return cls(
            rows=rows,
            task_name=rec.task_name,
            parameters=list(params),
            what=tuple(extra.get("what") or ("max_payload",)),
            status=rec.status,
            points=int(extra.get("points") or len(rows)),
            directory=saved.path,
            time=float(rec.timings.total or 0.0) if rec.timings.total is not None else 0.0,
        )


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: the points not yet done were cancelled.

    A ``KeyboardInterrupt`` (it stops a script as Ctrl-C does), carrying the
    partial :attr:`result`; its directory, when the study has one, is a valid
    partial sweep that ``resume=True`` completes.
    """

    def __init__(self, result: SweepResult) -> None:
        super().__init__(f"interrupted after {len(result.rows)} of {result.points} points")
        self.result = result


def ordered(rows: Sequence[SweepRow], keys: Sequence[str]) -> list[SweepRow]:
    """The rows in the order of ``keys`` (rows of other keys are dropped)."""
    by_key = {r.key: r for r in rows}
    return [by_key[k] for k in keys if k in by_key]


__all__ = ["CSV_COLUMNS", "MIN_TIME_COLUMNS", "SweepInterrupted", "SweepResult", "ordered"]
