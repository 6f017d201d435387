"""The objectives of the direct transcription: −m_p (optionally smoothed), or Eq. 26's cost.

:class:`CostObjective` is a mixin of
:class:`~maxload.direct.transcription.DirectTranscription` (which provides the mesh,
the variable indices, the robot copies and the RNEA derivatives it uses); see that
module's docstring, "Objectives", for the problem and the quadrature.

Torque smoothing
----------------
The maximum-payload optimum is bang-bang, and on the joints whose torque does not
limit the payload it is not unique: any torque that gets them to x_f in time will do,
and IPOPT ends on one that switches between its bounds from one collocation point to
the next.  Such a torque is far from what the scheme integrates exactly, and an
open-loop replay leaves the discrete solution where it switches (on the UR5 task the
largest defect of one interval is 1.08 rad/s plain, 0.46 smoothed).  The smoothed
objective picks, among (nearly) equal payloads, the one with the smallest torque changes:

    minimise  −m_p (1 − ε Φ),     Φ = 1/(m (P − 1)) Σ_k Σ_i ((u_{i,k+1} − u_{i,k}) / K₁ᵢ)²,

with ``u = RNEA_nr(q, v, a; m_p)`` at the collocation points (consecutive in time) and
ε = ``torque_smoothing`` [1].  Φ is the mean square of the per-interval torque change in
units of the stall torque: ≤ 4, O(1) for a torque that chatters, and O(1/P) for one
that switches a few times (a switch across one interval costs 4 / (m (P − 1))).  The
penalty is relative to the payload, so its effect on the limit is bounded independently
of the task's size: with w* the unsmoothed optimum, m_p* (1 − ε Φ(w*)) ≤ m_p (1 − ε Φ)
≤ m_p, so the payload drops by at most a fraction ε Φ(w*) ≤ 4 ε: at the default ε = 1e-3
and 100 nodes 2e-5 on Case 1 (Φ* = 0.024) and 8e-5 on Case 2 (Φ* = 0.081); measured
6e-7 and 1e-5 (``docs/direct-replay.md``).  ``"effort"`` penalises the torque's size
instead, Φ = 1/(m P) Σ_j Σ_i (u_{i,j} / K₁ᵢ)² (measured: no better for the replay).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SmoothingTerms:
    """The smoothing penalty's parts at one iterate (see the module docstring).

    Attributes
    ----------
    value : float [1]
        Φ.
    d_payload : float [1/kg]
        ∂Φ/∂m_p.
    d_torque : (P, m) [1/(N·m)]
        g = ∂Φ/∂u at every point.
    d_z : (P, 3m)
        ∂Φ/∂z_j = D_jᵀ g_j, D_j = ∂u_j/∂[q_j, v_j, a_j].
    D : (P, m, 3m)
        The arm rows of the RNEA derivatives at the iterate's payload.
    rate : (P − 1, m) or (P, m) [1]
        The residuals ρ: (u_{k+1} − u_k) / K₁ (``"rate"``) or u_j / K₁ (``"effort"``).
    payload_rate : like ``rate`` [1/kg]
        ∂ρ/∂m_p.
    """

    value: float
    d_payload: float
    d_torque: np.ndarray
    d_z: np.ndarray
    D: np.ndarray
    rate: np.ndarray
    payload_rate: np.ndarray


#: Penalties Φ of the smoothed objective: the torque's change per interval, or its size.
SMOOTHING_KINDS = ("rate", "effort")


def torque_smoothness(u: np.ndarray, k1: np.ndarray, kind: str = "rate") -> float:
    """Φ [1] of torques ``u`` (m, P) [N·m] at consecutive points, stall torques ``k1`` (m,).

    ``"rate"``: the mean square of (u_{k+1} − u_k) / K₁ over the intervals and joints;
    ``"effort"``: the mean square of u / K₁ over the points and joints.
    """
    u = np.asarray(u, dtype=float)
    m, P = u.shape
    k = np.asarray(k1, dtype=float)[:, None]
    if kind == "effort":
        return float(np.sum((u / k) ** 2) / (m * P))
    return float(np.sum((np.diff(u, axis=1) / k) ** 2) / (m * (P - 1)))


class CostObjective:
    """Objective value and gradient of a transcription (``objective`` ``"payload"``/``"cost"``).

    The Hessian terms of the cost join :meth:`DirectTranscription.hessian`.
    """

    def _quadrature_weights(self) -> np.ndarray:
        """Weights [s] of the scheme's quadrature at the P collocation points (module doc)."""
        h, wq = self.h, np.zeros(self.P)
        if self.method == "trapezoidal":
            wq[:-1] += h / 2
            wq[1:] += h / 2
        else:
            wq[:-2:2] += h / 6
            wq[1::2] += 4 * h / 6
            wq[2::2] += h / 6
        return wq

    def cost(self, w: np.ndarray) -> float:
        """Eq. 26's J [cost units] by the scheme's quadrature (not scaled by ``cost_scale``)."""
        w = np.asarray(w, dtype=float).ravel()
        q, v = w[self.iq], w[self.iv]  # (P, m)
        u = self.inverse_dynamics(w)[:, self._arm_v_idx]
        L = 0.5 * (
            np.einsum("pi,ij,pj->p", q, self.W1, q)
            + np.einsum("pi,ij,pj->p", v, self.W2, v)
            + np.einsum("pi,ij,pj->p", u, self.R, u)
        )
        return float(self.quadrature @ L)

    @property
    def _arm_v_idx(self) -> np.ndarray:
        """Positions of the arm rows within the full velocity vector."""
        return np.asarray(self.task.robot.arm_v, dtype=int)

    def objective_value(self, w: np.ndarray) -> float:
        """The NLP's objective: −m_p (1 − ε Φ) (``"payload"``) or J s (``"cost"``)."""
        w = np.asarray(w, dtype=float).ravel()
        if self.objective == "payload":
            if not self.smoothed:
                return -float(w[0])
            u = self.inverse_dynamics(w)[:, self._arm_v_idx]
            phi = torque_smoothness(u.T, self.k1[: self.m], self.smoothing)
            return -float(w[0]) * (1.0 - self.torque_smoothing * phi)
        return (self.cost(w) + self.penalty_cost(w)) * self.cost_scale

    def penalty_cost(self, w: np.ndarray) -> float:
        """∫ P dt [cost units] of the joint-limit penalty by the scheme's quadrature (0: none).

        P is the barrier the TPBVP adds to L under ``[limits] indirect = "penalty"``
        (:class:`~maxload.indirect.limits.LimitPenalty`); ``"cost"`` only.
        """
        if self.limit_penalty is None:
            return 0.0
        w = np.asarray(w, dtype=float).ravel()
        return float(self.quadrature @ self.limit_penalty.cost(w[self.iq].T, w[self.iv].T))

    def penalty_hessian(self, w: np.ndarray, lam_f: float) -> tuple[np.ndarray, np.ndarray]:
        """λ_f ω_j s⁻¹ times the diagonals of ∂²P/∂q² and ∂²P/∂v², each (P, m) (zeros: none)."""
        m, P = self.m, self.P
        if self.limit_penalty is None or float(lam_f) == 0.0:
            return np.zeros((P, m)), np.zeros((P, m))
        w = np.asarray(w, dtype=float).ravel()
        hq, hv = self.limit_penalty.hessian(w[self.iq].T, w[self.iv].T)  # (m, P)
        wq = float(lam_f) * self.cost_scale * self.quadrature
        return (wq * hq).T, (wq * hv).T

    def smoothing_terms(self, w: np.ndarray) -> SmoothingTerms:
        """Φ and its first derivatives at w (the RNEA derivatives of :meth:`derivatives_at`)."""
        w = np.asarray(w, dtype=float).ravel()
        m, P = self.m, self.P
        mp = float(w[0])
        d0, d1, tau0, tau1 = self.derivatives_at(w)
        arm = self._arm_v_idx
        delta = tau1[:, arm] - tau0[:, arm]  # (P, m): ∂u/∂m_p
        u = tau0[:, arm] + mp * delta
        k = self.k1[:m]
        if self.smoothing == "effort":  # residuals ρ_j = u_j / K₁ at the points
            c = 1.0 / (m * P)
            rho, beta = u / k, delta / k
            g = (2.0 * c / k) * rho
        else:  # residuals ρ_k = (u_{k+1} − u_k) / K₁ on the intervals
            c = 1.0 / (m * (P - 1))
            rho = np.diff(u, axis=0) / k
            beta = np.diff(delta, axis=0) / k
            pad = np.zeros((1, m))
            r = np.vstack([pad, rho, pad])
            g = (2.0 * c / k) * (r[:-1] - r[1:])  # ∂Φ/∂u_j = 2c (ρ_{j−1} − ρ_j) / K₁
        d = (d0 + mp * (d1 - d0))[:, :, :m, :]  # arm rows come first among the bounded rows
        D = d.transpose(0, 2, 1, 3).reshape(P, m, 3 * m)
        return SmoothingTerms(
            value=float(c * np.sum(rho**2)),
            d_payload=float(np.sum(g * delta)),
            d_torque=g,
            d_z=self._contract(d, g),
            D=D,
            rate=rho,
            payload_rate=beta,
        )

    def smoothing_hessian(
        self, w: np.ndarray, lam_f: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """The smoothing term's part of ∇²(λ_f f), f = ε m_p Φ, as five pieces.

        Returns
        -------
        mu : (P, m) [1/(N·m)]
            λ_f ε m_p g: weights of the second derivatives of u, added to the torque rows'
            multipliers by :meth:`DirectTranscription.hessian`.
        diag : (P, 3m, 3m)
            The Gauss–Newton (z_j, z_j) blocks, 2 c λ_f ε m_p n_j D̃_jᵀ D̃_j with
            D̃ = D / K₁ and n_j the intervals next to point j (1 or 2).
        cross : (P, 3m)
            (m_p, z_j): λ_f ε (∂Φ/∂z_j + 2 c m_p D̃_jᵀ (β_{j−1} − β_j)), β = ∂ρ/∂m_p.
        h00 : float
            (m_p, m_p): λ_f ε (2 ∂Φ/∂m_p + 2 c m_p Σ ‖β‖²).
        links : (P − 1, 3m, 3m)
            (z_j, z_{j+1}): −2 c λ_f ε m_p D̃_jᵀ D̃_{j+1}.
        """
        w = np.asarray(w, dtype=float).ravel()
        m, P = self.m, self.P
        mp = float(w[0])
        s = float(lam_f) * self.torque_smoothing
        terms = self.smoothing_terms(w)
        effort = self.smoothing == "effort"
        c2 = 2.0 / (m * (P if effort else P - 1)) * s * mp
        Dk = terms.D / self.k1[:m][None, :, None]
        DtD = np.matmul(Dk.transpose(0, 2, 1), Dk)
        if effort:  # ρ_j depends on z_j only: no links between the points
            diag = c2 * DtD
            links = np.zeros((P - 1, 3 * m, 3 * m))
            b_j = terms.payload_rate
        else:
            adjacent = np.full(P, 2.0)
            adjacent[[0, -1]] = 1.0
            diag = (c2 * adjacent)[:, None, None] * DtD
            links = -c2 * np.matmul(Dk[:-1].transpose(0, 2, 1), Dk[1:])
            pad = np.zeros((1, m))
            b = np.vstack([pad, terms.payload_rate, pad])
            b_j = b[:-1] - b[1:]
        cross = s * terms.d_z + c2 * np.matmul(Dk.transpose(0, 2, 1), b_j[:, :, None]).reshape(
            P, 3 * m
        )
        h00 = 2.0 * s * terms.d_payload + c2 * float(np.sum(terms.payload_rate**2))
        return s * mp * terms.d_torque, diag, cross, h00, links

    def objective_gradient(self, w: np.ndarray) -> tuple[float, np.ndarray]:
        """(objective, its gradient (n_w,)).

        For ``"payload"``: ∂/∂m_p = −1 + ε (Φ + m_p ∂Φ/∂m_p), ∂/∂z_j = ε m_p ∂Φ/∂z_j
        (:meth:`smoothing_terms`; −1 and 0 without smoothing).
        For ``"cost"``: per point j with weight ω_j, ∂/∂z_j = ω_j ([W₁ q + ∂P/∂q;
        W₂ v + ∂P/∂v; 0] + Dᵀ R u) with D = [∂u/∂q, ∂u/∂v, M] the arm rows of the RNEA
        derivatives and P the joint-limit penalty (when the task has one), and
        ∂/∂m_p = Σ ω_j (u₁ − u₀)ᵀ R u (m_p is fixed; given for completeness); all × s⁻¹.
        """
        w = np.asarray(w, dtype=float).ravel()
        grad = np.zeros(self.n_w)
        if self.objective == "payload":
            grad[0] = -1.0
            if not self.smoothed:
                return -float(w[0]), grad
            eps, mp = self.torque_smoothing, float(w[0])
            terms = self.smoothing_terms(w)
            grad[0] += eps * (terms.value + mp * terms.d_payload)
            dz = eps * mp * terms.d_z
            grad[self.iq] = dz[:, : self.m]
            grad[self.iv] = dz[:, self.m : 2 * self.m]
            grad[self.ia] = dz[:, 2 * self.m :]
            return -mp * (1.0 - eps * terms.value), grad
        m, P = self.m, self.P
        mp = float(w[0])
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        tau0 = np.empty((P, self._V.shape[1]))
        tau1 = np.empty_like(tau0)
        d0 = self._rnea_derivatives(r0, Q, V, A, tau0)
        d1 = self._rnea_derivatives(r1, Q, V, A, tau1)
        arm = self._arm_v_idx
        u0, u1 = tau0[:, arm], tau1[:, arm]
        u = u0 + mp * (u1 - u0)
        d = (d0 + mp * (d1 - d0))[:, :, :m, :]  # arm rows come first among the bounded rows
        Ru = u @ self.R.T  # (P, m)
        gz = self._contract(d, Ru)  # (P, 3m)
        q, v = w[self.iq], w[self.iv]
        gz[:, :m] += q @ self.W1.T
        gz[:, m : 2 * m] += v @ self.W2.T
        wq = self.quadrature * self.cost_scale
        grad[self.iq] = wq[:, None] * gz[:, :m]
        grad[self.iv] = wq[:, None] * gz[:, m : 2 * m]
        grad[self.ia] = wq[:, None] * gz[:, 2 * m :]
        grad[0] = float(wq @ np.einsum("pi,pi->p", u1 - u0, Ru))
        L = 0.5 * (
            np.einsum("pi,ij,pj->p", q, self.W1, q)
            + np.einsum("pi,ij,pj->p", v, self.W2, v)
            + np.einsum("pi,pi->p", u, Ru)
        )
        if self.limit_penalty is not None:  # the TPBVP's barrier on the joint limits
            gq, gv = self.limit_penalty.gradient(q.T, v.T)  # (m, P)
            grad[self.iq] += wq[:, None] * gq.T
            grad[self.iv] += wq[:, None] * gv.T
            L = L + self.limit_penalty.cost(q.T, v.T)
        return float(wq @ L), grad


__all__ = ["SMOOTHING_KINDS", "CostObjective", "SmoothingTerms", "torque_smoothness"]
