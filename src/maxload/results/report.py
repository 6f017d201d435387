"""The dictionary interface of result directories, kept for callers written against it.

New code uses the typed record (:class:`maxload.results.summary.Summary`) and
:mod:`maxload.results.directory`; the functions here return and take the same
``summary.json`` dicts they always did, built from that record.  Tables are
rendered by :mod:`maxload.cli.render`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload._files import atomic_writer, dumps, jsonable, write_json, write_npz
from maxload.results import directory as _directory
from maxload.results.checkpoint import SearchCheckpoint, read_probes, write_probes
from maxload.results.directory import (
    SavedResult,
    describe_files,
    is_result_directory,
    load_result,
    prepare_directory,
)
from maxload.results.names import (
    DIRECT_TRAJECTORY_FILE,
    KINDS,
    PLAYBACK_FILE,
    PROBES_FILE,
    PROBES_SCHEMA,
    SCHEMA,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
)
from maxload.results.npz import (
    DIRECT_TRAJECTORY_KEYS,
    TRAJECTORY_KEYS,
    SavedDirectTrajectory,
    SavedTrajectory,
    trajectory_arrays,
)
from maxload.results.sections import (
    DirectSection,
    SearchSection,
    TaskRecord,
    Versions,
    probe_from_dict,
    probe_to_dict,
    task_at,
)
from maxload.results.summary import Summary
from maxload.search.sweep import SweepRow
from maxload.trajectory import TIME_MATCH

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult, PayloadResult, Probe
    from maxload.task import Task


def package_versions() -> dict[str, str | None]:
    """Versions of maxload and what it runs on (:class:`~maxload.results.sections.Versions`)."""
    return Versions.current().to_dict()


def task_record(task: Task) -> dict:
    """What a result needs to rebuild its task: description, document, base dir."""
    return TaskRecord.of(task).to_fields()


def task_from_record(summary: dict, where: str = "result") -> Task:
    """Rebuild the task a summary (or checkpoint) dict was made with."""
    return TaskRecord.from_fields(summary, where).task(where)


def search_section(result: PayloadResult) -> dict:
    """How a maximum-payload search went (:class:`~maxload.results.sections.SearchSection`)."""
    return SearchSection.of(result).to_dict()


def direct_section(
    result: DirectResult,
    verification: Any = None,
    *,
    timings: dict | None = None,
    trajectory: str | None = None,
) -> dict:
    """The outcome of the direct method (:class:`~maxload.results.sections.DirectSection`)."""
    return DirectSection.of(result, verification, timings=timings, trajectory=trajectory).to_dict()


def summarize(
    result: PayloadResult | MinTimeResult | TPBVPResult,
    task: Task,
    *,
    verification: Any = None,
    timings: dict | None = None,
    command: Sequence[str] | None = None,
    has_trajectory: bool | None = None,
    extra: dict | None = None,
) -> dict:
    """The ``summary.json`` dict of a finished run (:meth:`Summary.of_result`)."""
    out = Summary.of_result(
        result,
        task,
        verification=verification,
        timings=timings,
        command=command,
        has_trajectory=has_trajectory,
    ).to_dict()
    out.update(jsonable(extra or {}))
    return out


def summarize_direct(result: DirectResult, task: Task, **kwargs: Any) -> dict:
    """The ``summary.json`` dict of a direct-method run (:meth:`Summary.of_direct`)."""
    return Summary.of_direct(result, task, **kwargs).to_dict()


def direct_arrays(result: DirectResult, task: Task) -> dict[str, np.ndarray]:
    """The arrays of a direct ``trajectory.npz`` (:func:`maxload.results.npz.trajectory_arrays`)."""
    return trajectory_arrays(result, task)


def interrupted_summary(
    task: Task, probes: Sequence[Probe], bracket: tuple[float, float], **kwargs: Any
) -> dict:
    """The ``summary.json`` dict of a search stopped before its end."""
    return Summary.interrupted(task, probes, bracket, **kwargs).to_dict()


def running_summary(task: Task, kind: str, command: Sequence[str] | None = None) -> dict:
    """The ``summary.json`` dict of a run in progress."""
    return Summary.running(task, kind, command).to_dict()


def sweep_summary(
    task: Task, rows: Sequence[dict], final_times: Sequence[float], **kwargs: Any
) -> dict:
    """The ``summary.json`` dict of a time study (rows as dicts)."""
    typed = [r if isinstance(r, SweepRow) else SweepRow.from_dict(r) for r in rows]
    return Summary.of_sweep(task, typed, final_times, **kwargs).to_dict()


def write_result(
    directory: str | os.PathLike[str],
    result: PayloadResult | MinTimeResult | TPBVPResult,
    task: Task,
    *,
    extra: dict | None = None,
    **kwargs: Any,
) -> dict:
    """Write a finished run into ``directory``; return the summary dict written.

    ``extra`` adds top-level keys to the summary (kept when it is read back).
    """
    summary = _directory.write_result(directory, result, task, **kwargs)
    if extra:
        summary.extra.update(jsonable(extra))
        _directory.write_summary(directory, summary)
    return summary.to_dict()


def write_direct_result(
    directory: str | os.PathLike[str], result: DirectResult, task: Task, **kwargs: Any
) -> dict:
    """Write a direct-method run into ``directory``; return the summary dict written."""
    return _directory.write_direct_result(directory, result, task, **kwargs).to_dict()


__all__ = [
    "DIRECT_TRAJECTORY_FILE",
    "DIRECT_TRAJECTORY_KEYS",
    "KINDS",
    "PLAYBACK_FILE",
    "PROBES_FILE",
    "PROBES_SCHEMA",
    "SCHEMA",
    "SUMMARY_FILE",
    "TIME_MATCH",
    "TRAJECTORY_FILE",
    "TRAJECTORY_KEYS",
    "SavedDirectTrajectory",
    "SavedResult",
    "SavedTrajectory",
    "SearchCheckpoint",
    "atomic_writer",
    "describe_files",
    "direct_arrays",
    "direct_section",
    "dumps",
    "interrupted_summary",
    "is_result_directory",
    "jsonable",
    "load_result",
    "package_versions",
    "prepare_directory",
    "probe_from_dict",
    "probe_to_dict",
    "read_probes",
    "running_summary",
    "search_section",
    "summarize",
    "summarize_direct",
    "sweep_summary",
    "task_at",
    "task_from_record",
    "task_record",
    "trajectory_arrays",
    "write_direct_result",
    "write_json",
    "write_npz",
    "write_probes",
    "write_result",
]
