"""A speed baseline outside the library: Case 1's reduced dynamics in closed form, vectorised.

The arm rows of Eq. 36 (Appendix J₁₄…J₅₅, with C₄, C₅ from the kinetic energy
Eq. 35 by the Christoffel rule) are derived once with sympy, with their
derivatives with respect to the arm state, and lambdified to NumPy so that a
whole mesh is evaluated in a few array operations.  :class:`ClosedFormCase1`
has the interface of :class:`maxload.dynamics.ReducedDynamics` that
:class:`maxload.indirect.pmp.PMPProblem` and :func:`maxload.verification.verify` use,
so the same solver and search run on it (see ``run_benchmarks.py``).

This is benchmark code: it hard-codes Table I and the URDF's base data.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from maxload.dynamics import DynamicsEvaluation

L0, L1, L2, LC1, LC2 = 0.4, 0.5, 0.5, 0.25, 0.25
M1, M2, I1, I2 = 5.0, 3.0, 0.416, 0.0625
MB, IB = 20.0, 1.4833


@cache
def _functions():
    t = sp.symbols
    xf, yf, th0, th1, th2 = t("xf yf th0 th1 th2")
    dxf, dyf, dth0, dth1, dth2 = t("dxf dyf dth0 dth1 dth2")
    ddxf, ddyf, ddth0 = t("ddxf ddyf ddth0")
    mp = t("mp")
    q = [xf, yf, th0, th1, th2]
    dq = [dxf, dyf, dth0, dth1, dth2]
    t10, t210 = th0 + th1, th0 + th1 + th2
    rb = sp.Matrix([xf - L0 * sp.cos(th0), yf - L0 * sp.sin(th0)])
    r1 = sp.Matrix([xf + LC1 * sp.cos(t10), yf + LC1 * sp.sin(t10)])
    r2 = sp.Matrix(
        [xf + L1 * sp.cos(t10) + LC2 * sp.cos(t210), yf + L1 * sp.sin(t10) + LC2 * sp.sin(t210)]
    )
    rp = sp.Matrix(
        [xf + L1 * sp.cos(t10) + L2 * sp.cos(t210), yf + L1 * sp.sin(t10) + L2 * sp.sin(t210)]
    )
    qv = sp.Matrix(q)

    def jac(r):
        return r.jacobian(qv)

    # mass matrix from Eq. 35
    M = (
        MB * jac(rb).T * jac(rb)
        + M1 * jac(r1).T * jac(r1)
        + M2 * jac(r2).T * jac(r2)
        + mp * jac(rp).T * jac(rp)
    )
    w = [sp.Matrix([[0, 0, 1, 0, 0]]), sp.Matrix([[0, 0, 1, 1, 0]]), sp.Matrix([[0, 0, 1, 1, 1]])]
    M += IB * w[0].T * w[0] + I1 * w[1].T * w[1] + I2 * w[2].T * w[2]
    M = sp.simplify(M)
    # Christoffel: C_i = sum_jk Γ_ijk dq_j dq_k
    C = []
    for i in (3, 4):
        ci = 0
        for j in range(5):
            for k in range(5):
                g = (sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i])) / 2
                ci += g * dq[j] * dq[k]
        C.append(sp.simplify(ci))
    u1, u2 = t("u1 u2")
    A = sp.Matrix([[M[3, 3], M[3, 4]], [M[4, 3], M[4, 4]]])
    base_acc = [ddxf, ddyf, ddth0]
    Rbar = sp.Matrix([sum(M[i, j] * base_acc[j] for j in range(3)) + C[i - 3] for i in (3, 4)])
    det = A[0, 0] * A[1, 1] - A[0, 1] ** 2
    Ainv = sp.Matrix([[A[1, 1], -A[0, 1]], [-A[0, 1], A[0, 0]]]) / det
    rhs_u = sp.Matrix([u1, u2]) - Rbar
    acc = Ainv * rhs_u
    x = [th1, th2, dth1, dth2]
    dacc = acc.jacobian(sp.Matrix(x))
    args = [xf, yf, th0, dxf, dyf, dth0, ddxf, ddyf, ddth0, th1, th2, dth1, dth2, u1, u2, mp]
    f_acc = sp.lambdify(args, list(acc), "numpy", cse=True)
    f_dacc = sp.lambdify(args, list(dacc), "numpy", cse=True)
    f_Ainv = sp.lambdify(args, list(Ainv), "numpy", cse=True)
    f_tau0 = sp.lambdify(args, list(Rbar), "numpy", cse=True)
    f_acc_scalar = sp.lambdify(args, list(acc), "math", cse=True)
    return f_acc, f_dacc, f_Ainv, f_tau0, None, f_acc_scalar


class ClosedFormCase1:
    """Vectorised closed-form reduced dynamics of Case 1 (interface of ReducedDynamics).

    Parameters
    ----------
    base_motion
        The Case 1 differential-drive motion (``task.base_motion``).
    payload : float [kg]
    """

    m = 2

    def __init__(self, base_motion, payload: float) -> None:
        self.base_motion = base_motion
        self.payload = float(payload)
        self.fns = _functions()

    def base_states(self, t):
        return self.base_motion(np.asarray(t, dtype=float))

    def _args(self, t, q, v, u):
        qr, vr, ar = self.base_states(t)
        n = np.size(t)
        one = np.ones(n)
        return [
            qr[0],
            qr[1],
            qr[2],
            vr[0],
            vr[1],
            vr[2],
            ar[0],
            ar[1],
            ar[2],
            q[0],
            q[1],
            v[0],
            v[1],
            u[0],
            u[1],
            self.payload * one,
        ]

    def evaluate(
        self, t, q_nr, v_nr, u, derivatives=True, base_force=False, control=None, reuse=None
    ):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = t.size
        zeros = np.zeros((2, n))
        args = self._args(t, q_nr, v_nr, zeros)
        _f_acc, f_dacc, f_Ainv, f_tau0, _f_base, _ = self.fns
        Z = np.moveaxis(
            np.broadcast_to(np.array(f_Ainv(*args), dtype=float).reshape(2, 2, -1), (2, 2, n)),
            -1,
            0,
        ).copy()
        tau0 = np.broadcast_to(np.array(f_tau0(*args), dtype=float).reshape(2, -1), (2, n)).copy()
        if u is None:
            u = control(Z, tau0, v_nr)
        a = np.einsum("kij,jk->ik", Z, u - tau0)
        out = DynamicsEvaluation(a=a, Z=Z, tau0=tau0)
        args = self._args(t, q_nr, v_nr, u)
        if derivatives:
            d = np.broadcast_to(np.array(f_dacc(*args), dtype=float).reshape(2, 4, -1), (2, 4, n))
            out.da_dq = np.moveaxis(d[:, :2], -1, 0).copy()
            out.da_dv = np.moveaxis(d[:, 2:], -1, 0).copy()
        if base_force:
            # the baseline models the arm rows only; Case 1 checks no base bound
            out.base_force = np.full((3, n), np.nan)
        return out

    def f(self, t, x, u, base=None):
        """Single-point dynamics with scalar (math-module) code, as fast as it gets in Python.

        ``base``: the base motion at t when the caller has it (as ReducedDynamics.f).
        """
        qr, vr, ar = self.base_motion(float(t)) if base is None else base
        a1, a2 = self.fns[5](*qr, *vr, *ar, x[0], x[1], x[2], x[3], u[0], u[1], self.payload)
        return np.array([x[2], x[3], a1, a2])

    def base_force(self, t, q_nr, v_nr, u):
        return self.evaluate(t, q_nr, v_nr, u, derivatives=False, base_force=True).base_force


def closed_form_task(task):
    """A copy of the Case 1 task whose dynamics are :class:`ClosedFormCase1`."""
    from dataclasses import replace

    def dynamics(robot, motion, payload):
        model = ClosedFormCase1(motion, payload)
        model.robot = robot.at_payload(payload)  # for the Eq. 32 replay and J on the interpolant
        model.payload = payload
        return model

    return replace(task, dynamics=dynamics)
