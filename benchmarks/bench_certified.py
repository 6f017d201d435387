"""The default certified search against one direct NLP solve of the same task.

For each task: one maximum-payload direct NLP solve (``max_payload_direct`` at the
search's own node count, timed alone), then the default search of ``maxload solve``
(``max_payload(task)``: robust, certified, bracketed from the direct limit), and
the table row: direct limit, certified payload, the gap, probes, wall time and its
ratio to the one direct solve, measured in the same run.  The probes of each search
are listed below the table (payload, outcome, time, first attempt).

Usage::

    python benchmarks/bench_certified.py [--tasks ur5-track-gravity ...] [--out FILE]
                                         [--save DIR] [--repeats K]

``--save DIR`` also writes each search's result directory, ``DIR/NAME`` (NAME the task's name; what
``maxload solve TASK --out DIR/TASK`` writes: ``maxload plot``, ``html`` and
``verify`` read it; ``examples/gallery.py --results DIR`` draws from it).

``--repeats K`` times the direct solve and the search K times each and reports the
medians (and the ratio of the medians); the answer is the last run's (they are the same).

Not part of the test suite; the machine's load moves the times, the ratio less so.
"""

from __future__ import annotations

import argparse
import logging
import platform
from pathlib import Path

import pinocchio as pin
import scipy
from run_benchmarks import median_time  # benchmarks/ is on sys.path when run as a script

import maxload
from maxload.direct import DEFAULT_NODES
from maxload.direct.nlp import max_payload_direct
from maxload.search.payload import CERTIFY_GAP

DEFAULT_TASKS = (
    "ur5-track-gravity",
    "panda-planar-gravity",
    "tiago-planar-gravity",
    "wheeled-3link-strong",
    "wheeled-2link",
)


def bench(name: str, save: Path | None = None, repeats: int = 1) -> tuple[str, list[str]]:
    """The table row of one task and the lines listing its probes (``save``: result dirs)."""
    task = maxload.load_task(name)
    t_direct, d = median_time(lambda: max_payload_direct(task, DEFAULT_NODES), repeats)
    t_search, res = median_time(lambda: maxload.max_payload(task), repeats)
    verified = res.solution is not None and maxload.verify(res.solution, task).passed
    if save is not None:
        from maxload.results import write_result

        write_result(
            save / task.name,
            res,
            task,
            timings={"total": t_search},
            command=["python", "benchmarks/bench_certified.py", "--tasks", name],
        )
    direct = res.direct_payload if res.direct_payload is not None else d.payload
    gap = (direct - res.payload) / direct if res.success else float("nan")
    cert = getattr(res, "certified", None)
    row = (
        f"| `{name}` | {d.payload:.3f} kg ({t_direct:.1f} s) | "
        + (f"{res.payload:.3f} kg" if res.success else "none")
        + (f" | {100 * gap:+.1f} %" if res.success else " | —")
        + f" | {'yes' if cert else 'no'} | {len(res.history)} | "
        f"{t_search:.1f} s | {t_search / t_direct:.1f} | {'yes' if verified else 'no'} |"
    )
    probes = [f"- `{name}`: {res.message}"]
    for p in res.history:
        first = p.attempts[0]["strategy"] if p.attempts else "proof"
        probes.append(
            f"  - {p.value:.4g} kg: {p.outcome} ({p.time:.1f} s, {first}, "
            f"{len(p.attempts)} attempts, {p.nodes} nodes)"
        )
    return row, probes


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=list(DEFAULT_TASKS))
    ap.add_argument("--out", type=Path, help="also write the table to this file")
    ap.add_argument("--log", action="store_true", help="log the search (INFO)")
    ap.add_argument("--save", type=Path, help="write each search's result directory DIR/TASK")
    ap.add_argument("--repeats", type=int, default=1, help="median of K timings (default 1)")
    args = ap.parse_args(argv)
    if args.log:
        logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    lines = [
        "## The default certified search against one direct NLP solve",
        "",
        f"maxload {maxload.__version__}, Pinocchio {pin.__version__}, SciPy {scipy.__version__}, "
        f"Python {platform.python_version()}; direct NLP on {DEFAULT_NODES} nodes. "
        f"Certified: within {100 * CERTIFY_GAP:g} % of the direct limit. Wall times on this "
        "machine; the ratio is the search's time over the one direct solve's, same run"
        + (f" (medians of {args.repeats} runs each)." if args.repeats > 1 else "."),
        "",
        "| task | direct limit (one solve) | certified search | gap | certified | probes | "
        "time | ratio | verified |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    details: list[str] = ["", "Probes:", ""]
    for name in args.tasks:
        row, probes = bench(name, args.save, args.repeats)
        lines.append(row)
        details += probes
        print(row, flush=True)
    text = "\n".join(lines + details) + "\n"
    print(text)
    if args.out is not None:
        args.out.write_text(text, encoding="utf-8")
    return text


if __name__ == "__main__":
    main()
