"""The objectives of the direct transcription: −m_p, or Eq. 26's cost at a fixed payload.

:class:`CostObjective` is a mixin of
:class:`~maxload.direct.transcription.DirectTranscription` (which provides the mesh,
the variable indices, the robot copies and the RNEA derivatives it uses); see that
module's docstring, "Objectives", for the problem and the quadrature.
"""

from __future__ import annotations

import numpy as np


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
        """The NLP's objective: −m_p (``"payload"``) or J · ``cost_scale`` (``"cost"``)."""
        if self.objective == "payload":
            return -float(np.asarray(w).ravel()[0])
        return self.cost(w) * self.cost_scale

    def objective_gradient(self, w: np.ndarray) -> tuple[float, np.ndarray]:
        """(objective, its gradient (n_w,)).

        For ``"cost"``: per point j with weight ω_j, ∂/∂z_j = ω_j ([W₁ q; W₂ v; 0] +
        Dᵀ R u) with D = [∂u/∂q, ∂u/∂v, M] the arm rows of the RNEA derivatives, and
        ∂/∂m_p = Σ ω_j (u₁ − u₀)ᵀ R u (m_p is fixed; given for completeness); all × s⁻¹.
        """
        w = np.asarray(w, dtype=float).ravel()
        grad = np.zeros(self.n_w)
        if self.objective == "payload":
            grad[0] = -1.0
            return -float(w[0]), grad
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
        return float(wq @ L), grad


__all__ = ["CostObjective"]
