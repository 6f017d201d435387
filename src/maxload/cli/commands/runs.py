"""``maxload cases``, ``tpbvp`` and ``min-time`` (``sweep`` is :mod:`.sweep`)."""

from __future__ import annotations

import argparse
import sys
import time

from maxload.cli.commands.common import (
    EXIT_INFEASIBLE,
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
from maxload.cli.render import PROG, Progress, note, say
from maxload.results.checkpoint import SearchCheckpoint
from maxload.results.directory import prepare_directory, write_result
from maxload.results.sections import task_at
from maxload.results.summary import Summary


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


__all__ = ["cmd_cases", "cmd_min_time", "cmd_tpbvp"]
