"""Single-arc against multi-arc TPBVP solves on a payload ladder just below the direct limit.

Usage::

    python benchmarks/bench_multiarc.py wheeled-3link-strong [--limit 30.13]
        [--fractions 0.98,0.99,0.995,0.998,1.0] [--nodes 100]

For each payload m = fraction × limit (the limit of the maximum-payload direct NLP,
``max_payload_direct`` at ``--nodes``, unless ``--limit`` gives it [kg]):

* the min-cost direct NLP at m (its J is the reference);
* the single-arc ``solve_tpbvp`` warm-started from the last converged single-arc solution
  (the first payload, and after a failure: from the min-cost solution at m);
* ``solve_multiarc`` warm-started from the last converged TPBVP solution of either kind,
  its structure read off that guess; when that fails, once more with the structure of the
  min-cost direct solution at m.

Printed per payload and method: converged, status, nodes, time [s], J and its relative
difference from the min-cost J, the Eq. 33 error, and whether ``verify`` passes.  Not part
of the pass/fail test suite.
"""

from __future__ import annotations

import argparse
import logging
import time

import maxload
from maxload.direct import max_payload_direct, solve_min_cost
from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.multiarc import solve_multiarc
from maxload.verification import verify


def _row(label: str, r, t: float, j_ref: float, task) -> str:
    ver = verify(r, task).passed if r.success else None
    dj = (r.cost - j_ref) / abs(j_ref)
    return (
        f"  {label:<12} ok={r.success!s:<5} status={int(r.status)} nodes={r.nodes:<6} "
        f"time={t:7.1f}s J={r.cost:.7g} (ΔJ/J {dj:+.1e}) Eq33={r.final_error:.2g} verify={ver}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("task")
    ap.add_argument("--limit", type=float, default=None, help="direct limit [kg]")
    ap.add_argument("--fractions", default="0.98,0.99,0.995,0.998,1.0")
    ap.add_argument("--nodes", type=int, default=100, help="direct NLP nodes")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    task = maxload.load_task(args.task)
    limit = args.limit
    if limit is None:
        t0 = time.perf_counter()
        limit = max_payload_direct(task, nodes=args.nodes).payload
        print(f"direct limit {limit:.5g} kg ({time.perf_counter() - t0:.1f} s)")
    last_single = last_any = None
    for frac in (float(f) for f in args.fractions.split(",")):
        mp = round(frac * limit, 6)
        t0 = time.perf_counter()
        mc = solve_min_cost(task, mp, nodes=args.nodes)
        took = time.perf_counter() - t0
        print(f"{mp:.6g} kg ({frac:g} × limit): min-cost J={mc.cost:.7g} ({took:.1f} s)")
        t0 = time.perf_counter()
        single = solve_tpbvp(task, mp, guess=last_single if last_single is not None else mc)
        print(_row("single-arc", single, time.perf_counter() - t0, mc.cost, task))
        t0 = time.perf_counter()
        first = single if single.success else mc
        multi = solve_multiarc(task, mp, last_any if last_any is not None else first)
        label = "multi-arc"
        if not multi.success:
            print(_row(label, multi, time.perf_counter() - t0, mc.cost, task))
            print(f"    {multi.message}")
            t0 = time.perf_counter()
            guess = last_any if last_any is not None else mc
            multi = solve_multiarc(task, mp, guess, structure=mc)
            label = "multi (dir.)"
        print(_row(label, multi, time.perf_counter() - t0, mc.cost, task))
        if not multi.success:
            print(f"    {multi.message}")
        if single.success:
            last_single = single
        for r in (multi, single):
            if r.success:
                last_any = r
                break


if __name__ == "__main__":
    main()
