"""``maxload cases``, ``tpbvp``, ``min-time`` and ``sweep``."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from maxload.cli.commands.common import (
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    check_plot,
    command_line,
    interrupted,
    live,
    load_task,
    out_dir,
    print_json,
    print_summary,
    search_callback,
    write_plots,
)
from maxload.cli.commands.solve import check_rule
from maxload.cli.render import PROG, Progress, error_line, note, say, sweep_table
from maxload.results.checkpoint import SearchCheckpoint
from maxload.results.directory import ResultStore, prepare_directory, write_result, write_summary
from maxload.results.names import COMPLETE, INTERRUPTED, RUNNING
from maxload.results.sections import task_at
from maxload.results.summary import Summary
from maxload.search.sweep import SweepRow, points_of, sweep, worker_initializer


def cmd_cases(args: argparse.Namespace) -> int:
    """List the bundled tasks."""
    from maxload.task import bundled_tasks

    tasks = bundled_tasks()
    if args.json:
        print_json(tasks)
        return EXIT_OK
    width = max(len(n) for n in tasks)
    for name, desc in tasks.items():
        say(f"{name.ljust(width)}  {desc}")
    return EXIT_OK


def cmd_tpbvp(args: argparse.Namespace) -> int:
    """One TPBVP solve at a payload, verified."""
    from maxload.indirect.bvp import solve_tpbvp
    from maxload.verification import verify

    check_plot(args)
    started = time.perf_counter()
    task = load_task(args.task)
    out = out_dir(args)
    if out is not None:
        prepare_directory(out, task, "tpbvp", command=command_line(args), force=args.force)
    tf = args.final_time
    note(
        f"solving the TPBVP of {task.name} at m_p = {args.payload:g} kg, "
        f"t_f = {tf if tf is not None else task.final_time:g} s ..."
    )
    sol = solve_tpbvp(task, args.payload, final_time=tf)
    ver = verify(sol, task_at(task, sol.final_time)) if sol.success else None
    kwargs = {
        "verification": ver,
        "timings": {"total": time.perf_counter() - started},
        "command": command_line(args),
    }
    if out is not None:
        summary = write_result(out, sol, task, **kwargs)
        if args.plot:
            write_plots(sol, task, out)
    else:
        summary = Summary.of_result(sol, task, **kwargs)
    print_summary(args, summary, f"result: {out}" if out is not None else "")
    if not sol.success:
        note(
            f"TPBVP not converged at m_p = {args.payload:g} kg (not proved infeasible): "
            f"{sol.message}"
        )
        return EXIT_INFEASIBLE
    if not ver.passed:
        note(f"verification failed: {ver.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def cmd_min_time(args: argparse.Namespace) -> int:
    """Minimum final time at a payload."""
    from maxload.search.payload import min_time

    check_plot(args)
    started = time.perf_counter()
    task = load_task(args.task)
    out = out_dir(args)
    if out is not None:
        prepare_directory(out, task, "min-time", command=command_line(args), force=args.force)
    s = task.search
    tmax = s.final_time_max or task.final_time
    progress = Progress(sys.stderr, "t_f", "s", live=live(args))
    checkpoint = (
        SearchCheckpoint(out, task, kind="min-time", payload=args.payload)
        if out is not None
        else None
    )
    callback, state = search_callback(checkpoint, progress, None)
    progress.start(
        f"{PROG}: minimum-time search on {task.name} at m_p = {args.payload:g} kg: "
        f"t_f,max {tmax:g} s, first step {s.time_step:g} s, accuracy {s.time_accuracy:g} s"
    )
    try:
        res = min_time(task, args.payload, callback=callback)
    except KeyboardInterrupt:
        progress.close()
        elapsed = time.perf_counter() - started
        return interrupted(args, task, out, state, "min-time", None, elapsed)
    progress.close()
    kwargs = {"timings": {"total": time.perf_counter() - started}, "command": command_line(args)}
    if out is not None:
        summary = write_result(out, res, task, **kwargs)
        if args.plot and res.solution is not None:
            write_plots(res.solution, task, out)
    else:
        summary = Summary.of_result(res, task, **kwargs)
    print_summary(args, summary, f"result: {out}" if out is not None else "")
    if not res.success:
        note(f"no final time converged and verified: {res.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _executor(workers: int):
    """A pool of ``workers`` processes (spawned: workers rebuild the task from its document)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # the workers start with ``python -c``: PYTHONSAFEPATH keeps the working directory off
    # their sys.path, so no file there is imported in place of a module
    os.environ["PYTHONSAFEPATH"] = "1"
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=worker_initializer,
    )


def cmd_sweep(args: argparse.Namespace) -> int:
    """Maximum payload for each final time (the paper's Table V study), in parallel."""
    started = time.perf_counter()
    check_rule(args)
    task = load_task(args.task)  # bad input fails here, before any worker starts
    final_times = args.final_times
    out = out_dir(args)
    if out is not None:
        prepare_directory(out, task, "sweep", command=command_line(args), force=args.force)
    workers = args.workers or min(len(final_times), os.cpu_count() or 1)
    workers = max(1, min(workers, len(final_times)))
    note(
        f"maximum payload of {task.name} at {len(final_times)} final times "
        f"({', '.join(f'{x:g}' for x in final_times)} s) with {workers} worker"
        + ("s" if workers > 1 else "")
    )
    points = points_of(  # the rule is explicit: the CLI does not depend on library defaults
        task,
        final_times,
        robust=not args.plain,
        certify=args.certify and not args.plain,
        bracketing=args.bracketing,
        directory=None if out is None else str(out),
    )
    rows: list[SweepRow] = []

    def done(row: SweepRow) -> None:
        rows.append(row)
        if row.error:
            what = f"error: {row.error}"
        elif row.payload is None:
            what = "no feasible payload"
        else:
            what = f"m_p = {row.payload:.4f} kg"
        note(
            f"  t_f = {row.final_time:.4g} s: {what}  "
            f"({row.probes} probes, {row.time:.1f} s)  [{len(rows)}/{len(final_times)}]"
        )
        if out is not None:
            running = Summary.of_sweep(
                task, rows, final_times, status=RUNNING, command=command_line(args)
            )
            write_summary(out, running)

    status = COMPLETE
    store = ResultStore() if out is not None else None
    executor = _executor(workers) if workers > 1 else None
    try:
        sweep(points, executor=executor, store=store, on_row=done)
    except KeyboardInterrupt:
        status = INTERRUPTED
    finally:
        if executor is not None:  # pending points are cancelled; running ones are awaited
            executor.shutdown(wait=True, cancel_futures=True)
    summary = Summary.of_sweep(
        task,
        rows,
        final_times,
        status=status,
        timings={"total": time.perf_counter() - started},
        command=command_line(args),
    )
    files: list[Path] = []
    if out is not None:
        if rows:
            from maxload.show import plots

            files = plots.write_time_study_figure(
                [r.final_time for r in summary.rows],
                [r.payload for r in summary.rows],
                out,
                task.name,
            )
        write_summary(out, summary)
    if status == INTERRUPTED:
        note(f"interrupted after {len(rows)} of {len(final_times)} final times")
        return EXIT_INTERRUPTED
    if args.json:
        print_json(summary.to_dict())
    else:
        say(f"maximum payload of {task.name} against the final time")
        say(sweep_table(summary))
        if out is not None:
            say()
            say(f"result: {out}")
            for f in files:
                say(f"figure: {f}")
    errors = [r for r in rows if r.error]
    if errors:
        error_line(f"{len(errors)} final times failed: {errors[0].error}")
        return EXIT_INFEASIBLE
    if not any(r.payload is not None for r in rows):
        note("no feasible payload at any final time")
        return EXIT_INFEASIBLE
    return EXIT_OK


__all__ = ["cmd_cases", "cmd_min_time", "cmd_sweep", "cmd_tpbvp"]
