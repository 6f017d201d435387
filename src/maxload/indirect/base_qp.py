"""The per-node minimiser of H over the torque box and the base-drive slab.

With the base motion prescribed, the force the base drive must supply is affine in
the arm torques at each state (:mod:`maxload.dynamics`):

    F_b(x, U) = τ0_b(x) + M_ba(x) θ̈,   θ̈ = Z(x) (U − τ₀(x))
              = c(x) + G(x) U,          G = M_ba Z,  c = τ0_b − G τ₀,

so the bound F_b⁻(v_b) ≤ F_b ≤ F_b⁺(v_b) of a DC-motor base drive (Eq. 24 with the
prescribed base speed v_b(t)) is a *mixed control–state constraint*.  At each node
the control of the Pontryagin problem minimises the Hamiltonian of Eq. 28, which is
quadratic in U with the diagonal Hessian R, over the polytope

    Ω(x) = {U⁻(v) ≤ U ≤ U⁺(v),  F_b⁻ ≤ c(x) + G(x) U ≤ F_b⁺}.

One bounded base coordinate (G a row g): a closed form
---------------------------------------------------------
Dualise the slab with one signed multiplier ν (ν > 0 on the upper bound, ν < 0 on
the lower).  For a fixed ν the minimiser of the Lagrangian over the box is the
clip of Eq. 32 shifted by the base term,

    U(ν) = clip(U_f − ν R⁻¹ g, U⁻, U⁺),    U_f = −R⁻¹ Zᵀ ψ₂,

and φ(ν) = c + gᵀ U(ν) is continuous, piecewise linear and non-increasing in ν, with
its kinks where a component of U_f − ν R⁻¹ g crosses a bound (2m breakpoints).  The
KKT conditions of the node's QP are: ν = 0 when F_b⁻ ≤ φ(0) ≤ F_b⁺; otherwise φ(ν) =
F_b⁺ (ν > 0) or φ(ν) = F_b⁻ (ν < 0).  Evaluating φ at the sorted breakpoints and
interpolating on the segment that brackets the target gives ν exactly, for every
node at once (no iteration).  The box multipliers follow from stationarity,

    R U + Zᵀψ₂ + μ + gν = 0,    μ_i = r_i (U_f,i − ν g_i / r_i − U_i)  on a clipped U_i.

When no torque in the box keeps the force within its bound (the target lies beyond
φ(±∞)), the node's QP is infeasible: the control is then the box vertex closest to
the bound, with the smallest |ν| that reaches it, and the node is flagged
(:attr:`SlabSolution.infeasible`); a solution with such nodes leaves the base bound
and the search's post-check rejects it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SlabSolution:
    """The minimiser of H over box ∩ slab at N nodes.

    Attributes
    ----------
    u : (m, N) [N·m]
        The control.
    shifted : (m, N) [N·m]
        U_f − ν R⁻¹ g before the clip (its components beyond a bound are the saturated ones).
    nu : (N,)
        Signed multiplier of the slab in the units of the Hamiltonian given (> 0: upper).
    infeasible : (N,) bool
        No torque in the box keeps the base force within its bound.
    """

    u: np.ndarray
    shifted: np.ndarray
    nu: np.ndarray
    infeasible: np.ndarray


def minimise_on_slab(
    u_free: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    r: np.ndarray,
    g: np.ndarray,
    c: np.ndarray,
    f_lower: np.ndarray,
    f_upper: np.ndarray,
) -> SlabSolution:
    """min ½UᵀRU − (RU_f)ᵀU over lo ≤ U ≤ up, F⁻ ≤ c + gᵀU ≤ F⁺ at N nodes (module doc).

    Parameters
    ----------
    u_free : (m, N) [N·m]
        The unconstrained minimiser U_f = −R⁻¹Zᵀψ₂.
    lower, upper : (m, N) [N·m]
        The torque box U⁻(v), U⁺(v).
    r : (m,)
        diag R (positive).
    g : (m, N) [N/(N·m)]
        The base force's gradient in U, G = M_ba Z.
    c : (N,) [N]
        The base force at U = 0.
    f_lower, f_upper : (N,) [N]
        The base drive's bounds.

    Returns
    -------
    SlabSolution
    """
    rr = r[:, None]
    u0 = np.clip(u_free, lower, upper)
    phi0 = c + np.einsum("in,in->n", g, u0)
    over = phi0 > f_upper
    under = phi0 < f_lower
    m, n = u_free.shape
    nu = np.zeros(n)
    infeasible = np.zeros(n, dtype=bool)
    act = np.nonzero(over | under)[0]
    if act.size:
        ga, ra = g[:, act], np.broadcast_to(rr, (m, act.size))
        uf, lo, up = u_free[:, act], lower[:, act], upper[:, act]
        safe = np.where(ga != 0.0, ga, 1.0)
        # ν at which component i of U_f − ν g / r meets its lower and its upper bound
        b_lo = np.where(ga != 0.0, (uf - lo) * ra / safe, 0.0)
        b_up = np.where(ga != 0.0, (uf - up) * ra / safe, 0.0)
        B = np.sort(np.vstack([b_lo, b_up, np.zeros((1, act.size))]), axis=0)  # (2m+1, A)
        W = uf[None] - B[:, None, :] * (ga / ra)[None]  # (2m+1, m, A)
        U = np.clip(W, lo[None], up[None])
        phi = c[act][None] + np.einsum("kia,ia->ka", U, ga)  # non-increasing along k
        target = np.where(over[act], f_upper[act], f_lower[act])
        k_last = B.shape[0] - 1
        cols = np.arange(act.size)
        # upper side: the first breakpoint with φ ≤ F⁺ (φ(0) > F⁺, so it lies at ν > 0)
        reach_up = phi <= target[None]
        k_up = np.where(reach_up.any(axis=0), np.argmax(reach_up, axis=0), -1)
        # lower side: the last breakpoint with φ ≥ F⁻ (φ(0) < F⁻, so it lies at ν < 0)
        reach_lo = phi >= target[None]
        k_lo = np.where(reach_lo.any(axis=0), k_last - np.argmax(reach_lo[::-1], axis=0), -1)
        is_up = over[act]
        k = np.where(is_up, k_up, k_lo)
        bad = k < 0
        # neighbour on the other side of the crossing (the segment's far end)
        kk = np.where(bad, 0, k)
        j = np.clip(np.where(is_up, kk - 1, kk + 1), 0, k_last)
        p_k, p_j = phi[kk, cols], phi[j, cols]
        b_k, b_j = B[kk, cols], B[j, cols]
        dphi = p_j - p_k
        frac = np.where(dphi != 0.0, (target - p_k) / np.where(dphi != 0.0, dphi, 1.0), 0.0)
        nu_a = b_k + frac * (b_j - b_k)
        # no torque reaches the bound: the farthest kink (where φ stops changing)
        nu_a = np.where(bad, np.where(is_up, B[k_last], B[0]), nu_a)
        nu[act] = nu_a
        infeasible[act] = bad
    shifted = u_free - nu[None] * g / rr
    u = np.clip(shifted, lower, upper)
    return SlabSolution(u=u, shifted=shifted, nu=nu, infeasible=infeasible)


def minimise_on_slab_at(
    u_free: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    r: np.ndarray,
    g: np.ndarray,
    c: float,
    f_lower: float,
    f_upper: float,
) -> np.ndarray:
    """:func:`minimise_on_slab` at one node, (m,) arrays and scalars → u (m,) [N·m].

    The same minimiser by the same rule (breakpoints, the bracketing segment,
    linear interpolation), written for one node: the open-loop replay calls it
    thousands of times, where the vectorised version's array overhead would dominate.
    """
    u0 = np.minimum(np.maximum(u_free, lower), upper)
    phi0 = c + float(g @ u0)
    if f_lower <= phi0 <= f_upper:
        return u0
    is_up = phi0 > f_upper
    target = f_upper if is_up else f_lower
    nz = g != 0.0
    gr = g / r
    safe = np.where(nz, g, 1.0)
    b = np.concatenate(
        [
            np.where(nz, (u_free - lower) * r / safe, 0.0),
            np.where(nz, (u_free - upper) * r / safe, 0.0),
            [0.0],
        ]
    )
    b.sort()
    U = np.minimum(np.maximum(u_free[None] - b[:, None] * gr[None], lower[None]), upper[None])
    phi = c + U @ g
    if is_up:
        hit = np.nonzero(phi <= target)[0]
        if hit.size == 0:
            nu = b[-1]
        else:
            k = int(hit[0])
            j = max(k - 1, 0)
            d = phi[j] - phi[k]
            nu = b[k] + ((target - phi[k]) / d if d != 0.0 else 0.0) * (b[j] - b[k])
    else:
        hit = np.nonzero(phi >= target)[0]
        if hit.size == 0:
            nu = b[0]
        else:
            k = int(hit[-1])
            j = min(k + 1, b.size - 1)
            d = phi[j] - phi[k]
            nu = b[k] + ((target - phi[k]) / d if d != 0.0 else 0.0) * (b[j] - b[k])
    return np.minimum(np.maximum(u_free - nu * gr, lower), upper)


__all__ = ["SlabSolution", "minimise_on_slab", "minimise_on_slab_at"]
