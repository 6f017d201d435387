"""Benchmark of the sweep: serial against 2 workers, and the Dask path against the process pool.

Usage::

    python benchmarks/bench_sweep.py [--task single-link] [--final-times 0.9,1.0,1.1,1.2]
                                     [--points 200]

Part 1 runs the same study (the task at the final times, the default search rule:
robust Fig. 1, certified) serially, on a process pool of 2 workers
(``maxload.sweep(workers=2)``, pool start included) and on a Dask ``LocalCluster``
of 2 one-thread worker processes (cluster start excluded, timed apart), in one
run, and checks that the three give the same payloads and brackets.

Part 2 measures the overhead per point of each executor with a work unit that
does nothing (it returns a row at once): ``--points`` points through
:func:`maxload.search.sweep.sweep` on the warm pool and on the warm cluster;
wall time / points is the cost of submitting a point, shipping it and its row,
and handling the row.  Prints one markdown table.
"""

from __future__ import annotations

import argparse
import os
import time

import maxload
from maxload.search.points import SweepPoint, SweepRow
from maxload.search.sweep import sweep as run_points
from maxload.study import ProcessPool, dask_local_cluster


def nothing(point: SweepPoint, store=None) -> SweepRow:
    """A work unit that does no work (the overhead of the executor alone)."""
    return SweepRow(final_time=float(point.final_time), key=point.key)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _answers(result) -> list:
    return [(r.key, r.payload, r.bracket) for r in result]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="single-link")
    ap.add_argument("--final-times", default="0.9,1.0,1.1,1.2")
    ap.add_argument("--points", type=int, default=200)
    args = ap.parse_args()
    tfs = [float(x) for x in args.final_times.split(",")]
    task = maxload.load_task(args.task)
    n = len(tfs)
    load = os.getloadavg()[0]

    serial, t_serial = _timed(lambda: maxload.sweep(task, final_times=tfs))
    pooled, t_pool = _timed(lambda: maxload.sweep(task, final_times=tfs, workers=2))
    t0 = time.perf_counter()
    with dask_local_cluster(2) as client:
        t_cluster = time.perf_counter() - t0
        dasked, t_dask = _timed(lambda: maxload.sweep(task, final_times=tfs, executor=client))
        ex = client.get_executor(pure=False)
        points = [SweepPoint(document={}, final_time=1.0, key=f"p{i}") for i in range(args.points)]
        run_points(points[:4], executor=ex, run=nothing)  # warm: the function is shipped once
        _, t_dask_nothing = _timed(lambda: run_points(points, executor=ex, run=nothing))
    pool = ProcessPool(2)
    try:
        _, t_pool_start = _timed(lambda: run_points(points[:4], executor=pool.current, run=nothing))
        _, t_pool_nothing = _timed(lambda: run_points(points, executor=pool.current, run=nothing))
    finally:
        pool.shutdown()
    same = _answers(serial) == _answers(pooled) == _answers(dasked)

    print(f"task {args.task}, {n} final times {tfs} s, default rule (robust Fig. 1, certified); ")
    print(f"machine: {os.cpu_count()} cores, load average {load:.1f} at the start\n")
    print("| run | wall [s] | per point [s] | vs serial |")
    print("|---|---:|---:|---:|")
    print(f"| serial | {t_serial:.2f} | {t_serial / n:.2f} | 1.00x |")
    print(
        f"| process pool, 2 workers (start included) | {t_pool:.2f} | {t_pool / n:.2f} | "
        f"{t_serial / t_pool:.2f}x |"
    )
    print(
        f"| Dask LocalCluster, 2 workers (start {t_cluster:.1f} s excluded) | {t_dask:.2f} | "
        f"{t_dask / n:.2f} | {t_serial / t_dask:.2f}x |"
    )
    print(f"\nsame payloads and brackets serial / pool / Dask: {same}\n")
    print(f"| executor overhead, {args.points} empty points | wall [s] | per point [ms] |")
    print("|---|---:|---:|")
    print(
        f"| process pool, 2 workers (warm; first 4 points incl. start {t_pool_start:.2f} s) | "
        f"{t_pool_nothing:.3f} | {1e3 * t_pool_nothing / args.points:.2f} |"
    )
    print(
        f"| Dask LocalCluster, 2 workers (warm) | {t_dask_nothing:.3f} | "
        f"{1e3 * t_dask_nothing / args.points:.2f} |"
    )
    extra = (t_dask_nothing - t_pool_nothing) / args.points
    print(f"\nDask costs {1e3 * extra:+.2f} ms per point more than the process pool")


if __name__ == "__main__":
    main()
