"""Result directories: JSON summaries, NPZ trajectories, search checkpoints, tables.

A *result directory* holds one run of maxload:

``summary.json``
    What was asked and what came out: the kind of run (``"max-payload"``,
    ``"tpbvp"``, ``"min-time"``, ``"sweep"``, ``"direct"``), its status (``"complete"``,
    ``"infeasible"``, ``"running"``, ``"interrupted"``), the task
    (:meth:`~maxload.task.Task.describe` and the task document itself, so the
    directory is self-contained), payload, bracket, every probe, the
    verification, timings and the package versions.  It is written last: a
    directory is a result once its ``summary.json`` is.
``trajectory.npz``
    The solution on its mesh: ``t`` [s], ``q`` [rad or m], ``v`` [rad/s or
    m/s], ``u`` [N·m or N], ``costate``, the bounds ``upper``/``lower``
    [N·m or N], ``base_force``, ``base_upper``/``base_lower`` (when the task
    bounds the base drive), the base coordinates ``q_base``, and solve_bvp's raw
    mesh ``mesh_t``, ``mesh_y`` (solver scaling) from which
    ``solve_tpbvp(task, payload, guess=(mesh_t, mesh_y))`` reconstructs the
    solution.  A ``"direct"`` result (:func:`maxload.direct.nlp.max_payload_direct`)
    holds the collocation solution instead: ``t``, ``q``, ``v``, ``u``, ``a``,
    ``base_force``, ``upper``/``lower`` and the rest of :func:`direct_arrays`
    (no costate, no solve_bvp mesh).
``direct_trajectory.npz``
    The direct method's solution beside the indirect one, when a
    ``"max-payload"`` run also ran the direct method (``maxload solve --method
    both``); its summary then has a ``"direct"`` section (:func:`direct_section`)
    and a ``"comparison"``.
``probes.json``
    The search checkpoint: rewritten after every probe, read back by
    ``maxload solve --resume``.
figures (:mod:`maxload.show.plots`) and ``playback.html`` (:mod:`maxload.show.viz`).

Every file is written atomically (:func:`atomic_writer`: a temporary file in
the same directory, flushed and synced, then :func:`os.replace`), so a reader
sees the old file or the new one, never half of one.  JSON holds no NaN or
infinity: a missing or unbounded number is ``null``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import json
import logging
import math
import os
import platform
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload._files import atomic_writer, dumps, jsonable, write_json, write_npz
from maxload.errors import ResultFileError

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult, PayloadResult, Probe
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Schema tag of ``summary.json``.
SCHEMA = "maxload-result/1"
#: Schema tag of ``probes.json``.
PROBES_SCHEMA = "maxload-probes/1"
SUMMARY_FILE = "summary.json"
TRAJECTORY_FILE = "trajectory.npz"
DIRECT_TRAJECTORY_FILE = "direct_trajectory.npz"
PROBES_FILE = "probes.json"
PLAYBACK_FILE = "playback.html"
#: Two final times closer than this are the same [s].
TIME_MATCH = 1e-12
#: Arrays every ``trajectory.npz`` holds.
TRAJECTORY_KEYS = (
    "t",
    "q",
    "v",
    "u",
    "costate",
    "upper",
    "lower",
    "base_force",
    "mesh_t",
    "mesh_y",
    "payload",
    "final_time",
)
#: The kinds of run a result directory can hold.
KINDS = ("max-payload", "tpbvp", "min-time", "sweep", "direct")
#: Arrays every direct ``trajectory.npz`` holds.
DIRECT_TRAJECTORY_KEYS = (
    "t",
    "q",
    "v",
    "u",
    "a",
    "base_force",
    "upper",
    "lower",
    "payload",
    "final_time",
)


# ----------------------------------------------------------- task & versions
def package_versions() -> dict[str, str | None]:
    """Versions of maxload, pinocchio, numpy, scipy, matplotlib and Python."""
    from importlib import metadata

    import numpy
    import scipy

    from maxload._version import __version__

    out: dict[str, str | None] = {"maxload": __version__}
    try:
        import pinocchio

        out["pinocchio"] = str(pinocchio.__version__)
    except ImportError:  # pragma: no cover - pinocchio is a dependency
        out["pinocchio"] = None
    out["numpy"] = numpy.__version__
    out["scipy"] = scipy.__version__
    try:
        out["matplotlib"] = metadata.version("matplotlib")
    except metadata.PackageNotFoundError:  # pragma: no cover
        out["matplotlib"] = None
    out["python"] = platform.python_version()
    return out


def task_at(task: Task, final_time: float) -> Task:
    """The task itself, or a copy re-timed to ``final_time`` [s] when that differs."""
    if abs(task.final_time - float(final_time)) > TIME_MATCH:
        return task.with_final_time(float(final_time))
    return task


def task_record(task: Task) -> dict:
    """What a result needs to rebuild its task: description, document, source, base dir."""
    base_dir = None
    if task.source and Path(task.source).is_file():
        base_dir = str(Path(task.source).resolve().parent)
    return {
        "task": task.describe(),
        "task_document": task.document,
        "task_base_dir": base_dir,
    }


def _normalised(doc: Any) -> Any:
    return json.loads(dumps(doc))


def task_from_record(summary: dict, where: str = "result") -> Task:
    """Rebuild the task a summary (or checkpoint) was made with.

    Raises
    ------
    ResultFileError
        The record holds no task document.
    TaskError
        The document no longer loads (e.g. its URDF moved).
    """
    from maxload.task import task_from_dict

    doc = summary.get("task_document")
    if not isinstance(doc, dict):
        raise ResultFileError(f"{where}: no task document in {SUMMARY_FILE}")
    described = summary.get("task") or {}
    source = described.get("source") or "<result>"
    base = summary.get("task_base_dir")
    return task_from_dict(doc, source=source, base_dir=Path(base) if base else None)


# ---------------------------------------------------------------- probes
def probe_to_dict(probe: Probe) -> dict:
    """JSON-friendly dict of a probe."""
    return jsonable(probe.to_dict())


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
        "updated": _now(),
        "bracket": bracket,
        "payload": payload,
        "probes": [probe_to_dict(p) for p in probes],
        **task_record(task),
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
    rec = _read_json(path)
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


# -------------------------------------------------------------- summaries
def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _finite(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _base(kind: str, status: str, task: Task, command: Sequence[str] | None) -> dict:
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    return {
        "schema": SCHEMA,
        "kind": kind,
        "status": status,
        "created": _now(),
        "command": None if command is None else list(command),
        **task_record(task),
        "versions": package_versions(),
    }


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
    """The ``summary.json`` record of a finished run.

    Parameters
    ----------
    result
        A :class:`~maxload.search.payload.PayloadResult`, :class:`~maxload.search.payload.MinTimeResult`
        or :class:`~maxload.indirect.bvp.TPBVPResult`.
    task
        The task solved.
    verification
        For a TPBVPResult: its :class:`~maxload.verification.Verification`
        (search results carry their own).
    timings
        Extra timings [s] (e.g. ``{"total": ...}``).
    command
        The command line, when run from the CLI.
    has_trajectory
        Whether a ``trajectory.npz`` goes with it (default: when there is a solution).
    extra
        More top-level sections (e.g. ``"direct"`` and ``"comparison"`` of
        ``maxload solve --method both``).
    """
    from maxload.indirect.bvp import TPBVPResult
    from maxload.search.payload import MinTimeResult, PayloadResult

    timings = dict(timings or {})
    if isinstance(result, TPBVPResult):
        sol = result
        ok = bool(sol.success) and (verification is None or bool(verification.passed))
        out = _base("tpbvp", "complete" if ok else "infeasible", task, command)
        out.update(
            success=ok,
            result_status=int(sol.status),
            message=sol.message
            if verification is None or verification.passed or not sol.success
            else f"verification failed: {verification.message}",
            payload=float(sol.payload),
            final_time=float(sol.final_time),
            bracket=None,
            probes=[],
            verification=None if verification is None else verification.to_dict(),
            diagnosis=None,
        )
        timings.setdefault("solve", float(sol.solve_time))
    elif isinstance(result, PayloadResult | MinTimeResult):
        sol = result.solution
        is_payload = isinstance(result, PayloadResult)
        kind = "max-payload" if is_payload else "min-time"
        out = _base(kind, "complete" if result.success else "infeasible", task, command)
        diag = getattr(result, "diagnosis", None)
        out.update(
            success=bool(result.success),
            result_status=int(result.status),
            message=result.message,
            payload=_finite(result.payload),
            final_time=_finite(
                result.final_time
                if not is_payload
                else (sol.final_time if sol is not None else task.final_time)
            ),
            bracket=list(result.bracket),
            probes=[probe_to_dict(p) for p in result.history],
            verification=None if result.verification is None else result.verification.to_dict(),
            diagnosis=None if diag is None else diag.to_dict(),
        )
        if is_payload:
            out["search"] = search_section(result)
        timings.setdefault("search", float(result.time))
        timings.setdefault("probes", float(sum(p.time for p in result.history)))
    else:
        raise TypeError(f"cannot summarize a {type(result).__name__}")
    out["solution"] = None if sol is None else sol.summary()
    out["timings"] = timings
    out["trajectory"] = (
        TRAJECTORY_FILE if (sol is not None if has_trajectory is None else has_trajectory) else None
    )
    out.update(extra or {})
    return out


def search_section(result: PayloadResult) -> dict:
    """How a maximum-payload search went: its rule, retries, proofs and certification.

    ``rule`` (``"robust"``/``"plain"``), ``retries`` (attempts after the first
    over all probes), ``outcomes`` (probes per outcome), ``bracket_proved``
    (the bracket's upper end is proved infeasible), and the certification by
    the direct method: ``direct_payload`` [kg] (also when the robust search
    solved the NLP only for proofs), ``certified`` (None when not asked),
    ``gap`` [kg], ``gap_relative`` [1], ``gap_cause`` and ``gap_message``.
    """
    outcomes: dict[str, int] = {}
    for p in result.history:
        outcomes[p.outcome] = outcomes.get(p.outcome, 0) + 1
    return {
        "rule": result.rule,
        "retries": int(result.retries),
        "outcomes": outcomes,
        "bracket_proved": bool(result.bracket_proved),
        "direct_payload": _finite(result.direct_payload),
        "certified": result.certified,
        "gap": _finite(result.gap),
        "gap_relative": _finite(result.gap_relative),
        "gap_cause": result.gap_cause,
        "gap_message": result.gap_message,
    }


def direct_section(
    result: DirectResult,
    verification: Any = None,
    *,
    timings: dict | None = None,
    trajectory: str | None = None,
) -> dict:
    """The outcome of the direct method (:func:`~maxload.direct.nlp.max_payload_direct`).

    The ``"direct"`` section of a ``maxload solve --method both`` summary, and
    the fields of a ``"direct"`` summary (:func:`summarize_direct`).

    ``success`` is the NLP's convergence and, when a verification is given, its
    passing; ``payload`` is ``null`` when IPOPT did not converge (its last
    iterate is no answer).  ``solution`` is :meth:`DirectResult.summary`.
    """
    ok = bool(result.success) and (verification is None or bool(verification.passed))
    if not result.success:
        message = f"NLP not solved: {result.message}"
    elif not ok:
        message = f"verification failed: {verification.message}"
    else:
        message = f"NLP solved: {result.message}"
    return {
        "success": ok,
        "status": "complete" if ok else "infeasible",
        "result_status": int(result.status),
        "message": message,
        "method": result.method,
        "nodes": int(result.nodes),
        "payload": _finite(result.payload) if result.success else None,
        "final_time": _finite(result.final_time),
        "solution": result.summary(),
        "verification": None if verification is None else verification.to_dict(),
        "timings": dict(timings or {"solve": float(result.solve_time)}),
        "trajectory": trajectory,
    }


def summarize_direct(
    result: DirectResult,
    task: Task,
    *,
    verification: Any = None,
    timings: dict | None = None,
    command: Sequence[str] | None = None,
    has_trajectory: bool | None = None,
) -> dict:
    """The ``summary.json`` of a direct-method run (kind ``"direct"``).

    The same top-level fields as the other kinds (``payload`` [kg],
    ``final_time`` [s], ``verification``, ``solution``, ``timings``, ...), plus
    ``method`` and ``nodes``; ``bracket`` is ``null`` and ``probes`` empty.

    Parameters
    ----------
    result
        A :class:`~maxload.direct.nlp.DirectResult`.
    verification
        Its :func:`~maxload.direct.nlp.verify_direct` (None when the NLP failed).
    has_trajectory
        Whether a ``trajectory.npz`` goes with it (default: when the NLP converged).
    """
    if has_trajectory is None:
        has_trajectory = bool(result.success)
    timings = dict(timings or {})
    timings.setdefault("solve", float(result.solve_time))
    sec = direct_section(
        result,
        verification,
        timings=timings,
        trajectory=TRAJECTORY_FILE if has_trajectory else None,
    )
    out = _base("direct", sec.pop("status"), task, command)
    out.update(sec)
    out.update(bracket=None, probes=[], diagnosis=None)
    return out


def direct_arrays(result: DirectResult, task: Task) -> dict[str, np.ndarray]:
    """The arrays of a direct ``trajectory.npz`` (see :data:`DIRECT_TRAJECTORY_KEYS`).

    ``t`` [s] are the collocation points; ``q``, ``v``, ``a`` [rad, rad/s,
    rad/s²], ``u``, ``upper``, ``lower`` [N·m] the arm's, ``base_force`` the
    base rows of RNEA; ``method`` and ``nodes`` name the scheme.
    """
    task = task_at(task, result.final_time)
    t = np.asarray(result.t, dtype=float)
    arrays: dict[str, np.ndarray] = {
        "t": t,
        "q": np.asarray(result.q, dtype=float),
        "v": np.asarray(result.v, dtype=float),
        "u": np.asarray(result.u, dtype=float),
        "a": np.asarray(result.a, dtype=float),
        "base_force": np.asarray(result.base_force, dtype=float),
        "upper": np.asarray(result.upper, dtype=float),
        "lower": np.asarray(result.lower, dtype=float),
        "payload": np.float64(result.payload),
        "final_time": np.float64(result.final_time),
        "method": np.str_(result.method),
        "nodes": np.int64(result.nodes),
        "arm_joints": np.array(task.robot.arm_joints, dtype=np.str_),
        "base_joints": np.array(task.robot.base_joints, dtype=np.str_),
    }
    if result.base_upper is not None and result.base_lower is not None:
        arrays["base_upper"] = np.asarray(result.base_upper, dtype=float)
        arrays["base_lower"] = np.asarray(result.base_lower, dtype=float)
    n_base = task.robot.n_base
    if n_base:
        qr, vr, _ar = task.base_motion(t)
        arrays["q_base"] = np.asarray(qr, dtype=float).reshape(n_base, t.size)
        arrays["v_base"] = np.asarray(vr, dtype=float).reshape(n_base, t.size)
    return arrays


def write_direct_result(
    directory: str | os.PathLike[str],
    result: DirectResult,
    task: Task,
    *,
    verification: Any = None,
    timings: dict | None = None,
    command: Sequence[str] | None = None,
) -> dict:
    """Write a direct-method run into ``directory``: trajectory (when solved), then summary.

    Returns
    -------
    dict
        The summary written (:func:`summarize_direct`).
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    if result.success:
        write_npz(d / TRAJECTORY_FILE, direct_arrays(result, task))
    else:
        with contextlib.suppress(FileNotFoundError):
            (d / TRAJECTORY_FILE).unlink()
    summary = summarize_direct(
        result, task, verification=verification, timings=timings, command=command
    )
    write_json(d / SUMMARY_FILE, summary)
    log.info("wrote direct result %s (%s)", d, summary["status"])
    return summary


def interrupted_summary(
    task: Task,
    probes: Sequence[Probe],
    bracket: tuple[float, float],
    *,
    kind: str = "max-payload",
    message: str = "",
    timings: dict | None = None,
    command: Sequence[str] | None = None,
) -> dict:
    """The ``summary.json`` of a search stopped before its end (status ``"interrupted"``).

    ``payload`` is ``null``; ``bracket`` holds the best feasible value so far
    (a lower bound of the answer) and the smallest infeasible one.
    """
    out = _base(kind, "interrupted", task, command)
    out.update(
        success=False,
        result_status=3,
        message=message or f"interrupted after {len(probes)} probes",
        payload=None,
        final_time=task.final_time,
        bracket=list(bracket),
        probes=[probe_to_dict(p) for p in probes],
        verification=None,
        diagnosis=None,
        solution=None,
        timings=dict(timings or {}),
        trajectory=None,
    )
    return out


def running_summary(task: Task, kind: str, command: Sequence[str] | None = None) -> dict:
    """The ``summary.json`` of a run in progress (status ``"running"``)."""
    out = _base(kind, "running", task, command)
    out.update(
        success=False,
        result_status=None,
        message="running",
        payload=None,
        final_time=task.final_time,
        bracket=None,
        probes=[],
        verification=None,
        diagnosis=None,
        solution=None,
        timings={},
        trajectory=None,
    )
    return out


def sweep_summary(
    task: Task,
    rows: Sequence[dict],
    final_times: Sequence[float],
    *,
    status: str = "complete",
    timings: dict | None = None,
    command: Sequence[str] | None = None,
) -> dict:
    """The ``summary.json`` of a time study: the maximum payload at each final time.

    Parameters
    ----------
    rows
        One dict per final time done: ``final_time`` [s], ``payload`` [kg] (None
        when infeasible), ``success``, ``message``, ``probes``, ``time`` [s] and
        ``directory`` (its own result directory, relative to the sweep's).
    final_times
        Every final time asked for [s] (rows may be fewer when interrupted).
    """
    rows = sorted(rows, key=lambda r: r["final_time"])
    feasible = [r for r in rows if r.get("payload") is not None]
    out = _base("sweep", status, task, command)
    out.update(
        success=status == "complete" and bool(feasible),
        result_status=0 if feasible else 1,
        message=(
            f"{len(feasible)} of {len(final_times)} final times feasible"
            + ("" if status == "complete" else f" ({len(rows)} done, {status})")
        ),
        payload=None,
        final_time=None,
        final_times=[float(x) for x in final_times],
        rows=list(rows),
        bracket=None,
        probes=[],
        verification=None,
        diagnosis=None,
        solution=None,
        timings=dict(timings or {}),
        trajectory=None,
    )
    return out


def trajectory_arrays(solution: TPBVPResult, task: Task) -> dict[str, np.ndarray]:
    """The arrays of ``trajectory.npz`` for a solution (see the module docstring)."""
    task = task_at(task, solution.final_time)
    t = np.asarray(solution.t, dtype=float)
    arrays: dict[str, np.ndarray] = {
        "t": t,
        "q": np.asarray(solution.q, dtype=float),
        "v": np.asarray(solution.v, dtype=float),
        "u": np.asarray(solution.u, dtype=float),
        "costate": np.asarray(solution.costate, dtype=float),
        "upper": np.asarray(solution.upper, dtype=float),
        "lower": np.asarray(solution.lower, dtype=float),
        "base_force": np.asarray(solution.base_force, dtype=float),
        "payload": np.float64(solution.payload),
        "final_time": np.float64(solution.final_time),
        "scale": np.float64(getattr(solution, "scale", 1.0)),
        "arm_joints": np.array(task.robot.arm_joints, dtype=np.str_),
        "base_joints": np.array(task.robot.base_joints, dtype=np.str_),
    }
    if solution.base_upper is not None:
        arrays["base_upper"] = np.asarray(solution.base_upper, dtype=float)
        arrays["base_lower"] = np.asarray(solution.base_lower, dtype=float)
    n_base = task.robot.n_base
    if n_base:
        qr, vr, _ar = task.base_motion(t)
        arrays["q_base"] = np.asarray(qr, dtype=float).reshape(n_base, t.size)
        arrays["v_base"] = np.asarray(vr, dtype=float).reshape(n_base, t.size)
    else:
        arrays["q_base"] = np.zeros((0, t.size))
        arrays["v_base"] = np.zeros((0, t.size))
    raw = solution.raw
    if raw is not None:
        arrays["mesh_t"] = np.asarray(raw.x, dtype=float)
        arrays["mesh_y"] = np.asarray(raw.y, dtype=float)
        if getattr(raw, "yp", None) is not None:
            arrays["mesh_yp"] = np.asarray(raw.yp, dtype=float)
        if getattr(raw, "rms_residuals", None) is not None:
            arrays["mesh_rms"] = np.asarray(raw.rms_residuals, dtype=float)
    else:
        arrays["mesh_t"] = t
        arrays["mesh_y"] = np.vstack([arrays["q"], arrays["v"], arrays["costate"]])
    return arrays


# ------------------------------------------------------------- directories
def is_result_directory(directory: str | os.PathLike[str]) -> bool:
    """Whether a directory holds a ``summary.json`` or ``probes.json`` of maxload."""
    d = Path(directory)
    return (d / SUMMARY_FILE).is_file() or (d / PROBES_FILE).is_file()


def prepare_directory(
    directory: str | os.PathLike[str],
    task: Task,
    kind: str,
    *,
    resume: bool = False,
    command: Sequence[str] | None = None,
    stale: Sequence[str] = (),
) -> Path:
    """Make ``directory`` ready for a new run and mark it ``"running"``.

    A missing directory is created; an existing one must be empty or a
    maxload result directory.  The files of an earlier run (its trajectory,
    figures, playback, the names in ``stale``, and the checkpoint unless
    ``resume``) are removed so the directory never mixes two runs.

    Raises
    ------
    ResultFileError
        ``directory`` is a file, or a non-empty directory that is not a maxload result.
    """
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise ResultFileError(f"{d} exists and is not a directory")
    if d.is_dir() and any(d.iterdir()) and not is_result_directory(d):
        raise ResultFileError(
            f"{d} is not empty and not a maxload result directory; choose another --out"
        )
    d.mkdir(parents=True, exist_ok=True)
    from maxload.show.plots import figure_files

    old = [TRAJECTORY_FILE, DIRECT_TRAJECTORY_FILE, PLAYBACK_FILE, *figure_files(), *stale]
    if not resume:
        old.append(PROBES_FILE)
    for name in old:
        with contextlib.suppress(FileNotFoundError):
            (d / name).unlink()
    write_json(d / SUMMARY_FILE, running_summary(task, kind, command))
    return d


def write_result(
    directory: str | os.PathLike[str],
    result: PayloadResult | MinTimeResult | TPBVPResult,
    task: Task,
    *,
    verification: Any = None,
    timings: dict | None = None,
    command: Sequence[str] | None = None,
    extra: dict | None = None,
) -> dict:
    """Write a finished run into ``directory``: trajectory, checkpoint, then summary.

    ``summary.json`` is written last, so a directory whose summary says
    ``"complete"`` has all its files.  ``extra`` adds top-level sections to the
    summary (see :func:`summarize`).

    Returns
    -------
    dict
        The summary written.
    """
    from maxload.indirect.bvp import TPBVPResult

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    sol = result if isinstance(result, TPBVPResult) else result.solution
    if sol is not None:
        write_npz(d / TRAJECTORY_FILE, trajectory_arrays(sol, task))
    else:
        with contextlib.suppress(FileNotFoundError):
            (d / TRAJECTORY_FILE).unlink()
    if not isinstance(result, TPBVPResult):
        from maxload.search.payload import MinTimeResult

        kind = "min-time" if isinstance(result, MinTimeResult) else "max-payload"
        write_probes(
            d,
            result.history,
            task,
            kind=kind,
            bracket=tuple(result.bracket),
            payload=result.payload if kind == "min-time" else None,
        )
    summary = summarize(
        result, task, verification=verification, timings=timings, command=command, extra=extra
    )
    write_json(d / SUMMARY_FILE, summary)
    log.info("wrote result %s (%s)", d, summary["status"])
    return summary


# ---------------------------------------------------------------- reading
def _read_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{path}: cannot read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultFileError(f"{path}: corrupt JSON ({exc})") from None


def _read_trajectory_npz(
    path: str | os.PathLike[str], required: Sequence[str], kind: str
) -> dict[str, np.ndarray]:
    """The arrays of a trajectory file, with ``required`` among them.

    Raises
    ------
    ResultFileError
        Missing, corrupt, or without one of ``required`` (named as a ``kind``).
    """
    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: missing (the result has no trajectory file)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.array(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise ResultFileError(f"{path}: corrupt trajectory file ({exc})") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise ResultFileError(f"{path}: not a {kind} (missing {missing})")
    return arrays


#: How the scalar and name fields of a saved trajectory are read back from their arrays.
_SAVED_CONVERSIONS: dict[str, Callable[[np.ndarray], Any]] = {
    "payload": float,
    "final_time": float,
    "nodes": int,
    "method": str,
    "arm_joints": lambda a: tuple(str(x) for x in a.tolist()),
    "base_joints": lambda a: tuple(str(x) for x in a.tolist()),
}


def _saved_fields(cls: type, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The constructor arguments of a saved-trajectory dataclass from the file's arrays.

    Only the arrays named like a field of ``cls`` are used (the others are the caller's).
    """
    known = {f.name for f in dataclasses.fields(cls)}
    return {k: _SAVED_CONVERSIONS.get(k, lambda x: x)(a) for k, a in arrays.items() if k in known}


@dataclass
class SavedTrajectory:
    """A solution read from ``trajectory.npz`` (the same field names as TPBVPResult).

    Attributes
    ----------
    t : (N,) [s]
    q, v : (m, N) [rad or m, rad/s or m/s]
    u, upper, lower : (m, N) [N·m or N]
    costate : (2m, N)
    base_force : (n_base, N) [N or N·m]
    base_upper, base_lower : (n_base, N) or None
    q_base, v_base : (n_base, N) [m or rad, m/s or rad/s]
    mesh_t, mesh_y : solve_bvp's mesh and state–costate values (solver scaling)
    payload : float [kg]
    final_time : float [s]
    arm_joints, base_joints : tuple of str
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    costate: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    mesh_t: np.ndarray
    mesh_y: np.ndarray
    payload: float
    final_time: float
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    q_base: np.ndarray | None = None
    v_base: np.ndarray | None = None
    arm_joints: tuple[str, ...] = ()
    base_joints: tuple[str, ...] = ()
    task_name: str = ""
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | os.PathLike[str], task_name: str = "") -> SavedTrajectory:
        """Read a ``trajectory.npz``.

        Raises
        ------
        ResultFileError
            Missing, corrupt, or without one of :data:`TRAJECTORY_KEYS`.
        """
        arrays = _read_trajectory_npz(path, TRAJECTORY_KEYS, "maxload trajectory")
        kw = _saved_fields(cls, arrays)
        kw["extra"] = {k: a for k, a in arrays.items() if k not in kw}
        return cls(task_name=task_name, **kw)


@dataclass
class SavedDirectTrajectory:
    """A direct solution read from a direct ``trajectory.npz`` (:func:`direct_arrays`).

    It has the fields the figures need (:mod:`maxload.show.plots`), on the
    collocation points, but no costate and no solve_bvp mesh: it cannot be
    re-solved as a TPBVP.

    Attributes
    ----------
    t : (P,) [s]
    q, v, a : (m, P) [rad or m, rad/s or m/s, rad/s² or m/s²]
    u, upper, lower : (m, P) [N·m or N]
    base_force : (n_base, P) [N or N·m]
    base_upper, base_lower : (n_base, P) or None
    payload : float [kg]
    final_time : float [s]
    method : str
    nodes : int
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    a: np.ndarray
    base_force: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    payload: float
    final_time: float
    method: str = ""
    nodes: int = 0
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    q_base: np.ndarray | None = None
    v_base: np.ndarray | None = None
    arm_joints: tuple[str, ...] = ()
    base_joints: tuple[str, ...] = ()
    task_name: str = ""

    @classmethod
    def load(cls, path: str | os.PathLike[str], task_name: str = "") -> SavedDirectTrajectory:
        """Read a direct ``trajectory.npz``.

        Raises
        ------
        ResultFileError
            Missing, corrupt, or without one of :data:`DIRECT_TRAJECTORY_KEYS`.
        """
        arrays = _read_trajectory_npz(path, DIRECT_TRAJECTORY_KEYS, "direct-method trajectory")
        return cls(task_name=task_name, **_saved_fields(cls, arrays))


@dataclass
class SavedResult:
    """A result directory read by :func:`load_result`.

    Attributes
    ----------
    path : Path
    summary : dict
        The contents of ``summary.json``.
    """

    path: Path
    summary: dict
    _trajectory: SavedTrajectory | None = field(default=None, repr=False)

    @property
    def kind(self) -> str:
        """``"max-payload"``, ``"tpbvp"``, ``"min-time"`` or ``"sweep"``."""
        return str(self.summary.get("kind"))

    @property
    def status(self) -> str:
        """``"complete"``, ``"infeasible"``, ``"running"`` or ``"interrupted"``."""
        return str(self.summary.get("status"))

    @property
    def payload(self) -> float:
        """The payload [kg] (NaN when none)."""
        p = self.summary.get("payload")
        return math.nan if p is None else float(p)

    @property
    def final_time(self) -> float:
        """The final time [s] (NaN when none)."""
        t = self.summary.get("final_time")
        return math.nan if t is None else float(t)

    @property
    def task_name(self) -> str:
        return str((self.summary.get("task") or {}).get("name", ""))

    @property
    def has_trajectory(self) -> bool:
        """Whether the run saved a solution."""
        return bool(self.summary.get("trajectory"))

    @property
    def probes(self) -> list[Probe]:
        """The probes of the search, in order."""
        return [probe_from_dict(p, str(self.path / SUMMARY_FILE)) for p in self.summary["probes"]]

    def require_trajectory(self) -> None:
        """Raise ResultFileError, saying why, when the result has no TPBVP solution.

        A ``"direct"`` result has none to re-solve (see :meth:`direct_trajectory`).
        """
        if self.kind == "direct":
            raise ResultFileError(
                f"{self.path} is a direct-method result: a collocation solution with no "
                "TPBVP mesh to re-solve (its open-loop replay is the 'verification' of "
                f"its {SUMMARY_FILE}; 'maxload plot' draws it)"
            )
        if self.has_trajectory:
            return
        if self.kind == "sweep":
            subs = [r.get("directory") for r in self.summary.get("rows", []) if r.get("directory")]
            hint = f"; use one of its final-time results: {', '.join(subs)}" if subs else ""
            raise ResultFileError(f"{self.path} is a sweep and holds no single trajectory{hint}")
        raise ResultFileError(
            f"{self.path} holds no trajectory (status {self.status!r}: "
            f"{self.summary.get('message', '')})"
        )

    def trajectory(self) -> SavedTrajectory:
        """The saved solution (read once).

        Raises
        ------
        ResultFileError
            No trajectory in this result, or a corrupt file.
        """
        self.require_trajectory()
        if self._trajectory is None:
            self._trajectory = SavedTrajectory.load(
                self.path / str(self.summary["trajectory"]), self.task_name
            )
        return self._trajectory

    def direct_trajectory(self) -> SavedDirectTrajectory:
        """The saved solution of a ``"direct"`` result.

        Raises
        ------
        ResultFileError
            Not a direct result, no trajectory (the NLP failed), or a corrupt file.
        """
        if self.kind != "direct":
            raise ResultFileError(f"{self.path} is not a direct-method result ({self.kind})")
        if not self.has_trajectory:
            raise ResultFileError(
                f"{self.path} holds no trajectory (status {self.status!r}: "
                f"{self.summary.get('message', '')})"
            )
        return SavedDirectTrajectory.load(
            self.path / str(self.summary["trajectory"]), self.task_name
        )

    def task(self) -> Task:
        """The task of the run, rebuilt from the saved document, at the run's final time."""
        task = task_from_record(self.summary, str(self.path))
        tf = self.summary.get("final_time")
        if self.has_trajectory and self.kind != "direct":
            tf = self.trajectory().final_time
        return task if tf is None else task_at(task, float(tf))

    def solution(self, task: Task | None = None) -> TPBVPResult:
        """Reconstruct the solution: ``solve_tpbvp`` warm-started from the saved mesh.

        solve_bvp starts on its own converged mesh and values, so it stops at
        once on the same solution (to within its Newton tolerance).
        """
        from maxload.indirect.bvp import solve_tpbvp

        traj = self.trajectory()
        task = self.task() if task is None else task_at(task, traj.final_time)
        return solve_tpbvp(
            task,
            traj.payload,
            guess=(traj.mesh_t, traj.mesh_y),
            final_time=traj.final_time,
            continuation=False,
        )


def load_result(directory: str | os.PathLike[str]) -> SavedResult:
    """Read a result directory.

    Raises
    ------
    ResultFileError
        The path is not a directory, or holds no readable maxload ``summary.json``.
    """
    d = Path(directory)
    if not d.exists():
        raise ResultFileError(f"{d}: no such result directory")
    if not d.is_dir():
        raise ResultFileError(f"{d} is not a result directory (it is a file)")
    path = d / SUMMARY_FILE
    if not path.is_file():
        raise ResultFileError(f"{d} is not a maxload result directory (no {SUMMARY_FILE})")
    summary = _read_json(path)
    if not isinstance(summary, dict) or summary.get("schema") != SCHEMA:
        raise ResultFileError(
            f"{path} is not a maxload result summary (schema {SCHEMA!r} expected)"
        )
    for key in ("kind", "status", "task"):
        if key not in summary:
            raise ResultFileError(f"{path}: corrupt summary (no {key!r})")
    if summary["kind"] not in KINDS:
        raise ResultFileError(f"{path}: unknown result kind {summary['kind']!r}")
    if not isinstance(summary.get("probes", []), list):
        raise ResultFileError(f"{path}: corrupt summary ('probes' must be a list)")
    summary.setdefault("probes", [])
    return SavedResult(d, summary)


# ------------------------------------------------------------------ tables
def format_table(headers: Sequence[str], rows: Sequence[Sequence[Any]], indent: int = 0) -> str:
    """Plain-text table: right-aligned numbers, left-aligned text, a rule under the header."""
    cells = [[_cell(x) for x in row] for row in rows]
    widths = [len(h) for h in headers]
    for row in cells:
        for i, c in enumerate(row):
            widths[i] = max(widths[i], len(c))
    numeric = [all(_is_number(row[i]) for row in rows) and bool(rows) for i in range(len(headers))]

    def line(vals: Sequence[str]) -> str:
        parts = [
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(vals, widths, numeric, strict=True)
        ]
        return " " * indent + "  ".join(parts).rstrip()

    out = [line(headers), " " * indent + "  ".join("-" * w for w in widths)]
    out += [line(r) for r in cells]
    return "\n".join(out)


def _is_number(x: Any) -> bool:
    if x is None:
        return True
    return isinstance(x, int | float | np.number) and not isinstance(x, bool)


def _cell(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = float(x)
        if math.isnan(x):
            return "-"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e6):
            return f"{x:.3e}"
        return f"{x:.4f}".rstrip("0").rstrip(".") if abs(x) < 1e3 else f"{x:.1f}"
    return str(x)


def probe_table(probes: Sequence[Probe] | Sequence[dict], unit: str = "kg") -> str:
    """The probes of a search as a table (value, outcome, Eq. 33 error, nodes, time)."""
    rows = []
    for k, p in enumerate(probes, 1):
        d = p if isinstance(p, dict) else p.to_dict()
        rows.append(
            [
                k,
                d.get("value"),
                d.get("outcome", ""),
                d.get("final_error"),
                d.get("nodes"),
                max(0, len(d.get("attempts") or []) - 1),
                d.get("time"),
            ]
        )
    label = "m_p [kg]" if unit == "kg" else f"t_f [{unit}]"
    return format_table(
        ["#", label, "outcome", "Eq.33 error", "nodes", "retries", "time [s]"], rows
    )


def summary_table(summary: dict) -> str:
    """The headline of a summary as two aligned columns (what, value)."""
    rows: list[tuple[str, str]] = []
    task = summary.get("task") or {}
    rows.append(("task", f"{task.get('name', '?')}  ({task.get('description', '')})".rstrip()))
    rows.append(("run", f"{summary.get('kind')}: {summary.get('status')}"))
    rows.append(("message", str(summary.get("message", ""))))
    if summary.get("payload") is not None:
        rows.append(("payload", f"{_cell(summary['payload'])} kg"))
    if summary.get("final_time") is not None:
        rows.append(("final time", f"{_cell(summary['final_time'])} s"))
    br = summary.get("bracket")
    if br:
        unit = "s" if summary.get("kind") == "min-time" else "kg"
        rows.append(
            ("bracket", f"{_cell(br[0])} {unit} feasible, {_cell(br[1])} {unit} infeasible")
        )
    search = summary.get("search") or {}
    if br and search.get("bracket_proved"):
        rows[-1] = (rows[-1][0], rows[-1][1] + " (proved)")
    if summary.get("probes"):
        n = len(summary["probes"])
        text = f"{n} ({_cell(summary.get('timings', {}).get('probes'))} s)"
        if search:
            rule = "robust" if search.get("rule") == "robust" else "plain Fig. 1 rule"
            text += f", {rule}, {search.get('retries', 0)} retries"
        rows.append(("probes", text))
    if search.get("direct_payload") is not None:
        text = f"{_cell(search['direct_payload'])} kg (direct method, NLP maximum)"
        if search.get("gap_message"):
            text += f"; {search['gap_message']}"
        rows.append(("direct limit", text))
    sol = summary.get("solution")
    if sol and summary.get("kind") == "direct":
        rows += _direct_rows(summary)
    elif sol:
        rows.append(
            (
                "solution",
                f"{sol.get('nodes')} nodes, Eq. 33 error {_cell(sol.get('final_error'))}, "
                f"{_cell(sol.get('solve_time'))} s",
            )
        )
    ver = summary.get("verification")
    if ver:
        rows.append(
            ("verification", ("passed" if ver.get("passed") else "FAILED") + f": {ver['message']}")
        )
    diag = summary.get("diagnosis")
    if diag:
        rows.append(("diagnosis", str(diag.get("message", ""))))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def _direct_rows(sec: dict) -> list[tuple[str, str]]:
    """Rows of a direct-method outcome: scheme, solver, NLP size, replay error."""
    sol = sec.get("solution") or {}
    rows = [
        (
            "method",
            f"direct transcription, {sol.get('method')}, {sol.get('nodes')} nodes "
            f"({sol.get('points')} collocation points)",
        ),
        (
            "solver",
            f"IPOPT {sol.get('message')} (status {sol.get('status')}), "
            f"{sol.get('iterations')} iterations, {_cell(sol.get('solve_time'))} s",
        ),
        (
            "NLP",
            f"{sol.get('n_variables')} variables, {sol.get('n_constraints')} constraints, "
            f"constraint violation {_cell(sol.get('constraint_violation'))}",
        ),
    ]
    ver = sec.get("verification")
    if ver:
        rows.append(("replay error", f"{_cell(ver.get('final_error'))} (final state, open loop)"))
    return rows


def direct_table(sec: dict) -> str:
    """The direct section of a ``--method both`` summary as two aligned columns."""
    rows: list[tuple[str, str]] = [("run", f"direct: {sec.get('status')}")]
    rows.append(("message", str(sec.get("message", ""))))
    if sec.get("payload") is not None:
        rows.append(("payload", f"{_cell(sec['payload'])} kg"))
    rows += _direct_rows(sec)
    ver = sec.get("verification")
    if ver:
        rows.append(
            ("verification", ("passed" if ver.get("passed") else "FAILED") + f": {ver['message']}")
        )
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)


def describe_files(directory: str | os.PathLike[str]) -> list[Path]:
    """The files of a result directory (no temporary files), sorted."""
    d = Path(directory)
    return sorted(p for p in d.iterdir() if p.is_file() and not p.name.startswith("."))


__all__ = [
    "DIRECT_TRAJECTORY_FILE",
    "DIRECT_TRAJECTORY_KEYS",
    "PLAYBACK_FILE",
    "PROBES_FILE",
    "SCHEMA",
    "SUMMARY_FILE",
    "TRAJECTORY_FILE",
    "SavedDirectTrajectory",
    "SavedResult",
    "SavedTrajectory",
    "SearchCheckpoint",
    "atomic_writer",
    "direct_arrays",
    "direct_section",
    "direct_table",
    "dumps",
    "format_table",
    "interrupted_summary",
    "jsonable",
    "load_result",
    "package_versions",
    "prepare_directory",
    "probe_from_dict",
    "probe_table",
    "read_probes",
    "search_section",
    "summarize",
    "summarize_direct",
    "summary_table",
    "task_at",
    "task_from_record",
    "trajectory_arrays",
    "write_direct_result",
    "write_json",
    "write_npz",
    "write_probes",
    "write_result",
]
