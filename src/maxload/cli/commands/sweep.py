"""``maxload sweep``: a design study on this machine's processes or on a Dask cluster."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import time
from collections.abc import Iterator
from typing import Any

from maxload.cli.commands.common import (
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    command_line,
    out_dir,
    print_json,
)
from maxload.cli.commands.solve import check_rule
from maxload.cli.parser import UsageError
from maxload.cli.render import error_line, format_table, note, say
from maxload.results.checkpoint import read_json
from maxload.results.names import SUMMARY_FILE
from maxload.search.grid import FINAL_TIME, check_grid, expand_grid
from maxload.search.points import SweepRow
from maxload.study import SweepInterrupted, SweepResult, dask_client, dask_local_cluster
from maxload.study import sweep as run_sweep
from maxload.study.executors import require_distributed


def _row_line(row: SweepRow, what: tuple[str, ...]) -> str:
    if row.error:
        return f"error: {row.error}"
    parts = []
    if "max_payload" in what:
        parts.append(
            "no feasible payload" if row.payload is None else f"m_p = {row.payload:.4f} kg"
        )
    if "min_time" in what:
        mt = row.min_time
        parts.append("no feasible final time" if mt is None else f"t_f,min = {mt:.4f} s")
    return ", ".join(parts)


def _shown(path: str, row: SweepRow) -> Any:
    if path == FINAL_TIME:
        return row.final_time
    value = (row.parameters or {}).get(path)
    if isinstance(value, list):
        return (
            "[" + ", ".join(f"{v:g}" if isinstance(v, int | float) else str(v) for v in value) + "]"
        )
    return value


def study_table(result: SweepResult) -> str:
    """The rows of a study: its parameters, then the answers, one line per point."""
    params = result.parameters or [FINAL_TIME]
    heads = ["t_f [s]" if p == FINAL_TIME else p for p in params]
    if "max_payload" in result.what:
        heads += ["m_p [kg]", "bracket [kg]", "direct [kg]", "certified"]
    if "min_time" in result.what:
        heads += ["t_f,min [s]"]
    heads += ["probes", "time [s]", "result"]
    rows = []
    for r in result.rows:
        line: list[Any] = [_shown(p, r) for p in params]
        if "max_payload" in result.what:
            b = r.bracket
            line += [
                r.payload,
                "-" if not b else f"[{b[0]:.4g}, {b[1]:.4g}]",
                r.direct_payload,
                "-" if r.certified is None else ("yes" if r.certified else "no"),
            ]
        if "min_time" in result.what:
            line += [r.min_time]
        line += [r.probes, r.time, r.message]
        rows.append(line)
    return format_table(heads, rows)


@contextlib.contextmanager
def _executor(args: argparse.Namespace, workers: int) -> Iterator[tuple[dict, str]]:
    """The sweep's keyword for where it runs, and those words for the note."""
    plural = "s" if workers > 1 else ""
    if args.dask:
        require_distributed("--dask")
        with dask_local_cluster(workers) as client:
            yield {"executor": client}, f"on a Dask LocalCluster of {workers} worker{plural}"
    elif args.scheduler:
        client = dask_client(args.scheduler)
        try:
            yield {"executor": client}, f"on the Dask scheduler at {args.scheduler}"
        finally:
            client.close()
    else:
        yield {"workers": workers if workers > 1 else None}, f"with {workers} worker{plural}"


def cmd_sweep(args: argparse.Namespace) -> int:
    """A design study: the maximum payload (Table V) at final times × a grid of task fields."""
    from maxload.task import load_task

    started = time.perf_counter()
    check_rule(args)
    if args.scheduler is not None:
        require_distributed("--scheduler")
    if args.final_times is None and not args.grid:
        raise UsageError("give --final-times A:B:N, or --grid PATH=VALUES, or both")
    what = args.what
    if "min_time" in what and args.payload is None:
        raise UsageError("--what min_time needs --payload KG (the payload of that search)")
    out = out_dir(args)
    if args.resume and out is None:
        raise UsageError("--resume needs --out DIR (the sweep to continue)")
    grid: dict[str, list] = {}
    for path, values in args.grid:
        if path in grid:
            raise UsageError(f"--grid {path} given twice")
        grid[path] = values
    task = load_task(args.task)  # bad input fails here and below, before any worker starts
    points = expand_grid(task, args.final_times, check_grid(grid))
    count = len(points)
    workers = args.workers or min(count, os.cpu_count() or 1)
    workers = max(1, min(workers, count)) if not args.dask else max(1, workers)
    timeout = (
        {} if args.no_worker_timeout is None else {"no_worker_timeout": args.no_worker_timeout}
    )
    with _executor(args, workers) as (where, words):
        note(f"maximum payload of {task.name} at {count} point{'s' if count > 1 else ''} {words}")

        def arrived(row: SweepRow) -> None:
            arrived.count += 1  # type: ignore[attr-defined]
            n = arrived.count  # type: ignore[attr-defined]
            name = row.key or f"t_f = {row.final_time:.4g} s"
            note(
                f"  {name}: {_row_line(row, what)}  ({row.probes} probes, {row.time:.1f} s)  "
                f"[{n}/{count}]"
            )

        arrived.count = 0  # type: ignore[attr-defined]
        try:
            result = run_sweep(
                task,
                final_times=args.final_times,
                grid=grid,
                out=out,
                what=what,
                payload=args.payload,
                robust=not args.plain,
                certify=args.certify and not args.plain,
                bracketing=args.bracketing,
                resume=args.resume,
                force=args.force,
                on_row=arrived,
                command=command_line(args),
                **where,
                **timeout,
            )
        except SweepInterrupted as exc:
            result = exc.result
            note(f"interrupted after {len(result.rows)} of {result.points} points")
            if out is not None:
                note(f"partial sweep: {out} (continue with --resume)")
            return EXIT_INTERRUPTED
    if result.reused:
        note(f"{result.reused} points kept from the earlier run in {out}")
    if args.json:
        print_json(read_json(out / SUMMARY_FILE) if out is not None else _as_dict(result))
    else:
        say(f"maximum payload of {task.name} ({time.perf_counter() - started:.1f} s)")
        say(study_table(result))
        if out is not None:
            say()
            say(f"result: {out}")
            for f in result.figures:
                say(f"figure: {f}")
    errors = result.failed
    if errors:
        error_line(f"{len(errors)} of {result.points} points failed: {errors[0].error}")
        return EXIT_INFEASIBLE
    feasible = [
        r
        for r in result.rows
        if r.payload is not None or (r.min_time is not None and not math.isnan(r.min_time))
    ]
    if not feasible:
        note("nothing feasible at any point")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _as_dict(result: SweepResult) -> dict:
    return {
        "kind": "sweep",
        "status": result.status,
        "task": result.task_name,
        "parameters": result.parameters,
        "what": list(result.what),
        "points": result.points,
        "rows": [r.to_dict() for r in result.rows],
    }


__all__ = ["cmd_sweep", "study_table"]
