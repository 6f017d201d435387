"""Same-run A/B timing of two source trees of maxload (e.g. before and after a change).

Usage::

    git worktree add /tmp/before <commit>
    python benchmarks/ab_trees.py /tmp/before/src src [--repeats 5]

Each measurement runs in a fresh interpreter with one tree first on ``sys.path``; the two
trees alternate (A, B, A, B, ...) so that the machine's drift hits both alike, and every
figure is reported as the median of ``--repeats`` runs and as the ratio B / A.  Only the
public API is used (``load_task``, ``solve_tpbvp``, ``max_payload``), so any two versions
with that API can be compared.  Not part of the pass/fail test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

#: What is timed: label -> Python statements run after ``import maxload`` (``task`` bound).
CASES = {
    "Case 1 TPBVP at 10 kg": (
        "wheeled-2link",
        "maxload.solve_tpbvp(task, 10.0)",
    ),
    "Case 2 TPBVP at 10 kg": (
        "puma-track",
        "maxload.solve_tpbvp(task, 10.0)",
    ),
    "Case 1 plain Fig. 1 search": (
        "wheeled-2link",
        "maxload.max_payload(task, robust=False, certify=False)",
    ),
    "Case 1 robust search": (
        "wheeled-2link",
        "maxload.max_payload(task, certify=False)",
    ),
}

_RUNNER = """
import json, sys, time
import maxload
task = maxload.load_task({task!r})
{stmt}  # warm-up: imports, caches
t0 = time.perf_counter()
out = {stmt}
elapsed = time.perf_counter() - t0
payload = getattr(out, "payload", None)
print(json.dumps({{"time": elapsed, "payload": payload}}))
"""


def _run(src: Path, task: str, stmt: str) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    code = _RUNNER.format(task=task, stmt=stmt)
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="source directory of version A (holds maxload/)")
    ap.add_argument("b", type=Path, help="source directory of version B")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    rows = [
        "| measurement | A [s] | B [s] | B / A | payload A | payload B |",
        "|---|---|---|---|---|---|",
    ]
    for label, (task, stmt) in CASES.items():
        times: dict[str, list[float]] = {"a": [], "b": []}
        payloads: dict[str, object] = {}
        for _ in range(args.repeats):
            for key in ("a", "b"):
                res = _run(getattr(args, key), task, stmt)
                times[key].append(res["time"])
                payloads[key] = res["payload"]
        ta, tb = statistics.median(times["a"]), statistics.median(times["b"])
        rows.append(
            f"| {label} | {ta:.3f} | {tb:.3f} | {tb / ta:.2f} | {payloads['a']} | {payloads['b']} |"
        )
        print(rows[-1], flush=True)
    print()
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
