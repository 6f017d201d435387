"""Benchmark of the direct multistart: the best of k local optima on ``puma-track``, and its time.

Usage::

    python benchmarks/bench_multistart.py [--task puma-track] [--starts 32] [--workers 2]
                                          [--seed 0] [--json out.json]

In one run, on a shared and loaded machine (so the ratio is the figure that
travels): one ``starts=1`` solve (the straight-line guess, the package's answer
before the multistart), then ``max_payload_direct(task, starts=K)`` on a
:class:`concurrent.futures.ProcessPoolExecutor` of ``--workers`` processes
(started and warmed before the clock: a pool is made once per session), and the
best solution's open-loop replay (:func:`maxload.verify_direct`).  Prints the
payloads, the wall times and their ratio, the basins the coarse screening found,
the refined optima, the best motion's joint ranges and the via configuration of
its start.  Because the wall times depend on the load, it also reports processor
times: of the k = 1 solve, of every job (in its worker), and their schedule on
``--workers`` cores in the pool's order (``unloaded_estimate_time``: what the
multistart takes on cores of its own).  Not a pytest test.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import maxload
from maxload.direct import max_payload_direct


def _warm(_: int) -> int:
    """Import the solver stack in a worker (what the first job would pay)."""
    import maxload.direct.multistart  # noqa: F401

    return os.getpid()


def _makespan(costs: list[float], workers: int) -> float:
    """Finish time of jobs taken in order by the first free of ``workers`` (a pool's FIFO)."""
    free = [0.0] * workers
    for c in costs:
        i = min(range(workers), key=free.__getitem__)
        free[i] += c
    return max(free) if costs else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="puma-track")
    ap.add_argument("--starts", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="write the figures to this file")
    args = ap.parse_args()
    task = maxload.load_task(args.task)

    max_payload_direct(task, 10)  # imports CasADi/IPOPT in this process before any clock
    t0, c0 = time.perf_counter(), time.process_time()
    one = max_payload_direct(task)
    t_one, cpu_one = time.perf_counter() - t0, time.process_time() - c0

    with ProcessPoolExecutor(args.workers) as pool:
        pids = set(pool.map(_warm, range(4 * args.workers)))
        t0, c0 = time.perf_counter(), time.process_time()
        best = max_payload_direct(task, starts=args.starts, executor=pool, seed=args.seed)
        t_multi, cpu_parent = time.perf_counter() - t0, time.process_time() - c0
    rec = best.multistart
    # processor time of every solve, scheduled as the pool takes them: the wall time the
    # multistart would take on `workers` cores of its own
    fine = rec.stage("fine")
    first = [fine[0].process_time] + [o.process_time for o in rec.stage("coarse")]
    refined = [o.process_time for o in fine[1:]]
    cpu_wall = _makespan(first, args.workers) + _makespan(refined, args.workers) + cpu_parent
    ver = maxload.verify_direct(best, task)
    start = next((o for o in rec.optima if o.label == rec.best and o.via is not None), None)
    coarse = rec.stage("coarse")
    load = os.getloadavg()
    out = {
        "task": task.name,
        "starts": rec.starts,
        "seed": rec.seed,
        "workers": len(pids),
        "load_average_1min": load[0],
        "k1_payload": float(one.payload),
        "k1_time": t_one,
        "payload": float(best.payload),
        "claim": best.claim,
        "best_start": rec.best,
        "best_via_deg": None if start is None else np.degrees(start.via).round(1).tolist(),
        "time": t_multi,
        "ratio": t_multi / t_one,
        "coarse_solve_time_sum": float(sum(o.time for o in coarse)),
        "k1_process_time": cpu_one,
        "jobs_process_time_sum": float(sum(first) + sum(refined)),
        "parent_process_time": cpu_parent,
        "unloaded_estimate_time": cpu_wall,
        "unloaded_estimate_ratio": cpu_wall / cpu_one,
        "coarse_basins": [round(b, 4) for b in rec.basins("coarse")],
        "coarse_converged": sum(o.success for o in coarse),
        "fine": [(o.label, round(o.payload, 4), o.success) for o in rec.stage("fine")],
        "fine_spread": rec.spread("fine"),
        "q_max_deg": np.degrees(best.q.max(axis=1)).round(1).tolist(),
        "q_min_deg": np.degrees(best.q.min(axis=1)).round(1).tolist(),
        "replay_passed": bool(ver.passed),
        "replay_final_error": float(ver.final_error),
        "replay_message": ver.message,
        "replay_point_bound_violation": float(ver.point_bound_violation),
        "replay_point_base_bound_violation": float(ver.point_base_bound_violation),
    }
    for key, val in out.items():
        print(f"{key:>36}: {val}")
    if args.json:  # with every local optimum (start, mesh, payload, status, via)
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({**out, "record": rec.summary()}, fh, indent=1)


if __name__ == "__main__":
    main()
