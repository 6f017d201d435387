"""The TPBVP Jacobian's two methods and the NLP Hessian, timed in the same run.

For each task the min-cost direct guess at a payload is solved once; the TPBVP is then
solved from it with ``jacobian_method = "differences"`` (the dynamics re-evaluated per
column) and ``"linearised"`` (:mod:`maxload.indirect.jacobian`), and one Jacobian call
at the first solution's mesh is timed with each.  The report gives both times, their
ratio, and whether the two solves end on the same solution (nodes, J).

Run::

    PYTHONPATH=src python benchmarks/bench_jacobian.py [--tasks NAME:PAYLOAD ...]
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np

import maxload
from maxload.direct import solve_min_cost_guess
from maxload.indirect import pmp
from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.pmp import build_problem

DEFAULT = ["wheeled-2link:10", "ur5-track-gravity:26.875", "panda-planar-gravity:15.125"]
#: Jacobian calls timed per method (the best of them is reported) [1].
REPEAT = 3


def _jacobian_time(task, payload, guess, method: str) -> float:
    prob = build_problem(task, payload)
    prob.jacobian_method = method
    t, y = guess
    best = np.inf
    for _ in range(REPEAT):
        prob.forget()
        t0 = time.perf_counter()
        prob.jac(t, y)
        best = min(best, time.perf_counter() - t0)
    return best


def bench(name: str, payload: float) -> dict:
    task = maxload.load_task(name)
    g = solve_min_cost_guess(task, payload)
    row = {"task": name, "payload": payload, "guess nodes": int(g.nodes)}
    nodes = None
    for method in pmp.JACOBIAN_METHODS:
        pmp.JACOBIAN_METHOD = method
        t0 = time.perf_counter()
        r = solve_tpbvp(task, payload, g, strategy="direct guess")
        row[f"{method} solve"] = time.perf_counter() - t0
        row[f"{method} result"] = (bool(r.success), int(r.nodes), float(r.cost))
        if nodes is None:
            nodes = (r.raw.x, r.raw.y)  # the first solution's mesh, for the Jacobian timing
    pmp.JACOBIAN_METHOD = pmp.JACOBIAN_METHODS[0]
    for method in pmp.JACOBIAN_METHODS:
        row[f"{method} jac"] = _jacobian_time(task, payload, nodes, method)
    return row


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=DEFAULT, help="NAME:PAYLOAD [kg]")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    lines = [
        "| task | payload | TPBVP solve, differences | linearised | ratio | "
        "one Jacobian, differences | linearised | ratio | same solution |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for spec in args.tasks:
        name, payload = spec.split(":")
        r = bench(name, float(payload))
        a, b = r["differences result"], r["linearised result"]
        same = a[0] and b[0] and a[1] == b[1] and abs(a[2] - b[2]) <= 1e-6 * abs(a[2])
        lines.append(
            f"| `{name}` | {float(payload):g} kg | {r['differences solve']:.2f} s | "
            f"{r['linearised solve']:.2f} s | "
            f"{r['differences solve'] / r['linearised solve']:.2f} | "
            f"{1e3 * r['differences jac']:.0f} ms | {1e3 * r['linearised jac']:.0f} ms | "
            f"{r['differences jac'] / r['linearised jac']:.2f} | "
            f"{'yes' if same else f'no ({a[1]} vs {b[1]} nodes)'} |"
        )
        print(lines[-1], flush=True)
    return "\n".join(lines)


if __name__ == "__main__":
    print(main())
