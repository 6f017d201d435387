"""Direct transcription of the maximum-payload problem: the NLP, its constraints and derivatives.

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

Objectives
----------
``objective="payload"`` (the default) maximises m_p as above.  ``objective="cost"`` fixes
m_p at a given value and minimises instead the Eq. 26 cost of the indirect method,

    J = ∫₀^{t_f} ½‖q_nr‖²_W₁ + ½‖v_nr‖²_W₂ + ½‖u‖²_R dt,   u = RNEA_nr(q, v, a; m_p),

under the same collocation, boundary states and bounds, by the quadrature of the scheme
(trapezoidal: weights h/2, h, …, h, h/2 at the nodes; Hermite–Simpson: Simpson's
h/6, 4h/6, h/6 per interval at node, midpoint, node).  The NLP sees J / s with
``s = mean(diag R)``, the scaling of :mod:`maxload.indirect.pmp`, so its multipliers are of
the order of the scaled costates (see :mod:`maxload.direct.min_cost`).  Under
``[limits] indirect = "penalty"`` the TPBVP's L holds the joint-limit barrier P
(:mod:`maxload.indirect.limits`), and so does the ``"cost"`` objective: J + ∫P, the
problem the TPBVP solves (:meth:`CostObjective.penalty_cost`; the reported J is Eq. 26's alone).

The NLP is solved by :mod:`maxload.direct.solve` (IPOPT through CasADi).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from maxload.direct.limits import joint_limit_bounds
from maxload.direct.objective import SMOOTHING_KINDS, CostObjective
from maxload.direct.structure import Structure
from maxload.direct.warm_start import transcription_guess
from maxload.dynamics import gravity_free, mass_along, mass_derivative
from maxload.errors import InvalidValueError
from maxload.indirect.limits import task_penalty
from maxload.trajectory import Trajectory

if TYPE_CHECKING:
    from maxload.model.robot import Robot
    from maxload.task import Task

#: Transcription schemes.
METHODS = ("trapezoidal", "hermite-simpson")
#: Default number of mesh nodes.
DEFAULT_NODES = 100
#: Relative forward-difference step of the Hessian of the Lagrangian [1].
FD_STEP = 1e-7
#: NLP objectives: maximise the payload, or minimise Eq. 26's cost at a fixed payload.
OBJECTIVES = ("payload", "cost")
#: Default ε of the smoothed payload objective −m_p (1 − ε Φ) [1]
#: (:mod:`maxload.direct.objective`): lowers the limit by at most the fraction ε Φ* (measured
#: 6e-7 on Case 1, 1e-5 on Case 2) and removes the chattering torques (``docs/direct-replay.md``).
DEFAULT_TORQUE_SMOOTHING = 1e-3
#: Largest admissible ε [1] (Φ ≤ 4: beyond 1/4 the smoothed payload could change sign).
MAX_TORQUE_SMOOTHING = 0.25


# --------------------------------------------------------------- the problem
#: Most mesh nodes of a transcription [1]: beyond this the NLP does not fit in memory.
MAX_NODES = 100_000


class DirectTranscription(CostObjective, Structure):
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
    objective
        ``"payload"`` (maximise m_p) or ``"cost"`` (m_p fixed at ``payload``, minimise
        Eq. 26's J; see the module docstring).
    payload
        The fixed payload [kg] of ``objective="cost"``.
    torque_smoothing
        ε [1] of the smoothed payload objective −m_p (1 − ε Φ)
        (:mod:`maxload.direct.objective`); default :data:`DEFAULT_TORQUE_SMOOTHING`
        for ``"payload"``; 0 (the plain −m_p) for ``"cost"``, which it does not apply to.
    smoothing
        Φ of the smoothed objective: ``"rate"`` (torque change per interval) or
        ``"effort"`` (torque size), both in stall torques.
    joint_limits
        Bound the arm's positions (and velocities) at every collocation point by the
        URDF's limits (:func:`~maxload.direct.limits.joint_limit_bounds`); default
        the task's ``[direct]`` settings for ``"payload"``, off for ``"cost"`` (the
        TPBVP it stands for has no state bounds).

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

    def __init__(
        self,
        task: Task,
        nodes: int = DEFAULT_NODES,
        method: str = "trapezoidal",
        *,
        objective: str = "payload",
        payload: float | None = None,
        torque_smoothing: float | None = None,
        joint_limits: bool | None = None,
        smoothing: str = "rate",
    ) -> None:
        if method not in METHODS:
            raise InvalidValueError("method", method, f"one of {list(METHODS)}")
        if objective not in OBJECTIVES:
            raise InvalidValueError("objective", objective, f"one of {list(OBJECTIVES)}")
        if objective == "cost" and (
            payload is None or not np.isfinite(payload) or float(payload) < 0.0
        ):
            raise InvalidValueError("payload", payload, "a payload ≥ 0 [kg]")
        self.objective = objective
        if torque_smoothing is None:
            torque_smoothing = DEFAULT_TORQUE_SMOOTHING if objective == "payload" else 0.0
        if (
            isinstance(torque_smoothing, bool)
            or not isinstance(torque_smoothing, int | float | np.floating | np.integer)
            or not 0.0 <= float(torque_smoothing) <= MAX_TORQUE_SMOOTHING
        ):
            raise InvalidValueError(
                "torque_smoothing", torque_smoothing, f"a number in [0, {MAX_TORQUE_SMOOTHING}]"
            )
        if objective == "cost" and torque_smoothing:
            raise InvalidValueError(
                "torque_smoothing", torque_smoothing, "0 with objective='cost' (payload only)"
            )
        self.torque_smoothing = float(torque_smoothing)
        if smoothing not in SMOOTHING_KINDS:
            raise InvalidValueError("smoothing", smoothing, f"one of {list(SMOOTHING_KINDS)}")
        self.smoothing = smoothing
        if (
            isinstance(nodes, bool)
            or not isinstance(nodes, int | np.integer)
            or not 3 <= nodes <= MAX_NODES
        ):
            raise InvalidValueError("nodes", nodes, f"an integer in [3, {MAX_NODES}]")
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
        if objective == "cost":
            self.lbw[0] = self.ubw[0] = float(payload)
            self._robots[2] = robot.at_payload(float(payload))
        # Eq. 26 weights (physical) and the objective scale 1 / mean(diag R)
        self.W1 = np.asarray(task.W1, dtype=float).reshape(m, m)
        self.W2 = np.asarray(task.W2, dtype=float).reshape(m, m)
        self.R = np.asarray(task.R, dtype=float).reshape(m, m)
        self.cost_scale = 1.0 / float(np.mean(np.diag(self.R)))
        self.quadrature = self._quadrature_weights()
        # joint limits on the interior points, then the boundary states fixed
        # (not for "cost": the indirect method's TPBVP, whose costates its multipliers give,
        # has no state bounds)
        if joint_limits is None and objective == "cost":
            joint_limits = False
        self.limits = joint_limit_bounds(task, joint_limits)
        # "cost" under [limits] indirect = "penalty": the TPBVP's barrier joins J
        self.limit_penalty = task_penalty(task) if objective == "cost" else None
        for idx, lo, up in ((self.iq, *self.limits.position), (self.iv, *self.limits.velocity)):
            self.lbw[idx[1:-1]] = lo
            self.ubw[idx[1:-1]] = up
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
        # the last w[1:] with the derivative blocks and torques of the 0 kg and 1 kg copies
        self._jac_cache: tuple[np.ndarray, ...] | None = None
        self._free: tuple | None = None  # (robot, its gravity-free model and data)
        self.n_constraint_evals = 0
        self.n_jacobian_evals = 0
        self.n_hessian_evals = 0

    @property
    def smoothed(self) -> bool:
        """The payload objective carries the torque-smoothing term (ε > 0)."""
        return self.objective == "payload" and self.torque_smoothing > 0.0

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

    def initial_guess(self, warm_start: Trajectory | None = None) -> np.ndarray:
        """w₀: :func:`~maxload.direct.warm_start.transcription_guess` on this mesh."""
        return transcription_guess(self, warm_start)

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
        """``G = [(∂τ/∂q)ᵀ μ, (∂τ/∂v)ᵀ μ, Mᵀ μ]`` (..., 3m) for derivative blocks d
        (..., 3, n_c, m) of :meth:`_rnea_derivatives` and row weights μ (..., n_c)
        [1/(N·m) or 1/N] broadcast against ``d.shape[:-3]``.

        One BLAS matrix-vector product per block, with the operands and strides of a
        per-point ``Dᵀ @ μ`` on a C-ordered block, hence rounded as that one is
        (``einsum`` is not: BLAS fuses multiply and add).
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

    def derivatives_at(self, w: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(d₀, d₁, τ₀, τ₁)``: RNEA derivative blocks (P, 3, n_c, m) and torques (P, nv)
        of the 0 kg and 1 kg copies at w's motion, kept for the next call at the same w[1:]
        (they do not depend on m_p): the Jacobian, the smoothed objective's gradient and
        the Hessian at one iterate share one set of Pinocchio calls."""
        w = np.asarray(w, dtype=float).ravel()
        cache = self._jac_cache
        if cache is not None and np.array_equal(cache[0], w[1:]):
            return cache[1:]
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        tau0 = np.empty((self.P, self._V.shape[1]))
        tau1 = np.empty_like(tau0)
        d0 = self._rnea_derivatives(r0, Q, V, A, tau0)
        d1 = self._rnea_derivatives(r1, Q, V, A, tau1)
        self._jac_cache = (w[1:].copy(), d0, d1, tau0, tau1)
        return d0, d1, tau0, tau1

    def jacobian(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g(w), ∂g/∂w values in the order of ``jac_rows``, ``jac_cols``).

        The derivatives of the 0 kg and 1 kg copies are kept for a
        :meth:`hessian` call at the same w (IPOPT asks for both at every iterate)
        by :meth:`derivatives_at`.
        """
        self.n_jacobian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        m, P, n_c = self.m, self.P, self.n_c
        mp = float(w[0])
        d0, d1, tau0, tau1 = self.derivatives_at(w)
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

    def hessian(self, w: np.ndarray, lam_g: np.ndarray, lam_f: float = 0.0) -> np.ndarray:
        """Upper triangle of ∇²(λ_f f + λ_gᵀ g) in the order of ``hess_rows``, ``hess_cols``.

        ``f`` is the objective: linear for ``"payload"`` (no term); for ``"cost"``
        ½ ω_j s⁻¹ (‖q‖²_W₁ + ‖v‖²_W₂ + ‖u‖²_R) per point, whose Hessian is
        λ_f ω_j s⁻¹ (W₁ ⊕ W₂ ⊕ 0 + Dᵀ R D) plus the second derivatives of u
        contracted with λ_f ω_j s⁻¹ R u, which join the torque rows' μ below.

        Per point j, with μ = λ_j / K₁ and G(z) = (∂τ/∂z)ᵀ μ (analytic):
        the q columns of ∂²/∂z² are the forward difference of G over q, the v
        columns follow by symmetry and from the Christoffel symbols of M
        (:meth:`_velocity_hessian`), the a-columns by symmetry (τ being linear in
        a), and ∂²/∂m_p∂z = (∂(τ₁ − τ₀)/∂z)ᵀ μ.  Points where μ = 0 contribute
        nothing and cost nothing.  The Pinocchio calls (m + 1 derivative passes and
        two CRBA per point, two passes more unless :meth:`jacobian` was last called
        at the same w) run in loops over the points; the products with μ, the
        differences and the symmetrisation are done for all points at once.
        """
        self.n_hessian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        lam = np.asarray(lam_g, dtype=float).ravel()[self.n_lin :].reshape(self.P, self.n_c)
        mu = lam / self.k1
        m, P, n_c = self.m, self.P, self.n_c
        self._set_payload(float(w[0]))
        r0, r1, rm = self._robots
        out = np.zeros((P, 3 * m + self._hb_i.size))  # [cross (m_p, z_j) | block (z_j, z_j)]
        cost = self.objective == "cost" and float(lam_f) != 0.0
        if cost:
            wq = float(lam_f) * self.cost_scale * self.quadrature  # (P,)
            u = self.inverse_dynamics(w)[:, self._arm_v_idx]
            mu = mu.copy()
            mu[:, :m] += wq[:, None] * (u @ self.R.T)
        smooth = self.smoothed and float(lam_f) != 0.0
        tail = np.zeros(0 if not self.smoothed else 1 + (P - 1) * 9 * m * m)
        if smooth:
            mu_s, s_diag, s_cross, tail[0], links = self.smoothing_hessian(w, float(lam_f))
            tail[1:] = links.ravel()
            mu = mu + np.hstack([mu_s, np.zeros((P, n_c - m))])
            out[:, : 3 * m] = s_cross
            out[:, 3 * m :] = s_diag[:, self._hb_i, self._hb_j]
        if cost and self.limit_penalty is not None:  # the barrier's diagonal, every point
            hq, hv = self.penalty_hessian(w, float(lam_f))
            diag = np.flatnonzero(self._hb_i == self._hb_j)[: 2 * m]  # q then v diagonals
            out[:, 3 * m + diag] += np.hstack([hq, hv])
        active = np.flatnonzero(np.any(mu, axis=1))
        n_a = active.size
        if n_a == 0:
            return np.concatenate([out.ravel(), tail])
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
        # perturbed configurations (point, k, q_k + δ) [rad]: the q columns of H
        arm_q = self._arm_q
        step_q = FD_STEP * np.maximum(1.0, np.abs(Q[:, arm_q]))  # (n_a, m)
        Qp = np.repeat(Q, m, axis=0)
        Vp = np.repeat(V, m, axis=0)
        Ap = np.repeat(A, m, axis=0)
        k = np.arange(m)
        Qp.reshape(n_a, m, -1)[:, k, arm_q] += step_q
        dp = self._rnea_derivatives(rm, Qp, Vp, Ap).reshape(n_a, m, 3, n_c, m)
        gp = self._contract(dp, mu[:, None, :])  # (n_a, m, 3m)
        cols = (gp - gm[:, None, :]) / step_q[..., None]  # cols[:, k] = H[:, k]
        H = np.empty((n_a, 3 * m, 3 * m))
        H[:, :, :m] = cols.transpose(0, 2, 1)
        # the v columns without differences in v: H_qv = H_vqᵀ, H_av = 0 (M does not depend
        # on v) and H_vv the Hessian of μᵀC(q, v)v (module doc of maxload.indirect.jacobian)
        H[:, :m, m : 2 * m] = H[:, m : 2 * m, :m].transpose(0, 2, 1)
        H[:, m : 2 * m, m : 2 * m] = self._velocity_hessian(rm, Q, mu)
        H[:, 2 * m :, m : 2 * m] = 0.0
        H[:, : 2 * m, 2 * m :] = H[:, 2 * m :, : 2 * m].transpose(0, 2, 1)
        S = H[:, : 2 * m, : 2 * m]
        H[:, : 2 * m, : 2 * m] = 0.5 * (S + S.transpose(0, 2, 1))
        if cost or self.smoothed:  # entries of the pattern that τ's second derivatives lack
            H[:, 2 * m :, 2 * m :] = 0.0
        if cost:
            dm = (d0 + rm.payload * (d1 - d0))[:, :, :m, :]  # (n_a, 3, m, m): arm rows
            D = dm.transpose(0, 2, 1, 3).reshape(n_a, m, 3 * m)
            wa = wq[active]
            H += wa[:, None, None] * np.matmul(D.transpose(0, 2, 1), self.R @ D)
            H[:, :m, :m] += wa[:, None, None] * self.W1
            H[:, m : 2 * m, m : 2 * m] += wa[:, None, None] * self.W2
        out[active, : 3 * m] += cross
        out[active, 3 * m :] += H[:, self._hb_i, self._hb_j]
        return np.concatenate([out.ravel(), tail])

    def _velocity_hessian(self, robot: Robot, Q: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """∂²(μᵀτ)/∂v_nr² at N points, (N, m, m), exact in v: the Christoffel symbols of M
        contracted with μ on the bounded rows (:func:`~maxload.dynamics.mass_along`)."""
        if self._free is None or self._free[0] is not robot:
            self._free = (robot, gravity_free(robot.model))
        W = np.zeros((Q.shape[0], self._V.shape[1]))
        W[:, self.rows] = mu
        arm = self._arm_v
        B = mass_derivative(self._free[1], Q, W)[:, arm][:, :, arm]
        dM = mass_along(robot.model, robot.data, Q, W, FD_STEP)[:, arm][:, :, arm]
        return B + B.transpose(0, 2, 1) - dM

    def violation(self, w: np.ndarray) -> float:
        """Largest violation of the (scaled) constraints and variable bounds at w."""
        w = np.asarray(w, dtype=float).ravel()
        g = self.constraints(w)
        viol = np.concatenate([self.lbg - g, g - self.ubg, self.lbw - w, w - self.ubw, [0.0]])
        return float(np.max(viol[np.isfinite(viol)]))


__all__ = [
    "DEFAULT_NODES",
    "DEFAULT_TORQUE_SMOOTHING",
    "FD_STEP",
    "MAX_TORQUE_SMOOTHING",
    "METHODS",
    "OBJECTIVES",
    "DirectTranscription",
]
