"""Structure of the direct transcription: the linear collocation rows and the sparsity patterns.

:class:`Structure` is a mixin of
:class:`~maxload.direct.transcription.DirectTranscription` (which provides the mesh,
the variable indices and the options); see that module's docstring for the schemes.
The Hessian pattern has three parts, in this order: per collocation point j the
(m_p, z_j) row and the structurally non-zero entries of the (z_j, z_j) block; then,
with torque smoothing (:mod:`maxload.direct.objective`), the (m_p, m_p) entry and
the full (z_j, z_{j+1}) blocks between neighbouring points, which the smoothing
term's Gauss–Newton part couples.
"""

from __future__ import annotations

import numpy as np


class Structure:
    """The linear (collocation) constraints and the Jacobian and Hessian sparsity."""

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
        if self.objective == "cost" or self.smoothed:  # (∂u/∂z)ᵀ(∂u/∂z) couples a with v, a
            keep[:] = True
        self._hb_i, self._hb_j = ii[keep], jj[keep]
        h_rows = [np.zeros((P, 3 * m), dtype=int), zc[:, self._hb_i]]
        h_cols = [zc, zc[:, self._hb_j]]
        self.hess_rows = np.hstack(h_rows).ravel()
        self.hess_cols = np.hstack(h_cols).ravel()
        if self.smoothed:
            # (m_p, m_p), then the (z_j, z_{j+1}) blocks row-major: z_j's indices are all
            # below z_{j+1}'s, so each whole block lies in the upper triangle
            link_rows = np.repeat(zc[:-1, :, None], 3 * m, axis=2)
            link_cols = np.repeat(zc[1:, None, :], 3 * m, axis=1)
            self.hess_rows = np.concatenate([self.hess_rows, [0], link_rows.ravel()])
            self.hess_cols = np.concatenate([self.hess_cols, [0], link_cols.ravel()])


__all__ = ["Structure"]
