"""The ``maxload`` command line.

Verbs::

    maxload cases                                  bundled tasks, one line each
    maxload solve TASK [--out DIR] [--resume]      maximum-payload search (Fig. 1)
        [--method indirect|direct|both]            ... or direct transcription (IPOPT), or both
        [--nodes N] [--scheme trapezoidal|hermite-simpson]
    maxload tpbvp TASK --payload KG [--out DIR]    one TPBVP solve and its verification
    maxload min-time TASK --payload KG [--out DIR] minimum final time at a payload (§5.3)
    maxload sweep TASK --final-times A:B:N         maximum payload for each final time (Table V)
    maxload verify RESULT                          re-solve and re-verify a saved result
    maxload plot RESULT                            write the figures into the result directory
    maxload play RESULT                            live meshcat playback on 127.0.0.1
    maxload html RESULT -o FILE                    self-contained HTML playback
    maxload demo [TASK]                            solve, figures and playback in out/TASK

TASK is a bundled task name (``maxload cases``) or a path to a ``.toml`` file;
RESULT is a result directory written with ``--out`` (see :mod:`maxload.results.report`).
Every verb takes ``--json`` (print the summary as JSON on stdout),
``--verbose`` (log to stderr) and ``--debug`` (log more; show tracebacks).
Searches show their progress on stderr — each probe, its outcome and the
current bracket — and print their result table on stdout.

``solve --method direct`` solves the maximum-payload NLP by collocation
(:func:`maxload.direct.nlp.max_payload_direct`, ``--nodes`` mesh nodes, ``--scheme``)
and replays it open loop (:func:`maxload.direct.nlp.verify_direct`); its result
directory has kind ``"direct"``.  ``--method both`` runs the indirect search,
then the direct method, and compares the payloads: the gap
(direct − indirect) / direct; its summary is the search's plus a ``"direct"``
section and a ``"comparison"``, and the direct solution goes to
``direct_trajectory.npz``.

Exit codes: 0 success; 1 nothing feasible (no payload, TPBVP not converged,
NLP not solved, verification failed; with ``--method both``: either method) or
an internal error; 2 bad input (an unknown task, a bad
task file, a bad argument, a directory that is not a result: one line on
stderr, ``maxload: error: ...``); 130 interrupted (Ctrl-C; a search leaves a
partial result that ``--resume`` continues).

For tests only: the environment variable ``MAXLOAD_STOP_AFTER_PROBES=k``
makes ``solve``, ``min-time`` and ``demo`` behave as if Ctrl-C were pressed
after k newly solved probes.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import shlex
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from maxload.errors import MaxloadError
from maxload.results import report

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.search.payload import PayloadResult, Probe
    from maxload.task import Task
    from maxload.verification import DirectVerification

PROG = "maxload"
EXIT_OK = 0
EXIT_INFEASIBLE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
#: Test hook: behave as if interrupted after this many newly solved probes.
STOP_ENV = "MAXLOAD_STOP_AFTER_PROBES"
#: Refresh period of the live progress line on a terminal [s].
TICK = 0.25
DEMO_TASK = "wheeled-2link"
#: Methods of ``maxload solve``.
SOLVE_METHODS = ("indirect", "direct", "both")
#: Mesh nodes of the direct method by default (maxload.direct.nlp.DEFAULT_NODES).
DIRECT_NODES = 100
#: Fewest mesh nodes of the direct method (maxload.direct.nlp.DirectTranscription).
DIRECT_NODES_MIN = 3
#: Collocation schemes of the direct method (maxload.direct.nlp.METHODS).
DIRECT_SCHEMES = ("trapezoidal", "hermite-simpson")

log = logging.getLogger("maxload.cli.main")


class UsageError(Exception):
    """A bad command line (reported like argparse errors, exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


# ------------------------------------------------------------------ output
def _say(text: str = "", stream: TextIO | None = None) -> None:
    print(text, file=stream or sys.stdout, flush=True)


def _note(text: str) -> None:
    _say(f"{PROG}: {text}", sys.stderr)


def _error_line(text: str) -> None:
    _say(f"{PROG}: error: {' '.join(str(text).split())}", sys.stderr)


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if math.isinf(x):
        return "inf"
    return f"{x:.{digits}f}"


class Progress:
    """Search progress on stderr: one line per probe, and a live timer on a terminal.

    Parameters
    ----------
    stream
        Where to write (stderr).
    symbol, unit
        ``"m_p"``, ``"kg"`` for payload searches, ``"t_f"``, ``"s"`` for time searches.
    live
        Rewrite a "solving ..." line while a probe runs (only on a terminal).
    """

    def __init__(self, stream: TextIO, symbol: str, unit: str, live: bool = False) -> None:
        self.stream = stream
        self.symbol = symbol
        self.unit = unit
        self.live = live
        self.count = 0
        self._lock = threading.Lock()
        self._started = time.perf_counter()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._dirty = False

    def start(self, header: str) -> None:
        self._write(header + "\n")
        self._started = time.perf_counter()
        if self.live:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _write(self, text: str) -> None:
        with self._lock:
            if self._dirty:
                self.stream.write("\r\033[K")
                self._dirty = False
            self.stream.write(text)
            self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(TICK):
            with self._lock:
                dt = time.perf_counter() - self._started
                self.stream.write(f"\r\033[K  probe {self.count + 1:>2}  solving ... {dt:5.1f} s")
                self.stream.flush()
                self._dirty = True

    def bracket_text(self, bracket: tuple[float, float]) -> str:
        lo, hi = bracket
        if self.unit == "kg":  # feasible below, infeasible above
            return f"[{_fmt(lo)}, {_fmt(hi)}) {self.unit}"
        return f"({_fmt(hi)}, {_fmt(lo)}] {self.unit}"  # min-time: infeasible below

    def probe(self, probe: Probe, bracket: tuple[float, float], replayed: bool = False) -> None:
        self.count += 1
        outcome = probe.outcome + (" (replayed)" if replayed else "")
        took = "    -   " if replayed else f"{probe.time:6.2f} s"
        self._write(
            f"  probe {self.count:>2}  {self.symbol} = {probe.value:9.4f} {self.unit}  "
            f"{outcome:<25} {took}  bracket {self.bracket_text(bracket)}\n"
        )
        self._started = time.perf_counter()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._write("")


# ------------------------------------------------------------------ helpers
def _load_task(spec: str) -> Task:
    from maxload.task import load_task

    return load_task(spec)


def _task_spec_for_workers(spec: str) -> str:
    """The task argument as a worker in another process can load it."""
    from maxload.task import bundled_tasks

    if spec in bundled_tasks():
        return spec
    return str(Path(spec).resolve())


def _nonneg_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [kg], got {text!r}") from None
    if not math.isfinite(x) or x < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0 [kg], got {text!r}")
    return x


def _pos_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number [s], got {text!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0 [s], got {text!r}")
    return x


def _pos_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return n


def _nodes(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < DIRECT_NODES_MIN:
        raise argparse.ArgumentTypeError(
            f"expected a whole number >= {DIRECT_NODES_MIN} (mesh nodes), got {text!r}"
        )
    return n


def parse_final_times(text: str) -> list[float]:
    """``A:B:N`` (N final times from A to B [s]) or ``A,B,...``, sorted and distinct.

    Raises
    ------
    argparse.ArgumentTypeError
        Malformed, non-positive or non-finite.
    """
    import numpy as np

    what = "START:STOP:COUNT (e.g. 1.0:1.6:7) or a comma-separated list of final times [s]"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1 or (n == 1 and a != b) or b < a:
                raise ValueError
            values = np.linspace(a, b, n).tolist()
        else:
            values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive final times: {what}, got {text!r}")
    return sorted({round(v, 12) for v in values})


def _stop_after() -> int | None:
    raw = os.environ.get(STOP_ENV)
    if not raw:
        return None
    try:
        n = int(raw)
    except ValueError:
        raise UsageError(f"{STOP_ENV} must be a whole number, got {raw!r}") from None
    return n if n > 0 else None


def _command(argv: Sequence[str]) -> list[str]:
    return [PROG, *argv]


def _live(args: argparse.Namespace) -> bool:
    return bool(sys.stderr.isatty() and not args.verbose and not args.debug)


def _check_plot(args: argparse.Namespace) -> None:
    if getattr(args, "plot", False) and not args.out:
        raise UsageError("--plot needs --out DIR (the figures go into the result directory)")


def _print_summary(args: argparse.Namespace, summary: dict, extra: str = "") -> None:
    if args.json:
        _say(report.dumps(summary).rstrip())
        return
    _say(report.summary_table(summary))
    if summary.get("probes"):
        unit = "s" if summary.get("kind") == "min-time" else "kg"
        _say()
        _say(report.probe_table(summary["probes"], unit))
    if extra:
        _say()
        _say(extra)


def _search_callback(
    checkpoint: report.SearchCheckpoint | None,
    progress: Progress,
    history: Sequence[Probe] | None,
) -> tuple[Callable[[Probe, tuple[float, float]], None], dict]:
    """The callback of a search: checkpoint, progress line, then the test stop hook."""
    replayed_ids = {id(p) for p in history or ()}
    stop_after = _stop_after()
    state: dict[str, Any] = {"probes": [], "bracket": (math.nan, math.inf), "new": 0}

    def callback(probe: Probe, bracket: tuple[float, float]) -> None:
        replayed = id(probe) in replayed_ids
        state["probes"].append(probe)
        state["bracket"] = (float(bracket[0]), float(bracket[1]))
        if checkpoint is not None:
            checkpoint(probe, bracket)
        progress.probe(probe, bracket, replayed)
        if not replayed:
            state["new"] += 1
            if stop_after is not None and state["new"] >= stop_after:
                raise KeyboardInterrupt(f"{STOP_ENV}={stop_after}")

    return callback, state


def _interrupted(
    args: argparse.Namespace,
    task: Task,
    out: Path | None,
    state: dict,
    kind: str,
    resume_hint: str | None,
    started: float,
) -> int:
    n = len(state["probes"])
    if out is None:
        _note(f"interrupted after {n} probes (nothing saved: no --out DIR)")
        return EXIT_INTERRUPTED
    hint = f"resume with: {resume_hint}" if resume_hint else "run it again to redo it"
    summary = report.interrupted_summary(
        task,
        state["probes"],
        state["bracket"],
        kind=kind,
        message=f"interrupted after {n} probes; {hint}",
        timings={"total": time.perf_counter() - started},
        command=_command(args.argv),
    )
    report.write_json(out / report.SUMMARY_FILE, summary)
    _note(f"interrupted after {n} probes; partial result in {out} (status 'interrupted')")
    _note(hint)
    return EXIT_INTERRUPTED


def _write_plots(solution: Any, task: Task, out: Path) -> list[Path]:
    from maxload.show import plots

    return plots.write_figures(solution, task, out)


# ------------------------------------------------------------------- verbs
def cmd_cases(args: argparse.Namespace) -> int:
    """List the bundled tasks."""
    from maxload.task import bundled_tasks

    tasks = bundled_tasks()
    if args.json:
        _say(report.dumps(tasks).rstrip())
        return EXIT_OK
    width = max(len(n) for n in tasks)
    for name, desc in tasks.items():
        _say(f"{name.ljust(width)}  {desc}")
    return EXIT_OK


def _run_search(
    args: argparse.Namespace,
    task: Task,
    out: Path | None,
    after: Callable[[PayloadResult], dict] | None = None,
) -> tuple[int, PayloadResult | None, dict | None]:
    """The maximum-payload search of ``solve`` and ``demo`` (checkpoint, progress, resume).

    ``after`` runs once the search is done, before the summary is written; it
    returns more sections for the summary (``solve --method both``: the direct
    method's).  Ctrl-C in it leaves the search's probes to ``--resume``.
    """
    from maxload.search.payload import max_payload

    _check_rule(args)
    started = time.perf_counter()
    history = None
    if args.resume:
        if out is None:
            raise UsageError("--resume needs --out DIR (the directory of the interrupted search)")
        history = report.read_probes(out, task) if out.is_dir() else None
        if history is None:
            _note(f"nothing to resume in {out}; starting a new search")
    if out is not None:
        report.prepare_directory(
            out, task, "max-payload", resume=history is not None, command=_command(args.argv)
        )
    s = task.search
    progress = Progress(sys.stderr, "m_p", "kg", live=_live(args))
    checkpoint = report.SearchCheckpoint(out, task) if out is not None else None
    callback, state = _search_callback(checkpoint, progress, history)
    progress.start(
        f"{PROG}: maximum-payload search on {task.name}: m_p,min {s.payload_min:g} kg, "
        f"first jump {s.step:g} kg, accuracy {s.accuracy:g} kg"
        + (f", resuming after {len(history)} probes" if history else "")
    )
    resume_hint = None
    if out is not None:
        resume_hint = shlex.join(
            [PROG, args.verb, args.task, "--out", str(out), "--resume", *_method_args(args)]
            if args.verb == "solve"
            else [PROG, "demo", args.task, "--out", str(out), "--resume"]
        ) + "".join(f" {a}" for a in _rule_args(args))
    try:
        res = max_payload(
            task,
            callback=callback,
            history=history,
            robust=not args.plain,
            certify=args.certify and not args.plain,
            bracketing=args.bracketing,
        )
    except KeyboardInterrupt:
        progress.close()
        return _interrupted(args, task, out, state, "max-payload", resume_hint, started), None, None
    progress.close()
    extra = None
    if after is not None:
        try:
            extra = after(res)
        except KeyboardInterrupt:
            return (
                _interrupted(args, task, out, state, "max-payload", resume_hint, started),
                None,
                None,
            )
    timings = {"total": time.perf_counter() - started}
    if out is not None:
        summary = report.write_result(
            out, res, task, timings=timings, command=_command(args.argv), extra=extra
        )
    else:
        summary = report.summarize(
            res, task, timings=timings, command=_command(args.argv), extra=extra
        )
    if args.plot and out is not None and res.solution is not None:
        _write_plots(res.solution, task, out)
    code = EXIT_OK if res.success else EXIT_INFEASIBLE
    return code, res, summary


def _check_rule(args: argparse.Namespace) -> None:
    """Refuse search options that do not go together."""
    if getattr(args, "plain", False) and getattr(args, "bracketing", "fig1") == "direct":
        raise UsageError(
            "--bracketing direct uses the robust search's proofs: it cannot go with --plain"
        )


def _rule_args(args: argparse.Namespace) -> list[str]:
    """The ``--bracketing``, ``--plain`` and ``--no-certify`` options of a search command."""
    out = [] if getattr(args, "bracketing", "fig1") == "fig1" else ["--bracketing", "direct"]
    if getattr(args, "plain", False):
        return [*out, "--plain"]
    return out if getattr(args, "certify", True) else [*out, "--no-certify"]


def _method_args(args: argparse.Namespace) -> list[str]:
    """The ``--method``, ``--nodes`` and ``--scheme`` options of a ``solve`` command line."""
    if getattr(args, "method", "indirect") == "indirect":
        return []
    return ["--method", args.method, "--nodes", str(args.nodes), "--scheme", args.scheme]


def _check_method(args: argparse.Namespace) -> None:
    """Check the method options of ``solve``; fill in the direct method's defaults."""
    if args.method == "indirect":
        given = [o for o, v in (("--nodes", args.nodes), ("--scheme", args.scheme)) if v]
        if given:
            verb = "apply" if len(given) > 1 else "applies"
            raise UsageError(
                f"{' and '.join(given)} {verb} to the direct method: add --method direct or both"
            )
        return
    if args.method == "direct" and args.resume:
        raise UsageError(
            "--resume continues an interrupted indirect search; --method direct has none"
        )
    args.nodes = DIRECT_NODES if args.nodes is None else args.nodes
    args.scheme = args.scheme or DIRECT_SCHEMES[0]


def _run_direct(
    args: argparse.Namespace, task: Task
) -> tuple[DirectResult, DirectVerification | None, dict]:
    """Solve the maximum-payload NLP and replay it; progress on stderr."""
    from maxload.direct.nlp import max_payload_direct
    from maxload.verification import verify_direct

    _note(f"direct method on {task.name}: {args.scheme} collocation, {args.nodes} nodes, IPOPT ...")
    res = max_payload_direct(task, args.nodes, method=args.scheme)
    found = f"m_p = {res.payload:.4f} kg, " if res.success else ""
    _note(f"  {res.message}: {found}{res.iterations} iterations, {res.solve_time:.2f} s")
    ver = None
    timings = {"solve": float(res.solve_time)}
    if res.success:
        started = time.perf_counter()
        ver = verify_direct(res, task)
        timings["verification"] = time.perf_counter() - started
        _note(
            f"  open-loop replay: final error {ver.final_error:.2e}, "
            + ("passed" if ver.passed else "FAILED")
        )
    return res, ver, timings


def _direct_failure(res: DirectResult, ver: DirectVerification | None) -> str | None:
    """Why a direct solution is no answer, for stderr (None when it is one)."""
    if not res.success:
        return f"no feasible payload: NLP not solved: {res.message} (IPOPT status {res.status})"
    if ver is not None and not ver.passed:
        return f"verification failed: {ver.message}"
    return None


def _figure_lines(files: Sequence[Path]) -> list[str]:
    pngs = [Path(f).name for f in files if str(f).endswith(".png")]
    if not pngs:
        return []
    d = Path(files[0]).parent
    return [f"figures: {d}/{{{','.join(pngs)}}} (and .svg)"]


def _solve_direct(args: argparse.Namespace, task: Task, out: Path | None) -> int:
    """``solve --method direct``: one NLP, its replay, and its result directory."""
    started = time.perf_counter()
    if out is not None:
        report.prepare_directory(out, task, "direct", command=_command(args.argv))
    try:
        res, ver, timings = _run_direct(args, task)
    except KeyboardInterrupt:
        if out is not None:
            summary = report.running_summary(task, "direct", _command(args.argv))
            summary.update(status="interrupted", message="interrupted; run it again to redo it")
            report.write_json(out / report.SUMMARY_FILE, summary)
            _note(f"interrupted; partial result in {out} (status 'interrupted')")
        else:
            _note("interrupted (nothing saved: no --out DIR)")
        return EXIT_INTERRUPTED
    timings["total"] = time.perf_counter() - started
    kwargs = {"verification": ver, "timings": timings, "command": _command(args.argv)}
    lines: list[str] = []
    if out is not None:
        summary = report.write_direct_result(out, res, task, **kwargs)
        lines.append(f"result: {out}")
        if args.plot and res.success:
            lines += _figure_lines(_write_plots(res, task, out))
    else:
        summary = report.summarize_direct(res, task, **kwargs)
    _print_summary(args, summary, "\n".join(lines))
    why = _direct_failure(res, ver)
    if why is not None:
        _note(why)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _comparison(indirect: float | None, direct: float | None) -> dict:
    """The two payloads [kg] and the relative gap (direct − indirect) / direct [%]."""
    gap = None
    if indirect is not None and direct is not None and direct != 0:
        gap = 100.0 * (direct - indirect) / direct
    return {"indirect_payload": indirect, "direct_payload": direct, "gap_percent": gap}


def _comparison_table(summary: dict) -> str:
    """Both methods side by side: payload, status, work, time, replay final error."""
    d = summary["direct"]
    ver_i = summary.get("verification") or {}
    ver_d = d.get("verification") or {}
    sol_d = d.get("solution") or {}
    timings = summary.get("timings") or {}
    search_time = timings.get("search")
    rows = [
        [
            "indirect (PMP search)",
            summary.get("payload"),
            summary.get("status"),
            f"{len(summary.get('probes') or [])} probes",
            search_time,
            ver_i.get("final_error"),
        ],
        [
            f"direct ({d.get('method')}, {d.get('nodes')} nodes)",
            d.get("payload"),
            f"{d.get('status')} ({sol_d.get('message')})",
            f"{sol_d.get('iterations')} iterations",
            sol_d.get("solve_time"),
            ver_d.get("final_error"),
        ],
    ]
    table = report.format_table(
        ["method", "m_p [kg]", "result", "work", "time [s]", "replay error"], rows
    )
    gap = summary["comparison"]["gap_percent"]
    text = "-" if gap is None else f"{gap:+.3f} %"
    return f"{table}\ngap (direct - indirect) / direct: {text}"


def _solve_both(args: argparse.Namespace, task: Task, out: Path | None) -> int:
    """``solve --method both``: the indirect search, then the direct method, compared."""
    found: dict[str, Any] = {}

    def after(res: PayloadResult) -> dict:
        dres, ver, timings = _run_direct(args, task)
        found.update(res=dres, ver=ver)
        traj = None
        if out is not None and dres.success:
            report.write_npz(out / report.DIRECT_TRAJECTORY_FILE, report.direct_arrays(dres, task))
            traj = report.DIRECT_TRAJECTORY_FILE
        sec = report.direct_section(dres, ver, timings=timings, trajectory=traj)
        indirect = float(res.payload) if res.success else None
        return {"direct": sec, "comparison": _comparison(indirect, sec["payload"])}

    code, res, summary = _run_search(args, task, out, after=after)
    if res is None:
        return code
    if args.json:
        _say(report.dumps(summary).rstrip())
    else:
        _say(report.summary_table(summary))
        if summary.get("probes"):
            _say()
            _say(report.probe_table(summary["probes"], "kg"))
        _say()
        _say(report.direct_table(summary["direct"]))
        _say()
        _say(_comparison_table(summary))
        if out is not None:
            _say()
            _say(f"result: {out} (direct solution: {report.DIRECT_TRAJECTORY_FILE})")
            if args.plot and res.solution is not None:
                _say(
                    f"figures: {out}/ of the indirect solution only (the direct one: "
                    f"'{PROG} solve {args.task} --method direct --plot --out DIR')"
                )
    if not res.success:
        _note(f"indirect: no feasible payload: {' '.join(res.message.split())}")
    why = _direct_failure(found["res"], found["ver"])
    if why is not None:
        _note(f"direct: {' '.join(why.split())}")
        code = EXIT_INFEASIBLE
    return code


def cmd_solve(args: argparse.Namespace) -> int:
    """Maximum-payload search (indirect), direct transcription, or both."""
    _check_plot(args)
    _check_method(args)
    task = _load_task(args.task)
    out = Path(args.out) if args.out else None
    if args.method == "direct":
        return _solve_direct(args, task, out)
    if args.method == "both":
        return _solve_both(args, task, out)
    code, res, summary = _run_search(args, task, out)
    if res is None:
        return code
    _print_summary(args, summary, f"result: {out}" if out is not None else "")
    if not res.success:
        _note(f"no feasible payload: {' '.join(res.message.split())}")
    return code


def cmd_tpbvp(args: argparse.Namespace) -> int:
    """One TPBVP solve at a payload, verified."""
    from maxload.indirect.bvp import solve_tpbvp
    from maxload.verification import verify

    _check_plot(args)
    started = time.perf_counter()
    task = _load_task(args.task)
    out = Path(args.out) if args.out else None
    if out is not None:
        report.prepare_directory(out, task, "tpbvp", command=_command(args.argv))
    tf = args.final_time
    _note(
        f"solving the TPBVP of {task.name} at m_p = {args.payload:g} kg, "
        f"t_f = {tf if tf is not None else task.final_time:g} s ..."
    )
    sol = solve_tpbvp(task, args.payload, final_time=tf)
    ver = verify(sol, report.task_at(task, sol.final_time)) if sol.success else None
    timings = {"total": time.perf_counter() - started}
    if out is not None:
        summary = report.write_result(
            out, sol, task, verification=ver, timings=timings, command=_command(args.argv)
        )
        if args.plot:
            _write_plots(sol, task, out)
    else:
        summary = report.summarize(
            sol, task, verification=ver, timings=timings, command=_command(args.argv)
        )
    _print_summary(args, summary, f"result: {out}" if out is not None else "")
    if not sol.success:
        _note(f"TPBVP not converged at m_p = {args.payload:g} kg: {sol.message}")
        return EXIT_INFEASIBLE
    if not ver.passed:
        _note(f"verification failed: {ver.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def cmd_min_time(args: argparse.Namespace) -> int:
    """Minimum final time at a payload."""
    from maxload.search.payload import min_time

    _check_plot(args)
    started = time.perf_counter()
    task = _load_task(args.task)
    out = Path(args.out) if args.out else None
    if out is not None:
        report.prepare_directory(out, task, "min-time", command=_command(args.argv))
    s = task.search
    tmax = s.final_time_max or task.final_time
    progress = Progress(sys.stderr, "t_f", "s", live=_live(args))
    checkpoint = (
        report.SearchCheckpoint(out, task, kind="min-time", payload=args.payload)
        if out is not None
        else None
    )
    callback, state = _search_callback(checkpoint, progress, None)
    progress.start(
        f"{PROG}: minimum-time search on {task.name} at m_p = {args.payload:g} kg: "
        f"t_f,max {tmax:g} s, first step {s.time_step:g} s, accuracy {s.time_accuracy:g} s"
    )
    try:
        res = min_time(task, args.payload, callback=callback)
    except KeyboardInterrupt:
        progress.close()
        return _interrupted(args, task, out, state, "min-time", None, started)
    progress.close()
    timings = {"total": time.perf_counter() - started}
    if out is not None:
        summary = report.write_result(out, res, task, timings=timings, command=_command(args.argv))
        if args.plot and res.solution is not None:
            _write_plots(res.solution, task, out)
    else:
        summary = report.summarize(res, task, timings=timings, command=_command(args.argv))
    _print_summary(args, summary, f"result: {out}" if out is not None else "")
    if not res.success:
        _note(f"no feasible final time: {res.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _saved_solution(path: str) -> tuple[report.SavedResult, Task, Any]:
    """A result directory, its task and its reconstructed solution (warm-started re-solve)."""
    saved = report.load_result(path)
    saved.require_trajectory()
    task = saved.task()
    sol = saved.solution(task)
    if not sol.success:
        raise report.ResultFileError(
            f"{saved.path}: the saved trajectory does not re-solve the TPBVP of its task "
            f"({sol.message}); was the task changed?"
        )
    return saved, task, sol


def cmd_verify(args: argparse.Namespace) -> int:
    """Re-solve the saved solution (warm start on its mesh) and verify it open loop."""
    import numpy as np

    from maxload.verification import verify

    saved = report.load_result(args.result)
    saved.require_trajectory()
    task = saved.task()
    traj = saved.trajectory()
    sol = saved.solution(task)
    out: dict[str, Any] = {
        "result": str(saved.path),
        "kind": saved.kind,
        "task": task.name,
        "payload": traj.payload,
        "final_time": traj.final_time,
        "resolve": sol.summary(),
        "saved_verification": saved.summary.get("verification"),
    }
    if sol.success:
        m = np.shape(traj.q)[0]
        y = sol(traj.t)
        out["deviation"] = {
            "q": float(np.max(np.abs(y[:m] - traj.q))),
            "v": float(np.max(np.abs(y[m : 2 * m] - traj.v))),
        }
        ver = verify(sol, task)
        out["verification"] = ver.to_dict()
        out["passed"] = bool(ver.passed)
    else:
        out["deviation"] = None
        out["verification"] = None
        out["passed"] = False
    if args.json:
        _say(report.dumps(out).rstrip())
    else:
        rows = [
            ("result", f"{saved.path} ({saved.kind}, {saved.status})"),
            ("task", task.name),
            ("payload", f"{traj.payload:.6g} kg"),
            ("final time", f"{traj.final_time:.6g} s"),
            (
                "re-solve",
                f"{'converged' if sol.success else 'FAILED'}: {sol.message} "
                f"({sol.iterations} iterations, {sol.nodes} nodes, {sol.solve_time:.3f} s)",
            ),
        ]
        if out["deviation"] is not None:
            dev = out["deviation"]
            rows.append(
                ("deviation", f"max |dq| {dev['q']:.2e} rad, max |dv| {dev['v']:.2e} rad/s")
            )
        if out["verification"] is not None:
            v = out["verification"]
            rows.append(
                ("verification", ("passed" if v["passed"] else "FAILED") + f": {v['message']}")
            )
        sv = out["saved_verification"]
        if sv is not None:
            rows.append(("saved", "passed" if sv.get("passed") else "failed"))
        width = max(len(k) for k, _ in rows)
        _say("\n".join(f"{k.ljust(width)}  {val}" for k, val in rows))
    if not out["passed"]:
        _note(
            "verification failed"
            if sol.success
            else f"the saved trajectory does not re-solve: {sol.message}"
        )
        return EXIT_INFEASIBLE
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    """Write the figures of a result into its directory."""
    from maxload.show import plots

    saved = report.load_result(args.result)
    if saved.kind == "sweep":
        rows = saved.summary.get("rows") or []
        if not rows:
            raise report.ResultFileError(f"{saved.path}: the sweep holds no finished final time")
        files = plots.write_time_study_figure(
            [r["final_time"] for r in rows],
            [r.get("payload") for r in rows],
            saved.path,
            saved.task_name,
        )
    elif saved.kind == "direct":
        files = plots.write_figures(saved.direct_trajectory(), saved.task(), saved.path)
    else:
        saved.require_trajectory()
        files = plots.write_figures(saved.trajectory(), saved.task(), saved.path)
    if args.json:
        _say(report.dumps({"figures": [str(f) for f in files]}).rstrip())
    else:
        for f in files:
            _say(str(f))
    return EXIT_OK


def cmd_play(args: argparse.Namespace) -> int:
    """Live meshcat playback; runs until Ctrl-C."""
    saved, task, sol = _saved_solution(args.result)
    from maxload.show import viz

    url = viz.play(sol, task=task, open_browser=args.open, loop=args.loop)
    try:  # from here on Ctrl-C is the normal way out
        if args.json:
            _say(report.dumps({"url": url, "result": str(saved.path)}).rstrip())
        else:
            _say(url)
        _note(f"playing {saved.path} (m_p = {sol.payload:.4g} kg) at {url}; press Ctrl-C to stop")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        _note("stopped")
    return EXIT_OK


def cmd_html(args: argparse.Namespace) -> int:
    """Write a self-contained HTML playback of a result."""
    saved, task, sol = _saved_solution(args.result)
    from maxload.show import viz

    path = viz.export_html(sol, args.output, task=task)
    if args.json:
        _say(report.dumps({"html": str(path), "result": str(saved.path)}).rstrip())
    else:
        _say(str(path))
    return EXIT_OK


def _worker_init() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C


def sweep_point(
    task_spec: str,
    final_time: float,
    out_dir: str | None,
    robust: bool = True,
    certify: bool = True,
    bracketing: str = "fig1",
) -> dict:
    """Maximum payload at one final time [s]: a worker of ``maxload sweep``.

    Loads the task itself, re-times it with ``task.with_final_time``, runs
    :func:`~maxload.search.payload.max_payload` and, when ``out_dir`` is given, writes
    a complete result directory there.  Never raises: an error becomes the
    row's ``error``.

    Returns
    -------
    dict
        ``final_time`` [s], ``payload`` [kg] (None when infeasible),
        ``success``, ``status``, ``message``, ``probes``, ``time`` [s],
        ``directory``, ``error``, ``retries``, ``direct_payload`` [kg] and
        ``certified`` (see :class:`~maxload.search.payload.PayloadResult`).
    """
    started = time.perf_counter()
    row: dict[str, Any] = {
        "final_time": float(final_time),
        "payload": None,
        "success": False,
        "status": None,
        "message": "",
        "probes": 0,
        "time": 0.0,
        "directory": None if out_dir is None else Path(out_dir).name,
        "error": None,
        "retries": 0,
        "direct_payload": None,
        "certified": None,
    }
    try:
        from maxload.search.payload import max_payload

        task = _load_task(task_spec).with_final_time(final_time)
        checkpoint = None
        if out_dir is not None:
            report.prepare_directory(out_dir, task, "max-payload")
            checkpoint = report.SearchCheckpoint(out_dir, task)
        res = max_payload(
            task,
            callback=checkpoint,
            robust=robust,
            certify=certify and robust,
            bracketing=bracketing,
        )
        if out_dir is not None:
            report.write_result(out_dir, res, task)
        row.update(
            payload=float(res.payload) if res.success else None,
            success=bool(res.success),
            status=int(res.status),
            message=res.message,
            probes=len(res.history),
            retries=res.retries,
            direct_payload=res.direct_payload,
            certified=res.certified,
        )
    except Exception as exc:  # reported in the row, not raised across processes
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["message"] = row["error"]
    row["time"] = time.perf_counter() - started
    return row


def cmd_sweep(args: argparse.Namespace) -> int:
    """Maximum payload for each final time (the paper's Table V study), in parallel."""
    started = time.perf_counter()
    _check_rule(args)
    task = _load_task(args.task)  # bad input fails here, before any worker starts
    final_times = args.final_times
    spec = _task_spec_for_workers(args.task)
    out = Path(args.out) if args.out else None
    sub = {tf: f"tf-{tf:.6g}" for tf in final_times}
    if out is not None:
        report.prepare_directory(out, task, "sweep", command=_command(args.argv))
    workers = args.workers or min(len(final_times), os.cpu_count() or 1)
    workers = max(1, min(workers, len(final_times)))
    _note(
        f"maximum payload of {task.name} at {len(final_times)} final times "
        f"({', '.join(f'{x:g}' for x in final_times)} s) with {workers} worker"
        + ("s" if workers > 1 else "")
    )
    rows: list[dict] = []
    rule = (not args.plain, args.certify and not args.plain, args.bracketing)

    def done(row: dict) -> None:
        rows.append(row)
        if row["error"]:
            what = f"error: {row['error']}"
        elif row["payload"] is None:
            what = "no feasible payload"
        else:
            what = f"m_p = {row['payload']:.4f} kg"
        _note(
            f"  t_f = {row['final_time']:.4g} s: {what}  "
            f"({row['probes']} probes, {row['time']:.1f} s)  [{len(rows)}/{len(final_times)}]"
        )
        if out is not None:
            report.write_json(
                out / report.SUMMARY_FILE,
                report.sweep_summary(
                    task,
                    rows,
                    final_times,
                    status="running",
                    command=_command(args.argv),
                ),
            )

    def target(tf: float) -> str | None:
        return None if out is None else str(out / sub[tf])

    status = "complete"
    try:
        if workers == 1:
            for tf in final_times:
                done(sweep_point(spec, tf, target(tf), *rule))
        else:
            _sweep_parallel(spec, final_times, target, workers, done, rule)
    except KeyboardInterrupt:
        status = "interrupted"
    timings = {"total": time.perf_counter() - started}
    summary = report.sweep_summary(
        task, rows, final_times, status=status, timings=timings, command=_command(args.argv)
    )
    files: list[Path] = []
    if out is not None:
        if rows:
            from maxload.show import plots

            files = plots.write_time_study_figure(
                [r["final_time"] for r in rows], [r["payload"] for r in rows], out, task.name
            )
        report.write_json(out / report.SUMMARY_FILE, summary)
    if status == "interrupted":
        _note(f"interrupted after {len(rows)} of {len(final_times)} final times")
        return EXIT_INTERRUPTED
    if args.json:
        _say(report.dumps(summary).rstrip())
    else:
        table = report.format_table(
            ["t_f [s]", "m_p [kg]", "direct [kg]", "probes", "time [s]", "result"],
            [
                [
                    r["final_time"],
                    r["payload"],
                    r.get("direct_payload"),
                    r["probes"],
                    r["time"],
                    r["message"],
                ]
                for r in summary["rows"]
            ],
        )
        _say(f"maximum payload of {task.name} against the final time")
        _say(table)
        if out is not None:
            _say()
            _say(f"result: {out}")
            for f in files:
                _say(f"figure: {f}")
    errors = [r for r in rows if r["error"]]
    if errors:
        _error_line(f"{len(errors)} final times failed: {errors[0]['error']}")
        return EXIT_INFEASIBLE
    if not any(r["payload"] is not None for r in rows):
        _note("no feasible payload at any final time")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _sweep_parallel(
    spec: str,
    final_times: Sequence[float],
    target: Callable[[float], str | None],
    workers: int,
    done: Callable[[dict], None],
    rule: tuple[bool, bool, str] = (True, True, "fig1"),
) -> None:
    """Run :func:`sweep_point` over the final times in a process pool.

    ``rule`` is ``(robust, certify, bracketing)`` of :func:`~maxload.search.payload.max_payload`.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
    futures: list = []
    try:
        futures = [pool.submit(sweep_point, spec, tf, target(tf), *rule) for tf in final_times]
        for fut in as_completed(futures):
            done(fut.result())
    except BaseException:
        for fut in futures:
            fut.cancel()
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.terminate()  # our own workers: stop their solves now
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def cmd_demo(args: argparse.Namespace) -> int:
    """Solve a task (Case 1 by default) and write its figures and HTML playback."""
    task = _load_task(args.task)
    out = Path(args.out) if args.out else Path("out") / task.name
    code, res, summary = _run_search(args, task, out)
    if res is None:
        return code
    extra: dict[str, Any] = {"result": str(out), "figures": [], "playback": None}
    if res.solution is not None:
        _note("writing the figures ...")
        extra["figures"] = [str(p) for p in _write_plots(res.solution, task, out)]
        try:
            from maxload.show import viz
        except ImportError as exc:  # the player is optional
            _note(f"no HTML playback ({exc})")
        else:
            _note("writing the HTML playback ...")
            extra["playback"] = str(viz.export_html(res, out / report.PLAYBACK_FILE, task=task))
    if args.json:
        _say(report.dumps({**summary, "files": extra}).rstrip())
    else:
        lines = [f"result:    {out}/ ({report.SUMMARY_FILE}, {report.TRAJECTORY_FILE})"]
        pngs = [Path(f).name for f in extra["figures"] if f.endswith(".png")]
        if pngs:
            lines.append(f"figures:   {out}/{{{','.join(pngs)}}} (and .svg)")
        if extra["playback"]:
            uri = Path(extra["playback"]).resolve().as_uri()
            lines.append(f"playback:  {extra['playback']} - open it in a web browser: {uri}")
        lines.append(f"live view: {PROG} play {shlex.quote(str(out))}")
        lines.append(f"re-check:  {PROG} verify {shlex.quote(str(out))}")
        _print_summary(args, summary, "\n".join(lines))
    if not res.success:
        _note(f"no feasible payload: {' '.join(res.message.split())}")
    return code


# ------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``maxload``."""
    from maxload._version import __version__

    common = _Parser(add_help=False)
    common.add_argument(
        "--json", action="store_true", default=argparse.SUPPRESS, help="print JSON on stdout"
    )
    common.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show logs on stderr",
    )
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="debug logs and tracebacks",
    )
    parser = _Parser(
        prog=PROG,
        description="Maximum load-carrying capacity of mobile manipulators "
        "(Korayem, Nikoobin & Azimirad, Robotica 2009).",
        epilog="TASK: a bundled task name (see 'maxload cases') or a .toml file. "
        "RESULT: a directory written with --out. Exit codes: 0 ok, 1 nothing feasible, "
        "2 bad input, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--json", action="store_true", default=False, help=argparse.SUPPRESS)
    parser.add_argument("-v", "--verbose", action="store_true", default=False, help="show logs")
    parser.add_argument("--debug", action="store_true", default=False, help="show tracebacks")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)

    search_rule = _Parser(add_help=False)
    search_rule.add_argument(
        "--plain",
        action="store_true",
        default=False,
        help="the paper's Fig. 1 rule: the first solver failure counts (no retries, no "
        "proofs of infeasibility, no certification)",
    )
    search_rule.add_argument(
        "--bracketing",
        choices=("fig1", "direct"),
        default="fig1",
        help="fig1: the paper's search from m_p,min (default); direct: the direct method's "
        "maximum first, then Fig. 1's grid point just below it (2 probes when the methods "
        "agree)",
    )
    search_rule.add_argument(
        "--no-certify",
        dest="certify",
        action="store_false",
        default=True,
        help="skip the certification by the direct method (by default its limit is "
        "compared with the result and the search resumes when it is > 2 %% higher)",
    )

    def verb(
        name: str,
        func: Callable[[argparse.Namespace], int],
        help_: str,
        parents: Sequence[_Parser] = (),
    ) -> _Parser:
        p = verbs.add_parser(name, parents=[common, *parents], help=help_, description=help_)
        p.set_defaults(func=func)
        return p

    verb("cases", cmd_cases, "list the bundled tasks")

    p = verb(
        "solve",
        cmd_solve,
        "maximum-payload search (the paper's Fig. 1, robust to solver failures, certified "
        "by the direct method)",
        [search_rule],
    )
    p.add_argument("task", metavar="TASK")
    p.add_argument("--out", metavar="DIR", help="write the result directory (and checkpoints)")
    p.add_argument("--resume", action="store_true", help="continue the search saved in --out DIR")
    p.add_argument("--plot", action="store_true", help="also write the figures into --out DIR")
    p.add_argument(
        "--method",
        choices=SOLVE_METHODS,
        default="indirect",
        help="indirect: the PMP payload search (default); direct: one NLP by collocation "
        "and IPOPT; both: the two, compared",
    )
    p.add_argument(
        "--nodes",
        type=_nodes,
        metavar="N",
        help=f"mesh nodes of the direct method (default {DIRECT_NODES})",
    )
    p.add_argument(
        "--scheme",
        choices=DIRECT_SCHEMES,
        help=f"collocation of the direct method (default {DIRECT_SCHEMES[0]})",
    )

    p = verb("tpbvp", cmd_tpbvp, "solve the TPBVP at one payload and verify it")
    p.add_argument("task", metavar="TASK")
    p.add_argument("--payload", type=_nonneg_float, required=True, metavar="KG")
    p.add_argument("--final-time", type=_pos_float, metavar="S", help="override t_f [s]")
    p.add_argument("--out", metavar="DIR")
    p.add_argument("--plot", action="store_true", help="also write the figures into --out DIR")

    p = verb("min-time", cmd_min_time, "minimum final time at a payload")
    p.add_argument("task", metavar="TASK")
    p.add_argument("--payload", type=_nonneg_float, required=True, metavar="KG")
    p.add_argument("--out", metavar="DIR")
    p.add_argument("--plot", action="store_true", help="also write the figures into --out DIR")

    p = verb("sweep", cmd_sweep, "maximum payload for each final time (Table V)", [search_rule])
    p.add_argument("task", metavar="TASK")
    p.add_argument(
        "--final-times",
        type=parse_final_times,
        required=True,
        metavar="A:B:N",
        help="N final times from A to B [s], or a comma-separated list",
    )
    p.add_argument(
        "--workers", type=_pos_int, metavar="N", help="parallel processes (default: one per core)"
    )
    p.add_argument("--out", metavar="DIR")

    p = verb("verify", cmd_verify, "re-solve a saved result and verify it open loop")
    p.add_argument("result", metavar="RESULT")

    p = verb("plot", cmd_plot, "write the figures of a result into its directory")
    p.add_argument("result", metavar="RESULT")

    p = verb("play", cmd_play, "live meshcat playback on 127.0.0.1 (until Ctrl-C)")
    p.add_argument("result", metavar="RESULT")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument("--loop", action="store_true", help="repeat the motion")

    p = verb("html", cmd_html, "write a self-contained HTML playback of a result")
    p.add_argument("result", metavar="RESULT")
    p.add_argument("-o", "--output", required=True, metavar="FILE")

    p = verb(
        "demo", cmd_demo, "solve Case 1 and write its figures and HTML playback", [search_rule]
    )
    p.add_argument("task", metavar="TASK", nargs="?", default=DEMO_TASK)
    p.add_argument("--out", metavar="DIR", help="result directory (default: out/TASK)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted demo search")
    p.set_defaults(plot=False)
    return parser


def _configure_logging(verbose: bool, debug: bool) -> None:
    import warnings

    level = logging.DEBUG if debug else logging.INFO if verbose else logging.WARNING
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(name)s: %(levelname)s: %(message)s"))
    root = logging.getLogger("maxload")
    root.handlers[:] = [h for h in root.handlers if isinstance(h, logging.NullHandler)]
    root.addHandler(handler)
    root.setLevel(level)
    logging.captureWarnings(True)
    pyw = logging.getLogger("py.warnings")
    pyw.handlers[:] = [handler if (verbose or debug) else logging.NullHandler()]
    pyw.propagate = False
    if not (verbose or debug):
        warnings.filterwarnings("ignore", category=RuntimeWarning)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``maxload``; return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version
            return int(exc.code or 0)
        args.argv = argv
        _configure_logging(args.verbose, args.debug)
        return int(args.func(args))
    except UsageError as exc:
        if debug:
            traceback.print_exc()
        _error_line(f"{exc} (see '{PROG} --help')")
        return EXIT_USAGE
    except MaxloadError as exc:
        if debug:
            traceback.print_exc()
        _error_line(str(exc))
        return EXIT_USAGE
    except KeyboardInterrupt:
        _note("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        with_devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(with_devnull, sys.stdout.fileno())
        return EXIT_INFEASIBLE
    except Exception as exc:
        if debug:
            traceback.print_exc()
        _error_line(
            f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)"
        )
        return EXIT_INFEASIBLE


if __name__ == "__main__":
    sys.exit(main())
