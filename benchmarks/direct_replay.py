"""The direct answer's replay under each option: limit, replay errors, growth, time.

Usage::

    python benchmarks/direct_replay.py TASK [--nodes 100] [--method trapezoidal]
        [--smoothing 1e-3] [--kind rate] [--no-limits] [--out results.jsonl]

One configuration per call (the real-arm tasks take minutes each on Hermite–Simpson
meshes); prints one JSON line and appends it to ``--out``.  ``docs/direct-replay.md``
tabulates its output: the direct limit [kg], IPOPT's iterations, the solve's wall time
[s], the smoothness Φ, the active joint limits, and from
:func:`maxload.verification.verify_direct` the replay's error from x₀, the segment error
and count, the linearised growth, the first-order predicted error and the largest defect.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import maxload
from maxload.direct.solve import max_payload_direct
from maxload.task import DirectSettings
from maxload.verification import verify_direct


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--nodes", type=int, default=100)
    parser.add_argument("--method", default="trapezoidal")
    parser.add_argument("--smoothing", type=float, default=1e-3, help="ε [1]")
    parser.add_argument("--kind", default="rate", choices=["rate", "effort"])
    parser.add_argument("--no-limits", action="store_true", help="no joint limits")
    parser.add_argument("--out", default=None, help="append the JSON line to this file")
    args = parser.parse_args()
    task = maxload.load_task(args.task)
    if args.no_limits:
        task = dataclasses.replace(task, direct=DirectSettings(False, False))
    t0 = time.perf_counter()
    res = max_payload_direct(
        task, args.nodes, method=args.method, torque_smoothing=args.smoothing, smoothing=args.kind
    )
    solve = time.perf_counter() - t0
    t0 = time.perf_counter()
    check = verify_direct(res, task)
    row = {
        "task": args.task,
        "nodes": args.nodes,
        "method": args.method,
        "torque_smoothing": args.smoothing,
        "smoothing": args.kind,
        "limits": not args.no_limits,
        "payload": res.payload,
        "success": res.success,
        "iterations": res.iterations,
        "solve_time": solve,
        "smoothness": res.smoothness,
        "active_limits": [(a["joint"], a["kind"], a["side"]) for a in res.active_limits],
        "final_error": check.final_error,
        "segment_error": check.segment_error,
        "segments": check.segments,
        "growth": check.growth,
        "predicted_error": check.predicted_error,
        "max_defect": check.max_defect,
        "passed": check.passed,
        "verify_time": time.perf_counter() - t0,
    }
    line = json.dumps(row)
    print(line)
    if args.out:
        with open(args.out, "a", encoding="utf-8") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
