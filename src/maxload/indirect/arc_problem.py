"""The stacked multi-arc ODE of :mod:`maxload.indirect.multiarc` and its boundary conditions.

:class:`MultiArcProblem` is to the multi-arc TPBVP what :class:`~maxload.indirect.pmp.PMPProblem`
is to the single-arc one: the right-hand side, its Jacobians and the boundary conditions that
scipy's solve_bvp needs, built from a :class:`PMPProblem` (its dynamics, Eq. 32's pieces and
the costate right-hand side of Eq. 30 with the bound-sensitivity term) and a
:class:`~maxload.indirect.switching.SwitchingStructure`.  Arc a (of K + 1, between the
switch times t_a and t_{a+1}) runs on s ∈ [0, 1], ``t = t_a + s (t_{a+1} − t_a)``; the
unknowns are the stacked y = [y_0; …; y_K] ((K+1)·4m) and the switch times p = (t_1 … t_K).
:class:`MultiArcSolution` is a solve mapped back to physical time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly

from maxload._checks import same_time
from maxload.errors import InvalidValueError
from maxload.indirect.pmp import FD_STEP, ControlLaw, PMPProblem
from maxload.indirect.switching import SwitchingStructure, free_control

#: The structure holds when the unclipped torque is on the side of its arc's mode to this
#: fraction of the stall torque K₁ [1].
STRUCTURE_TOLERANCE = 1e-6
#: Points per mesh interval at which the structure is checked [1].
CHECK_SPLIT = 4
#: Nodes of the initial mesh of each arc, in s ∈ [0, 1] [1].
ARC_NODES = 11


@dataclass
class _Entry:
    """One evaluation of the stacked right-hand side at (s, Y, p)."""

    s: np.ndarray
    Y: np.ndarray
    p: np.ndarray
    t: np.ndarray  # (A·N,) physical times, arc-major
    y: np.ndarray  # (4m, A·N)
    mode: np.ndarray  # (m, A·N)
    tau: np.ndarray  # (A·N,) duration of each node's arc [s]
    base: tuple
    f: np.ndarray  # (4m, A·N) dy/dt


class MultiArcProblem:
    """The stacked multi-arc ODE and its boundary conditions (module docstring).

    The right-hand side of each arc is :class:`PMPProblem`'s own (its dynamics evaluation,
    its control law's pieces and its costate right-hand side, bound-sensitivity term
    included), with the applied torque fixed by the arc's modes instead of clipped.

    Parameters
    ----------
    problem
        The single-arc PMP problem (exact clip, DC-motor bounds).
    structure
        The switching structure, for ``problem.m`` joints and its final time.
    """

    def __init__(self, problem: PMPProblem, structure: SwitchingStructure) -> None:
        if problem.bounds is None:
            raise InvalidValueError("problem.bounds", None, "DC-motor bounds to switch on")
        if problem.sharpness is not None:
            raise InvalidValueError("problem.sharpness", problem.sharpness, "None (exact clip)")
        if not isinstance(structure, SwitchingStructure):
            raise InvalidValueError("structure", type(structure).__name__, "a SwitchingStructure")
        if structure.m != problem.m:
            raise InvalidValueError("structure", structure.m, f"modes of {problem.m} joints")
        if not same_time(structure.final_time, problem.final_time):
            raise InvalidValueError(
                "structure.final_time", structure.final_time, f"{problem.final_time:g} [s]"
            )
        self.problem = problem
        self.structure = structure
        self.m = problem.m
        self.n = 4 * problem.m
        self.modes = structure.arc_modes  # (A, m)
        self.arcs = self.modes.shape[0]
        self.K = self.arcs - 1
        self.joint = structure.switch_joint
        self.side = structure.bound_side
        self._k1 = problem.bounds.k1
        self._recent: list[_Entry] = []

    # ------------------------------------------------------------------ layout
    def edges(self, p: np.ndarray) -> np.ndarray:
        """Arc ends [0, t₁, …, t_K, t_f] (K+2,) [s] for switch times p."""
        return np.concatenate([[0.0], np.asarray(p, dtype=float), [self.problem.final_time]])

    def _unstack(self, Y: np.ndarray) -> np.ndarray:
        A, n, N = self.arcs, self.n, Y.shape[1]
        return Y.reshape(A, n, N).transpose(1, 0, 2).reshape(n, A * N)

    def _restack(self, F: np.ndarray) -> np.ndarray:
        A, n = self.arcs, self.n
        N = F.shape[1] // A
        return F.reshape(n, A, N).transpose(1, 0, 2).reshape(A * n, N)

    def _law(self, Z, p2, v, mode) -> ControlLaw:
        """The fixed-pattern control: the bound on bound arcs, Eq. 32 unclipped on free ones."""
        law = self.problem.control(Z, p2, v)
        u = np.where(mode > 0, law.upper, np.where(mode < 0, law.lower, law.u_free))
        return ControlLaw(u, law.u_free, law.upper, law.lower, mode != 0)

    def _evaluate(self, t, y, mode, reuse=None, reuse_mass=None):
        m = self.m
        q, v, p1, p2 = y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]
        laws: list[ControlLaw] = []

        def control(Z, tau0, v_nr):
            laws.append(self._law(Z, p2, v_nr, mode))
            return laws[0].u

        kw = {} if reuse_mass is None else {"reuse_mass": reuse_mass}
        ev = self.problem.dynamics.evaluate(
            t, q, v, None, derivatives=True, control=control, reuse=reuse, **kw
        )
        return q, v, p1, p2, ev, laws[0]

    def _f(self, base) -> np.ndarray:
        return self.problem._rhs_from(*base)  # Eq. 30 with the bound-sensitivity term

    def _entry(self, s: np.ndarray, Y: np.ndarray, p: np.ndarray) -> _Entry:
        for e in self._recent:
            if e.s.shape == s.shape and e.Y.shape == Y.shape and np.array_equal(e.s, s):
                if np.array_equal(e.p, p) and np.array_equal(e.Y, Y):
                    return e
        T = self.edges(p)
        dur = np.diff(T)
        N = s.size
        t = (T[:-1, None] + dur[:, None] * s[None, :]).ravel()
        y = self._unstack(Y)
        mode = np.repeat(self.modes.T, N, axis=1)
        base = self._evaluate(t, y, mode)
        self.problem.counters["rhs"] += 1
        self.problem.counters["rhs_nodes"] += t.size
        e = _Entry(
            s.copy(),
            Y.copy(),
            np.array(p, float),
            t,
            y,
            mode,
            np.repeat(dur, N),
            base,
            self._f(base),
        )
        self._recent = [*self._recent[-1:], e]
        return e

    # ------------------------------------------------------------------- ODE
    def rhs(self, s: np.ndarray, Y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """dY/ds on the stacked arcs: s (N,), Y ((K+1)·4m, N), p (K,) [s]."""
        e = self._entry(np.atleast_1d(s), Y, p)
        return self._restack(e.f * e.tau)

    def jac(self, s: np.ndarray, Y: np.ndarray, p: np.ndarray):
        """(∂(dY/ds)/∂Y ((K+1)4m, (K+1)4m, N), ∂(dY/ds)/∂p ((K+1)4m, K, N)), dense.

        The block-diagonal matrix of :meth:`jac_blocks` written out (solve_bvp's form).
        """
        blocks, dp = self.jac_blocks(s, Y, p)
        A, n, N = self.arcs, self.n, blocks.shape[-1]
        big = np.zeros((A * n, A * n, N))
        for a in range(A):
            big[a * n : (a + 1) * n, a * n : (a + 1) * n] = blocks[a]
        return big, dp

    def jac_blocks(self, s: np.ndarray, Y: np.ndarray, p: np.ndarray):
        """(∂(dY/ds)/∂Y as (K+1, 4m, 4m, N) diagonal blocks, ∂(dY/ds)/∂p ((K+1)4m, K, N)).

        Each arc's block is its duration times the Jacobian of f, formed as
        :meth:`PMPProblem.jac` forms it (forward differences of the analytic right-hand
        side in q, v and p₂; exact in p₁); the parameter columns come from the arc
        durations and a forward difference of f in t (the base motion).
        """
        self.problem.counters["jac"] += 1
        s = np.atleast_1d(s)
        e = self._entry(s, Y, p)
        m, n, A, N = self.m, self.n, self.arcs, s.size
        y, base, f0 = e.y, e.base, e.f
        J = np.zeros((n, n, A * N))
        reuse_mass = self.problem._reuse_mass
        for j in (*range(2 * m), *range(3 * m, 4 * m)):
            h = FD_STEP * np.maximum(1.0, np.abs(y[j]))
            yp = y.copy()
            yp[j] += h
            fp = self._f(
                self._evaluate(
                    e.t,
                    yp,
                    e.mode,
                    reuse=base[4] if j >= 3 * m else None,
                    reuse_mass=base[4] if m <= j < 2 * m and reuse_mass else None,
                )
            )
            J[:, j, :] = (fp - f0) / h
        J[3 * m :, 2 * m : 3 * m, :] = -np.eye(m)[:, :, None]
        J *= e.tau
        blocks = J.reshape(n, n, A, N).transpose(2, 0, 1, 3)
        # ∂f/∂t through the base motion: forward differences, backward at the final time
        tf = self.problem.final_time
        ht = FD_STEP * max(1.0, tf)
        step = np.where(e.t + ht <= tf, ht, -ht)
        f_t = (self._f(self._evaluate(e.t + step, y, e.mode)) - f0) / step
        dp = np.zeros((A * n, self.K, N))
        for a in range(A):
            sl = slice(a * N, (a + 1) * N)
            fa, fta, tau = f0[:, sl], f_t[:, sl], e.tau[a * N]
            rows = slice(a * n, (a + 1) * n)
            if a >= 1:  # the arc's start t_a = p[a − 1]
                dp[rows, a - 1] = -fa + tau * (1.0 - s) * fta
            if a < self.K:  # its end t_{a+1} = p[a]
                dp[rows, a] = fa + tau * s * fta
        return blocks, dp

    # ------------------------------------------------------------------- BCs
    def switching_residuals(self, yb: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(−R⁻¹Zᵀψ₂ − U±(v)) / K₁ of the switching joint at each switch, (K,) [1].

        ``yb`` is the stacked state–costate at s = 1: arc a's end is the switch t_{a+1}.
        """
        if self.K == 0:
            return np.zeros(0)
        y = yb.reshape(self.arcs, self.n)[:-1].T  # (4m, K)
        return self._residual_at(np.asarray(p, float), y)

    def _residual_at(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        m = self.m
        ev = self.problem.dynamics.evaluate(
            t, y[:m], y[m : 2 * m], np.zeros((m, t.size)), derivatives=False
        )
        law = self.problem.control(ev.Z, y[3 * m :], y[m : 2 * m])
        k = np.arange(t.size)
        j = self.joint
        bound = np.where(self.side > 0, law.upper[j, k], law.lower[j, k])
        return (law.u_free[j, k] - bound) / self._k1[j]

    def bc(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Boundary, continuity and switching residuals, ((K+1)·4m + K,)."""
        m2, n, A = 2 * self.m, self.n, self.arcs
        pr = self.problem
        cont = ya[n:] - yb[: (A - 1) * n]  # y_{a+1}(0) − y_a(1), a = 0 … K−1
        return np.concatenate(
            [
                ya[:m2] - pr.x0,
                yb[(A - 1) * n : (A - 1) * n + m2] - pr.xf,
                cont,
                self.switching_residuals(yb, p),
            ]
        )

    def bc_jac(self, ya: np.ndarray, yb: np.ndarray, p: np.ndarray):
        """Jacobians of :meth:`bc` in ya, yb and p (switching rows by forward differences)."""
        m, m2, n, A, K = self.m, 2 * self.m, self.n, self.arcs, self.K
        rows = A * n + K
        dya = np.zeros((rows, A * n))
        dyb = np.zeros((rows, A * n))
        dp = np.zeros((rows, K))
        dya[:m2, :m2] = np.eye(m2)
        dyb[m2 : 2 * m2, (A - 1) * n : (A - 1) * n + m2] = np.eye(m2)
        eye = np.eye((A - 1) * n)
        dya[2 * m2 : 2 * m2 + (A - 1) * n, n:] = eye
        dyb[2 * m2 : 2 * m2 + (A - 1) * n, : (A - 1) * n] = -eye
        if K:
            t = np.asarray(p, dtype=float)
            y = yb.reshape(A, n)[:-1].T
            r0 = self._residual_at(t, y)
            k = np.arange(K)
            for c in (*range(2 * m), *range(3 * m, 4 * m)):  # p₁ does not enter
                h = FD_STEP * np.maximum(1.0, np.abs(y[c]))
                yp = y.copy()
                yp[c] += h
                dyb[A * n + k, k * n + c] = (self._residual_at(t, yp) - r0) / h
            ht = FD_STEP * max(1.0, self.problem.final_time)
            dp[A * n + k, k] = (self._residual_at(t + ht, y) - r0) / ht
        return dya, dyb, dp

    # ---------------------------------------------------------------- meshes
    def initial(self, y_of_t, nodes: int = ARC_NODES):
        """The stacked guess ``(s, Y, p)`` from ``y_of_t(t) -> (4m, N)`` (solver scaling)."""
        s = np.linspace(0.0, 1.0, nodes)
        p = self.structure.times
        T = self.edges(p)
        t = (T[:-1, None] + np.diff(T)[:, None] * s[None, :]).ravel()
        Y = self._restack(np.asarray(y_of_t(t), dtype=float))
        Y[: 2 * self.m, 0] = self.problem.x0
        Y[(self.arcs - 1) * self.n : (self.arcs - 1) * self.n + 2 * self.m, -1] = self.problem.xf
        return s, Y, p

    def solution(self, res) -> MultiArcSolution:
        """The stacked solve_bvp result mapped back to physical time (module docstring)."""
        A, n = self.arcs, self.n
        p = np.asarray(res.p if res.p is not None else np.zeros(0), dtype=float)
        T = self.edges(p)
        structure = self.structure
        if np.all(np.isfinite(T)) and np.all(np.diff(T) > 0):
            try:
                structure = structure.with_times(p)  # the solved switch times
            except InvalidValueError:
                pass  # switch times closer than the structure's separation: keep the input's
        else:
            T = self.edges(structure.times)  # a failed solve: map on the guess's times
        dur = np.diff(T)
        s = res.x
        c = res.sol.c  # (4, N − 1, A·n): powers 3, 2, 1, 0 of (s − s_i)
        powers = np.array([3, 2, 1, 0])[:, None, None]
        xs, cs, ys, yps = [], [], [], []
        yp_s = res.yp if getattr(res, "yp", None) is not None else res.sol(s, 1)
        for a in range(A):
            xs.append(T[a] + dur[a] * s[:-1])
            cs.append(c[:, :, a * n : (a + 1) * n] / dur[a] ** powers)
            ys.append(res.y[a * n : (a + 1) * n, :-1])
            yps.append(yp_s[a * n : (a + 1) * n, :-1] / dur[a])
        last = A - 1
        x = np.concatenate([*xs, [T[-1]]])
        y = np.hstack([*ys, res.y[last * n : (last + 1) * n, -1:]])
        yp = np.hstack([*yps, yp_s[last * n : (last + 1) * n, -1:] / dur[last]])
        sol = PPoly(np.moveaxis(np.concatenate(cs, axis=1), 2, 0), x, extrapolate=True, axis=1)
        rms = None if res.rms_residuals is None else np.tile(res.rms_residuals, A)
        return MultiArcSolution(
            x=x,
            y=y,
            yp=yp,
            sol=sol,
            status=int(res.status),
            message=res.message,
            niter=int(res.niter),
            rms_residuals=rms,
            success=bool(res.success),
            switch_times=p.copy(),
            structure=structure,
            stacked=res,
        )

    def violation(self, sol: MultiArcSolution) -> str | None:
        """Why the structure fails at a solution (module docstring), or None when it holds."""
        T = self.edges(sol.switch_times)
        dur = np.diff(T)
        if np.any(dur <= 0):
            a = int(np.argmin(dur))
            return f"arc {a} has duration {dur[a]:.3g} s (switch times crossed)"
        s = np.linspace(0.0, 1.0, (sol.stacked.x.size - 1) * CHECK_SPLIT + 1)[1:-1]
        t = (T[:-1, None] + dur[:, None] * s[None, :]).ravel()
        mode = np.repeat(self.modes.T, s.size, axis=1)
        law = free_control(self.problem, sol.sol, t)
        tol = STRUCTURE_TOLERANCE * self._k1[:, None]
        over = law.u_free - law.upper  # > 0 beyond U⁺
        under = law.lower - law.u_free  # > 0 beyond U⁻
        bad = (
            np.where(mode > 0, -over, np.where(mode < 0, -under, np.maximum(over, under)))
            / self._k1[:, None]
        )
        bad = np.where(bad > tol / self._k1[:, None], bad, 0.0)
        if not np.any(bad):
            return None
        j, k = np.unravel_index(int(np.argmax(bad)), bad.shape)
        what = {1: "off U⁺ on its U⁺ arc", -1: "off U⁻ on its U⁻ arc", 0: "beyond a bound"}
        return (
            f"joint {j}'s unclipped torque is {bad[j, k]:.3g} K₁ {what[int(mode[j, k])]} "
            f"at t = {t[k]:.4g} s"
        )


@dataclass
class MultiArcSolution:
    """A multi-arc solve in physical time: what :class:`TPBVPResult` keeps as ``raw``.

    Attributes
    ----------
    x : (N,) [s]
        The arcs' meshes joined (a switch is a node).
    y : (4m, N)
        State–costate at x, costates in solver scaling.
    yp : (4m, N)
        dy/dt at x (at a switch, the next arc's: the same to the switching condition's
        tolerance, the torque being continuous there); the cubic Hermite spline through
        x, y, yp is ``sol``, as for solve_bvp's own result, so saved results rebuild it.
    sol : scipy PPoly
        Cubic interpolant in t, breakpoints at x; ``sol(t) -> (4m,) or (4m, M)``.
    status, message, niter, success
        The stacked solve_bvp call's (status 7 when the structure fails).
    rms_residuals : (N − 1,)
        Relative collocation residuals, each s-interval's repeated on every arc.
    switch_times : (K,) [s]
        The solve's switch times (the Newton iterate's when it failed).
    structure : SwitchingStructure
        The structure solved, with its solved switch times when they are ordered.
    stacked : scipy solve_bvp result on s ∈ [0, 1]
    """

    x: np.ndarray
    y: np.ndarray
    yp: np.ndarray
    sol: PPoly
    status: int
    message: str
    niter: int
    rms_residuals: np.ndarray | None
    success: bool
    switch_times: np.ndarray
    structure: SwitchingStructure
    stacked: object


__all__ = ["ARC_NODES", "CHECK_SPLIT", "STRUCTURE_TOLERANCE", "MultiArcProblem", "MultiArcSolution"]
