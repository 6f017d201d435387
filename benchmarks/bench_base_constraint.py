"""The base drive's bound inside the Pontryagin problem against the paper's post-check.

Usage::

    python benchmarks/bench_base_constraint.py [--out /tmp/base_constraint.json]
        [--figure /tmp/base_force.png] [--direct 18.76] [--tasks puma-track puma-track-w005]
        [--starts K]

For each task and each rule (``[solver] base_constraint = "pmp"`` and
``"post-check"``) the default search (``maxload.max_payload``: robust, certified) runs
once; the script prints the payload, the bracket, the probes, the wall time and the
gaps, checks whether the two W₂ variants agree within 2 % with "pmp", and compares
each payload with a direct limit (``--direct``, default the search's own direct
limit), and gives the ratio of each search's time to one straight-line direct solve
in the same run.  ``--starts`` sets the search's direct multistart k (default the
package's, :func:`maxload.search.direct_start.default_direct_starts`).  It also draws
the base-force figure (``show.plots.base_force_figure``) of the "pmp" solution of the
first task and saves it as a PNG.  Timing belongs here, never in pass/fail tests.
"""

from __future__ import annotations

import argparse
import json
import logging
import time

import numpy as np

import maxload
from maxload.search.proofs import base_bound_ratio
from maxload.task import with_base_constraint

RULES = ("pmp", "post-check")


def with_rule(task, rule: str):
    """The task with ``[solver] base_constraint = rule``."""
    return with_base_constraint(task, rule)


def run(name: str, rule: str, starts: int | None = None) -> tuple[dict, object]:
    task = with_rule(maxload.load_task(name), rule)
    t0 = time.perf_counter()
    maxload.max_payload_direct(task)  # one straight-line solve: the unit of the ratio
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = maxload.max_payload(task, direct_starts=starts)
    wall = time.perf_counter() - t0
    sol = res.solution
    ratio = None if sol is None else base_bound_ratio(task, sol)
    row = {
        "task": name,
        "rule": rule,
        "payload": float(res.payload),
        "bracket": [float(b) for b in res.bracket],
        "probes": len(res.history),
        "feasible_probes": sum(1 for p in res.history if p.feasible),
        "outcomes": sorted({str(p.outcome) for p in res.history}),
        "time": wall,
        "one_direct_time": t_one,
        "ratio_to_one_direct": wall / t_one,
        "direct_payload": res.direct_payload,
        "direct_starts": res.direct_starts,
        "certified": res.certified,
        "gap_cause": res.gap_cause,
        "base_bound_ratio": ratio,
        "cost": None if sol is None else float(sol.cost),
        "nodes": None if sol is None else int(sol.nodes),
        "message": res.message,
    }
    return row, (task, sol)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=["puma-track", "puma-track-w005"])
    ap.add_argument("--out", default="/tmp/base_constraint.json")
    ap.add_argument("--figure", default="/tmp/base_force.png")
    ap.add_argument("--direct", type=float, default=None, help="direct limit to compare [kg]")
    ap.add_argument("--starts", type=int, default=None, help="direct multistart k")
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING)
    rows, keep = [], {}
    for name in args.tasks:
        for rule in RULES:
            row, pair = run(name, rule, args.starts)
            rows.append(row)
            keep[name, rule] = pair
            print(
                f"{name:18s} {rule:10s} {row['payload']:8.4f} kg  bracket {row['bracket']}  "
                f"probes {row['probes']:3d}  {row['time']:7.1f} s "
                f"(×{row['ratio_to_one_direct']:.0f} one direct solve)  direct "
                f"{row['direct_payload']} (k = {row['direct_starts']})  "
                f"base ratio {row['base_bound_ratio']}",
                flush=True,
            )
    summary = {}
    pmp = [r for r in rows if r["rule"] == "pmp"]
    if len(pmp) >= 2:
        a, b = pmp[0]["payload"], pmp[1]["payload"]
        summary["pmp_w2_spread"] = abs(a - b) / max(a, b)
    for r in rows:
        limit = args.direct if args.direct is not None else r["direct_payload"]
        if limit:
            r["gap_to_direct"] = (limit - r["payload"]) / limit
    summary["rows"] = rows
    with open(args.out, "w", encoding="utf-8") as fh:
        json.dump(summary, fh, indent=2, default=str)
    for r in rows:
        print(f"{r['task']:18s} {r['rule']:10s} gap to direct {r.get('gap_to_direct')}")
    if "pmp_w2_spread" in summary:
        print(f"pmp: the two W2 variants differ by {100 * summary['pmp_w2_spread']:.2f} %")
    task, sol = keep[args.tasks[0], "pmp"]
    if sol is not None:
        from maxload.show.plots import base_force_figure

        fig = base_force_figure(sol, task)
        if fig is not None:
            fig.savefig(args.figure, dpi=120)
            on = np.isclose(
                sol.base_force, sol.base_upper, rtol=0, atol=1e-6 * float(task.base_actuators.k1[0])
            )
            print(
                f"figure {args.figure}: force on its upper bound at {int(on.sum())} of "
                f"{sol.t.size} nodes"
            )


if __name__ == "__main__":
    main()
