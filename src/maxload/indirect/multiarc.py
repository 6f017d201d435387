"""Multi-arc TPBVP near the payload limit: the switching structure fixed, its times unknown.

Near the limit the torques of Eq. 32 ride on their DC-motor bounds (Eq. 24) almost
everywhere; the single-arc TPBVP of :mod:`maxload.indirect.bvp` then has a kink in its
right-hand side at every switch, and solve_bvp buries the short free arcs between them
in mesh nodes.  The multi-arc formulation (the classic finish of hybrid direct–indirect
codes) takes the switching structure from a direct solution
(:func:`~maxload.indirect.switching.switching_structure`) and solves a smooth problem:

* the switch times t₁ < … < t_K of all joints together cut [0, t_f] into K + 1 arcs, on
  each of which every joint's torque is either on a bound, ``u_i = U±_i(v)`` (Eq. 24), or
  free, ``u_i = (−R⁻¹Zᵀψ₂)_i`` (Eq. 32 unclipped); the costate equation (Eq. 30) carries
  the bound-sensitivity term of :mod:`maxload.indirect.pmp` on the bound arcs;
* each arc a is scaled to s ∈ [0, 1], ``t = t_a + s (t_{a+1} − t_a)``, and the K + 1 arcs'
  state–costates y_a = [q, v, p₁, p₂] are stacked into one ODE of dimension (K+1)·4m,
  ``dy_a/ds = (t_{a+1} − t_a) f(t, y_a)``, solved by scipy's solve_bvp with the switch
  times as its unknown parameters ``p``;
* boundary conditions: x(0) = x₀ and x(t_f) = x_f (Eq. 12–13); x and ψ continuous across
  every switch, ``y_a(1) = y_{a+1}(0)``; and at each switch the switching joint's
  unclipped torque equals the bound it joins or leaves,
  ``(−R⁻¹Zᵀψ₂)_i = U±_i(v)``, scaled by K₁,i.

A converged solution solves the single-arc TPBVP too when its structure holds: on a free
arc the unclipped torque stays within the bounds, on a bound arc it lies beyond its bound
(the multiplier's sign), and every arc has a positive duration.  :func:`solve_multiarc`
checks that to :data:`STRUCTURE_TOLERANCE` × K₁; where it fails the solution's own
crossings give a new structure (arcs split where the unclipped torque crosses a bound
inside an arc, merged where it does not reach the bound) and the solve is repeated from
the solution, at most :data:`MAX_RESTRUCTURES` times.  As the payload moves, pass the
structure of the direct solution at the new payload (``structure=``) and the previous
solution as the guess.

The result is a :class:`~maxload.indirect.bvp.TPBVPResult` like
:func:`~maxload.indirect.bvp.solve_tpbvp`'s: its ``raw`` holds the solution mapped back
to physical time (a cubic ``PPoly`` in t, breakpoints at the switches), and additionally
the switch times (``raw.switch_times`` [s]), the structure (``raw.structure``) and the
stacked solve_bvp result (``raw.stacked``).
"""

from __future__ import annotations

import contextlib
import logging
import time
import warnings
from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_bvp
from scipy.interpolate import CubicSpline, PPoly

from maxload.errors import InvalidValueError
from maxload.indirect import blockjac
from maxload.indirect.bvp import BVP_TOLERANCE, TPBVPResult, package_result
from maxload.indirect.mesh import BC_TOLERANCE, SOLVE_TIME_LIMIT
from maxload.indirect.pmp import FD_STEP, ControlLaw, PMPProblem, build_problem
from maxload.indirect.status import TPBVPStatus
from maxload.indirect.switching import (
    SwitchingStructure,
    free_control,
    structure_from_interpolant,
    switching_structure,
)

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Nodes of the initial mesh of each arc, in s ∈ [0, 1] [1].
ARC_NODES = 11
#: The structure holds when the unclipped torque is on the side of its arc's mode to this
#: fraction of the stall torque K₁ [1].
STRUCTURE_TOLERANCE = 1e-6
#: Solves from a new structure read off the last solution when its structure fails [1].
MAX_RESTRUCTURES = 2
#: Points per mesh interval at which the structure is checked [1].
CHECK_SPLIT = 4


class _TimeLimit(Exception):
    """Raised from the right-hand side when a solve exceeds its time limit."""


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
        if abs(structure.final_time - problem.final_time) > 1e-9 * problem.final_time:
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

    def jac_blocks(self, s: np.ndarray, Y: np.ndarray, p: np.ndarray, with_p: bool = True):
        """(∂(dY/ds)/∂Y as (K+1, 4m, 4m, N) diagonal blocks, ∂(dY/ds)/∂p ((K+1)4m, K, N)).

        ``with_p=False``: the blocks only (the switch times held fixed).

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
        if not with_p:
            return blocks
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
        if not (np.all(np.isfinite(T)) and np.all(np.diff(T) > 0)):
            T = self.edges(self.structure.times)  # a failed solve: map on the guess's times
        dur = np.diff(T)
        s = res.x
        c = res.sol.c  # (4, N − 1, A·n): powers 3, 2, 1, 0 of (s − s_i)
        powers = np.array([3, 2, 1, 0])[:, None, None]
        xs, cs, ys = [], [], []
        for a in range(A):
            xs.append(T[a] + dur[a] * s[:-1])
            cs.append(c[:, :, a * n : (a + 1) * n] / dur[a] ** powers)
            ys.append(res.y[a * n : (a + 1) * n, :-1])
        last = A - 1
        x = np.concatenate([*xs, [T[-1]]])
        y = np.hstack([*ys, res.y[last * n : (last + 1) * n, -1:]])
        sol = PPoly(np.moveaxis(np.concatenate(cs, axis=1), 2, 0), x, extrapolate=True, axis=1)
        rms = None if res.rms_residuals is None else np.tile(res.rms_residuals, A)
        return MultiArcSolution(
            x=x,
            y=y,
            sol=sol,
            status=int(res.status),
            message=res.message,
            niter=int(res.niter),
            rms_residuals=rms,
            success=bool(res.success),
            switch_times=p.copy(),
            structure=self.structure,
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
    sol : scipy PPoly
        Cubic interpolant in t, breakpoints at x; ``sol(t) -> (4m,) or (4m, M)``.
    status, message, niter, success
        The stacked solve_bvp call's (status 7 when the structure fails).
    rms_residuals : (N − 1,)
        Relative collocation residuals, each s-interval's repeated on every arc.
    switch_times : (K,) [s]
    structure : SwitchingStructure
    stacked : scipy solve_bvp result on s ∈ [0, 1]
    """

    x: np.ndarray
    y: np.ndarray
    sol: PPoly
    status: int
    message: str
    niter: int
    rms_residuals: np.ndarray | None
    success: bool
    switch_times: np.ndarray
    structure: SwitchingStructure
    stacked: object


def _run(
    prob: MultiArcProblem,
    s,
    Y,
    p,
    tol: float,
    max_nodes: int,
    time_limit: float,
    fixed: bool = False,
):
    """One stacked solve_bvp call (its own mesh refinement), or None past ``time_limit`` [s].

    ``fixed``: the switch times held at ``p`` and the switching conditions dropped (a
    BVP of the same size without parameters: the first stage of a solve).
    """
    deadline = time.perf_counter() + time_limit
    blocks = blockjac.available()
    context = blockjac.block_jacobian(prob.n) if blocks else contextlib.nullcontext()

    def fun(x, y, par=p):
        if time.perf_counter() > deadline:
            raise _TimeLimit
        return prob.rhs(x, y, par)

    if fixed:
        args = dict(
            fun_jac=lambda x, y: (
                prob.jac_blocks(x, y, p, with_p=False) if blocks else prob.jac(x, y, p)[0]
            ),
            bc_jac=lambda ya, yb: tuple(
                d[: prob.arcs * prob.n] for d in prob.bc_jac(ya, yb, p)[:2]
            ),
        )
        bc = lambda ya, yb: prob.bc(ya, yb, p)[: prob.arcs * prob.n]  # noqa: E731
    else:
        args = dict(p=p, fun_jac=prob.jac_blocks if blocks else prob.jac, bc_jac=prob.bc_jac)
        bc = prob.bc
    with warnings.catch_warnings(), context:
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            res = solve_bvp(
                fun, bc, s, Y, tol=tol, bc_tol=BC_TOLERANCE, max_nodes=max_nodes, **args
            )
        except _TimeLimit:
            return None
    if fixed:
        res.p = np.array(p, dtype=float)
    return res


def _guess_function(guess, problem: PMPProblem):
    """``y_of_t(t) -> (4m, N)`` in solver scaling from a TPBVP result, an object with
    ``tpbvp_guess(problem)`` (a direct result) or a ``(t, y)`` pair."""
    if isinstance(guess, TPBVPResult) and guess.raw is not None:
        c = problem.final_time / guess.final_time
        if abs(c - 1.0) > 1e-12:
            raise InvalidValueError("guess.final_time", guess.final_time, f"{problem.final_time}")
        return guess.raw.sol
    if hasattr(guess, "tpbvp_guess"):
        tg, yg = guess.tpbvp_guess(problem)
    elif isinstance(guess, tuple) and len(guess) == 2:
        tg, yg = (np.asarray(g, dtype=float) for g in guess)
    else:
        raise InvalidValueError(
            "guess", type(guess).__name__, "a TPBVPResult, a direct result or a (t, y) pair"
        )
    if yg.shape != (4 * problem.m, tg.size):
        raise InvalidValueError("guess", yg.shape, f"y of shape ({4 * problem.m}, {tg.size})")
    return lambda t: np.vstack([np.interp(t, tg, row) for row in yg])


def solve_multiarc(
    task: Task,
    payload: float,
    guess,
    *,
    structure: SwitchingStructure | object | None = None,
    final_time: float | None = None,
    tol: float | None = None,
    max_nodes: int | None = None,
    nodes_per_arc: int = ARC_NODES,
    time_limit: float = SOLVE_TIME_LIMIT,
    restructures: int = MAX_RESTRUCTURES,
) -> TPBVPResult:
    """Solve the TPBVP of §4.1 at one payload by the multi-arc formulation (module doc).

    Parameters
    ----------
    task
        The task.
    payload
        Payload [kg].
    guess
        States and costates to start from: a TPBVP result (single- or multi-arc), a
        min-cost direct result (states and multiplier costates; ``tpbvp_guess``) or a
        ``(t, y)`` pair in solver scaling.
    structure
        The switching structure, or a solution to read it from
        (:func:`~maxload.indirect.switching.switching_structure`, e.g. the direct
        solution at this payload); None: read from ``guess``.
    final_time
        Another t_f [s]; None: the task's.
    tol
        solve_bvp's relative residual tolerance (default the task's).
    max_nodes
        Largest mesh in physical time [nodes] (default the task's); the stacked mesh in s
        may grow to ``max_nodes // (K + 1) + 1`` nodes.
    nodes_per_arc
        Initial mesh nodes of each arc [1], ≥ 3.
    time_limit
        Wall-time limit of each solve_bvp call [s].
    restructures
        Further solves from the solution's own structure when it fails (module doc).

    Returns
    -------
    TPBVPResult
        ``raw`` is a :class:`MultiArcSolution`; ``attempts`` records each solve (its
        structure, arcs, switch times, status, nodes, time).  Status 7 when the solve
        converged but its structure does not hold.
    """
    t_start = time.perf_counter()
    problem = build_problem(task, payload, final_time=final_time)
    if problem.bounds is None:
        raise InvalidValueError("task.actuators", None, "DC-motor bounds to switch on")
    if not (isinstance(nodes_per_arc, int) and nodes_per_arc >= 3):
        raise InvalidValueError("nodes_per_arc", nodes_per_arc, "an integer ≥ 3")
    tol = task.solver.tol if tol is None else tol
    tol = BVP_TOLERANCE if tol is None else tol
    max_nodes = task.solver.max_nodes if max_nodes is None else max_nodes
    y_of_t = _guess_function(guess, problem)
    if structure is None:
        structure = switching_structure(guess, problem)
    elif not isinstance(structure, SwitchingStructure):
        structure = switching_structure(structure, problem)
    attempts: list[dict] = []
    raw = None
    for round_ in range(restructures + 1):
        prob = MultiArcProblem(problem, structure)
        s, Y, p = prob.initial(y_of_t, nodes_per_arc)
        cap = max(max_nodes // prob.arcs + 1, s.size)
        raw = None
        for fixed in (True, False):
            t0 = time.perf_counter()
            res = _run(prob, s, Y, p, tol, cap, time_limit, fixed=fixed)
            if res is None:
                res = _stopped(s, Y, p)
            raw = prob.solution(res)
            detail = None
            if not fixed and raw.status == TPBVPStatus.CONVERGED:
                detail = prob.violation(raw)
            if detail is not None:
                raw.status = int(TPBVPStatus.WRONG_STRUCTURE)
                raw.success = False
                raw.message = TPBVPStatus.WRONG_STRUCTURE.describe(detail=detail)
            attempts.append(
                {
                    "strategy": "multi-arc",
                    "stage": f"structure {round_}, {'fixed' if fixed else 'free'} times",
                    "arcs": prob.arcs,
                    "structure": structure.to_dict(),
                    "tol": tol,
                    "status": raw.status,
                    "success": raw.status == TPBVPStatus.CONVERGED,
                    "nodes": int(raw.x.size),
                    "arc_nodes": int(res.x.size),
                    "iterations": int(res.niter),
                    "switch_times": raw.switch_times.tolist(),
                    "message": raw.message,
                    "time": time.perf_counter() - t0,
                }
            )
            log.debug("multi-arc %s: %s", attempts[-1]["stage"], raw.message)
            if raw.status != TPBVPStatus.CONVERGED:
                break
            s, Y = res.x, res.y  # the fixed-times solution seeds the free-times solve
        if detail is None or round_ == restructures or "crossed" in detail:
            break
        grid = np.linspace(0.0, problem.final_time, raw.x.size * CHECK_SPLIT)
        structure = structure_from_interpolant(problem, raw.sol, np.union1d(grid, raw.x))
        y_of_t = raw.sol
    out = package_result(task, problem, raw, attempts, payload, time.perf_counter() - t_start)
    problem.forget()
    log.info(
        "multi-arc TPBVP m_p = %.4g kg: %s (%d arcs, %d nodes, %.3f s)",
        payload,
        "converged" if out.success else out.message,
        attempts[-1]["arcs"],
        out.nodes,
        out.solve_time,
    )
    return out


def _stopped(s, Y, p):
    """A stand-in solve_bvp result for a call stopped by its time limit (status 5)."""
    return SimpleNamespace(
        x=s,
        y=Y,
        p=p,
        sol=CubicSpline(s, Y, axis=1),  # a PPoly, (4, N − 1, n) coefficients as solve_bvp's
        status=int(TPBVPStatus.TIME_LIMIT),
        message=TPBVPStatus.TIME_LIMIT.message,
        niter=0,
        rms_residuals=None,
        success=False,
    )


__all__ = [
    "ARC_NODES",
    "MAX_RESTRUCTURES",
    "STRUCTURE_TOLERANCE",
    "MultiArcProblem",
    "MultiArcSolution",
    "SwitchingStructure",
    "solve_multiarc",
    "switching_structure",
]
