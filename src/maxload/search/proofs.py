"""Proofs of infeasibility and the diagnosis of an infeasible task.

One proof makes a failed probe ``"infeasible"`` (not just a solver failure):
the payload exceeds the best local optimum of the direct NLP found
(:class:`DirectLimit`: the NLP of :mod:`maxload.direct.nlp` with every bound, base
drive included, solved from k starts, extrapolated to a fine mesh, plus
:data:`DIRECT_PROOF_MARGIN`).  The NLP is solved by a local method, so the proof is
as strong as that optimum is global (the best of k local optima, not an upper bound
on the true maximum); it is the best evidence the package has.

The static check (:func:`static_shortfalls`: an actuator cannot hold a boundary
configuration at rest) is no proof that a motion is infeasible: Eq. 12–13 fix the
boundary states, not that the arm stays at rest, and at t = 0 and t_f the torque
M a + g meets its bound with an acceleration a ≠ 0.  On ur5-track-gravity the
shoulder cannot hold the final configuration above 15.9 kg (213 N·m needed at
25 kg, stall 150), while the TPBVP converges at 18–24 kg and the direct NLP carries
30 kg.  The search checks it once, at m_p,min, where it ends the search with the
diagnosis of :func:`diagnose` (a task whose arm cannot even hold its start and goal
with the smallest payload); probes above are not "proved" infeasible by it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from maxload.direct import DEFAULT_NODES, direct_claim
from maxload.direct.optima import check_starts
from maxload.indirect.bvp import TPBVPResult, solve_tpbvp
from maxload.search.outcomes import Diagnosis
from maxload.task import Task
from maxload.trajectory import same_time

if TYPE_CHECKING:
    from concurrent.futures import Executor

    from maxload.direct.nlp import DirectResult

log = logging.getLogger(__name__)

#: Mesh nodes of the direct method used for proofs, guesses and certification [1]
#: (the direct method's own default; this name is kept for code that imports it).
DIRECT_NODES = DEFAULT_NODES
#: A payload is proved infeasible when it exceeds the direct maximum (extrapolated to a
#: fine mesh) by more than this fraction [1].
DIRECT_PROOF_MARGIN = 2e-3
#: Fewest nodes of the coarse direct solve of the Richardson estimate [1].
COARSE_NODES_MIN = 3
#: Order of convergence of the trapezoidal payload in the mesh size: the Richardson
#: estimate adds (m_N − m_{N/2}) / (2^ORDER − 1) [1].
TRAPEZOID_ORDER = 2


def base_bound_ratio(task: Task, sol: TPBVPResult) -> float | None:
    """Largest ratio of the base force to the bound it must stay within (>1: violated) [1].

    None when the task has no base drive or the solution carries no base bounds.
    """
    if task.base_actuators is None or sol.base_upper is None:
        return None
    f = sol.base_force
    up, lo = sol.base_upper, sol.base_lower
    # the drive can supply between lo and up; ratio of excess relative to the stall force
    k1 = task.base_actuators.k1[:, None]
    excess = np.maximum(f - up, lo - f)
    return float(1.0 + np.max(excess / k1))


class DirectLimit:
    """The best local optimum of a task's direct NLP, solved on demand.

    Used by the robust search for proofs of infeasibility, for guesses at a
    payload, and by ``certify``.  The NLP (:func:`maxload.direct.nlp.max_payload_direct`,
    ``nodes`` trapezoidal nodes) is solved from its cold quintic guess (or, with
    ``starts`` > 1, multistarted: :mod:`maxload.direct.multistart`) and from the
    best TPBVP solution so far (the NLP is not convex: from different starts IPOPT
    can find different local maxima; the largest is kept, and :attr:`claim` says
    of how many it is the best).  A
    second solve on half the nodes gives a Richardson estimate of the limit of
    the continuous problem (the trapezoidal payload converges at second order).

    Parameters
    ----------
    task
        The task.
    nodes
        Mesh nodes of the NLP [1].
    starts
        k of the cold solve's multistart (1: the quintic guess alone).
    executor
        Where the multistart's solves run (None: in this process).

    Attributes
    ----------
    result : DirectResult or None
        The best converged direct solution.
    estimate : float [kg]
        ``m_N + max(0, (m_N − m_{N/2}) / 3)`` from the best solution (nan before any).
    solves : list of dict
        Every NLP solve: ``kind``, ``nodes``, ``payload`` [kg], ``success``, ``time`` [s],
        ``starts`` (k).
    """

    def __init__(
        self,
        task: Task,
        nodes: int = DEFAULT_NODES,
        starts: int = 1,
        executor: Executor | None = None,
    ) -> None:
        self.task = task
        self.nodes = int(nodes)
        self.starts_cold = check_starts(starts)
        self.executor = executor
        self.result: DirectResult | None = None
        self.estimate = math.nan
        self.solves: list[dict] = []
        self._cold_done = False
        self._warm_from = -math.inf

    def __repr__(self) -> str:
        return (
            f"DirectLimit(task={self.task.name!r}, nodes={self.nodes}, payload={self.payload}, "
            f"solves={len(self.solves)})"
        )

    @property
    def time(self) -> float:
        """Wall time of all NLP solves [s]."""
        return float(sum(x["time"] for x in self.solves))

    def _optima(self) -> list[dict]:
        return [x for x in self.solves if x["kind"] in ("cold", "warm")]

    @property
    def starts(self) -> int:
        """k: the starts of the cold and warm solves so far, whose best is :attr:`payload`."""
        return int(sum(x["starts"] for x in self._optima()))

    @property
    def claim(self) -> str:
        """What :attr:`payload` is, in words (:func:`maxload.direct.direct_claim`)."""
        return direct_claim(max(self.starts, 1))

    @property
    def spread(self) -> float | None:
        """Largest minus smallest converged local optimum on the NLP's mesh [kg].

        Over the cold multistart's refined optima and the warm solves; None with
        fewer than two.
        """
        found: list[float] = []
        for x in self._optima():
            found += x["optima"]
        return float(max(found) - min(found)) if len(found) > 1 else None

    @property
    def payload(self) -> float | None:
        """The best direct maximum [kg] (None before a converged solve)."""
        return None if self.result is None else float(self.result.payload)

    def _solve(self, kind: str, task: Task, nodes: int, warm, starts: int = 1) -> DirectResult:
        from maxload.direct.nlp import max_payload_direct

        t0 = time.perf_counter()
        more = {} if starts == 1 else {"starts": starts, "executor": self.executor}
        res = max_payload_direct(task, nodes, warm_start=warm, **more)
        if res.multistart is not None:
            optima = res.multistart.payloads("fine")
        else:
            optima = [float(res.payload)] if res.success else []
        self.solves.append(
            {
                "kind": kind,
                "nodes": nodes,
                "payload": float(res.payload),
                "success": bool(res.success),
                "time": time.perf_counter() - t0,
                "starts": int(res.starts),
                "optima": optima,
            }
        )
        log.info("direct (%s, %d nodes): %.5g kg, %s", kind, nodes, res.payload, res.message)
        return res

    def _consider(self, res: DirectResult) -> None:
        if not res.success or (self.result is not None and res.payload <= self.result.payload):
            return
        self.result = res
        coarse = self._solve("coarse", self.task, max(COARSE_NODES_MIN, self.nodes // 2), res)
        est = res.payload
        if coarse.success:
            est += max(0.0, (res.payload - coarse.payload) / (2**TRAPEZOID_ORDER - 1))
        self.estimate = float(est)

    def update(self, warm: TPBVPResult | None = None) -> DirectResult | None:
        """Solve cold (once) and from ``warm`` (when it carries more than any start so far).

        A warm start is tried when none was yet, or when the TPBVP solution carries
        more than the direct maximum found (the NLP then sat in a poorer local maximum).
        """
        if not self._cold_done:
            self._cold_done = True
            self._consider(self._solve("cold", self.task, self.nodes, None, self.starts_cold))
        if warm is not None and warm.success and same_time(warm.final_time, self.task.final_time):
            below = self.result is None or warm.payload > self.result.payload
            if warm.payload > self._warm_from and (below or self._warm_from == -math.inf):
                self._warm_from = warm.payload
                self._consider(self._solve("warm", self.task, self.nodes, warm))
        return self.result

    @property
    def guess_start(self) -> DirectResult | None:
        """The motion a min-cost direct guess at a probe's payload starts from, or None.

        The best local optimum (:attr:`result`) when the cold solve was multistarted
        (``starts`` > 1): its basin is the one the limit claims, and the min-cost NLP
        started from the quintic stays in the straight line's basin (on puma-track at
        20.125 kg, above that basin's 18.76 kg, it failed after 83 s, where started
        from the best of 32 optima, 19.68 kg, it converged in 0.6 s).  None with one
        start: the min-cost NLP starts from its quintic, as the straight line's optimum.
        """
        return self.result if self.starts_cold > 1 else None

    @property
    def bound(self) -> float:
        """Payloads above this are proved infeasible [kg] (inf before a converged solve)."""
        if self.result is None:
            return math.inf
        return self.estimate * (1.0 + DIRECT_PROOF_MARGIN)

    def at(self, payload: float) -> DirectResult | None:
        """A direct solution carrying ``payload`` [kg] (or as much as the NLP can, if less).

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


def static_shortfalls(task: Task, payload: float) -> list[dict]:
    """Actuators that cannot hold a boundary configuration at rest (gravity vs stall torque).

    Parameters
    ----------
    task
    payload : float [kg]

    Returns
    -------
    list of dict
        One per shortfall: ``joint``, ``time`` [s], ``configuration``
        ("initial"/"final"), ``needed`` and ``available`` [N·m or N], ``payload``
        [kg], ``source`` ("static").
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


def static_proof(shortfalls: list[dict]) -> str:
    """The proof text of the first static shortfall ("" when there is none)."""
    if not shortfalls:
        return ""
    s = shortfalls[0]
    return (
        f"static: {s['joint']} needs {s['needed']:.4g} but has {s['available']:.4g} to "
        f"hold the {s['configuration']} configuration"
    )


def infeasibility_proof(
    task: Task, payload: float, direct: DirectLimit | None, warm: TPBVPResult | None = None
) -> str:
    """Why ``payload`` [kg] is infeasible, or "" when that is not proved.

    The proof: the payload exceeds :attr:`DirectLimit.bound` (after
    :meth:`DirectLimit.update` from ``warm``).  A static shortfall is not one (module
    docstring).
    """
    if direct is not None:
        direct.update(warm)
        if payload > direct.bound:
            return (
                f"direct method: {direct.claim} is {direct.payload:.5g} kg "
                f"(≈ {direct.estimate:.5g} kg on a fine mesh) < {payload:.5g} kg"
            )
    return ""


def diagnose(
    task: Task,
    payload: float | None = None,
    *,
    shortfalls: list[dict] | None = None,
    failure: str | None = None,
) -> Diagnosis:
    """Which actuator cannot do the task at ``payload`` (default m_p,min), when, by how much.

    Two checks: (1) static: the torque to hold each boundary configuration at
    rest (gravity) against the stall torques, for the arm and the base drive,
    at the payload and with no payload; (2) dynamic, when the static check
    passes: the TPBVP without torque bounds, along whose motion the needed
    torque is compared with the speed-dependent bounds.

    Parameters
    ----------
    task
    payload : float or None [kg]
    shortfalls
        ``static_shortfalls(task, payload)`` when the caller has it already (the
        search checks m_p,min once); computed here when None.
    failure
        How the bounded TPBVP at ``payload`` failed (the search's probe outcome and
        message); None: "did not converge".
    """
    mp = task.search.payload_min if payload is None else payload
    robot = task.robot
    shortfalls = static_shortfalls(task, mp) if shortfalls is None else list(shortfalls)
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
            "TPBVP " + ("did not converge" if failure is None else failure)
        )
    return Diagnosis(static_ok, shortfalls + empty, msg)


def limits_only_the_nlp_keeps(verification, direct_result) -> list:
    """The joint limits a TPBVP answer leaves that the direct NLP kept as path constraints.

    The direct NLP bounds the arm's positions and speeds by the URDF's limits
    (:mod:`maxload.direct.limits`); the TPBVP of §4.1 knows only the torque
    bounds (Eq. 24) and checks the limits afterwards (``[limits] indirect =
    "check"``).  When its answer leaves a limit the NLP kept, the two methods
    answer different problems: the direct limit is no certificate of the TPBVP's
    payload, and a proof from the NLP holds only within those limits.

    Parameters
    ----------
    verification
        The answer's :class:`~maxload.verification.Verification` (``joint_limits``:
        the worst excursion per joint and quantity).
    direct_result
        The direct NLP's result (``joint_limits["bounded"]``: quantity -> joints).

    Returns
    -------
    list of LimitViolation
        Empty when the answer keeps every limit the NLP bounds.
    """
    left = getattr(verification, "joint_limits", None) or []
    bounded = (getattr(direct_result, "joint_limits", None) or {}).get("bounded") or {}
    return [v for v in left if v.joint in (bounded.get(v.quantity) or ())]


def describe_limits_left(left) -> str:
    """``elbow_joint velocity by 0.398, ...``: the excursions, worst first [rad, rad/s, m, m/s]."""
    worst = sorted(left, key=lambda v: -abs(v.amount))
    return ", ".join(f"{v.joint} {v.quantity} by {abs(v.amount):.3g}" for v in worst)


def stiffness_note(task: Task, sol: TPBVPResult | None) -> str:
    """Why a TPBVP may be hard to converge here: its stiffness and the arm's lightest inertia.

    The fastest mode λ of the state–costate system at ``sol``
    (:func:`~maxload.indirect.mesh.fastest_mode`) grows as √(W₂/R)/I with I the
    arm's smallest mass-matrix eigenvalue (a light wrist joint against Eq. 26's small
    R): boundary layers of width ~1/λ at both ends, and near the limit a Newton basin
    in the payload that shrinks with them (a Panda on the planar base, λ·t_f ≈ 10⁴:
    warm starts 0.25 kg apart fail at 13.5 kg, 87 % of its direct limit; with a
    reflected inertia of 0.1 kg·m² on each joint, λ·t_f ≈ 600 and steps of 0.4 kg
    converge up to 97 %).  A motor's rotor, reflected through its gearbox, is the
    inertia URDF leaves out (``[robot] armature``).

    Returns
    -------
    str
        "" when ``sol`` is not a converged TPBVP solution or the problem is not stiff
        (λ·t_f ≤ :data:`~maxload.indirect.mesh.STIFF_PRODUCT`), else a clause to append
        to a message.
    """
    from maxload.indirect.mesh import STIFF_PRODUCT, fastest_mode
    from maxload.indirect.pmp import build_problem

    if sol is None or not getattr(sol, "success", False) or getattr(sol, "raw", None) is None:
        return ""
    problem = build_problem(task, float(sol.payload))
    lam = fastest_mode(problem, np.asarray(sol.raw.x), np.asarray(sol.raw.y))
    product = lam * float(sol.final_time)
    if product <= STIFF_PRODUCT:
        return ""
    robot = task.robot.at_payload(float(sol.payload))
    q = robot.neutral()
    lightest, joint = math.inf, ""
    for k in np.linspace(0, sol.q.shape[1] - 1, 5).astype(int):
        q[robot.arm_q] = sol.q[:, k]
        block = robot.mass_matrix(q)[np.ix_(robot.arm_v, robot.arm_v)]
        w, vec = np.linalg.eigh(block)
        if w[0] < lightest:
            lightest, joint = float(w[0]), robot.arm_joints[int(np.argmax(np.abs(vec[:, 0])))]
    text = (
        f"; the TPBVP is stiff here (fastest mode {lam:.3g} 1/s, λ·t_f = {product:.3g}): the "
        f"arm's smallest inertia is {lightest:.3g} kg·m², mostly {joint}, against Eq. 26's R"
    )
    armature = np.asarray(robot.model.armature, dtype=float)[robot.arm_v]
    if np.any(armature > 0.0):  # the usual missing term is there already
        return text + (
            f" (with the rotor inertia the task states, up to {np.max(armature):.3g} kg·m² "
            "per joint: what is left is the ratio of W₂ to R)"
        )
    return text + (
        "; motors' reflected inertia, which URDF does not state, is the usual missing term "
        "([robot] armature)"
    )
