"""``maxload verify``, ``plot``, ``play`` and ``html``: commands on a saved result.

Each uses the task stored in the result (:meth:`SavedResult.task`), never a
bundled task looked up by name, and the solution rebuilt from the saved arrays
(:meth:`SavedResult.solution`): nothing is re-solved.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from maxload.cli.commands.common import EXIT_INFEASIBLE, EXIT_OK, print_json
from maxload.cli.render import note, say, two_columns
from maxload.errors import ResultFileError
from maxload.results.directory import SavedResult, load_result
from maxload.results.names import (
    DIRECT_TRAJECTORY_FILE,
    LOCK_FILE,
    PLAYBACK_FILE,
    PROBES_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
)

#: How often ``maxload play`` wakes while it serves [s].
PLAY_SLEEP = 3600.0


def cmd_verify(args: argparse.Namespace) -> int:
    """Rebuild the saved solution from its mesh and verify it open loop against its task."""
    from maxload.verification import verify

    saved = load_result(args.result)
    saved.require_tpbvp()
    task = saved.task()
    sol = saved.trajectory()
    m = sol.m
    y = sol.state(sol.t)  # the mesh's interpolant at the saved points: the file is consistent
    ver = verify(sol, task)
    out: dict[str, Any] = {
        "result": str(saved.path),
        "kind": saved.kind,
        "task": task.name,
        "payload": sol.payload,
        "final_time": sol.final_time,
        "resolve": {**sol.summary(), "success": sol.success, "source": "saved mesh"},
        "saved_verification": saved.summary.get("verification"),
        "deviation": {
            "q": float(np.max(np.abs(y[:m] - sol.q))),
            "v": float(np.max(np.abs(y[m : 2 * m] - sol.v))),
        },
        "verification": ver.to_dict(),
        "passed": bool(ver.passed),
    }
    if args.json:
        print_json(out)
    else:
        dev = out["deviation"]
        rows = [
            ("result", f"{saved.path} ({saved.kind}, {saved.status})"),
            ("task", task.name),
            ("payload", f"{sol.payload:.6g} kg"),
            ("final time", f"{sol.final_time:.6g} s"),
            ("solution", f"rebuilt from the saved mesh ({sol.nodes} nodes): {sol.message}"),
            ("deviation", f"max |dq| {dev['q']:.2e} rad, max |dv| {dev['v']:.2e} rad/s"),
            ("verification", ("passed" if ver.passed else "FAILED") + f": {ver.message}"),
        ]
        sv = out["saved_verification"]
        if sv is not None:
            rows.append(("saved", "passed" if sv.get("passed") else "failed"))
        say(two_columns(rows))
    if not out["passed"]:
        note("verification failed")
        return EXIT_INFEASIBLE
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    """Write the figures of a result into its directory."""
    from maxload.show import plots

    saved = load_result(args.result)
    if saved.kind == "sweep":
        from maxload.show.sweep_figures import write_sweep_figures

        rows = saved.record.rows or []
        if not rows:
            raise ResultFileError(f"{saved.path}: the sweep holds no finished final time")
        parameters = saved.record.extra.get("parameters") or ["final_time"]
        files = write_sweep_figures(rows, parameters, saved.path, saved.task_name)
    else:
        files = plots.write_figures(saved.solution(), saved.task(), saved.path)
    if args.json:
        print_json({"figures": [str(f) for f in files]})
    else:
        for f in files:
            say(str(f))
    return EXIT_OK


def _saved_solution(path: str) -> tuple[SavedResult, Any, Any]:
    """A result directory, its stored task and its saved solution (TPBVP or direct)."""
    saved = load_result(path)
    saved.require_trajectory()
    return saved, saved.task(), saved.solution()


def cmd_play(args: argparse.Namespace) -> int:
    """Live meshcat playback; runs until Ctrl-C."""
    saved, task, sol = _saved_solution(args.result)
    from maxload.show import viz

    url = viz.play(sol, task=task, open_browser=args.open, loop=args.loop, geometry=args.geometry)
    try:  # from here on Ctrl-C is the normal way out
        if args.json:
            print_json({"url": url, "result": str(saved.path)})
        else:
            say(url)
        note(f"playing {saved.path} (m_p = {sol.payload:.4g} kg) at {url}; press Ctrl-C to stop")
        while True:
            time.sleep(PLAY_SLEEP)
    except KeyboardInterrupt:
        note("stopped")
    return EXIT_OK


#: Files of a result directory that ``html -o`` never replaces.
PROTECTED_FILES = (SUMMARY_FILE, TRAJECTORY_FILE, DIRECT_TRAJECTORY_FILE, PROBES_FILE, LOCK_FILE)


def check_output_file(output: Path, result: Path) -> Path:
    """An output file that is no directory, has a directory, and is no file of the result.

    Raises
    ------
    ResultFileError
        ``output`` is a directory, its directory is missing, or it is one of
        :data:`PROTECTED_FILES` of ``result``.
    """
    if output.is_dir():
        raise ResultFileError(f"{output} is a directory; -o names the HTML file to write")
    parent = output.parent
    if not parent.is_dir():
        raise ResultFileError(f"{output}: its directory {parent} does not exist")
    if parent.resolve() == result.resolve() and output.name in PROTECTED_FILES:
        raise ResultFileError(
            f"{output} is a file of the result {result}; write the playback elsewhere "
            f"(e.g. {result / PLAYBACK_FILE})"
        )
    return output


def cmd_html(args: argparse.Namespace) -> int:
    """Write a self-contained HTML playback of a result."""
    saved, task, sol = _saved_solution(args.result)
    from maxload.show import viz

    output = check_output_file(Path(args.output), saved.path)
    try:
        path = viz.export_html(sol, output, task=task, geometry=args.geometry)
    except OSError as exc:
        raise ResultFileError(
            f"{output}: cannot write the HTML playback ({exc.strerror or exc})"
        ) from None
    if args.json:
        print_json({"html": str(path), "result": str(saved.path)})
    else:
        say(str(path))
    return EXIT_OK


__all__ = ["cmd_html", "cmd_play", "cmd_plot", "cmd_verify"]
