"""``maxload solve`` and ``maxload demo``: the maximum-payload search, the direct method, both.

``solve --method direct`` solves the maximum-payload NLP by collocation
(:func:`maxload.direct.nlp.max_payload_direct`) and replays it open loop; its
result directory has kind ``"direct"``.  ``--method both`` runs the indirect
search, then the direct method; the library compares them
(:class:`maxload.results.sections.Comparison`) and the direct solution goes to
``direct_trajectory.npz``.  With ``--out DIR`` the figures are written into the
directory unless ``--no-plot``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maxload.cli.commands.common import (
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    check_plot,
    command_line,
    figure_lines,
    interrupted,
    live,
    load_task,
    out_dir,
    print_json,
    print_summary,
    search_callback,
    write_plots,
)
from maxload.cli.parser import DIRECT_SCHEMES, UsageError
from maxload.cli.render import (
    PROG,
    Progress,
    comparison_table,
    direct_table,
    note,
    one_line,
    probe_table,
    say,
    summary_table,
)
from maxload.direct import DEFAULT_NODES
from maxload.results.checkpoint import SearchCheckpoint, read_best_mesh, read_probes
from maxload.results.directory import (
    prepare_directory,
    write_direct_result,
    write_result,
    write_summary,
)
from maxload.results.names import (
    BEST_MESH_FILE,
    DIRECT_TRAJECTORY_FILE,
    INTERRUPTED,
    PLAYBACK_FILE,
    SUMMARY_FILE,
    TRAJECTORY_FILE,
)
from maxload.results.sections import DirectSection
from maxload.results.summary import Summary

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult
    from maxload.search.payload import PayloadResult
    from maxload.task import Task
    from maxload.verification import DirectVerification

#: What the direct method gives a search: its result, its replay and its timings [s].
DirectRun = tuple["DirectResult", "DirectVerification | None", dict]


def check_rule(args: argparse.Namespace) -> None:
    """Refuse search options that do not go together."""
    if getattr(args, "plain", False) and getattr(args, "bracketing", "fig1") == "direct":
        raise UsageError(
            "--bracketing direct uses the robust search's proofs: it cannot go with --plain"
        )


def rule_args(args: argparse.Namespace) -> list[str]:
    """The ``--bracketing``, ``--starts``, ``--plain`` and ``--no-certify`` options of a search."""
    bracketing = getattr(args, "bracketing", "auto")
    out = [] if bracketing == "auto" else ["--bracketing", bracketing]
    if getattr(args, "starts", None) is not None:
        out += ["--starts", str(args.starts)]
    if getattr(args, "plain", False):
        return [*out, "--plain"]
    return out if getattr(args, "certify", True) else [*out, "--no-certify"]


def method_args(args: argparse.Namespace) -> list[str]:
    """The ``--method``, ``--nodes`` and ``--scheme`` options of a ``solve`` command line."""
    if getattr(args, "method", "indirect") == "indirect":
        return []
    return ["--method", args.method, "--nodes", str(args.nodes), "--scheme", args.scheme]


def check_method(args: argparse.Namespace) -> None:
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
    args.nodes = DEFAULT_NODES if args.nodes is None else args.nodes
    args.scheme = args.scheme or DIRECT_SCHEMES[0]


def run_search(
    args: argparse.Namespace,
    task: Task,
    out: Path | None,
    after: Callable[[PayloadResult], DirectRun] | None = None,
) -> tuple[int, PayloadResult | None, Summary | None]:
    """The maximum-payload search of ``solve`` and ``demo`` (checkpoint, progress, resume).

    ``after`` runs once the search is done, before the summary is written
    (``solve --method both``: the direct method).  Ctrl-C in it leaves the
    search's probes to ``--resume``.
    """
    from maxload.search.payload import max_payload

    check_rule(args)
    started = time.perf_counter()
    history = None
    best_mesh = None
    if args.resume:
        if out is None:
            raise UsageError("--resume needs --out DIR (the directory of the interrupted search)")
        history = read_probes(out, task) if out.is_dir() else None
        if history is None:
            note(f"nothing to resume in {out}; starting a new search")
        else:
            best_mesh = read_best_mesh(out)
    if out is not None:
        prepare_directory(
            out,
            task,
            "max-payload",
            resume=history is not None,
            command=command_line(args),
            stale=() if history is not None else (BEST_MESH_FILE,),
            force=args.force,
        )
    s = task.search
    progress = Progress(sys.stderr, "m_p", "kg", live=live(args))
    checkpoint = SearchCheckpoint(out, task) if out is not None else None
    callback, state = search_callback(checkpoint, progress, history)
    progress.start(
        f"{PROG}: maximum-payload search on {task.name}: m_p,min {s.payload_min:g} kg, "
        f"first jump {s.step:g} kg, accuracy {s.accuracy:g} kg"
        + (f", resuming after {len(history)} probes" if history else "")
    )
    resume_hint = None
    if out is not None:
        words = (
            [PROG, args.verb, args.task, "--out", str(out), "--resume", *method_args(args)]
            if args.verb == "solve"
            else [PROG, "demo", args.task, "--out", str(out), "--resume"]
        )
        resume_hint = shlex.join(words) + "".join(f" {a}" for a in rule_args(args))

    def stopped() -> int:
        elapsed = time.perf_counter() - started
        return interrupted(args, task, out, state, "max-payload", resume_hint, elapsed)

    try:  # the rule is passed explicitly: the CLI does not depend on the library's defaults
        res = max_payload(
            task,
            callback=callback,
            history=history,
            best_mesh=best_mesh,
            on_best=None if checkpoint is None else checkpoint.best,
            robust=not args.plain,
            certify=args.certify and not args.plain,
            bracketing=args.bracketing,
            direct_starts=getattr(args, "starts", None),  # None: default_direct_starts
        )
    except KeyboardInterrupt:
        progress.close()
        return stopped(), None, None
    progress.close()
    direct: DirectRun | None = None
    if after is not None:
        try:
            direct = after(res)
        except KeyboardInterrupt:
            return stopped(), None, None
    kwargs: dict[str, Any] = {
        "timings": {"total": time.perf_counter() - started},
        "command": command_line(args),
    }
    if out is not None:
        if direct is not None:
            kwargs.update(direct=direct[0], direct_verification=direct[1], direct_timings=direct[2])
        summary = write_result(out, res, task, **kwargs)
    else:
        section = None if direct is None else DirectSection.of(*direct[:2], timings=direct[2])
        summary = Summary.of_result(res, task, direct=section, **kwargs)
    return (EXIT_OK if res.success else EXIT_INFEASIBLE), res, summary


def run_direct(args: argparse.Namespace, task: Task) -> DirectRun:
    """Solve the maximum-payload NLP and replay it; progress on stderr."""
    from maxload.direct.nlp import max_payload_direct
    from maxload.replay import SEGMENT_GROWTH
    from maxload.search.direct_start import default_direct_starts
    from maxload.verification import verify_direct

    k = getattr(args, "starts", None)
    k = default_direct_starts(task) if k is None else k
    starts = f", {k} starts" if k > 1 else ""
    note(
        f"direct method on {task.name}: {args.scheme} collocation, {args.nodes} nodes"
        f"{starts}, IPOPT ..."
    )
    res = max_payload_direct(task, args.nodes, method=args.scheme, starts=k)
    found = f"m_p = {res.payload:.4f} kg ({res.claim}), " if res.success else ""
    note(f"  {res.message}: {found}{res.iterations} iterations, {res.solve_time:.2f} s")
    ver = None
    timings = {"solve": float(res.solve_time)}
    if res.success:
        started = time.perf_counter()
        ver = verify_direct(res, task)
        timings["verification"] = time.perf_counter() - started
        note(
            f"  open-loop replay: final error {ver.final_error:.2e}, {ver.segments} segment(s) "
            f"of growth ≤ {SEGMENT_GROWTH:g}: {ver.segment_error:.2e}, "
            + ("passed" if ver.passed else "FAILED")
        )
    return res, ver, timings


def direct_failure(res: DirectResult, ver: DirectVerification | None) -> str | None:
    """Why a direct solution is no answer, for stderr (None when it is one).

    An NLP IPOPT did not solve is no answer (which proves nothing about the
    payload); one it solved whose open-loop replay misses the tolerance says so,
    with the replay's final error: see :func:`replay_miss`.
    """
    if not res.success:
        return f"no feasible payload: NLP not solved: {res.message} (IPOPT status {res.status})"
    return replay_miss(res, ver)


def replay_miss(res: DirectResult, ver: DirectVerification | None) -> str | None:
    """The message of a direct solution IPOPT solved whose replay fails (None when it passes)."""
    if ver is None or ver.passed:
        return None
    from maxload.verification import FINAL_ERROR_TOLERANCE

    return (
        f"IPOPT solved the NLP (m_p = {res.payload:.4g} kg) but its open-loop replay misses "
        f"the tolerance: replay error {ver.segment_error:.3g} over {ver.segments} segment(s) "
        f"(tolerance {FINAL_ERROR_TOLERANCE:g}); {ver.message}"
    )


def no_payload(res: PayloadResult) -> str:
    """Why a search found no payload: proved or diagnosed infeasible, or only not converged.

    The diagnosis (an actuator short of the torque the motion needs, needed vs
    available) is evidence the message states; without a proof or a shortfall
    the TPBVP only did not converge, and the message says that.
    """
    diag = res.diagnosis
    if res.bracket_proved or (diag is not None and diag.shortfalls):
        return f"no feasible payload: {one_line(res.message)}"
    return (
        "no payload converged and verified (not proved infeasible: the TPBVP did not "
        f"converge): {one_line(res.message)}"
    )


def wants_plots(args: argparse.Namespace, out: Path | None) -> bool:
    """Figures go into the result directory unless ``--no-plot``."""
    return out is not None and args.plot is not False


def solve_direct(args: argparse.Namespace, task: Task, out: Path | None) -> int:
    """``solve --method direct``: one NLP, its replay, and its result directory."""
    started = time.perf_counter()
    if out is not None:
        prepare_directory(out, task, "direct", command=command_line(args), force=args.force)
    try:
        res, ver, timings = run_direct(args, task)
    except KeyboardInterrupt:
        if out is not None:
            summary = Summary.running(task, "direct", command_line(args))
            summary.status = INTERRUPTED
            summary.message = "interrupted; run it again to redo it"
            write_summary(out, summary)
            note(f"interrupted; partial result in {out} (status 'interrupted')")
        else:
            note("interrupted (nothing saved: no --out DIR)")
        return EXIT_INTERRUPTED
    timings["total"] = time.perf_counter() - started
    kwargs = {"verification": ver, "timings": timings, "command": command_line(args)}
    lines: list[str] = []
    if out is not None:
        summary = write_direct_result(out, res, task, **kwargs)
        lines.append(f"result: {out}")
        if wants_plots(args, out) and res.success:
            lines += figure_lines(write_plots(res, task, out))
    else:
        summary = Summary.of_direct(res, task, **kwargs)
    print_summary(args, summary, "\n".join(lines))
    why = direct_failure(res, ver)
    if why is not None:
        note(why)
        return EXIT_INFEASIBLE
    return EXIT_OK


def solve_both(args: argparse.Namespace, task: Task, out: Path | None) -> int:
    """``solve --method both``: the indirect search, then the direct method, compared."""
    found: dict[str, Any] = {}

    def after(_res: PayloadResult) -> DirectRun:
        run = run_direct(args, task)
        found.update(res=run[0], ver=run[1])
        return run

    code, res, summary = run_search(args, task, out, after=after)
    if res is None:
        return code
    plotted = []
    if wants_plots(args, out) and res.solution is not None:
        plotted = write_plots(res.solution, task, out)
    if args.json:
        print_json(summary.to_dict())
    else:
        say(summary_table(summary))
        if summary.probes:
            say()
            say(probe_table(summary.probes, "kg"))
        say()
        say(direct_table(summary.direct))
        say()
        say(comparison_table(summary))
        if out is not None:
            say()
            say(f"result: {out} (direct solution: {DIRECT_TRAJECTORY_FILE})")
            if plotted:
                say(
                    f"figures: {out}/ of the indirect solution only (the direct one: "
                    f"'{PROG} solve {args.task} --method direct --out DIR')"
                )
    if not res.success:
        note(f"indirect: {no_payload(res)}")
    direct = found["res"]
    why = direct_failure(direct, found["ver"])
    if why is not None:
        note(f"direct: {one_line(why)}")
    if not direct.success:  # both produced answers: exit 0 (a replay miss is reported above)
        code = EXIT_INFEASIBLE
    return code


def cmd_solve(args: argparse.Namespace) -> int:
    """Maximum-payload search (indirect), direct transcription, or both."""
    check_plot(args)
    check_method(args)
    task = load_task(args.task)
    out = out_dir(args)
    if args.method == "direct":
        return solve_direct(args, task, out)
    if args.method == "both":
        return solve_both(args, task, out)
    code, res, summary = run_search(args, task, out)
    if res is None:
        return code
    lines = [f"result: {out}"] if out is not None else []
    if wants_plots(args, out) and res.solution is not None:
        lines += figure_lines(write_plots(res.solution, task, out))
    print_summary(args, summary, "\n".join(lines))
    if not res.success:
        note(no_payload(res))
    return code


def cmd_demo(args: argparse.Namespace) -> int:
    """Solve a task (Case 1 by default) and write its figures and HTML playback."""
    task = load_task(args.task)
    out = Path(args.out) if args.out else Path("out") / task.path_name
    code, res, summary = run_search(args, task, out)
    if res is None:
        return code
    extra: dict[str, Any] = {"result": str(out), "figures": [], "playback": None}
    if res.solution is not None:
        note("writing the figures ...")
        extra["figures"] = [str(p) for p in write_plots(res.solution, task, out)]
        try:
            from maxload.show import viz
        except ImportError as exc:  # the player is optional
            note(f"no HTML playback ({exc})")
        else:
            note("writing the HTML playback ...")
            extra["playback"] = str(viz.export_html(res, out / PLAYBACK_FILE, task=task))
    if args.json:
        print_json({**summary.to_dict(), "files": extra})
    else:
        lines = [f"result:    {out}/ ({SUMMARY_FILE}, {TRAJECTORY_FILE})"]
        lines += figure_lines([Path(f) for f in extra["figures"]], "figures:  ")
        if extra["playback"]:
            uri = Path(extra["playback"]).resolve().as_uri()
            lines.append(f"playback:  {extra['playback']} - open it in a web browser: {uri}")
        lines.append(f"live view: {PROG} play {shlex.quote(str(out))}")
        lines.append(f"re-check:  {PROG} verify {shlex.quote(str(out))}")
        print_summary(args, summary, "\n".join(lines))
    if not res.success:
        note(no_payload(res))
    return code


__all__ = ["cmd_demo", "cmd_solve", "run_search"]
