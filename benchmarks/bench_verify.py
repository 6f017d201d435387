"""Benchmark of the open-loop verification: the fast ``verify`` against the old one.

Usage::

    python benchmarks/bench_verify.py [--repeats 7]

The old implementation (a control closure with ``np.triu`` copies,
``np.linalg.solve``, ``PPoly.__call__`` for the heading and the interpolant, a dynamics
call that evaluates the base motion a second time, and the node torques from a full
``evaluate``) is kept here, verbatim in what it computes, as
the baseline.  Both run interleaved in the same process; figures are medians.  The script
also checks that every :class:`~maxload.verification.Verification` field agrees
(≤ 1e-9 absolute) on Case 1 at 10 and 20 kg and on ``puma-track`` at 10 kg, and times
one right-hand-side call of each on the points a real integration visits.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

import maxload
from maxload.base_motion import DifferentialDrive, QuinticTrack, quintic
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.indirect.pmp import build_problem
from maxload.task import with_base_constraint
from maxload.verification import (
    BOUND_TOLERANCE,
    FINAL_ERROR_TOLERANCE,
    SIMULATED_BOUND_TOLERANCE,
    VERIFY_ATOL,
    VERIFY_RTOL,
    Verification,
    open_loop_rhs,
    verify,
)


def paper_task(name: str):
    """The bundled task under the paper's base-drive rule: the TPBVP ignores the base
    drive and the search checks it (``base_constraint = "post-check"``, §5.2), so the
    figures reproduced here stay those of the paper's method."""
    return with_base_constraint(maxload.load_task(name), "post-check")


#: Largest admissible |old − new| of a Verification field [same units as the field].
AGREEMENT = 1e-9
CASES = (("wheeled-2link", 10.0), ("wheeled-2link", 20.0), ("puma-track", 10.0))


# --------------------------------------------------------------- the baseline
def _old_base_motion(motion, t: float):
    """The base motion at one t as it was computed before (``PPoly.__call__`` for the
    heading, the array code path for a track)."""
    if isinstance(motion, QuinticTrack):
        s, ds, dds = quintic(np.asarray(t), motion.duration)
        d = motion.end - motion.start
        return motion.start + d * s, d * ds, d * dds
    if not isinstance(motion, DifferentialDrive):
        return motion(t)
    T = motion.duration
    tau = min(max(t / T, 0.0), 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    inside = 0.0 <= t <= T
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T if inside else 0.0
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2 if inside else 0.0
    dx, dy = motion.end - motion.start
    th = float(motion._heading(s))
    c, sn = np.cos(th), np.sin(th)
    xd, yd, xdd, ydd = dx * ds, dy * ds, dx * dds, dy * dds
    thd = (yd * c - xd * sn) / motion.offset
    thdd = (ydd * c - xdd * sn - thd * (yd * sn + xd * c)) / motion.offset
    return (
        np.array([motion.start[0] + dx * s, motion.start[1] + dy * s, th]),
        np.array([xd, yd, thd]),
        np.array([xdd, ydd, thdd]),
    )


def _old_f(dyn, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``ReducedDynamics.f`` as it was."""
    m = dyn.m
    robot = dyn.robot
    x = np.asarray(x, dtype=float)
    qr, vr, ar = _old_base_motion(dyn.base_motion, t)
    q, v, a = np.zeros(robot.nq), np.zeros(robot.nv), np.zeros(robot.nv)
    q[dyn._base_q], q[dyn._arm_q] = qr, x[:m]
    v[dyn._base_v], v[dyn._arm_v] = vr, x[m:]
    a[dyn._base_v] = ar
    arm = dyn._arm_sel
    tau0 = pin.rnea(robot.model, robot.data, q, v, a)[arm]
    M = pin.crba(robot.model, robot.data, q)
    Mnn = M[arm, arm] if isinstance(arm, slice) else M[dyn._ix]
    iu = dyn._triu
    Mnn[iu[1], iu[0]] = Mnn[iu]
    out = np.empty(2 * m)
    out[:m] = x[m:]
    out[m:] = np.linalg.solve(Mnn, np.asarray(u, dtype=float) - tau0)
    return out


def _old_rhs(task, problem, result: TPBVPResult):
    dyn = problem.dynamics
    m = problem.m
    robot = problem.dynamics.robot  # the robot at the result's payload (task.robot carries none)
    model, data = robot.model, robot.data
    sol_y = result.raw.sol
    q_full = np.zeros(robot.nq)
    arm_ix = np.ix_(robot.arm_v, robot.arm_v)
    bounds = task.actuators

    def control(t: float) -> np.ndarray:
        y = sol_y(t)
        q_full[robot.base_q] = _old_base_motion(dyn.base_motion, t)[0]
        q_full[robot.arm_q] = y[:m]
        M = pin.crba(model, data, q_full)[arm_ix]
        M = np.triu(M) + np.triu(M, 1).T
        u = -problem._Rinv @ np.linalg.solve(M, y[3 * m :])
        v = y[m : 2 * m]
        return np.clip(u, bounds.lower(v), bounds.upper(v))

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return _old_f(dyn, t, x, control(t))

    return rhs


def _old_solution_control(task, result: TPBVPResult, t: np.ndarray) -> np.ndarray:
    problem = build_problem(task, result.payload, final_time=result.final_time)
    m = problem.m
    y = result.raw.sol(np.atleast_1d(t))
    law: list = []

    def control(Z, tau0, v_nr):
        law.append(problem.control(Z, y[3 * m :], y[m : 2 * m]))
        return law[0].u

    problem.dynamics.evaluate(
        np.atleast_1d(t), y[:m], y[m : 2 * m], None, derivatives=False, control=control
    )
    return law[0].u


def old_verify(result: TPBVPResult, task, grid_points: int = 2001) -> Verification:
    """``maxload.verification.verify`` before its fast right-hand side."""
    tf = result.final_time
    problem = build_problem(task, result.payload, final_time=tf)
    dyn = problem.dynamics
    m = problem.m
    grid = np.linspace(0.0, tf, grid_points)
    nodes = np.union1d(grid, result.t)
    u_nodes = _old_solution_control(task, result, nodes)
    sol = solve_ivp(
        _old_rhs(task, problem, result),
        (0.0, tf),
        problem.x0,
        method="DOP853",
        rtol=VERIFY_RTOL,
        atol=VERIFY_ATOL,
        dense_output=True,
    )
    if not sol.success:
        raise RuntimeError(sol.message)
    xs = sol.sol(nodes)
    xT = sol.y[:, -1]
    final_error = float(np.max(np.abs(xT - problem.xf)))
    own_v = result.raw.sol(nodes)[m : 2 * m]
    viol = float(np.max(task.actuators.violation(u_nodes, own_v)))
    sim_viol = float(np.max(task.actuators.violation(u_nodes, xs[m:])))
    base_viol = 0.0
    if task.base_actuators is not None and task.robot.n_base:
        bf = dyn.base_force(nodes, xs[:m], xs[m:], u_nodes)
        vr = dyn.base_states(nodes)[1]
        base_viol = float(np.max(task.base_actuators.violation(bf, vr)))
    passed = (
        final_error <= FINAL_ERROR_TOLERANCE
        and viol <= BOUND_TOLERANCE
        and sim_viol <= SIMULATED_BOUND_TOLERANCE
    )
    return Verification(passed, final_error, xT, viol, sim_viol, base_viol, nodes.size, "")


# ----------------------------------------------------------------- measuring
def differences(a: Verification, b: Verification) -> dict[str, float]:
    """|a − b| of every numeric field (inf when ``passed`` or ``grid_points`` differ)."""
    out = {
        name: float(np.max(np.abs(np.asarray(getattr(a, name)) - getattr(b, name))))
        for name in (
            "final_error",
            "final_state",
            "bound_violation",
            "simulated_bound_violation",
            "base_bound_violation",
        )
    }
    out["passed/grid_points"] = (
        0.0 if (a.passed, a.grid_points) == (b.passed, b.grid_points) else np.inf
    )
    return out


def rhs_call_cost(task, result: TPBVPResult, repeats: int) -> tuple[float, float, int]:
    """Median cost of one old and one new rhs call on the points an integration visits [s]."""
    problem = build_problem(task, result.payload, final_time=result.final_time)
    points: list[tuple[float, np.ndarray]] = []
    new = open_loop_rhs(task, problem, result)

    def record(t, x):
        points.append((t, np.array(x)))
        return new(t, x)

    solve_ivp(record, (0.0, result.final_time), problem.x0, method="DOP853",
              rtol=VERIFY_RTOL, atol=VERIFY_ATOL, dense_output=True)  # fmt: skip
    old = _old_rhs(task, problem, result)
    times: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(repeats):
        for name, fn in (("old", old), ("new", new)):
            t0 = time.perf_counter()
            for t, x in points:
                fn(t, x)
            times[name].append((time.perf_counter() - t0) / len(points))
    return statistics.median(times["old"]), statistics.median(times["new"]), len(points)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    print("agreement of the Verification fields, |old − new| (must be ≤ 1e-9):")
    worst = 0.0
    for name, payload in CASES:
        task = paper_task(name)
        r = solve_tpbvp(task, payload)
        d = differences(old_verify(r, task), verify(r, task))
        worst = max(worst, *d.values())
        print(f"  {name} {payload:g} kg: " + ", ".join(f"{k} {v:.1e}" for k, v in d.items()))
    print(f"  worst {worst:.1e}: {'OK' if worst <= AGREEMENT else 'FAILED'}")

    print(f"\nmedians of {args.repeats}, old and new interleaved:")
    for name, payload in (("wheeled-2link", 20.0), ("puma-track", 10.0)):
        task = paper_task(name)
        r = solve_tpbvp(task, payload)
        times: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(args.repeats):  # interleaved: the machine is shared and noisy
            for which, fn in (("old", old_verify), ("new", verify)):
                t0 = time.perf_counter()
                fn(r, task)
                times[which].append(time.perf_counter() - t0)
        t_old, t_new = statistics.median(times["old"]), statistics.median(times["new"])
        c_old, c_new, n = rhs_call_cost(task, r, args.repeats)
        print(
            f"  {name} {payload:g} kg: verify old {t_old * 1e3:.1f} ms, new {t_new * 1e3:.1f} ms, "
            f"ratio {t_old / t_new:.2f}×; one rhs call ({n} per verify) old "
            f"{c_old * 1e6:.1f} µs, new {c_new * 1e6:.1f} µs, ratio {c_old / c_new:.2f}×"
        )


if __name__ == "__main__":
    main()
