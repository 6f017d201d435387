"""The payload search with and without its multi-arc retry, in the same run.

For each case (the default certified search of ``maxload solve`` on
``wheeled-3link-strong`` and ``wheeled-2link``, and the robust Fig. 1 search,
``bracketing="fig1"``, on ``wheeled-3link-strong``): one maximum-payload direct NLP
solve (``max_payload_direct``, timed alone), then the search *before* (retries
without ``"multi-arc"``) and *after* (the default :data:`RETRY_STRATEGIES`).  Printed
per search: payload, bracket, certified, probes, multi-arc attempts (and how many
converged to a feasible probe), wall time, its ratio to the one direct solve, and
the gap to the direct limit.

Usage::

    python benchmarks/bench_multiarc_search.py [--cases default:wheeled-2link ...]

Not part of the test suite; the machine's load moves the times, the ratio less so.
"""

from __future__ import annotations

import argparse
import logging
import time

import maxload
from maxload.direct import DEFAULT_NODES
from maxload.direct.nlp import max_payload_direct
from maxload.search.probe import MULTI_ARC, RETRY_STRATEGIES

DEFAULT_CASES = (
    "default:wheeled-3link-strong",
    "default:wheeled-2link",
    "fig1:wheeled-3link-strong",
)


def _search(task, bracketing: str, retries) -> tuple[object, float]:
    t0 = time.perf_counter()
    kwargs = {} if bracketing == "default" else {"bracketing": bracketing}
    res = maxload.max_payload(task, retries=retries, **kwargs)
    return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(DEFAULT_CASES))
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    before = tuple(r for r in RETRY_STRATEGIES if r != MULTI_ARC)
    print(
        "| search | task | retries | payload | bracket | certified | probes | multi-arc "
        "(feasible) | time | × direct | gap to direct |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in args.cases:
        bracketing, name = case.split(":")
        task = maxload.load_task(name)
        t0 = time.perf_counter()
        d = max_payload_direct(task, DEFAULT_NODES)
        t_direct = time.perf_counter() - t0
        for label, retries in (("before", before), ("after", RETRY_STRATEGIES)):
            res, took = _search(task, bracketing, retries)
            ma = [a for p in res.history for a in p.attempts if a["strategy"] == MULTI_ARC]
            ok = sum(a["status"] == "feasible" for a in ma)
            lo, hi = res.bracket
            print(
                f"| {bracketing} | {name} | {label} | {res.payload:.4g} kg | "
                f"[{lo:.4g}, {hi:.4g}) | "
                f"{getattr(res, 'certified', None)} | {len(res.history)} | {len(ma)} ({ok}) | "
                f"{took:.1f} s | {took / t_direct:.1f} | "
                f"{100 * (d.payload - res.payload) / d.payload:+.2f} % of {d.payload:.4g} kg "
                f"({t_direct:.1f} s) |",
                flush=True,
            )
            for p in res.history:
                steps = ", ".join(
                    f"{a['strategy']} {a['status']} {a['time']:.1f}s" for a in p.attempts
                )
                print(f"    {p.value:.5g} kg {p.outcome} {p.time:.1f} s: {steps}", flush=True)


if __name__ == "__main__":
    main()
