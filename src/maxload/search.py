"""Maximum-payload and minimum-time searches (paper §4.2, Fig. 1; §5.3).

The Fig. 1 algorithm: start at m_p,min; while the TPBVP at the current payload
is feasible, keep it as the best and grow the payload by the jump Δ; after a
failure go back to the best and halve the jump; stop when the jump is below
the accuracy e.  Each probe is warm-started from the last feasible solution.

A probe is *feasible* when the TPBVP converges (solve_bvp success and Eq. 33
≤ ε), the solution passes :func:`maxload.verification.verify`, and every actuator
that is not a control of the TPBVP (the base drive) stays within its DC-motor
bound along the motion.

Before searching, the task is checked at m_p,min; when even that is
infeasible, :func:`diagnose` says which actuator runs out, when, and by how
much (needed vs available torque).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from maxload.bvp import TPBVPResult, solve_tpbvp
from maxload.task import Task
from maxload.verification import Verification, verify

log = logging.getLogger(__name__)

#: Relative tolerance on the base drive's bound [1].
BASE_BOUND_TOLERANCE = 1e-6


@dataclass
class Probe:
    """One payload (or final time) tried by a search.

    Attributes
    ----------
    value : float
        Payload [kg] (or final time [s] for :func:`min_time`).
    feasible : bool
    outcome : str
        ``"feasible"``, ``"not converged"``, ``"verification failed"`` or
        ``"base drive over its bound"``.
    final_error : float
        Eq. 33 error of the TPBVP solution.
    nodes, iterations : int
    time : float [s]
        Wall time of the probe (solve and checks).
    verification : dict or None
    base_bound_ratio : float or None
        Largest |base force| / available force along the motion.
    warm_start : float or None
        Payload [kg] (or final time [s]) of the solution the probe was warm-started from.
    """

    value: float
    feasible: bool
    outcome: str
    final_error: float
    nodes: int
    iterations: int
    time: float
    verification: dict | None = None
    base_bound_ratio: float | None = None
    message: str = ""
    warm_start: float | None = None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Diagnosis:
    """Why a task is infeasible: the actuator that runs out, when, and by how much.

    Attributes
    ----------
    feasible_static : bool
        Every actuator can hold the boundary configurations at rest.
    shortfalls : list of dict
        One entry per actuator that runs out: ``joint``, ``time`` [s],
        ``needed`` and ``available`` [N·m or N], ``source`` ("static" or
        "dynamic").
    message : str
    """

    feasible_static: bool
    shortfalls: list[dict]
    message: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class PayloadResult:
    """Result of :func:`max_payload`.

    Attributes
    ----------
    success : bool
        A feasible payload was found.
    status : int
        0 bracket found, 1 no feasible payload, 2 stopped at ``payload_max``,
        3 interrupted.
    message : str
    payload : float [kg]
        The largest feasible payload (nan when none).
    solution : TPBVPResult or None
        Its TPBVP solution.
    verification : Verification or None
    bracket : (float, float) [kg]
        Largest feasible and smallest infeasible payload tried.
    history : list of Probe
    diagnosis : Diagnosis or None
        Set when no payload is feasible.
    time : float [s]
    """

    success: bool
    status: int
    message: str
    payload: float
    solution: TPBVPResult | None
    verification: Verification | None
    bracket: tuple[float, float]
    history: list[Probe] = field(default_factory=list)
    diagnosis: Diagnosis | None = None
    time: float = 0.0
    task_name: str = ""

    @property
    def probes(self) -> int:
        """Number of probes."""
        return len(self.history)


@dataclass
class MinTimeResult:
    """Result of :func:`min_time`: ``final_time`` [s] and the same fields as PayloadResult."""

    success: bool
    status: int
    message: str
    final_time: float
    payload: float
    solution: TPBVPResult | None
    verification: Verification | None
    bracket: tuple[float, float]
    history: list[Probe] = field(default_factory=list)
    time: float = 0.0


def base_bound_ratio(task: Task, sol: TPBVPResult) -> float | None:
    """Largest ratio of the base force to the bound it must stay within (>1: violated)."""
    if task.base_actuators is None or sol.base_upper is None:
        return None
    f = sol.base_force
    up, lo = sol.base_upper, sol.base_lower
    # the drive can supply between lo and up; ratio of excess relative to the stall force
    k1 = task.base_actuators.k1[:, None]
    excess = np.maximum(f - up, lo - f)
    return float(1.0 + np.max(excess / k1))


def evaluate_probe(
    task: Task,
    payload: float,
    guess: TPBVPResult | None,
    final_time: float | None = None,
) -> tuple[Probe, TPBVPResult, Verification | None]:
    """Solve, verify and check the base drive at one payload (the feasibility test)."""
    t0 = time.perf_counter()
    # Fig. 1: a warm-started probe that fails counts as a failure (no R-continuation);
    # the cold first probe uses the continuation to get started.
    sol = solve_tpbvp(task, payload, guess=guess, final_time=final_time, continuation=guess is None)
    ver = None
    ratio = None
    if not sol.success:
        outcome, feasible, msg = "not converged", False, sol.message
    else:
        t_task = task if final_time is None else task.with_final_time(final_time)
        ver = verify(sol, t_task)
        ratio = base_bound_ratio(task, sol)
        if not ver.passed:
            outcome, feasible, msg = "verification failed", False, ver.message
        elif ratio is not None and ratio > 1.0 + BASE_BOUND_TOLERANCE:
            outcome, feasible = "base drive over its bound", False
            msg = f"base force exceeds its bound by {100 * (ratio - 1):.3g} % of stall"
        else:
            outcome, feasible, msg = "feasible", True, ver.message
    probe = Probe(
        value=float(final_time if final_time is not None and payload is None else payload),
        feasible=feasible,
        outcome=outcome,
        final_error=sol.final_error,
        nodes=sol.nodes,
        iterations=sol.iterations,
        time=time.perf_counter() - t0,
        verification=None if ver is None else ver.to_dict(),
        base_bound_ratio=ratio,
        message=msg,
        warm_start=None
        if guess is None
        else float(guess.payload if final_time is None else guess.final_time),
    )
    return probe, sol, ver


def static_shortfalls(task: Task, payload: float) -> list[dict]:
    """Actuators that cannot hold a boundary configuration at rest (gravity vs stall torque).

    Returns one dict per shortfall: ``joint``, ``time`` [s], ``configuration``
    ("initial"/"final"), ``needed`` and ``available`` [N·m or N], ``payload`` [kg].
    """
    robot = task.robot
    robot.set_payload(payload)
    m = robot.n_arm
    out: list[dict] = []
    groups = [(robot.arm_joints, robot.arm_v, task.actuators)]
    if task.base_actuators is not None:
        groups.append((robot.base_joints, robot.base_v, task.base_actuators))
    for label, t, x in (("initial", 0.0, task.x0), ("final", task.final_time, task.xf)):
        q = np.zeros(robot.nq)
        q[robot.base_q] = task.base_motion(t)[0]
        q[robot.arm_q] = x[:m]
        g = robot.gravity(q)
        for names, idx, bounds in groups:
            for i, name in enumerate(names):
                need = abs(g[idx[i]])
                if need > bounds.k1[i]:
                    out.append(
                        {
                            "joint": name,
                            "time": float(t),
                            "configuration": label,
                            "needed": float(need),
                            "available": float(bounds.k1[i]),
                            "payload": float(payload),
                            "source": "static",
                        }
                    )
    return out


def diagnose(task: Task, payload: float | None = None) -> Diagnosis:
    """Which actuator cannot do the task at ``payload`` (default m_p,min), when, by how much.

    Two checks: (1) static: the torque to hold each boundary configuration at
    rest (gravity) against the stall torques, for the arm and the base drive,
    at the payload and with no payload; (2) dynamic, when the static check
    passes: the TPBVP without torque bounds, along whose motion the needed
    torque is compared with the speed-dependent bounds.
    """
    mp = task.search.payload_min if payload is None else payload
    robot = task.robot
    shortfalls = static_shortfalls(task, mp)
    empty = static_shortfalls(task, 0.0) if mp > 0 else []
    static_ok = not shortfalls
    if static_ok:
        free = solve_tpbvp(task, mp, bounds=False)
        if free.success:
            for i, name in enumerate(robot.arm_joints):
                up = task.actuators.upper(free.v)[i]
                lo = task.actuators.lower(free.v)[i]
                excess = np.maximum(free.u[i] - up, lo - free.u[i])
                k = int(np.argmax(excess))
                if excess[k] > 0:
                    avail = up[k] if free.u[i, k] > 0 else lo[k]
                    shortfalls.append(
                        {
                            "joint": name,
                            "time": float(free.t[k]),
                            "configuration": "motion",
                            "needed": float(free.u[i, k]),
                            "available": float(avail),
                            "payload": float(mp),
                            "source": "dynamic (unbounded optimum)",
                        }
                    )

    def fmt(s: dict) -> str:
        return (
            f"{s['joint']} needs {s['needed']:.4g} but has {s['available']:.4g} "
            f"at t = {s['time']:.3g} s ({s['configuration']}, {s['source']})"
        )

    if shortfalls:
        msg = f"infeasible at m_p = {mp:g} kg: " + "; ".join(fmt(s) for s in shortfalls)
        if empty:
            msg += "; even with no payload: " + "; ".join(fmt(s) for s in empty)
    else:
        msg = (
            f"no actuator runs out on the unbounded optimum at m_p = {mp:g} kg; the bounded "
            "TPBVP did not converge"
        )
    return Diagnosis(static_ok, shortfalls + empty, msg)


def max_payload(
    task: Task,
    *,
    payload_min: float | None = None,
    step: float | None = None,
    accuracy: float | None = None,
    payload_max: float | None = None,
    callback: Callable[[Probe, tuple[float, float]], None] | None = None,
    history: list[Probe] | None = None,
) -> PayloadResult:
    """The Fig. 1 search for the maximum payload.

    Parameters
    ----------
    task
        The task; its ``[search]`` table gives the defaults below.
    payload_min, step, accuracy, payload_max : float [kg]
        m_p,min, first jump, accuracy e, and a ceiling.
    callback
        Called after every probe with the probe and the current bracket
        (used by the CLI's progress bar and checkpoints).
    history
        Probes already made (for resuming): replayed without solving, except
        that the solution of the best feasible one is recomputed.

    Returns
    -------
    PayloadResult
        Its ``bracket`` (feasible, infeasible) is narrower than 2e, and its
        infeasible end failed when warm-started from the feasible end's solution.
    """
    s = task.search
    mp_min = s.payload_min if payload_min is None else float(payload_min)
    jump = s.step if step is None else float(step)
    e = s.accuracy if accuracy is None else float(accuracy)
    mp_max = s.payload_max if payload_max is None else float(payload_max)
    t0 = time.perf_counter()
    probes: list[Probe] = []
    done = {(round(p.value, 12), p.warm_start): p for p in (history or [])}
    best: float | None = None
    best_sol: TPBVPResult | None = None
    best_ver: Verification | None = None
    failures: dict[float, float | None] = {}  # failed payload -> payload it was warm-started from

    def fail() -> float:
        above = [f for f in failures if best is None or f > best]
        return min(above) if above else np.inf

    def probe_at(mp: float) -> bool:
        nonlocal best, best_sol, best_ver
        ws = None if best_sol is None and best is None else best
        key = (round(mp, 12), None if ws is None else float(ws))
        if key in done:
            p = done[key]
            sol = ver = None
        else:
            p, sol, ver = evaluate_probe(task, mp, best_sol)
            log.info("probe m_p = %.4g kg: %s (%.2f s)", mp, p.outcome, p.time)
        probes.append(p)
        if p.feasible:
            best, best_sol, best_ver = mp, sol, ver
            if sol is None:  # replayed: its solution is recomputed when needed
                best_sol = None
        else:
            failures[mp] = p.warm_start
        if callback:
            callback(p, (best if best is not None else np.nan, fail()))
        return p.feasible

    status = 0
    if static_shortfalls(task, mp_min) or not probe_at(mp_min):
        diag = diagnose(task, mp_min)
        return PayloadResult(
            success=False,
            status=1,
            message=diag.message,
            payload=float("nan"),
            solution=None,
            verification=None,
            bracket=(float("nan"), mp_min),
            history=probes,
            diagnosis=diag,
            time=time.perf_counter() - t0,
            task_name=task.name,
        )
    mp = mp_min
    while True:
        while jump >= e:
            trial = round(min(mp + jump, mp_max), 10)
            if trial >= fail() - 1e-12 or trial <= mp:
                jump /= 2.0
                continue
            if best_sol is None and best is not None and (round(trial, 12), best) not in done:
                _p, best_sol, best_ver = evaluate_probe(task, best, None)  # after a replay
            if probe_at(trial):
                mp = trial
                if mp >= mp_max:
                    status = 2
                    break
            else:
                jump /= 2.0
        f = fail()
        if status == 2 or not np.isfinite(f) or failures.get(f) == best:
            break
        # The failure above the bracket was warm-started from a smaller payload than the
        # final best: a solver failure far from the last solution proves little, so it is
        # confirmed from the best solution before the bracket is accepted.
        if best_sol is None and (round(f, 12), best) not in done:
            _p, best_sol, best_ver = evaluate_probe(task, best, None)
        if probe_at(f):
            mp = f
            jump = 2.0 * e
        else:
            break
    if best_sol is None:  # replayed history: recompute the best solution
        _p, best_sol, best_ver = evaluate_probe(task, best, None)
    f = fail()
    msg = {
        0: f"maximum payload {best:.4g} kg (bracket width {f - best:.3g} kg)",
        2: f"payload_max {mp_max:g} kg reached and still feasible",
    }[status]
    return PayloadResult(
        success=True,
        status=status,
        message=msg,
        payload=float(best),
        solution=best_sol,
        verification=best_ver,
        bracket=(float(best), float(f)),
        history=probes,
        time=time.perf_counter() - t0,
        task_name=task.name,
    )


def min_time(
    task: Task,
    payload: float,
    *,
    final_time_max: float | None = None,
    step: float | None = None,
    accuracy: float | None = None,
    callback: Callable[[Probe, tuple[float, float]], None] | None = None,
) -> MinTimeResult:
    """The same search on t_f: from t_f,max downwards while the TPBVP stays feasible (§5.3).

    Parameters
    ----------
    payload : float [kg]
    final_time_max, step, accuracy : float [s]
        Start, first decrement and accuracy (defaults from the task's ``[search]``).
    """
    s = task.search
    tmax = (s.final_time_max or task.final_time) if final_time_max is None else final_time_max
    jump = s.time_step if step is None else float(step)
    e = s.time_accuracy if accuracy is None else float(accuracy)
    t0 = time.perf_counter()
    probes: list[Probe] = []
    best, best_sol, best_ver, fail = None, None, None, 0.0
    guess = None

    def probe_at(tf: float) -> bool:
        nonlocal best, best_sol, best_ver, fail, guess
        p, sol, ver = evaluate_probe(task, payload, guess, final_time=tf)
        p.value = float(tf)
        probes.append(p)
        log.info("probe t_f = %.4g s: %s (%.2f s)", tf, p.outcome, p.time)
        if p.feasible:
            best, best_sol, best_ver, guess = tf, sol, ver, sol
        else:
            fail = max(fail, tf)
        if callback:
            callback(p, (best if best is not None else np.nan, fail))
        return p.feasible

    if not probe_at(tmax):
        return MinTimeResult(
            False,
            1,
            f"infeasible at t_f,max = {tmax:g} s",
            float("nan"),
            payload,
            None,
            None,
            (float("nan"), tmax),
            probes,
            time.perf_counter() - t0,
        )
    tf = tmax
    while jump >= e:
        trial = round(tf - jump, 10)
        if trial <= fail + 1e-12 or trial <= 0:
            jump /= 2.0
            continue
        if probe_at(trial):
            tf = trial
        else:
            jump /= 2.0
    return MinTimeResult(
        True,
        0,
        f"minimum time {best:.4g} s (bracket width {best - fail:.3g} s)",
        float(best),
        payload,
        best_sol,
        best_ver,
        (float(best), float(fail)),
        probes,
        time.perf_counter() - t0,
    )
