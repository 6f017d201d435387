"""Direct transcription of the maximum-payload problem: one NLP solved by IPOPT (issue 6).

The indirect method (§4, :mod:`maxload.search.payload`) fixes the payload, solves the
Pontryagin TPBVP of a smooth surrogate cost (Eq. 25–33) and grows the payload
(Fig. 1).  The direct method states the paper's *original* problem (§3,
Eq. 11–14) as a single nonlinear programme and lets an NLP solver find the
payload and the motion together:

    maximise    m_p
    over        m_p, and q_nr, v_nr, a_nr at every collocation point
    subject to  q̇_nr = v_nr,  v̇_nr = a_nr                  (collocation, below)
                x(0) = x₀,  x(t_f) = x_f                     (Eq. 12–13)
                U⁻(v_nr) ≤ RNEA_nr(q, v, a; m_p) ≤ U⁺(v_nr)    (Eq. 14, 24)
                B⁻(v_r) ≤ RNEA_r(q, v, a; m_p) ≤ B⁺(v_r)       (base drive, when bounded)

with the base coordinates ``q_r(t), v_r(t), a_r(t)`` prescribed by the task's
base motion (§2.1) and ``q = [q_r, q_nr]`` etc.  This is the inverse-dynamics
form: the arm torques are *eliminated*, ``u = RNEA_nr(q, v, a)`` (the arm rows
of Eq. 7–8), so the controls of the NLP are the arm accelerations and the
dynamics enter only through the torque-bound constraints.  The base drive's
force is not a control; it is the base rows of RNEA along the motion, and its
DC-motor bound is one more path constraint (Table III, Case 2).

The payload enters linearly: RNEA is linear in the inertial parameters, so
``RNEA(q, v, a; m_p) = τ₀ + m_p (τ₁ − τ₀)`` with ``τ₀``, ``τ₁`` the inverse
dynamics of two copies of the robot carrying 0 kg and 1 kg.  Values and first
derivatives come from Pinocchio (``rnea``, ``computeRNEADerivatives``).

Discretisation
--------------
``nodes`` mesh points ``t_k = k t_f / (nodes − 1)``, uniform.

* ``"trapezoidal"``: the collocation points are the nodes; per interval
  ``q_{k+1} − q_k = h (v_k + v_{k+1}) / 2`` and ``v_{k+1} − v_k = h (a_k + a_{k+1}) / 2``.
  Torque bounds at the nodes; the torque is linear between them.  Second order.
* ``"hermite-simpson"`` (separated form): the collocation points are the nodes
  and the interval midpoints (2·nodes − 1 points); per interval Simpson's rule
  ``x_{k+1} − x_k = h (f_k + 4 f_c + f_{k+1}) / 6`` and the Hermite midpoint
  ``x_c = (x_k + x_{k+1}) / 2 + h (f_k − f_{k+1}) / 8`` with ``x = [q, v]``,
  ``f = [v, a]``.  Torque bounds at nodes and midpoints; the torque is
  quadratic on each interval.  Fourth order where the solution is smooth.

The collocation constraints are divided by h (so their residuals are
velocities and accelerations) and the torque bounds by the stall torques
(so they read ``−1 ≤ (τ + K₂ v) / K₁ ≤ 1``).

The maximum-payload optimum is bang-bang (torques on their bounds, switching):
across a switch the discrete torque ramps over one interval, so the discrete
payload approaches the continuous one at second order in h for both schemes.

Solver
------
IPOPT (interior point, sparse MUMPS factorisation, exact or quasi-Newton
Hessian) through CasADi, whose PyPI wheels bundle IPOPT: no compiler and no
system library needed.  The pip wheels of Pinocchio do not ship
``pinocchio.casadi``, so the NLP is given to ``casadi.nlpsol`` as numpy
callbacks (``casadi.Callback``) with its own constraint Jacobian (``jac_g``,
analytic, from ``computeRNEADerivatives``) and Hessian of the Lagrangian
(``hess_lag``).  Pinocchio's Python bindings do not expose second-order RNEA
derivatives, so the Hessian is the forward difference of the analytic first
derivatives contracted with the multipliers (``hessian="finite-difference"``,
the default: block diagonal per collocation point, 2m extra
``computeRNEADerivatives`` calls per point); ``hessian="limited-memory"``
uses IPOPT's L-BFGS instead (it needs hundreds of iterations on Case 1 where
the default needs about 20, and does not converge on the single link in 3000).
The callbacks loop over the collocation points only to call Pinocchio (one
call per point and perturbation, the outputs copied whole into stacks); the
cutting, the products with the multipliers, the differences and the
symmetrisation are vectorised over the points, the 0 kg and 1 kg derivatives of
the last Jacobian are reused by the Hessian at the same iterate, and CasADi
hands its buffers over without building DMs (``benchmarks/bench_direct.py``
times this against the per-point loops and checks that the values are
unchanged).
scipy's ``trust-constr`` would also serve, but it is a pure-Python trust-region
interior point with projected conjugate gradients, much slower on NLPs of a few
thousand variables; SLSQP factors dense matrices.  CasADi is imported only when
a problem is solved, so ``import maxload.direct.nlp`` stays light.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicHermiteSpline

from maxload.base_motion import quintic
from maxload.direct.warm_start import guess_from_direct
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import TPBVPResult, solution_control
from maxload.indirect.pmp import build_problem

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem
    from maxload.model.robot import Robot
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Transcription schemes.
METHODS = ("trapezoidal", "hermite-simpson")
#: Hessian options.
HESSIANS = ("finite-difference", "limited-memory")
#: Default number of mesh nodes.
DEFAULT_NODES = 100
#: Default IPOPT tolerance (``tol`` and ``constr_viol_tol``; constraints scaled as above) [1].
DIRECT_TOLERANCE = 1e-8
#: Relative forward-difference step of the Hessian of the Lagrangian [1].
FD_STEP = 1e-7

#: IPOPT return statuses → (status code, success).
_IPOPT_STATUS: dict[str, tuple[int, bool]] = {
    "Solve_Succeeded": (0, True),
    "Solved_To_Acceptable_Level": (1, True),
    "Infeasible_Problem_Detected": (2, False),
    "Maximum_Iterations_Exceeded": (3, False),
    "Maximum_CpuTime_Exceeded": (3, False),
    "Maximum_WallTime_Exceeded": (3, False),
}


# ---------------------------------------------------------------------- result
@dataclass
class DirectResult:
    """Result of :func:`max_payload_direct` (scipy ``OptimizeResult`` habits).

    Attributes
    ----------
    success : bool
        IPOPT converged (to its tolerance, or to its acceptable level).
    status : int
        0 solved, 1 solved to the acceptable level, 2 infeasible problem
        detected, 3 iteration or time limit, 4 any other IPOPT failure.
    message : str
        IPOPT's return status.
    payload : float [kg]
        The maximum payload m_p of the discrete problem.
    final_time : float [s]
    method : str
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    nodes : int
        Mesh nodes (``points`` counts the collocation points: nodes, plus the
        midpoints for Hermite–Simpson).
    t : (P,) [s]
        Collocation points.
    q, v : (m, P) [rad, rad/s]
        Arm positions and velocities.
    a : (m, P) [rad/s²]
        Arm accelerations.
    u : (m, P) [N·m]
        Arm torques, RNEA_nr(q, v, a; m_p).
    upper, lower : (m, P) [N·m]
        Torque bounds U±(v).
    base_force : (n_base, P) [N or N·m]
        Base rows of RNEA: what the base drive supplies.
    base_upper, base_lower : (n_base, P) or None
        The base drive's bounds when the task gives them.
    iterations : int
        IPOPT iterations.
    solve_time : float [s]
        Wall time of the whole call (building, solving, packaging).
    constraint_violation : float
        Largest violation of the scaled NLP constraints at the solution [1].
    multipliers : dict
        NLP multipliers (CasADi's sign convention: the Lagrangian is
        ``−m_p + λ_gᵀ g + λ_xᵀ w``): ``"collocation"`` (rows per interval,
        nodes − 1), on the collocation residuals divided by h [kg·s/rad,
        kg·s²/rad], rows ``[q, v]`` (trapezoidal) or ``[q Simpson, q Hermite,
        v Simpson, v Hermite]`` (m each); ``"torque"`` (m, P) [kg/(N·m)] and ``"base"`` (n_base, P)
        or None [kg/N], on the unscaled torque bounds (> 0: upper bound
        active, < 0: lower); ``"x"`` (n_w,) on the variable bounds.
    n_variables, n_constraints : int
    hessian : str
    stats : dict
        IPOPT's statistics (iteration counts, timings, return status).
    task_name : str
    """

    success: bool
    status: int
    message: str
    payload: float
    final_time: float
    method: str
    nodes: int
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    iterations: int
    solve_time: float
    constraint_violation: float
    multipliers: dict[str, Any] = field(default_factory=dict)
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    n_variables: int = 0
    n_constraints: int = 0
    hessian: str = "finite-difference"
    stats: dict[str, Any] = field(default_factory=dict)
    task_name: str = ""

    @property
    def points(self) -> int:
        """Number of collocation points P."""
        return int(self.t.size)

    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """The transcription's torque at times t, (m,) or (m, N) [N·m].

        Piecewise linear between the nodes (trapezoidal), piecewise quadratic
        through node, midpoint and node (Hermite–Simpson): the control the
        scheme assumes, and the one :func:`verify_direct` applies open loop.
        """
        return _piecewise(self.t, self.u, self.method, t)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """The arm acceleration interpolated like :meth:`torque`, (m,) or (m, N) [rad/s²]."""
        return _piecewise(self.t, self.a, self.method, t)

    def tpbvp_guess(self, problem: PMPProblem) -> tuple[np.ndarray, np.ndarray]:
        """A TPBVP guess ``(t, y)`` in ``problem``'s scaling from this solution.

        See :func:`maxload.direct.warm_start.guess_from_direct`.
        """
        return guess_from_direct(problem, self)

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """x = [q, v] at times t by cubic Hermite interpolation, (2m,) or (2m, N)."""
        spline = CubicHermiteSpline(
            self.t, np.vstack([self.q, self.v]), np.vstack([self.v, self.a]), axis=1
        )
        return spline(np.clip(t, self.t[0], self.t[-1]))

    def summary(self) -> dict:
        """JSON-friendly summary (no arrays)."""
        return {
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "payload": float(self.payload),
            "final_time": float(self.final_time),
            "method": self.method,
            "nodes": int(self.nodes),
            "points": self.points,
            "iterations": int(self.iterations),
            "solve_time": float(self.solve_time),
            "constraint_violation": float(self.constraint_violation),
            "n_variables": int(self.n_variables),
            "n_constraints": int(self.n_constraints),
            "hessian": self.hessian,
        }


def _piecewise(tp: np.ndarray, y: np.ndarray, method: str, t: float | np.ndarray) -> np.ndarray:
    """Evaluate node values y (k, P) as the scheme's control interpolant at times t."""
    scalar = np.ndim(t) == 0
    tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), tp[0], tp[-1])
    if method == "trapezoidal":
        k = np.clip(np.searchsorted(tp, tt, side="right") - 1, 0, tp.size - 2)
        w = (tt - tp[k]) / (tp[k + 1] - tp[k])
        out = y[:, k] * (1.0 - w) + y[:, k + 1] * w
    else:
        nodes = tp[::2]
        k = np.clip(np.searchsorted(nodes, tt, side="right") - 1, 0, nodes.size - 2)
        s = (tt - nodes[k]) / (nodes[k + 1] - nodes[k])  # in [0, 1]; midpoint at 1/2
        l0 = 2.0 * (s - 0.5) * (s - 1.0)
        lc = -4.0 * s * (s - 1.0)
        l1 = 2.0 * s * (s - 0.5)
        out = y[:, 2 * k] * l0 + y[:, 2 * k + 1] * lc + y[:, 2 * k + 2] * l1
    return out[:, 0] if scalar else out


# --------------------------------------------------------------- the problem
class DirectTranscription:
    """The maximum-payload NLP of one task on one mesh (build and inspect; no solving).

    Variables ``w = [m_p, z_0, …, z_{P−1}]`` with ``z_j = [q_j, v_j, a_j]`` (3m
    each) at the collocation points; constraints ``g = [collocation (linear);
    torque bounds at every point]``, see the module docstring.

    Parameters
    ----------
    task
        The task (robot, base motion, boundary states, actuators, final time).
    nodes
        Mesh nodes, ≥ 3.
    method
        ``"trapezoidal"`` or ``"hermite-simpson"``.

    Attributes
    ----------
    t : (P,) [s]
        Collocation points.
    n_w, n_g, n_lin : int
        Variables, constraints, and linear (collocation) constraints.
    lbw, ubw : (n_w,)
        Variable bounds (boundary states fixed; 0 ≤ m_p ≤ payload_max).
    lbg, ubg : (n_g,)
        Constraint bounds.
    jac_rows, jac_cols, hess_rows, hess_cols : int arrays
        Sparsity of the constraint Jacobian and of the upper triangle of the
        Hessian of the Lagrangian, in the order of :meth:`jacobian` and
        :meth:`hessian`.
    """

    def __init__(self, task: Task, nodes: int = DEFAULT_NODES, method: str = "trapezoidal") -> None:
        if method not in METHODS:
            raise InvalidValueError("method", method, f"one of {list(METHODS)}")
        if isinstance(nodes, bool) or not isinstance(nodes, int | np.integer) or nodes < 3:
            raise InvalidValueError("nodes", nodes, "an integer ≥ 3")
        self.task = task
        self.method = method
        self.nodes = int(nodes)
        robot = task.robot
        self.m = m = robot.n_arm
        self.final_time = tf = float(task.final_time)
        # robot copies carrying 0 kg, 1 kg and the current iterate's payload
        self._robots = [robot.at_payload(0.0), robot.at_payload(1.0), robot.at_payload(0.0)]
        self.P = P = self.nodes if method == "trapezoidal" else 2 * self.nodes - 1
        self.t = np.linspace(0.0, tf, P)
        self.h = tf / (self.nodes - 1)
        qr, vr, ar = task.base_motion(self.t)
        self._Q = np.zeros((P, robot.nq))
        self._V = np.zeros((P, robot.nv))
        self._A = np.zeros((P, robot.nv))
        self._Q[:, robot.base_q] = np.asarray(qr).T
        self._V[:, robot.base_v] = np.asarray(vr).T
        self._A[:, robot.base_v] = np.asarray(ar).T
        self.v_base = np.asarray(vr, dtype=float).reshape(robot.n_base, P)
        self._arm_q, self._arm_v = robot.arm_q, robot.arm_v
        # variables
        self.n_w = 1 + 3 * m * P
        base = 1 + 3 * m * np.arange(P)[:, None]
        self.iq = base + np.arange(m)
        self.iv = base + m + np.arange(m)
        self.ia = base + 2 * m + np.arange(m)
        self.lbw = np.full(self.n_w, -np.inf)
        self.ubw = np.full(self.n_w, np.inf)
        self.lbw[0], self.ubw[0] = 0.0, float(task.search.payload_max)
        for j, x in ((0, task.x0), (P - 1, task.xf)):
            self.lbw[self.iq[j]] = self.ubw[self.iq[j]] = x[:m]
            self.lbw[self.iv[j]] = self.ubw[self.iv[j]] = x[m:]
        # rows of RNEA that are bounded: the arm's, then the base drive's
        self.bounded_base = task.base_actuators is not None and robot.n_base > 0
        self.rows = np.concatenate([robot.arm_v, robot.base_v if self.bounded_base else []])
        self.rows = self.rows.astype(int)
        self.n_c = self.rows.size
        k1 = [task.actuators.k1]
        k2 = [task.actuators.k2]
        if self.bounded_base:
            k1.append(task.base_actuators.k1)
            k2.append(task.base_actuators.k2)
        self.k1 = np.concatenate(k1)
        self.k2 = np.concatenate(k2)
        self._build_linear()
        self.n_g = self.n_lin + self.n_c * P
        # torque bounds: −1 ≤ (τ + K₂ v) / K₁ ≤ 1; the base velocity is known, so its term
        # moves into the bounds
        lb = -np.ones((P, self.n_c))
        ub = np.ones((P, self.n_c))
        if self.bounded_base:
            shift = (
                task.base_actuators.k2[:, None] * self.v_base / task.base_actuators.k1[:, None]
            ).T
            lb[:, m:] -= shift
            ub[:, m:] -= shift
        self.lbg = np.concatenate([np.zeros(self.n_lin), lb.ravel()])
        self.ubg = np.concatenate([np.zeros(self.n_lin), ub.ravel()])
        self._build_sparsity()
        # flat indices, into a flattened [∂τ/∂q, ∂τ/∂v, M] stack of nv × nv matrices, of the
        # (bounded rows × arm columns) blocks; M through its upper triangle (all Pinocchio
        # versions fill that one)
        nv = robot.nv
        r, c = np.meshgrid(self.rows, robot.arm_v, indexing="ij")
        rc = (r * nv + c).ravel()
        rc_sym = (np.minimum(r, c) * nv + np.maximum(r, c)).ravel()
        self._cut = np.concatenate([rc, nv * nv + rc, 2 * nv * nv + rc_sym])
        # the last jacobian's w[1:] and derivative blocks of the 0 kg and 1 kg copies
        self._jac_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.n_constraint_evals = 0
        self.n_jacobian_evals = 0
        self.n_hessian_evals = 0

    # ------------------------------------------------------------ structure
    def _build_linear(self) -> None:
        m, h = self.m, self.h
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        row = 0

        def add(terms: list[tuple[np.ndarray, float]]) -> None:
            nonlocal row
            for idx, c in terms:
                rows.append(row + np.arange(m))
                cols.append(idx)
                vals.append(np.full(m, c))
            row += m

        iq, iv, ia = self.iq, self.iv, self.ia
        if self.method == "trapezoidal":
            self.collocation_rows = 2 * m
            for k in range(self.nodes - 1):
                add([(iq[k + 1], 1 / h), (iq[k], -1 / h), (iv[k], -0.5), (iv[k + 1], -0.5)])
                add([(iv[k + 1], 1 / h), (iv[k], -1 / h), (ia[k], -0.5), (ia[k + 1], -0.5)])
        else:
            self.collocation_rows = 4 * m
            for k in range(self.nodes - 1):
                a, c, b = 2 * k, 2 * k + 1, 2 * k + 2
                for x, f in ((iq, iv), (iv, ia)):
                    add(
                        [
                            (x[b], 1 / h),
                            (x[a], -1 / h),
                            (f[a], -1 / 6),
                            (f[c], -4 / 6),
                            (f[b], -1 / 6),
                        ]
                    )
                    add(
                        [
                            (x[c], 1 / h),
                            (x[a], -0.5 / h),
                            (x[b], -0.5 / h),
                            (f[a], -1 / 8),
                            (f[b], 1 / 8),
                        ]
                    )
        self.n_lin = row
        self._lin_rows = np.concatenate(rows)
        self._lin_cols = np.concatenate(cols)
        self._lin_vals = np.concatenate(vals)

    def _build_sparsity(self) -> None:
        m, P, n_c = self.m, self.P, self.n_c
        # nonlinear Jacobian block of point j: rows n_c × columns [m_p, q_j, v_j, a_j]
        zc = np.hstack([self.iq, self.iv, self.ia])  # (P, 3m)
        cols = np.hstack([np.zeros((P, 1), dtype=int), zc])  # (P, 1 + 3m)
        r = self.n_lin + n_c * np.arange(P)[:, None] + np.arange(n_c)  # (P, n_c)
        nl_rows = np.repeat(r[:, :, None], 1 + 3 * m, axis=2)
        nl_cols = np.repeat(cols[:, None, :], n_c, axis=1)
        self.jac_rows = np.concatenate([self._lin_rows, nl_rows.ravel()])
        self.jac_cols = np.concatenate([self._lin_cols, nl_cols.ravel()])
        # Hessian of the Lagrangian, upper triangle: (m_p, z_j) and the structurally non-zero
        # entries of the z_j block (τ is linear in a and M does not depend on v)
        kind = np.repeat([0, 1, 2], m)  # q, v, a
        ii, jj = np.triu_indices(3 * m)
        keep = ~((kind[ii] >= 1) & (kind[jj] == 2))
        self._hb_i, self._hb_j = ii[keep], jj[keep]
        h_rows = [np.zeros((P, 3 * m), dtype=int), zc[:, self._hb_i]]
        h_cols = [zc, zc[:, self._hb_j]]
        self.hess_rows = np.hstack(h_rows).ravel()
        self.hess_cols = np.hstack(h_cols).ravel()

    # ------------------------------------------------------------ variables
    def unpack(self, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """``(m_p [kg], q (m, P) [rad], v (m, P) [rad/s], a (m, P) [rad/s²])`` from w."""
        w = np.asarray(w, dtype=float)
        return float(w[0]), w[self.iq].T.copy(), w[self.iv].T.copy(), w[self.ia].T.copy()

    def pack(self, payload: float, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """w from m_p [kg] and (m, P) arrays of q, v, a."""
        w = np.empty(self.n_w)
        w[0] = payload
        w[self.iq] = np.asarray(q).T
        w[self.iv] = np.asarray(v).T
        w[self.ia] = np.asarray(a).T
        return w

    def initial_guess(self, warm_start: TPBVPResult | DirectResult | None = None) -> np.ndarray:
        """w₀: the rest-to-rest quintic from x₀ to x_f at m_p,min, or a previous solution.

        A :class:`~maxload.indirect.bvp.TPBVPResult` is interpolated with solve_bvp's
        interpolant; its torque (Eq. 32) is turned into accelerations by the
        reduced dynamics at its payload.  A :class:`DirectResult` (another mesh
        or scheme) is interpolated by :meth:`DirectResult.state` and
        :meth:`DirectResult.acceleration`.
        """
        task, m, t = self.task, self.m, self.t
        if warm_start is None:
            s, ds, dds = quintic(t, self.final_time)
            q0, qf = task.x0[:m], task.xf[:m]
            d = (qf - q0)[:, None]
            return self.pack(task.search.payload_min, q0[:, None] + d * s, d * ds, d * dds)
        if isinstance(warm_start, DirectResult):
            x = warm_start.state(t)
            return self.pack(warm_start.payload, x[:m], x[m:], warm_start.acceleration(t))
        if isinstance(warm_start, TPBVPResult):
            if abs(warm_start.final_time - self.final_time) > 1e-9:
                raise InvalidValueError(
                    "warm_start.final_time", warm_start.final_time, f"{self.final_time} s"
                )
            y = warm_start.raw.sol(t)
            q, v = y[:m], y[m : 2 * m]
            u = solution_control(task, warm_start, t)
            problem = build_problem(task, warm_start.payload)
            a = problem.dynamics.evaluate(t, q, v, u, derivatives=False).a
            return self.pack(warm_start.payload, q, v, a)
        raise InvalidValueError(
            "warm_start", type(warm_start).__name__, "a TPBVPResult, a DirectResult or None"
        )

    # ------------------------------------------------------------ evaluation
    def _configurations(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full ``(Q (P, nq) [rad, m], V (P, nv) [rad/s, m/s], A (P, nv) [rad/s², m/s²])``.

        The base coordinates come from the prescribed base motion, the arm's from w.
        """
        Q, V, A = self._Q.copy(), self._V.copy(), self._A.copy()
        Q[:, self._arm_q] = w[self.iq]
        V[:, self._arm_v] = w[self.iv]
        A[:, self._arm_v] = w[self.ia]
        return Q, V, A

    def _set_payload(self, mp: float) -> None:
        mp = max(float(mp), 0.0)
        if mp != self._robots[2].payload:
            self._robots[2] = self._robots[2].at_payload(mp)

    def _rnea_derivatives(
        self,
        robot: Robot,
        Q: np.ndarray,
        V: np.ndarray,
        A: np.ndarray,
        tau: np.ndarray | None = None,
    ) -> np.ndarray:
        """The analytic RNEA derivatives of one robot copy at N configurations.

        One ``computeRNEADerivatives`` call per configuration (Pinocchio has no
        batched derivatives); its three (nv, nv) outputs are copied whole into a
        stack and cut to the bounded rows × arm columns by one ``np.take``
        after the loop.

        Parameters
        ----------
        robot
            One of the robot copies (its model and data are used).
        Q : (N, nq) [rad, m]
        V : (N, nv) [rad/s, m/s]
        A : (N, nv) [rad/s², m/s²]
        tau : (N, nv) or None
            Filled with τ = RNEA(q, v, a) [N·m or N] when given.

        Returns
        -------
        (N, 3, n_c, m) array
            ``[∂τ/∂q [N·m/rad], ∂τ/∂v [N·m·s/rad], ∂τ/∂a = M [kg·m²]]`` per
            configuration (bounded rows × arm columns; N or kg·m for base rows).
        """
        n, nv = len(Q), self._V.shape[1]
        full = np.empty((n, 3, nv, nv))
        model, data = robot.model, robot.data
        derivatives = pin.computeRNEADerivatives
        if tau is None:
            for q, v, a, out in zip(Q, V, A, full, strict=True):
                out[0], out[1], out[2] = derivatives(model, data, q, v, a)
        else:
            live = data.tau
            if np.shares_memory(live, data.tau):  # the binding hands out views of Data::tau
                for q, v, a, out, t in zip(Q, V, A, full, tau, strict=True):
                    out[0], out[1], out[2] = derivatives(model, data, q, v, a)
                    t[...] = live
            else:
                for q, v, a, out, t in zip(Q, V, A, full, tau, strict=True):
                    out[0], out[1], out[2] = derivatives(model, data, q, v, a)
                    t[...] = data.tau
        # np.take, not [:, cut] (which may come out in F order): each (n_c, m) block C-ordered,
        # so that _contract hands BLAS the strides the per-point products had
        cut = np.take(full.reshape(n, -1), self._cut, axis=1)
        return cut.reshape(n, 3, self.n_c, self.m)

    @staticmethod
    def _contract(d: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """``G = [(∂τ/∂q)ᵀ μ, (∂τ/∂v)ᵀ μ, Mᵀ μ]`` for stacks of derivative blocks.

        Parameters
        ----------
        d : (..., 3, n_c, m)
            Derivative blocks, as :meth:`_rnea_derivatives` returns them.
        mu : (..., n_c) [1/(N·m) or 1/N]
            Weights of the constraint rows, broadcast against ``d.shape[:-3]``.

        Returns
        -------
        (..., 3m) array
            The weighted sums over the rows: one BLAS matrix-vector product per
            block, with the operands and strides of a per-point ``Dᵀ @ μ`` on a
            C-ordered block, hence rounded as that one is (``einsum`` is not:
            BLAS fuses multiply and add).
        """
        g = np.matmul(d.swapaxes(-1, -2), mu[..., None, :, None])
        return g.reshape(*g.shape[:-3], 3 * d.shape[-1])

    def inverse_dynamics(self, w: np.ndarray) -> np.ndarray:
        """RNEA(q, v, a; m_p) at every collocation point, (P, nv) [N·m or N]."""
        w = np.asarray(w, dtype=float)
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        t0 = np.empty((self.P, self._V.shape[1]))
        t1 = np.empty_like(t0)
        rnea = pin.rnea
        for q, v, a, x0, x1 in zip(Q, V, A, t0, t1, strict=True):
            x0[...] = rnea(r0.model, r0.data, q, v, a)
            x1[...] = rnea(r1.model, r1.data, q, v, a)
        return t0 + float(w[0]) * (t1 - t0)

    def constraints(self, w: np.ndarray) -> np.ndarray:
        """g(w), (n_g,): collocation residuals / h, then (τ + K₂ v) / K₁ per point."""
        self.n_constraint_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        lin = np.bincount(
            self._lin_rows, weights=self._lin_vals * w[self._lin_cols], minlength=self.n_lin
        )
        tau = self.inverse_dynamics(w)[:, self.rows]
        tau[:, : self.m] += self.k2[: self.m] * w[self.iv]
        return np.concatenate([lin, (tau / self.k1).ravel()])

    def jacobian(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g(w), ∂g/∂w values in the order of ``jac_rows``, ``jac_cols``).

        The derivatives of the 0 kg and 1 kg copies are kept for a
        :meth:`hessian` call at the same w (IPOPT asks for both at every iterate).
        """
        self.n_jacobian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        m, P, n_c = self.m, self.P, self.n_c
        mp = float(w[0])
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        tau0 = np.empty((P, self._V.shape[1]))
        tau1 = np.empty_like(tau0)
        d0 = self._rnea_derivatives(r0, Q, V, A, tau0)
        d1 = self._rnea_derivatives(r1, Q, V, A, tau1)
        self._jac_cache = (w[1:].copy(), d0, d1)
        t0, t1 = tau0[:, self.rows], tau1[:, self.rows]
        tau = t0 + mp * (t1 - t0)
        blocks = np.empty((P, n_c, 1 + 3 * m))
        blocks[:, :, 0] = t1 - t0
        d = d0 + mp * (d1 - d0)  # (P, [q, v, a], n_c, m)
        blocks[:, :, 1:] = d.transpose(0, 2, 1, 3).reshape(P, n_c, 3 * m)
        idx = np.arange(m)
        blocks[:, idx, 1 + m + idx] += self.k2[:m]
        tau[:, :m] += self.k2[:m] * w[self.iv]
        blocks /= self.k1[None, :, None]
        lin = np.bincount(
            self._lin_rows, weights=self._lin_vals * w[self._lin_cols], minlength=self.n_lin
        )
        g = np.concatenate([lin, (tau / self.k1).ravel()])
        return g, np.concatenate([self._lin_vals, blocks.ravel()])

    def hessian(self, w: np.ndarray, lam_g: np.ndarray) -> np.ndarray:
        """Upper triangle of ∇²(λ_gᵀ g) in the order of ``hess_rows``, ``hess_cols``.

        Per point j, with μ = λ_j / K₁ and G(z) = (∂τ/∂z)ᵀ μ (analytic):
        ∂²/∂z² is the forward difference of G over q and v (the a-columns follow
        by symmetry, τ being linear in a), and ∂²/∂m_p∂z = (∂(τ₁ − τ₀)/∂z)ᵀ μ.
        Points where μ = 0 contribute nothing and cost nothing.  The Pinocchio
        calls (2 + 2m per point, or 2m when :meth:`jacobian` was last called at
        the same w) run in one loop; the products with μ, the differences and
        the symmetrisation are done for all points at once.
        """
        self.n_hessian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        lam = np.asarray(lam_g, dtype=float).ravel()[self.n_lin :].reshape(self.P, self.n_c)
        mu = lam / self.k1
        m, P, n_c = self.m, self.P, self.n_c
        self._set_payload(float(w[0]))
        r0, r1, rm = self._robots
        out = np.zeros((P, 3 * m + self._hb_i.size))  # [cross (m_p, z_j) | block (z_j, z_j)]
        active = np.flatnonzero(np.any(mu, axis=1))
        n_a = active.size
        if n_a == 0:
            return out.ravel()
        mu = mu[active]
        Q, V, A = self._configurations(w)
        Q, V, A = Q[active], V[active], A[active]
        cache = self._jac_cache
        if cache is not None and np.array_equal(cache[0], w[1:]):
            d0, d1 = cache[1][active], cache[2][active]
        else:
            d0 = self._rnea_derivatives(r0, Q, V, A)
            d1 = self._rnea_derivatives(r1, Q, V, A)
        g0 = self._contract(d0, mu)
        g1 = self._contract(d1, mu)
        cross = g1 - g0
        gm = g0 + rm.payload * cross
        # perturbed configurations (point, k, [q_k + δ, v_k + δ]) [rad, rad/s]
        arm_q, arm_v = self._arm_q, self._arm_v
        step_q = FD_STEP * np.maximum(1.0, np.abs(Q[:, arm_q]))  # (n_a, m)
        step_v = FD_STEP * np.maximum(1.0, np.abs(V[:, arm_v]))
        Qp = np.repeat(Q, 2 * m, axis=0)
        Vp = np.repeat(V, 2 * m, axis=0)
        Ap = np.repeat(A, 2 * m, axis=0)
        k = np.arange(m)
        Qp.reshape(n_a, m, 2, -1)[:, k, 0, arm_q] += step_q
        Vp.reshape(n_a, m, 2, -1)[:, k, 1, arm_v] += step_v
        dp = self._rnea_derivatives(rm, Qp, Vp, Ap).reshape(n_a, m, 2, 3, n_c, m)
        gp = self._contract(dp, mu[:, None, None, :])  # (n_a, m, 2, 3m)
        steps = np.stack([step_q, step_v], axis=-1)  # (n_a, m, 2)
        cols = (gp - gm[:, None, None, :]) / steps[..., None]  # cols[:, k, t] = H[:, t m + k]
        H = np.empty((n_a, 3 * m, 3 * m))
        H[:, :, : 2 * m] = cols.transpose(0, 3, 2, 1).reshape(n_a, 3 * m, 2 * m)
        H[:, : 2 * m, 2 * m :] = H[:, 2 * m :, : 2 * m].transpose(0, 2, 1)
        S = H[:, : 2 * m, : 2 * m]
        H[:, : 2 * m, : 2 * m] = 0.5 * (S + S.transpose(0, 2, 1))
        out[active, : 3 * m] = cross
        out[active, 3 * m :] = H[:, self._hb_i, self._hb_j]
        return out.ravel()

    def violation(self, w: np.ndarray) -> float:
        """Largest violation of the (scaled) constraints and variable bounds at w."""
        w = np.asarray(w, dtype=float).ravel()
        g = self.constraints(w)
        viol = np.concatenate([self.lbg - g, g - self.ubg, self.lbw - w, w - self.ubw, [0.0]])
        return float(np.max(viol[np.isfinite(viol)]))


# ------------------------------------------------------------- CasADi glue
def _casadi_functions(prob: DirectTranscription) -> tuple[Any, Any, Any]:
    """CasADi callbacks for g, jac_g and hess_lag (imported here: casadi is heavy)."""
    import casadi as ca

    def ccs(rows: np.ndarray, cols: np.ndarray, nrow: int, ncol: int) -> tuple[Any, np.ndarray]:
        order = np.lexsort((rows, cols))
        colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=ncol))])
        sp = ca.Sparsity(nrow, ncol, colind.tolist(), rows[order].tolist())
        return sp, order

    jac_sp, jac_order = ccs(prob.jac_rows, prob.jac_cols, prob.n_g, prob.n_w)
    hess_sp, hess_order = ccs(prob.hess_rows, prob.hess_cols, prob.n_w, prob.n_w)
    x_sp = ca.Sparsity.dense(prob.n_w, 1)
    g_sp = ca.Sparsity.dense(prob.n_g, 1)
    p_sp = ca.Sparsity.dense(0, 1)
    f_sp = ca.Sparsity.dense(1, 1)

    class _Numpy(ca.Callback):
        def __init__(
            self, name: str, ins: list, outs: list, fn: Callable, jacobian: Any = None
        ) -> None:
            ca.Callback.__init__(self)
            self._ins, self._outs, self._fn, self._jacobian = ins, outs, fn, jacobian
            self.construct(name, {})

        def has_jacobian(self) -> bool:
            return self._jacobian is not None

        def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> Any:
            # CasADi asks for d(output)/d(input) of the one-input, one-output g callback
            xs = ca.MX.sym(inames[0], x_sp)
            gs = ca.MX.sym(inames[1], g_sp)
            jac = self._jacobian(xs, ca.MX(0, 1))[1]
            return ca.Function(name, [xs, gs], [jac], inames, onames, opts)

        def get_n_in(self) -> int:
            return len(self._ins)

        def get_n_out(self) -> int:
            return len(self._outs)

        def get_sparsity_in(self, i: int) -> Any:
            return self._ins[i]

        def get_sparsity_out(self, i: int) -> Any:
            return self._outs[i]

        def eval(self, args: list) -> list:
            arrays = [np.asarray(a.nonzeros(), dtype=float) for a in args]
            return [ca.DM(sp, out) for sp, out in zip(self._outs, self._fn(*arrays), strict=True)]

        def has_eval_buffer(self) -> bool:
            return True

        def eval_buffer(self, args: list, res: list) -> int:
            # CasADi's nonzero buffers (memoryviews; None for an empty input or an output
            # nobody asked for): no DM built from, or read into, Python lists
            arrays = [
                np.zeros(sp.nnz()) if a is None else np.frombuffer(a, dtype=float)
                for sp, a in zip(self._ins, args, strict=True)
            ]
            for buf, out in zip(res, self._fn(*arrays), strict=True):
                if buf is not None:
                    np.frombuffer(buf, dtype=float)[:] = out
            return 0

    def g_fn(x: np.ndarray) -> list[np.ndarray]:
        return [prob.constraints(x)]

    def jac_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        g, vals = prob.jacobian(x)
        return [g, vals[jac_order]]

    def hess_fn(
        x: np.ndarray, _p: np.ndarray, _lam_f: np.ndarray, lam_g: np.ndarray
    ) -> list[np.ndarray]:
        return [prob.hessian(x, lam_g)[hess_order]]

    jac_cb = _Numpy("direct_jac_g", [x_sp, p_sp], [g_sp, jac_sp], jac_fn)
    g_cb = _Numpy("direct_g", [x_sp], [g_sp], g_fn, jacobian=jac_cb)
    hess_cb = _Numpy("direct_hess_lag", [x_sp, p_sp, f_sp, g_sp], [hess_sp], hess_fn)
    return g_cb, jac_cb, hess_cb


# ------------------------------------------------------------------- solve
def max_payload_direct(
    task: Task,
    nodes: int = DEFAULT_NODES,
    *,
    method: Literal["trapezoidal", "hermite-simpson"] = "trapezoidal",
    tol: float = DIRECT_TOLERANCE,
    max_iter: int = 3000,
    warm_start: TPBVPResult | DirectResult | None = None,
    hessian: Literal["finite-difference", "limited-memory"] = "finite-difference",
    verbose: bool = False,
    ipopt_options: dict[str, Any] | None = None,
) -> DirectResult:
    """The maximum payload by direct transcription and IPOPT (see the module docstring).

    Parameters
    ----------
    task
        The task.
    nodes
        Mesh nodes (uniform), ≥ 3.
    method
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    tol
        IPOPT's ``tol`` and ``constr_viol_tol`` [1] (constraints scaled: torque
        bounds by the stall torques, collocation residuals divided by h).
    max_iter
        IPOPT iteration limit.
    warm_start
        A TPBVP solution (interpolated: q, v, and the torques turned into
        accelerations) or a previous direct solution; default the quintic
        rest-to-rest guess at ``task.search.payload_min``.
    hessian
        ``"finite-difference"`` (of the analytic Jacobian; default) or
        ``"limited-memory"`` (IPOPT's L-BFGS).
    verbose
        Let IPOPT print its iterations.
    ipopt_options
        Extra IPOPT options (e.g. ``{"mu_strategy": "monotone"}``).

    Returns
    -------
    DirectResult
        Non-convergence is a status (``success = False``), never an exception.
    """
    import casadi as ca

    t_start = time.perf_counter()
    if hessian not in HESSIANS:
        raise InvalidValueError("hessian", hessian, f"one of {list(HESSIANS)}")
    if not (np.isfinite(tol) and tol > 0):
        raise InvalidValueError("tol", tol, "a tolerance > 0")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise InvalidValueError("max_iter", max_iter, "an integer ≥ 1")
    prob = DirectTranscription(task, nodes, method)
    w0 = np.clip(prob.initial_guess(warm_start), prob.lbw, prob.ubw)
    g_cb, jac_cb, hess_cb = _casadi_functions(prob)
    x = ca.MX.sym("w", prob.n_w)
    opts: dict[str, Any] = {
        "jac_g": jac_cb,
        "print_time": False,
        "calc_lam_p": False,
        "ipopt": {
            "tol": tol,
            "constr_viol_tol": tol,
            "max_iter": max_iter,
            "print_level": 5 if verbose else 0,
            "sb": "yes",
            "mu_strategy": "adaptive",
        },
    }
    if hessian == "finite-difference":
        opts["hess_lag"] = hess_cb
    else:
        opts["ipopt"]["hessian_approximation"] = "limited-memory"
    opts["ipopt"].update(ipopt_options or {})
    solver = ca.nlpsol("max_payload_direct", "ipopt", {"x": x, "f": -x[0], "g": g_cb(x)}, opts)
    sol = solver(x0=w0, lbx=prob.lbw, ubx=prob.ubw, lbg=prob.lbg, ubg=prob.ubg)
    stats = solver.stats()
    w = np.asarray(sol["x"]).ravel()
    lam_g = np.asarray(sol["lam_g"]).ravel()
    lam_x = np.asarray(sol["lam_x"]).ravel()
    return_status = str(stats.get("return_status", "unknown"))
    status, success = _IPOPT_STATUS.get(return_status, (4, False))
    result = _package(prob, w, lam_g, lam_x, stats, status, success, return_status, hessian)
    result.solve_time = time.perf_counter() - t_start
    log.info(
        "direct %s, %d nodes: m_p = %.5g kg, %s (%d iterations, %.2f s)",
        method,
        prob.nodes,
        result.payload,
        return_status,
        result.iterations,
        result.solve_time,
    )
    return result


def _package(
    prob: DirectTranscription,
    w: np.ndarray,
    lam_g: np.ndarray,
    lam_x: np.ndarray,
    stats: dict,
    status: int,
    success: bool,
    message: str,
    hessian: str,
) -> DirectResult:
    task, m = prob.task, prob.m
    robot = task.robot
    mp, q, v, a = prob.unpack(w)
    tau = prob.inverse_dynamics(w)
    u = tau[:, robot.arm_v].T.copy()
    base_force = tau[:, robot.base_v].T.copy()
    base_up = base_lo = None
    if task.base_actuators is not None and robot.n_base:
        base_up = task.base_actuators.upper(prob.v_base)
        base_lo = task.base_actuators.lower(prob.v_base)
    lam_c = lam_g[prob.n_lin :].reshape(prob.P, prob.n_c) / prob.k1
    multipliers = {
        "collocation": lam_g[: prob.n_lin].reshape(prob.nodes - 1, prob.collocation_rows).T,
        "torque": lam_c[:, :m].T.copy(),
        "base": lam_c[:, m:].T.copy() if prob.bounded_base else None,
        "x": lam_x,
    }
    keep = ("iter_count", "return_status", "success", "t_wall_total", "n_call_nlp_f")
    return DirectResult(
        success=bool(success),
        status=int(status),
        message=message,
        payload=mp,
        final_time=prob.final_time,
        method=prob.method,
        nodes=prob.nodes,
        t=prob.t.copy(),
        q=q,
        v=v,
        a=a,
        u=u,
        upper=task.actuators.upper(v),
        lower=task.actuators.lower(v),
        base_force=base_force,
        base_upper=base_up,
        base_lower=base_lo,
        iterations=int(stats.get("iter_count", 0)),
        solve_time=0.0,
        constraint_violation=prob.violation(w),
        multipliers=multipliers,
        n_variables=prob.n_w,
        n_constraints=prob.n_g,
        hessian=hessian,
        stats={k: stats[k] for k in keep if k in stats},
        task_name=task.name,
    )


__all__ = [
    "DEFAULT_NODES",
    "DIRECT_TOLERANCE",
    "HESSIANS",
    "METHODS",
    "DirectResult",
    "DirectTranscription",
    "max_payload_direct",
]
