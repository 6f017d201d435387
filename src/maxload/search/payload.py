"""Maximum-payload and minimum-time searches (paper §4.2, Fig. 1; §5.3; issue 7).

The Fig. 1 algorithm: start at m_p,min; while the TPBVP at the current payload
is feasible, keep it as the best and grow the payload by the jump Δ; after a
failure go back to the best and halve the jump; stop when the jump is below
the accuracy e.  Each probe is warm-started from the last feasible solution.

A probe is *feasible* when the TPBVP converges (solve_bvp success and Eq. 33
≤ ε), the solution passes :func:`maxload.verification.verify`, and every actuator
that is not a control of the TPBVP (the base drive) stays within its DC-motor
bound along the motion.

Robust search (issue 7, the default)
------------------------------------
A solver failure is not proof that a payload is infeasible.  Each probe has
one of these outcomes:

``feasible``
    converged, verified, base drive within its bound;
``base drive over its bound``
    converged and verified, but the computed motion needs more than the base
    drive can give (a property of that motion, not a proof: the TPBVP only
    *checks* the base drive, it does not optimise against it);
``infeasible``
    proved: an actuator cannot hold a boundary configuration at rest
    (:func:`static_shortfalls`), or the payload exceeds the direct method's
    maximum (:class:`DirectLimit`: the NLP of :mod:`maxload.direct.nlp` with every
    bound, base drive included, extrapolated to a fine mesh, plus
    :data:`DIRECT_PROOF_MARGIN`).  The NLP is solved by a local method, so
    this is as strong as its optimum is global; it is the best evidence the
    package has;
``not converged``, ``verification failed``
    the solver did not deliver a verified solution, after the retries below.
    Neither proves anything about the robot.

Before a failed probe counts as failed, and unless it is proved infeasible,
it is retried (:data:`RETRY_STRATEGIES`, see :func:`maxload.indirect.bvp.solve_problem`):
a smoothed saturation whose sharpness is raised back to the exact clip; a finer
initial mesh with more nodes; continuation in R from 10⁴ R down; and a guess
built from the direct solution at that payload
(:func:`maxload.indirect.bvp.guess_from_direct`).  A verification failure (the solution
converged) is retried on a finer mesh from its own solution: solve_bvp's
residual control is relative (to 1 + |f|), so with strong motors (large
accelerations) it accepts velocity errors that the replay's check of the
speed-dependent bounds along the simulated motion (K₂ Δv within 1e-4 of the
stall torque) rejects; a mesh finer than the residual control asks for removes
them.  Every attempt is logged in :attr:`Probe.attempts`.

Retries are spent where a failure could end the search: on the first probe, on
probes less than 2e above the best payload (the last jumps), on the
confirmation of the bracket's upper end, and in the resumed search. A failure
farther up only halves the jump, as in Fig. 1; when it ends up bounding the
bracket it is confirmed from the best solution, with retries, before it
counts; and after a failure has been overturned that way, the jump grows back
(doubling per feasible probe, up to the first jump) instead of crawling up by
2e.

``certify=True`` runs the direct method after the search; when its limit
exceeds the indirect result by more than :data:`CERTIFY_GAP`, the indirect
search resumes upward from the direct solution (bisection between the two,
each probe also tried from a guess built from the direct solution), and the
result reports both figures, the gap left and its likely cause.

Before searching, the task is checked at m_p,min; when even that is
infeasible, :func:`diagnose` says which actuator runs out, when, and by how
much (needed vs available torque).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from maxload.errors import InvalidValueError
from maxload.indirect.bvp import STRATEGIES, TPBVPResult, solve_tpbvp
from maxload.task import Task
from maxload.verification import Verification, verify

if TYPE_CHECKING:
    from maxload.direct.nlp import DirectResult

log = logging.getLogger(__name__)

#: Relative tolerance on the base drive's bound [1].
BASE_BOUND_TOLERANCE = 1e-6
#: Strategies a failed warm start is retried with, in this order (see maxload.indirect.bvp).
RETRY_STRATEGIES = ("smoothed saturation", "fine mesh", "R continuation", "direct guess")
#: Mesh nodes of the direct method used for proofs, guesses and certification [1].
DIRECT_NODES = 100
#: A payload is proved infeasible when it exceeds the direct maximum (extrapolated to a
#: fine mesh) by more than this fraction [1].
DIRECT_PROOF_MARGIN = 2e-3
#: certify: a direct limit more than this fraction above the indirect result resumes the
#: search and is reported as a gap [1].
CERTIFY_GAP = 0.02

#: Probe outcomes.
FEASIBLE = "feasible"
NOT_CONVERGED = "not converged"
VERIFICATION_FAILED = "verification failed"
BASE_OVER = "base drive over its bound"
INFEASIBLE = "infeasible"
#: Outcomes that prove nothing about the robot (retried by the robust search).
UNPROVEN = (NOT_CONVERGED, VERIFICATION_FAILED)


@dataclass
class Probe:
    """One payload (or final time) tried by a search.

    Attributes
    ----------
    value : float
        Payload [kg] (or final time [s] for :func:`min_time`).
    feasible : bool
    outcome : str
        ``"feasible"``, ``"not converged"``, ``"verification failed"``,
        ``"base drive over its bound"`` or ``"infeasible"`` (proved; see the
        module docstring and ``proof``).
    final_error : float
        Eq. 33 error of the TPBVP solution.
    nodes, iterations : int
    time : float [s]
        Wall time of the probe (solves, retries and checks).
    verification : dict or None
    base_bound_ratio : float or None
        Largest |base force| / available force along the motion.
    warm_start : float or None
        Payload [kg] (or final time [s]) of the solution the probe was warm-started from.
    attempts : list of dict
        Every solve of the probe, the first warm (or cold) start and each retry:
        ``strategy``, ``status`` (the outcome of that attempt), ``nodes``, ``time``
        [s], ``solve_bvp_calls``, ``message``.
    proof : str
        Why an ``"infeasible"`` probe is infeasible (empty otherwise).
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
    attempts: list[dict] = field(default_factory=list)
    proof: str = ""

    @property
    def retries(self) -> int:
        """Attempts after the first one."""
        return max(0, len(self.attempts) - 1)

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
        Largest feasible and smallest failed payload above it.
    history : list of Probe
    diagnosis : Diagnosis or None
        Set when no payload is feasible.
    time : float [s]
    bracket_proved : bool
        The upper end of the bracket is proved infeasible (outcome ``"infeasible"``).
    direct_payload : float or None [kg]
        The direct method's maximum payload (``certify=True``, or when the robust
        search needed it for a proof).
    direct : DirectResult or None
        Its solution.
    gap : float or None [kg]
        ``direct_payload − payload`` after certification.
    gap_relative : float or None [1]
        ``gap / payload``.
    gap_cause : str or None
        ``None`` when certified (gap ≤ :data:`CERTIFY_GAP`), else ``"base drive"``
        (the probes above the bracket converged and failed only the base-drive
        check), ``"solver"`` (they did not converge or verify despite the
        retries) or ``"mixed"``.
    gap_message : str
        The same in words.
    certified : bool or None
        None without ``certify``; else whether the gap is within :data:`CERTIFY_GAP`.
    rule : str
        ``"robust"`` (retries and proofs, the default) or ``"plain"`` (Fig. 1 as
        printed: the first solver failure counts).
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
    bracket_proved: bool = False
    direct_payload: float | None = None
    direct: DirectResult | None = None
    gap: float | None = None
    gap_relative: float | None = None
    gap_cause: str | None = None
    gap_message: str = ""
    certified: bool | None = None
    rule: str = "robust"

    @property
    def probes(self) -> int:
        """Number of probes."""
        return len(self.history)

    @property
    def retries(self) -> int:
        """Retry attempts over all probes."""
        return sum(p.retries for p in self.history)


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


class DirectLimit:
    """The direct method's maximum payload of a task, solved on demand (issue 7).

    Used by the robust search for proofs of infeasibility, for guesses at a
    payload, and by ``certify``.  The NLP (:func:`maxload.direct.nlp.max_payload_direct`,
    ``nodes`` trapezoidal nodes) is solved from its cold quintic guess and from
    the best TPBVP solution so far (the NLP is not convex: from different
    starts IPOPT can find different local maxima; the largest is kept).  A
    second solve on half the nodes gives a Richardson estimate of the limit of
    the continuous problem (the trapezoidal payload converges at second order).

    Parameters
    ----------
    task
        The task.
    nodes
        Mesh nodes of the NLP [1].

    Attributes
    ----------
    result : DirectResult or None
        The best converged direct solution.
    estimate : float [kg]
        ``m_N + max(0, (m_N − m_{N/2}) / 3)`` from the best solution (nan before any).
    solves : list of dict
        Every NLP solve: ``kind``, ``nodes``, ``payload`` [kg], ``success``, ``time`` [s].
    """

    def __init__(self, task: Task, nodes: int = DIRECT_NODES) -> None:
        self.task = task
        self.nodes = int(nodes)
        self.result: DirectResult | None = None
        self.estimate = math.nan
        self.solves: list[dict] = []
        self._cold_done = False
        self._warm_from = -math.inf

    @property
    def time(self) -> float:
        """Wall time of all NLP solves [s]."""
        return float(sum(x["time"] for x in self.solves))

    @property
    def payload(self) -> float | None:
        """The best direct maximum [kg] (None before a converged solve)."""
        return None if self.result is None else float(self.result.payload)

    def _solve(self, kind: str, task: Task, nodes: int, warm) -> DirectResult:
        from maxload.direct.nlp import max_payload_direct

        t0 = time.perf_counter()
        res = max_payload_direct(task, nodes, warm_start=warm)
        self.solves.append(
            {
                "kind": kind,
                "nodes": nodes,
                "payload": float(res.payload),
                "success": bool(res.success),
                "time": time.perf_counter() - t0,
            }
        )
        log.info("direct (%s, %d nodes): %.5g kg, %s", kind, nodes, res.payload, res.message)
        return res

    def _consider(self, res: DirectResult) -> None:
        if not res.success or (self.result is not None and res.payload <= self.result.payload):
            return
        self.result = res
        coarse = self._solve("coarse", self.task, max(3, self.nodes // 2), res)
        est = res.payload
        if coarse.success:
            est += max(0.0, (res.payload - coarse.payload) / 3.0)
        self.estimate = float(est)

    def update(self, warm: TPBVPResult | None = None) -> DirectResult | None:
        """Solve cold (once) and from ``warm`` (when it carries more than any start so far).

        A warm start is tried when none was yet, or when the TPBVP solution carries
        more than the direct maximum found (the NLP then sat in a poorer local maximum).
        """
        if not self._cold_done:
            self._cold_done = True
            self._consider(self._solve("cold", self.task, self.nodes, None))
        if warm is not None and warm.success and abs(warm.final_time - self.task.final_time) < 1e-9:
            below = self.result is None or warm.payload > self.result.payload
            if warm.payload > self._warm_from and (below or self._warm_from == -math.inf):
                self._warm_from = warm.payload
                self._consider(self._solve("warm", self.task, self.nodes, warm))
        return self.result

    @property
    def bound(self) -> float:
        """Payloads above this are proved infeasible [kg] (inf before a converged solve)."""
        if self.result is None:
            return math.inf
        return self.estimate * (1.0 + DIRECT_PROOF_MARGIN)

    def at(self, payload: float) -> DirectResult | None:
        """A direct solution carrying ``payload`` (or as much as the NLP can, if less).

        The same NLP with ``m_p ≤ payload``, warm-started from the best solution:
        the maximum sits on that bound when the payload is feasible, and the
        motion is then a feasible one at that payload (the NLP has no other
        objective).
        """
        if self.update() is None:
            return None
        capped = dataclasses.replace(
            self.task, search=dataclasses.replace(self.task.search, payload_max=float(payload))
        )
        res = self._solve("at payload", capped, self.nodes, self.result)
        return res if res.success else None


def infeasibility_proof(
    task: Task, payload: float, direct: DirectLimit | None, warm: TPBVPResult | None = None
) -> str:
    """Why ``payload`` [kg] is infeasible, or "" when that is not proved.

    Proofs: an actuator cannot hold a boundary configuration at rest
    (:func:`static_shortfalls`), or the payload exceeds :attr:`DirectLimit.bound`.
    """
    shortfalls = static_shortfalls(task, payload)
    if shortfalls:
        s = shortfalls[0]
        return (
            f"static: {s['joint']} needs {s['needed']:.4g} but has {s['available']:.4g} to "
            f"hold the {s['configuration']} configuration"
        )
    if direct is not None:
        direct.update(warm)
        if payload > direct.bound:
            return (
                f"direct method: the NLP's maximum is {direct.payload:.5g} kg "
                f"(≈ {direct.estimate:.5g} kg on a fine mesh) < {payload:.5g} kg"
            )
    return ""


def _check(
    task: Task, payload: float, sol: TPBVPResult, final_time: float | None
) -> tuple[str, str, Verification | None, float | None]:
    """Outcome, message, verification and base-bound ratio of one TPBVP solution."""
    if not sol.success:
        return NOT_CONVERGED, sol.message, None, None
    t_task = task if final_time is None else task.with_final_time(final_time)
    ver = verify(sol, t_task)
    ratio = base_bound_ratio(task, sol)
    if not ver.passed:
        return VERIFICATION_FAILED, ver.message, ver, ratio
    if ratio is not None and ratio > 1.0 + BASE_BOUND_TOLERANCE:
        return (
            BASE_OVER,
            f"base force exceeds its bound by {100 * (ratio - 1):.3g} % of stall",
            ver,
            ratio,
        )
    return FEASIBLE, ver.message, ver, ratio


def evaluate_probe(
    task: Task,
    payload: float,
    guess: TPBVPResult | None,
    final_time: float | None = None,
    *,
    retries: Sequence[str] = (),
    direct: DirectLimit | None = None,
    direct_first: bool = False,
    prove: bool | None = None,
    first: str = "warm start",
) -> tuple[Probe, TPBVPResult, Verification | None]:
    """Solve, verify and check the base drive at one payload (the feasibility test).

    Parameters
    ----------
    task
    payload : float [kg]
    guess
        Warm start (None: a cold start with R-continuation).
    final_time : float or None [s]
        Another t_f (minimum-time search).
    retries
        Strategies of :data:`maxload.indirect.bvp.STRATEGIES` to retry a failure with, in
        order (empty: the plain Fig. 1 test, one solve).  A ``"not converged"``
        probe is retried with all of them; a ``"verification failed"`` one with
        ``"fine mesh"`` only, from its own converged solution (the other
        strategies would find the same solution again; a denser mesh both
        sharpens the solution and gives the replay the torque at more points).
        Before retrying, the probe is checked for a proof of infeasibility
        (:func:`infeasibility_proof`).
    direct
        The direct method of the task (proofs and ``"direct guess"``); None: no
        direct proofs and no ``"direct guess"``.
    direct_first
        Try ``"direct guess"`` first among the retries, and also after a
        ``"base drive over its bound"`` (certification's resumed search).
    prove
        Look for a proof of infeasibility after a failure (default: when there are
        ``retries``); a proved probe is ``"infeasible"`` and not retried.
    first
        The first attempt: ``"warm start"`` (from ``guess``; a cold start when it
        is None) or ``"direct guess"`` (from ``direct.at(payload)``, the
        direct-bracketing search; falls back to the warm start when the direct
        method has no solution there).

    Returns
    -------
    probe, solution, verification
        The solution is the first feasible one, else the last converged one, else
        the first attempt's.
    """
    for r in retries:
        if r not in STRATEGIES:
            raise InvalidValueError("retries", r, f"strategies from {list(STRATEGIES)}")
    t0 = time.perf_counter()
    robust = bool(retries)
    prove = robust if prove is None else prove
    attempts: list[dict] = []

    def run(strategy: str, g) -> tuple[TPBVPResult, str, str, Verification | None, float | None]:
        ta = time.perf_counter()
        # Fig. 1: a warm-started probe that fails counts as a failure (no R-continuation);
        # the cold first probe uses the continuation to get started.
        sol = solve_tpbvp(
            task,
            payload,
            guess=g,
            final_time=final_time,
            continuation=g is None,
            strategy=strategy,
        )
        outcome, msg, ver, ratio = _check(task, payload, sol, final_time)
        attempts.append(
            {
                "strategy": strategy if g is not None or strategy != "warm start" else "cold start",
                "status": outcome,
                "nodes": int(sol.nodes),
                "time": time.perf_counter() - ta,
                "solve_bvp_calls": len(sol.attempts),
                "message": msg,
            }
        )
        return sol, outcome, msg, ver, ratio

    if first not in ("warm start", "direct guess"):
        raise InvalidValueError("first", first, '"warm start" or "direct guess"')
    at = direct.at(payload) if first == "direct guess" and direct is not None else None
    if at is not None:
        sol, outcome, msg, ver, ratio = run("direct guess", at)
        retries = [r for r in retries if r != "direct guess"]  # just tried
    else:
        sol, outcome, msg, ver, ratio = run("warm start", guess)
    proof = ""
    if prove and outcome in UNPROVEN:
        proof = infeasibility_proof(task, payload, direct, guess)
    if proof:
        outcome, msg = INFEASIBLE, proof
    elif robust and (outcome in UNPROVEN or (outcome == BASE_OVER and direct_first)):
        order = list(retries)
        if direct_first and "direct guess" in order:
            order.remove("direct guess")
            order.insert(0, "direct guess")
        if outcome == VERIFICATION_FAILED:
            order = [r for r in order if r == "fine mesh"]
        elif outcome == BASE_OVER:
            order = ["direct guess"] if "direct guess" in order else []
        for strategy in order:
            # a verification failure converged: refine its own solution, not the warm start
            g = sol if outcome == VERIFICATION_FAILED and sol.success else guess
            if strategy == "direct guess":
                if direct is None or final_time is not None:
                    continue
                ta = time.perf_counter()
                g = direct.at(payload)
                if g is None:
                    attempts.append(
                        {
                            "strategy": strategy,
                            "status": "skipped",
                            "nodes": 0,
                            "time": time.perf_counter() - ta,
                            "solve_bvp_calls": 0,
                            "message": "the direct method found no solution at this payload",
                        }
                    )
                    continue
            res = run(strategy, g)
            if res[1] in (FEASIBLE, BASE_OVER):
                # converged and verified: feasible, or a motion the base drive cannot follow
                sol, outcome, msg, ver, ratio = res
                break
            if res[0].success and not sol.success:
                sol, outcome, msg, ver, ratio = res  # keep a converged one
    if robust and len(attempts) > 1:
        log.info(
            "probe m_p = %.4g kg: %s after %d retries (%s)",
            payload,
            outcome,
            len(attempts) - 1,
            ", ".join(f"{a['strategy']}: {a['status']}" for a in attempts[1:]),
        )
    probe = Probe(
        value=float(final_time if final_time is not None and payload is None else payload),
        feasible=outcome == FEASIBLE,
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
        attempts=attempts,
        proof=proof,
    )
    return probe, sol, ver


def static_shortfalls(task: Task, payload: float) -> list[dict]:
    """Actuators that cannot hold a boundary configuration at rest (gravity vs stall torque).

    Returns one dict per shortfall: ``joint``, ``time`` [s], ``configuration``
    ("initial"/"final"), ``needed`` and ``available`` [N·m or N], ``payload`` [kg].
    """
    robot = task.robot.at_payload(payload)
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
    robust: bool = True,
    certify: bool = False,
    retries: Sequence[str] = RETRY_STRATEGIES,
    bracketing: str = "fig1",
) -> PayloadResult:
    """The Fig. 1 search for the maximum payload, robust to solver failures (issue 7).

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
    robust
        Retry failed probes (``retries``) and prove infeasibility before a
        failure counts (module docstring).  False: the plain Fig. 1 rule, where
        the first solver failure counts.
    certify
        After the search, compare with the direct method; when its limit is more
        than :data:`CERTIFY_GAP` above, resume the search upward from the
        direct solution and report the gap and its likely cause.
    retries
        The retry strategies, in order (default :data:`RETRY_STRATEGIES`).
    bracketing
        ``"fig1"`` (default): the paper's search from m_p,min.  ``"direct"``
        (robust only; issue 5's fewer probes): the direct method's maximum D
        first; the payload probed first is the largest point of Fig. 1's final
        grid (m_p,min + k h, h the smallest jump ≥ e that Fig. 1 reaches) below
        the proof bound D (1 + :data:`DIRECT_PROOF_MARGIN`), from a guess built
        from the direct solution at that payload; when it is feasible, the next
        grid point is above the bound, so it is infeasible by proof and is
        not solved, and the bracket is the one Fig. 1 finds whenever the two
        methods agree.  When that first probe fails, lower grid points are
        probed (see :func:`_direct_bracket`) and Fig. 1 continues from the
        first feasible one, or runs from m_p,min.

    Returns
    -------
    PayloadResult
        Its ``bracket`` (feasible, failed) is narrower than 2e, and its upper end
        is proved infeasible or failed when warm-started from the feasible end's
        solution.
    """
    s = task.search
    mp_min = s.payload_min if payload_min is None else float(payload_min)
    jump = s.step if step is None else float(step)
    e = s.accuracy if accuracy is None else float(accuracy)
    mp_max = s.payload_max if payload_max is None else float(payload_max)
    if bracketing not in ("fig1", "direct"):
        raise InvalidValueError("bracketing", bracketing, '"fig1" or "direct"')
    if bracketing == "direct" and not robust:
        raise InvalidValueError("bracketing", bracketing, '"fig1" with robust=False')
    strategies = tuple(retries) if robust else ()
    rule = "robust" if robust else "plain"
    direct = DirectLimit(task) if (robust or certify) else None
    t0 = time.perf_counter()
    probes: list[Probe] = []
    done = {(round(p.value, 12), p.warm_start): p for p in (history or [])}
    best: float | None = None
    best_sol: TPBVPResult | None = None
    best_ver: Verification | None = None
    failures: dict[float, float | None] = {}  # failed payload -> payload it was warm-started from
    proved: set[float] = set()  # failed payloads proved infeasible

    def fail() -> float:
        above = [f for f in failures if best is None or f > best]
        return min(above) if above else np.inf

    def recompute_best() -> None:
        nonlocal best_sol, best_ver
        p, best_sol, best_ver = evaluate_probe(task, best, None)
        if not p.feasible and direct is not None:  # a direct-bracketing best, far from cold
            _p, best_sol, best_ver = evaluate_probe(
                task, best, None, direct=direct, first="direct guess"
            )

    def probe_at(
        mp: float,
        resumed: bool = False,
        confirm: bool = False,
        first: str = "warm start",
        scout: bool = False,
    ) -> bool:
        nonlocal best, best_sol, best_ver
        ws = None if best_sol is None and best is None else best
        key = (round(mp, 12), None if ws is None else float(ws))
        if key in done and not resumed:
            p = done[key]
            sol = ver = None
        elif first == "proof":  # above the direct bound: infeasible by proof, not solved
            t1 = time.perf_counter()
            proof = infeasibility_proof(task, mp, direct)
            p = Probe(
                value=float(mp),
                feasible=False,
                outcome=INFEASIBLE if proof else NOT_CONVERGED,
                final_error=math.nan,
                nodes=0,
                iterations=0,
                time=time.perf_counter() - t1,
                message=proof or "not solved",
                warm_start=ws,
                proof=proof,
            )
            sol = ver = None
            log.info("probe m_p = %.4g kg: %s without solving", mp, p.outcome)
        else:
            if best is not None and best_sol is None:
                recompute_best()  # after a replay
            # Retries where a failure could end the search: the first probe, probes at the
            # last jump (< 2e) above the best, confirmations and the resumed search.  A
            # failure farther up only halves the jump (Fig. 1); if it ends up bounding the
            # bracket it is confirmed from the best solution, with retries, before it counts.
            near = best is None or mp - best < 2.0 * e - 1e-9 or confirm or resumed
            near = near and not scout  # direct bracketing's way down: confirmed later
            p, sol, ver = evaluate_probe(
                task,
                mp,
                best_sol,
                retries=strategies if near else (),
                direct=direct,
                direct_first=resumed,
                prove=robust,
                first=first,
            )
            log.info("probe m_p = %.4g kg: %s (%.2f s)", mp, p.outcome, p.time)
        probes.append(p)
        if p.feasible:
            best, best_sol, best_ver = mp, sol, ver
        else:
            failures[mp] = p.warm_start
            if p.outcome == INFEASIBLE:
                proved.add(mp)
        if callback:
            callback(p, (best if best is not None else np.nan, fail()))
        return p.feasible

    def direct_fields() -> dict:
        if direct is None or direct.result is None:
            return {}
        return {"direct_payload": direct.payload, "direct": direct.result}

    status = 0
    hinted = False
    if bracketing == "direct" and not static_shortfalls(task, mp_min):
        hinted = _direct_bracket(task, direct, mp_min, jump, e, mp_max, probe_at, probes)
    if hinted:
        pass
    elif static_shortfalls(task, mp_min) or not probe_at(mp_min):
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
            bracket_proved=bool(probes and probes[-1].outcome == INFEASIBLE)
            or bool(static_shortfalls(task, mp_min)),
            rule=rule,
            **direct_fields(),
        )
    mp = mp_min if best is None else best
    first_jump = jump
    if hinted:
        # bisection on Fig. 1's grid between the best and the lowest failure above it
        jump = _grid_step(jump, e)
        while 2.0 * jump < fail() - best:
            jump *= 2.0
        if best >= mp_max:
            status = 2
    regrow = False
    while status != 2:
        while jump >= e:
            trial = round(min(mp + jump, mp_max), 10)
            if trial >= fail() - 1e-12 or trial <= mp:
                jump /= 2.0
                continue
            if probe_at(trial):
                mp = trial
                if mp >= mp_max:
                    status = 2
                    break
                if regrow:  # after an overturned failure the jump grows back (robust)
                    jump = min(2.0 * jump, first_jump)
            else:
                jump /= 2.0
        f = fail()
        if status == 2 or not np.isfinite(f) or f in proved or failures.get(f) == best:
            break
        # The failure above the bracket was warm-started from a smaller payload than the
        # final best: a solver failure far from the last solution proves little, so it is
        # confirmed from the best solution before the bracket is accepted.
        if probe_at(f, confirm=True):
            mp = f
            jump = 2.0 * e
            regrow = robust
        else:
            break
    if best_sol is None:  # replayed history: recompute the best solution
        recompute_best()
    cert: dict = {}
    if certify and status == 0:
        cert = _certify(task, direct, probes, e, lambda: (best, best_sol), probe_at)
    f = fail()
    msg = {
        0: f"maximum payload {best:.4g} kg (bracket width {f - best:.3g} kg"
        + (", upper end proved infeasible)" if f in proved else ")"),
        2: f"payload_max {mp_max:g} kg reached and still feasible",
    }[status]
    if cert.get("gap_message"):
        msg += "; " + cert["gap_message"]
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
        bracket_proved=f in proved,
        rule=rule,
        **{**direct_fields(), **cert},
    )


def _grid_step(jump: float, e: float) -> float:
    """The smallest jump of Fig. 1 that is ≥ e: the spacing of its final payload grid [kg]."""
    h = float(jump)
    while h / 2.0 >= e:
        h /= 2.0
    return h


def _direct_bracket(
    task: Task,
    direct: DirectLimit,
    mp_min: float,
    jump: float,
    e: float,
    mp_max: float,
    probe_at: Callable[..., bool],
    probes: list[Probe],
) -> bool:
    """The direct-bracketing start of :func:`max_payload`; True when it found the bracket.

    Probes the largest point of Fig. 1's final grid below the direct proof bound
    (from the direct solution there), and, when that is feasible, records the
    next grid point as infeasible by proof.  When it is not, grid points 2, 4,
    8, ... steps lower are probed until one is feasible; the Fig. 1 loop then
    continues from it, between it and the lowest failure above (False when
    none down to m_p,min is feasible, or a probe does not converge from the direct
    guess: Fig. 1 then starts at m_p,min).
    """
    if direct.update() is None:
        return False
    h = _grid_step(jump, e)
    top = min(direct.bound, mp_max)
    k = math.floor((top - mp_min) / h + 1e-9)
    if mp_min + k * h > top - 1e-9 and top == direct.bound:
        k -= 1  # strictly below the bound
    if k < 1:
        return False
    trial = round(mp_min + k * h, 10)
    log.info(
        "direct bracketing: direct maximum %.5g kg (proof bound %.5g kg), first probe %.5g kg",
        direct.payload,
        direct.bound,
        trial,
    )
    # Each probe here from the direct solution at its payload and without retries: a failure
    # only sends the search lower, and the one that ends up bounding the bracket is
    # confirmed from the best solution, with retries, by the Fig. 1 loop that takes over.
    if probe_at(trial, first="direct guess", scout=True):
        above = round(trial + h, 10)
        if above <= mp_max and above > direct.bound:
            probe_at(above, first="proof")
        return True
    # Down from the direct limit in doubling steps of the grid, as long as the failures are
    # converged motions that fail a check (the base drive): a probe that does not converge
    # from the direct guess says the guess is poor, not where the limit is.
    step = 2
    while k - step >= 1 and probes[-1].outcome in (BASE_OVER, VERIFICATION_FAILED):
        if probe_at(round(mp_min + (k - step) * h, 10), first="direct guess", scout=True):
            return True
        step *= 2
    return False


def _certify(
    task: Task,
    direct: DirectLimit,
    probes: list[Probe],
    e: float,
    best: Callable[[], tuple[float, TPBVPResult]],
    probe_at: Callable[..., bool],
) -> dict:
    """Compare with the direct method, resume upward from it, and explain what gap is left."""
    indirect, sol = best()
    d = direct.update(sol)
    if d is None:
        return {
            "certified": False,
            "gap_cause": "direct method failed",
            "gap_message": "not certified: the direct method did not converge",
        }
    resumed_from = len(probes)
    if direct.payload > indirect * (1.0 + CERTIFY_GAP):
        log.info(
            "certify: direct %.4g kg > indirect %.4g kg; resuming from the direct solution",
            direct.payload,
            indirect,
        )
        # bisection between the indirect result and the direct limit, from the top down:
        # each probe warm-started from the best TPBVP solution, then from the direct one
        lo, hi = indirect, direct.payload
        trial = round(hi - 0.5 * e, 10)
        while trial > lo and hi - lo > e:
            if probe_at(trial, resumed=True):
                lo = trial
            else:
                hi = trial
            trial = round(0.5 * (lo + hi), 10)
    payload = best()[0]
    gap = float(direct.payload - payload)
    rel = gap / payload
    out = {
        "direct_payload": direct.payload,
        "direct": direct.result,
        "gap": gap,
        "gap_relative": rel,
    }
    if rel <= CERTIFY_GAP:
        gained = (
            f" (the resumed search gained {payload - indirect:.3g} kg)"
            if payload > indirect
            else ""
        )
        out.update(
            certified=True,
            gap_cause=None,
            gap_message=(
                f"certified: the direct limit {direct.payload:.4g} kg is within "
                f"{100 * CERTIFY_GAP:g} % ({100 * rel:+.2f} %){gained}"
            ),
        )
        return out
    above = [
        p
        for p in probes
        if not p.feasible and payload < p.value <= direct.bound and p.outcome != INFEASIBLE
    ]
    outcomes = {p.outcome for p in above}
    resumed = len(probes) - resumed_from
    if above and outcomes == {BASE_OVER}:
        cause = "base drive"
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg: "
            f"every probe above {payload:.4g} kg ({len(above)}, {resumed} of them resumed from "
            "the direct solution) converged and failed only the base-drive check. The base "
            "drive is a path constraint of the direct NLP but only a post-check of the TPBVP, "
            "whose penalty-optimal motion does not keep the base force within its bound; more "
            "solver effort cannot close this gap"
        )
    elif above and outcomes <= set(UNPROVEN):
        cause = "solver"
        n_retries = sum(p.retries for p in above)
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg: "
            f"the TPBVP did not converge or verify above {payload:.4g} kg ({len(above)} probes, "
            f"{n_retries} retries); the limit of the indirect method here is the solver's"
        )
    else:
        cause = "mixed"
        counts = {o: sum(p.outcome == o for p in above) for o in sorted(outcomes)}
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg; "
            "probes above the result: " + ", ".join(f"{n} {o}" for o, n in counts.items())
        )
    out.update(certified=False, gap_cause=cause, gap_message="not certified: " + text)
    return out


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
