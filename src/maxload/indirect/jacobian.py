"""The state–costate Jacobian with one RNEA-derivative pass per q column and none otherwise.

:meth:`~maxload.indirect.pmp.PMPProblem.jac` differences the right-hand side of
Eq. 29–30 column by column.  Evaluated plainly, each q column costs a CRBA, an RNEA
and an RNEA-derivative pass per node (M, τ₀ and ∂τ/∂x all change), each v column an
RNEA and a derivative pass, each p₂ column a derivative pass (p₂ moves the control,
hence the acceleration at which ∂τ/∂q is taken): 3m derivative passes per node.

The right-hand side needs the dynamics' derivatives only contracted with the costate,

    (∂a/∂q)ᵀ p₂ = −∇_q S,    (∂a/∂v)ᵀ p₂ = −∇_v S,    S = λᵀ τ(q, v, a),  λ = Zᵀ p₂,

and RNEA is affine in the accelerations: ``∂τ/∂q(q, v, a + δa) = ∂τ/∂q(q, v, a) +
∂(M δa)/∂q`` (∂τ/∂v does not depend on a).  M being symmetric,

    λᵀ ∂(M δa)/∂q = δaᵀ ∂(M λ)/∂q = δaᵀ B(q, λ),

with B one derivative pass at zero velocity and gravity
(:meth:`~maxload.dynamics.ReducedDynamics.mass_derivative`).  Each column is
therefore taken at the *base* accelerations a and corrected by B:

* a **q column** is one derivative pass at (q + δ, v, a), which also gives RNEA
  at a (a′ − a = Z′(u′ − τ)) and M itself; B is taken at (q, λ), an O(δ²) error in the
  perturbed right-hand side, O(δ) in the column: the order of the forward
  difference itself.  Its ∂τ/∂v, contracted with λ, is the column
  ∂²S/∂q∂v of S's Hessian;
* a **v column** needs no derivative pass: τ₀ moves by δ ∂τ/∂v (up to O(δ²)),
  M, Z and λ do not change, ∇_q S moves by δ ∂²S/∂q∂v (from the q columns)
  and ∇_v S by δ ∂²S/∂v², the Hessian of λᵀ C(q, v) v, which the Christoffel
  symbols of M give as B + Bᵀ − ∂M/∂q[λ] (∂M/∂q[λ], M's derivative along λ, is a
  central CRBA difference per node);
* a **p₂ column** needs no Pinocchio call at all: the control and a change, and
  λ changes by δ Zᵀeⱼ (B(q, λ) again, O(δ) in the column);
* the **p₁ columns** are exact (dy/dt is linear in p₁).

Per node that is m + 1 derivative passes and two CRBA instead of 3m derivative passes,
2m + 1 RNEA and m + 1 CRBA calls.  With the base drive's bound a constraint of the
problem (``base_constraint = "pmp"``) the right-hand side needs the base rows' full
derivatives; that problem keeps the plain differences.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from maxload.dynamics import ReducedDynamics


def _contracted(Dq, Dv, lam, B, da):
    """(∂a/∂q)ᵀ p₂ and (∂a/∂v)ᵀ p₂ at a + δa from ∂τ/∂x at a (module doc), each (m, N)."""
    cq = np.einsum("kil,ik->lk", Dq, lam)
    if da is not None:
        cq = cq + np.einsum("kil,ik->lk", B, da)
    return -cq, -np.einsum("kil,ik->lk", Dv, lam)


def _accel(Z, u, tau):
    """Z (u − τ) at every node: Z (N, m, m), u and τ (m, N) → (m, N)."""
    return np.einsum("kij,jk->ik", Z, u - tau)


def linearised_jacobian(
    dyn: ReducedDynamics,
    control: Callable,
    rhs: Callable,
    t: np.ndarray,
    base: tuple,
    step: float,
) -> np.ndarray:
    """∂(dy/dt)/∂y at N nodes, (4m, 4m, N), by the module's corrected differences.

    Parameters
    ----------
    dyn
        The problem's dynamics.
    control
        ``control(Z, p2, v)``: the problem's control law (Eq. 32) without the base slab.
    rhs
        ``rhs(q, v, p1, p2, a, lam, cq, cv, law)``: dy/dt from the dynamics' products with
        the costate (``PMPProblem._rhs_contracted``).
    t : (N,) [s]
    base
        ``PMPProblem._evaluate(t, y)``: q, v, p₁, p₂, the evaluation with derivatives,
        the control law.
    step
        Relative forward-difference step [1] (``FD_STEP``).
    """
    q, v, p1, p2, ev, law = base
    m = q.shape[0]
    n = 4 * m
    N = t.size
    Z, a = ev.Z, ev.a
    lam = np.einsum("kji,jk->ik", Z, p2)
    B = dyn.mass_derivative(t, q, lam)
    cq, cv = _contracted(ev.dtau_dq, ev.dtau_dv, lam, B, None)
    # the base point through the same products as the columns (their differences cancel
    # the rounding of the contraction, not only of the dynamics)
    f0 = rhs(q, v, p1, p2, a, lam, cq, cv, law)
    J = np.zeros((n, n, N))
    Sv = np.einsum("kil,ik->kl", ev.dtau_dv, lam)  # ∇_v S, (N, m)
    Hqv = np.empty((N, m, m))  # ∂²S/∂q_i∂v_j [k, i, j]
    for j in range(m):
        # q column: M, Z, RNEA at a and ∂τ/∂x from one derivative pass at (q + δ, v, a)
        h = step * np.maximum(1.0, np.abs(q[j]))
        qp = q.copy()
        qp[j] += h
        Dq, Dv, tau, Mp = dyn.rnea_derivatives(t, qp, v, a)
        Hqv[:, j, :] = (np.einsum("kil,ik->kl", Dv, lam) - Sv) / h[:, None]
        Zp = np.linalg.inv(Mp)
        lawp = control(Zp, p2, v)
        da = _accel(Zp, lawp.u, tau)  # a' − a = Z'(u' − RNEA(q', v, a)): no cancellation
        lamp = np.einsum("kji,jk->ik", Zp, p2)
        cqp, cvp = _contracted(Dq, Dv, lamp, B, da)
        fp = rhs(qp, v, p1, p2, a + da, lamp, cqp, cvp, lawp)
        J[:, j, :] = (fp - f0) / h
    # ∂²S/∂v² = B + Bᵀ − ∂M/∂q[λ] (module doc), M's derivative along λ by central differences
    Hvv = B + B.transpose(0, 2, 1) - dyn.mass_along(t, q, lam, step)
    for j in range(m):
        # v column: M, Z and λ unchanged, no Pinocchio call
        h = step * np.maximum(1.0, np.abs(v[j]))
        vp = v.copy()
        vp[j] += h
        lawp = control(Z, p2, vp)
        da = _accel(Z, lawp.u - law.u, h * ev.dtau_dv[:, :, j].T)  # τ₀ moves by δ ∂τ/∂vⱼ
        cqp = cq - h * Hqv[:, :, j].T - np.einsum("kil,ik->lk", B, da)
        cvp = cv - h * Hvv[:, :, j].T
        fp = rhs(q, vp, p1, p2, a + da, lam, cqp, cvp, lawp)
        J[:, m + j, :] = (fp - f0) / h
    for j in range(m):
        # p₂ column: no Pinocchio call (Z, τ₀ and ∂τ/∂x at a are the base point's)
        h = step * np.maximum(1.0, np.abs(p2[j]))
        p2p = p2.copy()
        p2p[j] += h
        lawp = control(Z, p2p, v)
        da = _accel(Z, lawp.u, law.u)
        lamp = np.einsum("kji,jk->ik", Z, p2p)
        cqp, cvp = _contracted(ev.dtau_dq, ev.dtau_dv, lamp, B, da)
        fp = rhs(q, v, p1, p2p, a + da, lamp, cqp, cvp, lawp)
        J[:, 3 * m + j, :] = (fp - f0) / h
    J[3 * m :, 2 * m : 3 * m, :] = -np.eye(m)[:, :, None]
    return J


__all__ = ["linearised_jacobian"]
