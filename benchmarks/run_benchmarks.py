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
import platform
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import scipy

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from closed_form_case1 import ClosedFormCase1, closed_form_task  # noqa: E402

import maxload  # noqa: E402
from maxload.bvp import solve_tpbvp  # noqa: E402
from maxload.task import task_from_dict  # noqa: E402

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
    "| robust search (issue 7) becomes the default: retries near the bracket, proofs from "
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


#: The searches compared (issue 7's plain/robust, issue 5's fewer probes): label, options.
SEARCH_VARIANTS = (
    ("plain Fig. 1", {"robust": False}),
    ("robust Fig. 1 (default)", {}),
    ("robust, direct bracketing", {"bracketing": "direct"}),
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
    maxload.mount("ur5", base="track", save_to=ur5)
    panda = tmp / "panda_planar.urdf"
    maxload.mount("panda", base="planar", save_to=panda)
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


def pinocchio_floor(task, ref, repeats: int, nodes: int = 200) -> dict:
    """Per node: the bare Pinocchio calls of one RHS evaluation against the whole evaluation [s].

    One RHS evaluation of the PMP problem makes three C++ calls per node (RNEA at zero arm
    acceleration, CRBA, RNEA derivatives at the actual one); timed here in a bare loop
    against ``PMPProblem.rhs`` on the same nodes (minimum of ``repeats`` × 20 calls).
    """
    robot = task.robot
    model, data = robot.model, robot.data
    prob = task.problem(10.0)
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
    for name, fn in (("pinocchio", bare), ("rhs", lambda: prob.rhs(t, y))):
        best = np.inf
        for _ in range(max(repeats, 3)):
            t0 = time.perf_counter()
            for _ in range(20):
                fn()
            best = min(best, (time.perf_counter() - t0) / 20 / nodes)
        out[name] = best
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(HERE.parent / "BENCHMARKS.md"))
    ap.add_argument("--quick", action="store_true", help="one repeat, no searches")
    args = ap.parse_args(argv)
    rep = 1 if args.quick else args.repeats

    case1 = maxload.load_task("wheeled-2link")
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
        strong = maxload.load_task("wheeled-3link-strong")
        for label, options in SEARCH_VARIANTS:
            searches["wheeled-2link", label] = search_stats(case1, rep, **options)
            searches["wheeled-2link, closed-form model", label] = search_stats(
                closed, rep, **options
            )
            searches["puma-track", label] = search_stats(
                maxload.load_task("puma-track"), max(1, rep // 2), **options
            )
            # the strong arm's robust search takes ~1 min: one run
            searches["wheeled-3link-strong", label] = search_stats(strong, 1, **options)

    direct = {}
    if not args.quick:
        from maxload.direct import max_payload_direct

        for name in ("wheeled-2link", "puma-track"):
            task = maxload.load_task(name)
            t_ind, r_ind = median_time(lambda task=task: maxload.max_payload(task), 1)
            t_dir, r_dir = median_time(lambda task=task: max_payload_direct(task, nodes=100), rep)
            direct[name] = (t_ind, r_ind.payload, t_dir, r_dir.payload, r_dir.iterations)

    scaling = {}
    with tempfile.TemporaryDirectory() as tmp:
        tasks = {"wheeled-2link": case1, "puma-track": maxload.load_task("puma-track")}
        tasks.update(mounted_tasks(Path(tmp)))
        for name, task in tasks.items():
            scaling[name] = {"m": task.m, **solve_stats(task, 2.0, rep)}

    # cost against mesh size: Case 1 solves on fixed meshes (one Newton solve each)
    mesh = {}
    mesh_closed = {}
    prob = case1.problem(10.0)
    prob_closed = closed.problem(10.0)
    ref = solve_tpbvp(case1, 10.0)
    for nodes in (50, 100, 200, 400, 800):
        tt = np.linspace(0.0, case1.final_time, nodes)
        yy = ref.raw.sol(tt)
        for target, pr in ((mesh, prob), (mesh_closed, prob_closed)):
            t0 = time.perf_counter()
            for _ in range(rep):
                # rhs then jac at the same points, as solve_bvp calls them
                pr.rhs(tt, yy)
                pr.jac(tt, yy)
            target[nodes] = (time.perf_counter() - t0) / rep

    prof = profile_top(lambda: solve_tpbvp(case1, 10.0))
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
            "With direct bracketing most of the search is the direct NLP, which runs on "
            "Pinocchio in both, and one TPBVP probe: that ratio is near 1 by construction and "
            "moved between 0.9 and 1.3 over runs of the same code on this machine. The TPBVP "
            "itself stays slower on Pinocchio (the one-solve table above; the per-node costs "
            "below).",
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
    # ---- where the targets stand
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
    lines += ["", *OPTIMISATION_LOG]
    c100, c800 = mesh[100] / mesh_closed[100], mesh[800] / mesh_closed[800]
    lines += [
        "",
        "## Largest remaining cost",
        "",
        "The per-node Pinocchio calls of `ReducedDynamics.evaluate`: one RHS evaluation on "
        f"200 Case 1 nodes costs {1e6 * floor['rhs']:.1f} µs per node, of which "
        f"{1e6 * floor['pinocchio']:.1f} µs ({100 * floor['pinocchio'] / floor['rhs']:.0f} %) "
        "are the three C++ calls alone (RNEA, CRBA, RNEA derivatives), made one node at a "
        "time from Python. The Python wheel has no batched CRBA or RNEA derivatives (only "
        "`rneaInParallel`/`abaInParallel`) and no second-order derivatives, so the Jacobian "
        "takes 2m + 1 such evaluations per node (q and v columns by differences, the p₂ columns "
        "re-using M and τ₀, the v columns re-using M) — the profile below shows `evaluate` "
        "owning most of a solve. The closed-form model evaluates a whole mesh in a few array "
        f"operations: per node it is {c100:.1f}× cheaper at 100 nodes and {c800:.1f}× at 800, "
        "and that difference is what the search ratios above measure. Closing it needs a "
        "batched or code-generated Pinocchio (e.g. `pinocchio.casadi`, absent from the PyPI "
        "wheel), not more Python.",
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
