"""What the commands share: exit codes, task loading, the search callback, interruptions."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload._files import dumps
from maxload.cli.parser import STOP_ENV, UsageError
from maxload.cli.render import PROG, Progress, note, probe_table, say, summary_table
from maxload.results.directory import write_interrupted

if TYPE_CHECKING:
    from maxload.results.checkpoint import SearchCheckpoint
    from maxload.results.summary import Summary
    from maxload.search.payload import Probe
    from maxload.task import Task

EXIT_OK = 0
EXIT_INFEASIBLE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def load_task(spec: str) -> Task:
    """A bundled task by name, or a task file."""
    from maxload.task import load_task as _load

    return _load(spec)


def out_dir(args: argparse.Namespace) -> Path | None:
    """The ``--out`` directory, when given."""
    return Path(args.out) if getattr(args, "out", None) else None


def command_line(args: argparse.Namespace) -> list[str]:
    """The command line of this run, as recorded in the summary."""
    return [PROG, *args.argv]


def live(args: argparse.Namespace) -> bool:
    """Whether to show live progress (stderr is a terminal and logs are off)."""
    return bool(sys.stderr.isatty() and not args.verbose and not args.debug)


def check_plot(args: argparse.Namespace) -> None:
    """``--plot`` needs a directory to write into."""
    if getattr(args, "plot", False) and not args.out:
        raise UsageError("--plot needs --out DIR (the figures go into the result directory)")


def print_json(obj: Any) -> None:
    say(dumps(obj).rstrip())


def print_summary(args: argparse.Namespace, summary: Summary, extra: str = "") -> None:
    """The summary table and the probes on stdout (or the summary as JSON)."""
    if args.json:
        print_json(summary.to_dict())
        return
    say(summary_table(summary))
    if summary.probes:
        say()
        say(probe_table(summary.probes, summary.unit))
    if extra:
        say()
        say(extra)


def stop_after() -> int | None:
    """The test hook :data:`~maxload.cli.parser.STOP_ENV` (None when unset)."""
    raw = os.environ.get(STOP_ENV)
    if not raw:
        return None
    try:
        n = int(raw)
    except ValueError:
        raise UsageError(f"{STOP_ENV} must be a whole number, got {raw!r}") from None
    return n if n > 0 else None


def search_callback(
    checkpoint: SearchCheckpoint | None,
    progress: Progress,
    history: Sequence[Probe] | None,
) -> tuple[Callable[[Probe, tuple[float, float]], None], dict]:
    """The callback of a search: checkpoint, progress line, then the test stop hook."""
    replayed_ids = {id(p) for p in history or ()}
    limit = stop_after()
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
            if limit is not None and state["new"] >= limit:
                raise KeyboardInterrupt(f"{STOP_ENV}={limit}")

    return callback, state


def interrupted(
    args: argparse.Namespace,
    task: Task,
    out: Path | None,
    state: dict,
    kind: str,
    resume_hint: str | None,
    elapsed: float,
) -> int:
    """Save what an interrupted search found (status ``"interrupted"``); exit code 130."""
    n = len(state["probes"])
    if out is None:
        note(f"interrupted after {n} probes (nothing saved: no --out DIR)")
        return EXIT_INTERRUPTED
    hint = f"resume with: {resume_hint}" if resume_hint else "run it again to redo it"
    write_interrupted(
        out,
        task,
        state["probes"],
        state["bracket"],
        kind=kind,
        message=f"interrupted after {n} probes; {hint}",
        timings={"total": elapsed},
        command=command_line(args),
    )
    note(f"interrupted after {n} probes; partial result in {out} (status 'interrupted')")
    note(hint)
    return EXIT_INTERRUPTED


def write_plots(solution: Any, task: Task, out: Path) -> list[Path]:
    """The figures of a solution, written into ``out``."""
    from maxload.show import plots

    return plots.write_figures(solution, task, out)


def figure_lines(files: Sequence[Path], label: str = "figures:") -> list[str]:
    """``figures: DIR/{a.png,b.png} (and .svg)`` for the files written (none: no line)."""
    pngs = [Path(f).name for f in files if str(f).endswith(".png")]
    if not pngs:
        return []
    d = Path(files[0]).parent
    return [f"{label} {d}/{{{','.join(pngs)}}} (and .svg)"]


__all__ = [
    "EXIT_INFEASIBLE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "check_plot",
    "command_line",
    "figure_lines",
    "interrupted",
    "live",
    "load_task",
    "out_dir",
    "print_json",
    "print_summary",
    "search_callback",
    "stop_after",
    "write_plots",
]
