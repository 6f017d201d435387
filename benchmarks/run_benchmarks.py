"""Benchmarks of maxload; writes BENCHMARKS.md.

Usage::

    python benchmarks/run_benchmarks.py [--repeats 5] [--out BENCHMARKS.md] [--quick]

Every figure is a median of ``--repeats`` runs, and every optimisation is
reported as a ratio against its own baseline measured in the same run (these
machines are noisy).  Not part of the pass/fail test suite.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import platform
import pstats
import statistics
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from closed_form_case1 import ClosedFormCase1, closed_form_task  # noqa: E402

import maxload  # noqa: E402
from maxload.indirect.bvp import solve_tpbvp  # noqa: E402
from maxload.indirect.pmp import build_problem  # noqa: E402
from maxload.task import task_from_dict, with_base_constraint  # noqa: E402


def paper_task(name: str):
    """The bundled task under the paper's base-drive rule: the TPBVP ignores the base
    drive and the search checks it (``base_constraint = "post-check"``, §5.2), so the
    figures reproduced here stay those of the paper's method."""
    return with_base_constraint(maxload.load_task(name), "post-check")


#: Development log: each optimisation with the Case 1 / Case 2 payloads before and after
#: (measured with the full searches when the change was made; not re-run by this script).
OPTIMISATION_LOG = [
    "## Optimisation log (payloads before → after each change)",
    "",
    "| change | Case 1 solve (10 kg) | Case 1 search | Case 1 payload | Case 2 payload |",
    "|---|---|---|---|---|",
    "| first version: FD Jacobian columns for (q, v), analytic costate columns | 1.0 s | "
    "35–68 s | 10.9–12.2 kg | — |",
    "| costate columns by differences too (the analytic block missed ∂(∂τ/∂q)/∂p₂ through "
    "the acceleration: a correctness fix, not a speed-up) | 0.35 s | 39 s | 23.875 kg | "
    "14.875 kg |",
    "| warm starts coarsened to ≤ 300 nodes; failed bracket end re-probed from the best | "
    "0.35 s | 25 s | 23.875 kg | 14.875 kg |",
    "| heading as a vectorised cubic Hermite spline (solve_ivp's dense output loops in "
    "Python); M, τ₀ reused for costate columns | 0.24 s | 18 s | 23.875 kg | 14.875 kg |",
    "| no per-node fancy indexing in ReducedDynamics | 0.20 s | 15 s | 23.875 kg | 14.875 kg |",
    "| probes capped at 1000 mesh nodes (feasible solutions need ≤ 400); preallocated "
    "single-point f for verification | 0.20 s | 11–14 s | 23.875 kg | 14.875 kg |",
    "| the robust search becomes the default: retries near the bracket, proofs from "
    "the direct NLP | 0.17 s | 7.5 s (12 probes) | 23.875 kg | 14.875 kg |",
    "| jac recalls the f that solve_bvp evaluated at the same nodes / midpoints | 0.154 s | "
    "— | 23.875 kg | 14.875 kg |",
    "| verification: fused open-loop RHS, one base-motion evaluation per call, dgesv, scalar "
    "base-motion paths (verify 125 → 36 ms, bit-identical; `benchmarks/bench_verify.py`) | "
    "0.154 s | 6.2–6.8 s | 23.875 kg | 14.875 kg |",
    "| velocity columns of jac reuse M (CRBA skipped) | ≈ 8 % less by the minimum of 15 | — "
    "| 23.875 kg | 14.875 kg |",
    '| `bracketing="direct"`: direct limit, then one probe on Fig. 1\'s grid below it '
    "(guess on 41 nodes: 164 took 1.45 s instead of 0.42 s) | — | 1.0–1.2 s (2 probes) | "
    "23.875 kg | 14.875 kg |",
    "| warm starts coarsened to ≤ 60 nodes instead of 300 (plain Fig. 1, same run: Case 1 "
    "4.5 → 3.2 s, Case 2 3.7 → 1.9 s; puma-track-w005 13.625 → 13.75 kg and the plain rule "
    "on wheeled-3link-strong 24.5 → 22.0 kg, robust 29.9 → 30.1 kg: a solver-dependent rule "
    "moves with the solver's guesses, every result verified) | — | see above | 23.875 kg | "
    "14.875 kg |",
    "| solve_bvp run one mesh at a time, with its own refinement rule (bit-identical: "
    "`test_mesh_by_mesh_run_is_solve_bvp_bit_for_bit`), so that a diverging run stops "
    "(status 6: residual > 1000 and ×10 in one refinement) instead of tripling its mesh up "
    "to max_nodes; a right-hand side at the point just evaluated is recalled (solve_bvp "
    "evaluates its guess twice) | — | plain Fig. 1 3.08 → 2.38 s (minimum of 3, interleaved) "
    "| 23.875 kg | 14.875 kg |",
    "| cold-start mesh 41 → 21 nodes, warm starts ≤ 30 nodes instead of 60 (RHS node "
    "evaluations of the plain Case 1 search 90.7k → 54.1k, puma-track 49.0k → 39.0k; "
    "puma-track-w005 13.75 → 13.625 kg: its 13.75 kg motion now fails the base-drive "
    "post-check by 0.09–0.15 % of the stall force, inside the collocation tolerance; "
    "wheeled-3link-strong plain 22.0 → 24.6 kg, robust 30.1 kg both) | 0.133 → 0.111 s | "
    "see the session table | 23.875 kg | 14.875 kg |",
    "| direct NLP callbacks: Pinocchio outputs stacked, products with the multipliers "
    "vectorised over the points, the Jacobian's derivatives reused by the Hessian at the "
    "same iterate (bit-identical payloads and IPOPT iterations; `benchmarks/bench_direct.py`: "
    "one solve 305 → 124 ms on Case 1, 456 → 161 ms on puma-track) | — | robust search: the "
    "proofs' NLP solves | 23.875 kg | 14.875 kg |",
    "| end game of the mesh refinement: when no interval is above 100 tol and at most 16 "
    "are above tol, each is split in 4 instead of 2 (the torque switches are kinks of the "
    "right-hand side: one node per mesh iteration halves them one Newton solve at a time; "
    "Newton/mesh iterations of a plain search: Case 1 86 → 64, puma-track 79 → 55) | "
    "0.116 → 0.086 s | plain Fig. 1 1.85 → 1.42 s (minimum of 2–3, interleaved) | 23.875 kg "
    "| 14.875 kg |",
    "| *tried, not kept* (one-off prototype measurements): a Gauss–Newton Jacobian (costate "
    "rows without the second derivatives; free) speeds puma-track's search 1.86 → 1.45 s "
    "but Case 1's plain search collapses to 9.25 kg, and keeping all but the p₂ columns "
    "exact still gives 22.875 kg: Newton needs the exact Jacobian here; a secant predictor "
    "for warm starts (no fewer Newton iterations: 86 → 89); splitting bad intervals in "
    "⌈√(r/tol)⌉ parts instead of solve_bvp's 2 or 3 (more nodes, slower); a K-copy "
    "batched Pinocchio model (below); the Newton matrix's midpoint Jacobians as means of "
    "the nodal ones (interleaved A/B of 5 in `run_benchmarks.py` on 2026-12-15 before it "
    "was removed: one Case 1 solve 0.100 → 0.093 s and puma-track's search ×0.90, but the "
    "plain Case 1 search ×1.23, its RHS node evaluations 56k → 108k: Newton converges "
    "more slowly with the inexact matrix) | — | — | — | — |",
    "",
]


def median_time(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def solve_stats(task, payload, repeats, **kw) -> dict:
    t, r = median_time(lambda: solve_tpbvp(task, payload, **kw), repeats)
    return {
        "time": t,
        "nodes": r.nodes,
        "newton": sum(a["iterations"] for a in r.attempts),
        "rhs": r.n_rhs,
        "jac": r.n_jac,
        "success": r.success,
        "attempts": len(r.attempts),
    }


#: The searches compared (plain and robust Fig. 1, direct bracketing), uncertified: label,
#: options.  ``max_payload`` certifies by default; the certificate is timed separately.
SEARCH_VARIANTS = (
    ("plain Fig. 1", {"robust": False, "certify": False}),
    ("robust Fig. 1", {"certify": False}),
    ("robust, direct bracketing", {"bracketing": "direct", "certify": False}),
)


def search_stats(task, repeats, **options) -> dict:
    t, r = median_time(lambda: maxload.max_payload(task, **options), repeats)
    return {
        "time": t,
        "payload": r.payload,
        "bracket": r.bracket,
        "probes": r.probes,
        "retries": r.retries,
        "direct": r.direct_payload,
        "newton": sum(p.iterations for p in r.history),
    }


#: Gravity of the mounted-arm tasks [m/s²].  With 9.81 m/s² along −z the UR5 task's TPBVP
#: stops converging between 5 and 7 m/s² (by continuation in g), even without torque bounds:
#: the extremals change character (the elbow swings through several radians); like Case 2 in
#: the paper's setting, the scaling series runs in a horizontal plane of no gravity.
GRAVITY = [0.0, 0.0, 0.0]


def mounted_tasks(tmp: Path) -> dict:
    """UR5 on a track and Panda on the planar base, with reachable joint boundary conditions."""
    ur5 = tmp / "ur5_track.urdf"
    maxload.model.mount("ur5", base="track", save_to=ur5)
    panda = tmp / "panda_planar.urdf"
    maxload.model.mount("panda", base="planar", save_to=panda)
    common = {
        "final_time": 2.0,
        "cost": {},
        "accuracy": {"epsilon": 1e-4},
        "search": {"payload_min": 1.0, "accuracy": 0.25, "step": 4.0},
    }
    ur5_doc = {
        **common,
        "name": "ur5-track",
        "robot": {
            "urdf": str(ur5),
            "payload_frame": "tool0",
            "base_joints": ["track"],
            "gravity": GRAVITY,
        },
        "base_motion": {"type": "track", "start": [0.0], "end": [0.5]},
        "boundary": {
            "q0": [0.0, -1.2, 1.2, -1.5, -1.57, 0.0],
            "qf": [1.2, -1.0, 0.9, -1.4, -1.57, 0.3],
        },
        "actuators": {
            "stall_torque": [150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
            "no_load_speed": [3.15] * 6,
        },
        "cost": {"W2": [0.01] * 6, "R": [1e-4] * 6},
    }
    panda_doc = {
        **common,
        "name": "panda-planar",
        "robot": {
            "urdf": str(panda),
            "payload_frame": "panda_hand_tcp",
            "base_joints": ["base_x", "base_y", "base_yaw"],
            "gravity": GRAVITY,
        },
        "base_motion": {
            "type": "differential-drive",
            "start": [0.0, 0.0],
            "end": [0.6, 0.2],
            "offset": 0.4,
        },
        "boundary": {
            "q0": [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
            "qf": [0.8, 0.2, 0.0, -1.6, 0.0, 1.9, 0.8],
        },
        "actuators": {
            "stall_torque": [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
            "no_load_speed": [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
        },
        "cost": {"W2": [0.01] * 7, "R": [1e-4] * 7},
    }
    return {
        "ur5-track": task_from_dict(ur5_doc, source=str(ur5)),
        "panda-planar": task_from_dict(panda_doc, source=str(panda)),
    }


def profile_top(fn, n: int = 8) -> str:
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(n)
    lines = [ln for ln in s.getvalue().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("ncalls"))
    return "\n".join(lines[start : start + n + 1])


#: The parts of a search whose cumulative time :func:`search_breakdown` reports:
#: label → (file name ending, function name).
SEARCH_PARTS = {
    "TPBVP solves (solve_bvp)": ("maxload/bvp.py", "solve_tpbvp"),
    "  of which: reduced dynamics (Pinocchio calls)": ("maxload/dynamics.py", "evaluate"),
    "  of which: sparse LU of the collocation system": ("", "gstrf"),
    "open-loop verifications": ("maxload/verification.py", "verify"),
    "direct NLP (proofs)": ("maxload/direct.py", "max_payload_direct"),
}


def search_breakdown(fn) -> tuple[float, dict]:
    """Total time of ``fn()`` under cProfile and the cumulative time of :data:`SEARCH_PARTS`."""
    pr = cProfile.Profile()
    pr.enable()
    t0 = time.perf_counter()
    fn()
    total = time.perf_counter() - t0
    pr.disable()
    stats = pstats.Stats(pr).stats  # (file, line, name) -> (cc, nc, tt, ct, callers)
    parts = {}
    for label, (file_end, name) in SEARCH_PARTS.items():
        cum = [
            v[3]
            for (f, _line, fname), v in stats.items()
            if (fname == name or (fname.startswith("<built-in") and name in fname))
            and f.endswith(file_end)
        ]
        parts[label] = max(cum) if cum else 0.0
    return total, parts


def pinocchio_floor(task, ref, repeats: int, nodes: int = 200) -> dict:
    """Per node: the bare Pinocchio calls of one RHS evaluation against the whole evaluation [s].

    One RHS evaluation of the PMP problem makes three C++ calls per node (RNEA at zero arm
    acceleration, CRBA, RNEA derivatives at the actual one); timed here in a bare loop
    against ``PMPProblem.rhs`` on the same nodes (minimum of ``repeats`` × 20 calls).
    """
    robot = task.robot
    model, data = robot.model, robot.data
    prob = build_problem(task, 10.0)
    t = np.linspace(0.0, task.final_time, nodes)
    y = ref.raw.sol(t)
    qr, vr, ar = prob.dynamics.base_states(t)
    Q = np.zeros((nodes, robot.nq))
    V = np.zeros((nodes, robot.nv))
    A = np.zeros((nodes, robot.nv))
    Q[:, robot.base_q], Q[:, robot.arm_q] = qr.T, y[: task.m].T
    V[:, robot.base_v], V[:, robot.arm_v] = vr.T, y[task.m : 2 * task.m].T
    A[:, robot.base_v] = ar.T

    def bare():
        for k in range(nodes):
            pin.rnea(model, data, Q[k], V[k], A[k])
            pin.crba(model, data, Q[k])
            pin.computeRNEADerivatives(model, data, Q[k], V[k], A[k])

    out = {}

    def rhs():
        prob.forget()  # an evaluation, not a recall of the last one
        prob.rhs(t, y)

    for name, fn in (("pinocchio", bare), ("rhs", rhs)):
        best = np.inf
        for _ in range(max(repeats, 3)):
            t0 = time.perf_counter()
            for _ in range(20):
                fn()
            best = min(best, (time.perf_counter() - t0) / 20 / nodes)
        out[name] = best
    return out


class WorkCounter:
    """Right-hand-side and Jacobian node evaluations of every PMP problem, while active.

    A deterministic measure of a search's work (the wall times on this machine are noisy):
    ``rhs`` counts nodes at which the right-hand side was evaluated (recalled points not
    counted), ``jac`` nodes at which a Jacobian was.
    """

    def __init__(self) -> None:
        self.rhs = 0
        self.jac = 0

    def __enter__(self) -> WorkCounter:
        from maxload.indirect.pmp import PMPProblem

        self._saved = PMPProblem.rhs, PMPProblem.jac
        rhs, jac = self._saved
        counter = self

        def counted_rhs(prob, t, y):
            before = prob.counters["rhs_nodes"]
            out = rhs(prob, t, y)
            counter.rhs += prob.counters["rhs_nodes"] - before
            return out

        def counted_jac(prob, t, y):
            counter.jac += np.size(t)
            return jac(prob, t, y)

        PMPProblem.rhs, PMPProblem.jac = counted_rhs, counted_jac
        return self

    def __exit__(self, *exc) -> None:
        from maxload.indirect.pmp import PMPProblem

        PMPProblem.rhs, PMPProblem.jac = self._saved


def ab_variants(run, variants: dict, repeats: int) -> dict:
    """Interleaved A/B: ``run()`` under each variant's settings, ``repeats`` rounds.

    ``variants`` maps a label to a callable that applies its settings and returns a callable
    undoing them.  Returns label → dict(time (median) [s], min [s], work, out).
    """
    times: dict = {k: [] for k in variants}
    out: dict = {}
    for _ in range(repeats):
        for label, apply in variants.items():
            undo = apply()
            try:
                with WorkCounter() as wc:
                    t0 = time.perf_counter()
                    res = run()
                    times[label].append(time.perf_counter() - t0)
            finally:
                undo()
            out[label] = {"out": res, "rhs": wc.rhs, "jac": wc.jac}
    for label in variants:
        out[label]["time"] = statistics.median(times[label])
        out[label]["min"] = min(times[label])
    return out


def _setting(obj, name: str, value):
    """A variant that sets ``obj.name = value`` (and its undo)."""

    def apply():
        old = getattr(obj, name)
        setattr(obj, name, value)
        return lambda: setattr(obj, name, old)

    return apply


def _nothing():
    return lambda: None


def session_ab(repeats: int) -> list[str]:
    """Changes to the solver, each against its own baseline in the same run."""
    import dataclasses

    import maxload.indirect.bvp as bvp

    lines = [
        "## This session's changes, each against its own baseline (interleaved runs)",
        "",
        "*Work*: right-hand-side / Jacobian node evaluations of the whole run (deterministic; "
        "the times are medians of interleaved runs, noisy on this machine).",
        "",
        "| change | task | run | baseline | changed | ratio | work before → after | "
        "payload before → after |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def row(change, task_name, what, res, base, new, fmt):
        b, n = res[base], res[new]
        lines.append(
            f"| {change} | {task_name} | {what} | {b['time']:.3f} s | {n['time']:.3f} s | "
            f"{n['time'] / b['time']:.2f} | {b['rhs'] // 1000}k / {b['jac'] // 1000}k → "
            f"{n['rhs'] // 1000}k / {n['jac'] // 1000}k | {fmt(b['out'])} → {fmt(n['out'])} |"
        )

    def payload(r):
        return f"{r.payload:.4g} kg"

    def nodes(r):
        return f"{r.nodes} nodes"

    # 1. divergence stop (status 6) against solve_bvp refining until max_nodes
    off = _setting(bvp, "DIVERGENCE_RESIDUAL", math.inf)
    for name in ("wheeled-2link", "puma-track"):
        task = paper_task(name)
        for what, kw in (
            ("plain Fig. 1", {"robust": False, "certify": False}),
            ("robust", {"certify": False}),
        ):
            res = ab_variants(
                lambda task=task, kw=kw: maxload.max_payload(task, **kw),
                {"off": off, "on": _nothing},
                repeats,
            )
            row("stop diverging runs (status 6)", name, what, res, "off", "on", payload)
    # 1b. the end-game split against solve_bvp's one node per bad interval
    for name in ("wheeled-2link", "puma-track"):
        task = paper_task(name)
        for what, kw in (
            ("plain Fig. 1", {"robust": False, "certify": False}),
            ("robust", {"certify": False}),
        ):
            res = ab_variants(
                lambda task=task, kw=kw: maxload.max_payload(task, **kw),
                {"off": _setting(bvp, "TAIL_INTERVALS", 0), "on": _nothing},
                repeats,
            )
            row(
                "end-game split of the last bad intervals in 4",
                name,
                what,
                res,
                "off",
                "on",
                payload,
            )
    res = ab_variants(
        lambda: solve_tpbvp(paper_task("wheeled-2link"), 10.0),
        {"off": _setting(bvp, "TAIL_INTERVALS", 0), "on": _nothing},
        repeats,
    )
    row(
        "end-game split of the last bad intervals in 4",
        "wheeled-2link",
        "one solve, 10 kg",
        res,
        "off",
        "on",
        nodes,
    )
    # 2. cold-start mesh: 41 → 21 nodes
    case1 = paper_task("wheeled-2link")
    for mp in (10.0, 23.875):
        res = ab_variants(
            lambda mp=mp: solve_tpbvp(case1, mp),
            {"41": _setting(bvp, "INITIAL_NODES", 41), "21": _nothing},
            repeats,
        )
        row(
            "cold-start mesh 41 → 21 nodes",
            "wheeled-2link",
            f"one solve, {mp:g} kg",
            res,
            "41",
            "21",
            nodes,
        )
    # 3. warm starts coarsened to 30 nodes instead of 60
    for name in ("wheeled-2link", "puma-track"):
        task = paper_task(name)
        t60 = dataclasses.replace(task, solver=dataclasses.replace(task.solver, warm_nodes=60))
        holder = types.SimpleNamespace(task=task)
        res = ab_variants(
            lambda holder=holder: maxload.max_payload(holder.task, robust=False, certify=False),
            {"60": _setting(holder, "task", t60), "30": _nothing},
            repeats,
        )
        row("warm starts ≤ 30 nodes instead of 60", name, "plain Fig. 1", res, "60", "30", payload)
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(HERE.parent / "BENCHMARKS.md"))
    ap.add_argument("--quick", action="store_true", help="one repeat, no searches")
    args = ap.parse_args(argv)
    rep = 1 if args.quick else args.repeats

    case1 = paper_task("wheeled-2link")
    closed = closed_form_task(case1)
    _ = ClosedFormCase1(case1.base_motion, 0.0).fns  # build (sympy) outside the timings
    rows = {}
    rows["case1 solve, analytic fun_jac"] = solve_stats(case1, 10.0, rep)
    rows["case1 solve, fun_jac=None"] = solve_stats(case1, 10.0, rep, analytic_jacobian=False)
    rows["case1 solve, closed-form model"] = solve_stats(closed, 10.0, rep)
    warm = solve_tpbvp(case1, 10.0)
    rows["case1 warm solve 10 -> 10.5 kg"] = solve_stats(case1, 10.5, rep, guess=warm)

    searches = {}  # (task label, variant) -> stats
    if not args.quick:
        strong = paper_task("wheeled-3link-strong")
        for label, options in SEARCH_VARIANTS:
            searches["wheeled-2link", label] = search_stats(case1, rep, **options)
            searches["wheeled-2link, closed-form model", label] = search_stats(
                closed, rep, **options
            )
            searches["puma-track", label] = search_stats(
                paper_task("puma-track"), max(1, rep // 2), **options
            )
            # the strong arm's robust search takes ~1 min: one run
            searches["wheeled-3link-strong", label] = search_stats(strong, 1, **options)

    direct = {}
    if not args.quick:
        from maxload.direct.nlp import max_payload_direct

        for name in ("wheeled-2link", "puma-track"):
            task = paper_task(name)
            t_ind, r_ind = median_time(
                lambda task=task: maxload.max_payload(task, certify=False), 1
            )
            t_dir, r_dir = median_time(lambda task=task: max_payload_direct(task, nodes=100), rep)
            direct[name] = (t_ind, r_ind.payload, t_dir, r_dir.payload, r_dir.iterations)

    scaling = {}
    with tempfile.TemporaryDirectory() as tmp:
        tasks = {"wheeled-2link": case1, "puma-track": paper_task("puma-track")}
        tasks.update(mounted_tasks(Path(tmp)))
        for name, task in tasks.items():
            scaling[name] = {"m": task.m, **solve_stats(task, 2.0, rep)}

    # cost against mesh size: Case 1 solves on fixed meshes (one Newton solve each)
    mesh = {}
    mesh_closed = {}
    prob = build_problem(case1, 10.0)
    prob_closed = build_problem(closed, 10.0)
    ref = solve_tpbvp(case1, 10.0)
    for nodes in (50, 100, 200, 400, 800):
        tt = np.linspace(0.0, case1.final_time, nodes)
        yy = ref.raw.sol(tt)
        for target, pr in ((mesh, prob), (mesh_closed, prob_closed)):
            t0 = time.perf_counter()
            for _ in range(rep):
                # rhs then jac at the same points, as solve_bvp calls them (jac recalls
                # the rhs evaluation; the one before is forgotten, so rhs evaluates)
                pr.forget()
                pr.rhs(tt, yy)
                pr.jac(tt, yy)
            target[nodes] = (time.perf_counter() - t0) / rep

    prof = profile_top(lambda: solve_tpbvp(case1, 10.0))
    breakdown = None if args.quick else search_breakdown(lambda: maxload.max_payload(case1))
    floor = pinocchio_floor(case1, ref, rep)

    base = rows["case1 solve, fun_jac=None"]["time"]
    lines = [
        "# Benchmarks",
        "",
        f"`python benchmarks/run_benchmarks.py --repeats {args.repeats}` on "
        f"{time.strftime('%Y-%m-%d')}: maxload {maxload.__version__}, Pinocchio "
        f"{pin.__version__}, NumPy {np.__version__}, SciPy {scipy.__version__}, Python "
        f"{platform.python_version()}, 2 cores. Medians of {rep} runs; ratios against a "
        "baseline measured in the same run.",
        "",
        "## One TPBVP solve (Case 1, 10 kg, cold start)",
        "",
        "| variant | time | ratio to fun_jac=None | nodes | Newton iterations | RHS evals "
        "| Jacobian evals |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, r in rows.items():
        lines.append(
            f"| {k} | {r['time']:.3f} s | {r['time'] / base:.2f} | {r['nodes']} | "
            f"{r['newton']} | {r['rhs']} | {r['jac']} |"
        )
    if searches:
        lines += [
            "",
            "## Searches: plain Fig. 1, robust, direct bracketing",
            "",
            f"Medians of {rep} runs ({max(1, rep // 2)} for puma-track, 1 for "
            "wheeled-3link-strong). *Plain*: the first solver failure counts. *Robust* "
            "(the default of `max_payload`): retries before a failure counts, `infeasible` only "
            "with a proof (the direct NLP's maximum, solved once when first needed, or a static "
            'shortfall). *Direct bracketing* (`bracketing="direct"`): the direct maximum first, '
            "then one probe on Fig. 1's final payload grid just below it, from the direct "
            "solution; the grid point above is infeasible by proof (when that first probe fails: "
            "down the grid in doubling steps while the probes converge, then bisection). The "
            "ratio column is the time "
            "against the plain search of the same task in the same run.",
            "",
            "| task | search | time | ratio to plain | payload | bracket [kg] | probes | retries "
            "| Newton iterations | direct limit |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for (k, label), r in searches.items():
            plain = searches[k, SEARCH_VARIANTS[0][0]]["time"]
            lo, hi = r["bracket"]
            direct_cell = "—" if r["direct"] is None else f"{r['direct']:.4g} kg"
            lines.append(
                f"| {k} | {label} | {r['time']:.2f} s | {r['time'] / plain:.2f} | "
                f"{r['payload']:.4g} kg | [{lo:.4g}, {hi:.4g}) | {r['probes']} | "
                f"{r['retries']} | {r['newton']} | {direct_cell} |"
            )
        lines += [
            "",
            "Pinocchio-backed Case 1 search / the same search on the closed-form model "
            "(the direct method, where a search uses it, runs on Pinocchio in both):",
            "",
        ]
        for label, _ in SEARCH_VARIANTS:
            ratio = (
                searches["wheeled-2link", label]["time"]
                / searches["wheeled-2link, closed-form model", label]["time"]
            )
            lines.append(f"- {label}: **{ratio:.2f}**")
        lines += [
            "",
            "Both run the same solver and search code on the same meshes, so the ratio is "
            "that of the dynamics evaluations (the per-node table below) diluted by what the "
            "two share: solve_bvp's own work, the verifications (whose control law calls "
            "Pinocchio's CRBA in both) and, in the robust searches, the direct NLP's proofs "
            "(Pinocchio in both). With direct bracketing the search is the direct NLP and one "
            "TPBVP probe from its solution. The TPBVP stays slower on Pinocchio (the one-solve "
            "table above): the smaller meshes of this session brought the plain search's "
            "ratio from 2.03 to the figure above, because at 50 nodes the two models cost the "
            "same per evaluation and at 800 nodes Pinocchio costs ~6×.",
        ]
    if direct:
        lines += [
            "",
            "## Direct (collocation, N = 100, IPOPT) against indirect search",
            "",
            "| task | indirect search | payload | direct | payload | IPOPT iterations "
            "| direct / indirect time |",
            "|---|---|---|---|---|---|---|",
        ]
        for k, (ti, pi, td, pd, it) in direct.items():
            lines.append(
                f"| {k} | {ti:.2f} s | {pi:.4g} kg | {td:.2f} s | {pd:.4g} kg | {it} | "
                f"{td / ti:.2f} |"
            )
    lines += [
        "",
        "## Scaling with arm DoF (one cold solve at 2 kg)",
        "",
        "| robot | arm joints | time | nodes | Newton iterations | RHS evals | Jacobian "
        "evals | converged |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, r in scaling.items():
        lines.append(
            f"| {k} | {r['m']} | {r['time']:.3f} s | {r['nodes']} | {r['newton']} | "
            f"{r['rhs']} | {r['jac']} | {r['success']} |"
        )
    lines += [
        "",
        "## Cost of one RHS + Jacobian evaluation against mesh size (Case 1)",
        "",
        "| nodes | time | per node | closed-form model | per node | ratio |",
        "|---|---|---|---|---|---|",
    ]
    for n, t in mesh.items():
        tc = mesh_closed[n]
        lines.append(
            f"| {n} | {1e3 * t:.1f} ms | {1e6 * t / n:.1f} µs | {1e3 * tc:.1f} ms | "
            f"{1e6 * tc / n:.1f} µs | {t / tc:.2f} |"
        )
    # ---- where the speed targets stand
    solve_t = rows["case1 solve, analytic fun_jac"]["time"]
    per_node = [t / n for n, t in mesh.items()]
    linear = max(per_node) / min(per_node)
    ur5 = scaling.get("ur5-track", {})
    tgt = [
        ("one Case 1 solve ≤ 0.15 s", f"{solve_t:.3f} s", solve_t <= 0.15),
        (
            "6-joint arm on a track (UR5): one solve ≤ 1 s",
            f"{ur5.get('time', float('nan')):.3f} s",
            ur5.get("time", 9.9) <= 1.0,
        ),
        (
            "cost per mesh node roughly constant (≤ linear growth)",
            f"per-node cost varies by ×{linear:.2f} over 50–800 nodes",
            linear <= 2.0,
        ),
    ]
    if searches:
        at = 1
        for label, _ in SEARCH_VARIANTS:
            st = searches["wheeled-2link", label]["time"]
            rt = st / searches["wheeled-2link, closed-form model", label]["time"]
            tgt.insert(at, (f"full Case 1 search ≤ 2 s ({label})", f"{st:.2f} s", st <= 2.0))
            tgt.insert(
                at + 1,
                (
                    f"Case 1 search no slower than the closed-form baseline ({label})",
                    f"ratio {rt:.2f}",
                    rt <= 1.0,
                ),
            )
            at += 2
    lines += ["", "## Targets", "", "| target | measured | met |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {'yes' if c else 'no'} |" for a, b, c in tgt]
    if not args.quick:
        lines += ["", *session_ab(rep)]
    lines += ["", *OPTIMISATION_LOG]
    c100, c800 = mesh[100] / mesh_closed[100], mesh[800] / mesh_closed[800]
    lines += ["", "## Largest remaining cost", ""]
    if breakdown is not None:
        total, parts = breakdown
        lines += [
            f"Where the default Case 1 search (`max_payload`, robust) spends its time, from "
            f"one run under cProfile ({total:.2f} s with the profiler's overhead; cumulative "
            "times, the indented rows are parts of the TPBVP solves):",
            "",
            "| part | time | share |",
            "|---|---|---|",
        ]
        lines += [f"| {k} | {v:.2f} s | {100 * v / total:.0f} % |" for k, v in parts.items()]
        lines.append("")
    lines += [
        "The largest single cost is the per-node Pinocchio calls of "
        "`ReducedDynamics.evaluate`: one RHS evaluation on "
        f"200 Case 1 nodes costs {1e6 * floor['rhs']:.1f} µs per node, of which "
        f"{1e6 * floor['pinocchio']:.1f} µs ({100 * floor['pinocchio'] / floor['rhs']:.0f} %) "
        "are the three C++ calls alone (RNEA, CRBA, RNEA derivatives), made one node at a "
        "time from Python. The Python wheel has no batched CRBA or RNEA derivatives (only "
        "`rneaInParallel`/`abaInParallel`) and no second-order derivatives, so the Jacobian "
        "takes 3m such evaluations per node (q and v columns by differences, the p₂ columns "
        "re-using M and τ₀, the v columns re-using M). Batching K nodes into one call, through "
        "a Pinocchio model holding K copies of the robot as separate trees (bit-identical "
        "results), was built and measured on 2026-12-14 and not kept: the bare calls go from "
        "6.5 to 5.3 µs per node at K = 16, but cutting the per-node blocks out of the dense "
        "(K·n_v)² outputs eats it (Case 1 RHS 6.3 → 5.5 µs per node at K = 8 and 7.1 at "
        "K = 16, Jacobian 38 → 35 and 44; the plain Case 1 search 1.80 → 1.92 s, minimum of "
        "4 interleaved): the C++ work itself, not the call overhead, is most of the cost. "
        "The closed-form model evaluates a whole mesh in a few array "
        f"operations: per node it is {c100:.1f}× cheaper at 100 nodes and {c800:.1f}× at 800, "
        "and that difference is what the search ratios above measure. Closing it needs a "
        "code-generated Pinocchio (e.g. `pinocchio.casadi`, absent from the PyPI wheel).",
        "",
        "## Profile of one Case 1 solve (cProfile, by own time)",
        "",
        "```",
        prof,
        "```",
        "",
    ]
    Path(args.out).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
