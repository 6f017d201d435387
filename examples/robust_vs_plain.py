"""Plain Fig. 1 search against the robust, certified search, as a Markdown table.

For each task: the plain rule (the first solver failure counts,
``max_payload(task, robust=False)``), the robust search from m_p,min with certification
(``max_payload(task, certify=True, bracketing="fig1")``: retries before a failure counts, proofs of
infeasibility, the direct method's limit, a resumed search when that limit is
more than 2 % above), and the same with direct bracketing
(``bracketing="direct"``: the first probe on Fig. 1's final grid just below the
direct limit, from the direct solution).  The table gives the payload, the bracket, the probes,
the retries, the wall time, the direct limit and what is left of the gap.

Usage::

    python examples/robust_vs_plain.py [--tasks wheeled-3link-strong wheeled-2link puma-track]
                                       [--accuracy E] [--out FILE]

Headless; prints the table (and writes it to ``--out`` when given).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy

import maxload

DEFAULT_TASKS = ("wheeled-3link-strong", "wheeled-2link", "puma-track")


#: The searches compared: label, max_payload keyword arguments.
SEARCHES = (
    ("plain Fig. 1", {"robust": False, "certify": False}),
    # Fig. 1 from m_p,min pinned: the default bracketing of a certified search is "direct"
    ("robust, certified", {"certify": True, "bracketing": "fig1"}),
    ("robust, direct bracketing, certified", {"certify": True, "bracketing": "direct"}),
)


def run(task: maxload.Task, options: dict, accuracy: float | None) -> dict:
    """One search and what the table shows of it."""
    t0 = time.perf_counter()
    res = maxload.max_payload(task, accuracy=accuracy, **options)
    wall = time.perf_counter() - t0
    verified = res.solution is not None and maxload.verify(res.solution, task).passed
    return {"result": res, "time": wall, "verified": verified}


def fmt_kg(x: float | None, digits: int = 4) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{x:.{digits}g} kg"


def row(name: str, label: str, out: dict, direct: float | None) -> str:
    res = out["result"]
    lo, hi = res.bracket
    top = f"{hi:.4g}" + (" (proved)" if res.bracket_proved else "")
    if direct is not None and res.success:
        gap = f"{100 * (direct - res.payload) / res.payload:+.1f} %"
        if res.gap_cause:
            gap += f" ({res.gap_cause})"
    else:
        gap = "—"
    return (
        f"| `{name}` | {label} | {fmt_kg(res.payload)} | [{lo:.4g}, {top}] | {res.probes} | "
        f"{res.retries} | {out['time']:.1f} s | {fmt_kg(direct)} | {gap} | "
        f"{'yes' if out['verified'] else 'no'} |"
    )


def comparison(tasks: list[str], accuracy: float | None = None) -> list[str]:
    """The Markdown table (and notes) of :data:`SEARCHES` on each task."""
    lines = [
        f"maxload {maxload.__version__}, Pinocchio {pin.__version__}, NumPy {np.__version__}, "
        f"SciPy {scipy.__version__}, Python {platform.python_version()}; "
        f"{time.strftime('%Y-%m-%d')}. Wall times on this machine.",
        "",
        "| task | search | payload | bracket [kg] | probes | retries | time | direct limit "
        "| gap to direct | verified |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for name in tasks:
        task = maxload.load_task(name)
        runs = [(label, run(task, options, accuracy)) for label, options in SEARCHES]
        direct = runs[1][1]["result"].direct_payload
        lines += [row(name, label, out, direct) for label, out in runs]
        if runs[1][1]["result"].gap_message:
            notes.append(f"- `{name}`: {runs[1][1]['result'].gap_message}.")
    return lines + (["", *notes] if notes else [])


def main(argv: list[str] | None = None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(DEFAULT_TASKS))
    parser.add_argument("--accuracy", type=float, default=None, help="search accuracy e [kg]")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    text = "\n".join(comparison(args.tasks, args.accuracy)) + "\n"
    if args.out is not None:
        args.out.write_text(text, encoding="utf-8")
    print(text, end="")
    return text


if __name__ == "__main__":
    main()
