"""The improved Pontryagin formulation of §4.1 (Eq. 25–32) as a 4m-dimensional ODE.

Cost ``L = ½‖q‖²_W₁ + ½‖v‖²_W₂ + ½‖u‖²_R`` (Eq. 26), Hamiltonian (Eq. 28)

    H = L + ψ₁ᵀ v + ψ₂ᵀ (N(x) + Z(x) u),

control law (Eq. 32) ``u = clip(−R⁻¹ Zᵀ ψ₂, U⁻(v), U⁺(v))`` with the DC-motor
bounds of Eq. 24, and costate equations (Eq. 30) ``ψ̇ = −∂H/∂x``.

State-dependent bounds
----------------------
The paper differentiates H with u held fixed.  When a torque rides on its
speed-dependent bound, ``u = U±(v)`` changes with v, and the necessary
condition for such mixed state–control constraints adds ``−μ ∂c/∂x`` to the
costate equation (``μ`` the constraint multiplier).  From stationarity of the
augmented Hamiltonian, ``μ = ∓∂H/∂u`` on the active bound, which makes the
corrected equation the total derivative of the minimised Hamiltonian
``H*(x, ψ) = H(x, u*(x, ψ), ψ)``:

    ψ̇₂ = −∂H/∂v|_u − (∂u*/∂v)ᵀ ∂H/∂u,    ∂u*_i/∂v_i = −K₂,ii on an active bound.

We use this (``bound_sensitivity=True``, the default) because it is the
condition a true optimum satisfies; ``bound_sensitivity=False`` reproduces the
paper's equations.  The term vanishes wherever no torque is saturated, and
for constant bounds (K₂ = 0).

The base drive as a mixed control–state constraint
--------------------------------------------------
With the base motion prescribed, the base drive's force F_b is no control of the
TPBVP but a function of the state and the arm torques, affine in U
(:mod:`maxload.indirect.base_qp`): ``F_b = c(x) + G(x) U`` with ``G = M_ba Z``.  The
paper checks its bound only after solving (``base_constraint = "post-check"``); then
the optimum is the one of the arm's weights, and the payload at which the check
fails depends on W₁, W₂, R although feasibility does not.  With
``base_constraint = "pmp"`` the bound ``C(x, U) = F_b(x, U) − F_b⁺(t) ≤ 0`` (and
``F_b⁻(t) − F_b ≤ 0``; the base speed, hence the bound, is a function of t) enters
the minimum principle as a mixed constraint.  The augmented Hamiltonian is

    𝓗 = H + μ₊ᵀ(U − U⁺(v)) + μ₋ᵀ(U⁻(v) − U) + ν₊(F_b − F_b⁺) + ν₋(F_b⁻ − F_b),

all multipliers ≥ 0 and complementary to their constraints.  The control minimises
H over the polytope Ω(x) of box and slab at each node (the closed form of
:func:`~maxload.indirect.base_qp.minimise_on_slab`, replacing Eq. 32's clip), with
stationarity (Eq. 31 extended)

    R U + Zᵀψ₂ + μ + Gᵀν = 0,    μ = μ₊ − μ₋,  ν = ν₊ − ν₋,

and the costate equations (Eq. 30) become ψ̇ = −∂𝓗/∂x:

    ψ̇₁ = −W₁ X₁ − (∂N/∂X₁ + ∂Z/∂X₁ U)ᵀψ₂ − (∂F_b/∂X₁)ᵀ ν,
    ψ̇₂ = −W₂ X₂ − ψ₁ − (∂N/∂X₂ + ∂Z/∂X₂ U)ᵀψ₂ − K₂ μ − (∂F_b/∂X₂)ᵀ ν,

the derivatives of F_b at fixed U (``∂F_b/∂x = ∂τ_b/∂x|_θ̈ + M_ba ∂θ̈/∂x``, from
Pinocchio's RNEA derivatives).  By the envelope theorem this is again the total
derivative of the minimised Hamiltonian, as for the torque bounds above: the
``−K₂ μ`` term is the active-bound term (``bound_sensitivity``, with μ now taken
from the extended stationarity), and ``−(∂F_b/∂x)ᵀν`` is present whenever the base
bound is a constraint.  Where the slab is inactive (ν = 0) the equations are Eq. 29–32
exactly, number for number.  The TPBVP keeps its 4m unknowns and its boundary
conditions; the Jacobian of :meth:`PMPProblem.jac` differences this right-hand side
as before.  Only one bounded base coordinate is supported (G a row: a track).

Scaling
-------
Only the ratios of W₁, W₂, R matter, so the problem is solved with the weights
divided by ``s = mean(diag R)``; the costates of the scaled problem are
``p = ψ / s`` (order of the torques rather than of R·u).  Results report ψ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from maxload._checks import diagonal_matrix_required
from maxload.dynamics import ReducedDynamics
from maxload.errors import InvalidValueError
from maxload.indirect.base_qp import minimise_on_slab
from maxload.indirect.jacobian import linearised_jacobian
from maxload.indirect.limits import LimitPenalty, task_penalty
from maxload.indirect.saturation import smooth_clip, smooth_clip_weights
from maxload.model.actuators import DCMotorBounds
from maxload.task import BASE_CONSTRAINTS

if TYPE_CHECKING:
    from maxload.task import Task

#: Relative step of the forward differences in :meth:`PMPProblem.jac` [1].
FD_STEP = 1e-7
#: :attr:`PMPProblem.jacobian_method`: :mod:`maxload.indirect.jacobian`'s corrected
#: columns, or the dynamics re-evaluated per column.
JACOBIAN_METHODS = ("linearised", "differences")
#: The :attr:`PMPProblem.jacobian_method` of a new problem.
JACOBIAN_METHOD = "linearised"
#: :func:`build_problem` re-times the base motion when t_f differs from its duration by
#: more than this [s].  Not :data:`maxload.trajectory.TIME_MATCH`: this is no test of two
#: final times being the same, it only skips a re-timing that would change nothing but
#: rounding (a few ulps), and the recorded searches depend on it bit for bit.
RETIME_THRESHOLD = 1e-15
#: A weight matrix is symmetric when it equals its transpose to this relative tolerance [1].
SYMMETRY_RTOL = 1e-12
#: A weight is positive semidefinite when its smallest eigenvalue is above −this × the
#: largest magnitude (at least 1) [1]: rounding of a singular matrix's zero eigenvalues.
SEMIDEFINITE_TOLERANCE = 1e-14


def _weight(name: str, w: Sequence[float] | np.ndarray | float, m: int, positive: bool):
    arr = np.asarray(w, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.ndim == 1:
        if arr.shape != (m,):
            raise InvalidValueError(name, w, f"{m} diagonal entries or an ({m}, {m}) matrix")
        arr = np.diag(arr)
    if arr.shape != (m, m) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(name, w, f"a finite ({m}, {m}) matrix")
    if not np.allclose(arr, arr.T, rtol=SYMMETRY_RTOL, atol=0):
        raise InvalidValueError(name, w, "a symmetric matrix")
    eig = np.linalg.eigvalsh(arr)
    if positive and eig.min() <= 0:
        raise InvalidValueError(name, w, "a positive definite matrix")
    if not positive and eig.min() < -SEMIDEFINITE_TOLERANCE * max(1.0, abs(eig).max()):
        raise InvalidValueError(name, w, "a positive semidefinite matrix")
    return arr


@dataclass
class ControlLaw:
    """The control of Eq. 32 at N nodes and what the Jacobians need of it."""

    u: np.ndarray  # (m, N) applied torque [N·m]
    u_free: np.ndarray  # (m, N) unconstrained −R⁻¹Zᵀψ₂ [N·m] (minus R⁻¹Gᵀν with the slab)
    upper: np.ndarray  # (m, N) U⁺(v)
    lower: np.ndarray  # (m, N) U⁻(v)
    saturated: np.ndarray  # (m, N) bool: on a bound
    #: (n_base, N) signed multiplier ν of the base-drive bound (scaled costate units), or None
    nu: np.ndarray | None = None
    #: (n_base, m, N) G = M_ba Z, the base force's gradient in u, or None
    G: np.ndarray | None = None
    #: (N,) bool: no torque in the box keeps the base force within its bound, or None
    base_infeasible: np.ndarray | None = None


@dataclass
class BaseRows:
    """The base force's affine map F_b = c + G u and its bounds at N nodes.

    Attributes
    ----------
    G : (n_base, m, N) [N/(N·m)]
    c : (n_base, N) [N]
    lower, upper : (n_base, N) [N]
        F_b⁻(v_b(t)), F_b⁺(v_b(t)).
    """

    G: np.ndarray
    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class PMPProblem:
    """The state–costate ODE y = [q, v, p₁, p₂] (4m) and its boundary conditions.

    :attr:`jacobian_method` (one of :data:`JACOBIAN_METHODS`) chooses how :meth:`jac`
    differences the right-hand side.

    Parameters
    ----------
    dynamics
        Reduced dynamics of the arm.
    bounds
        DC-motor bounds of the arm actuators (or None for unbounded controls).
    W1, W2, R
        Weights of Eq. 26, (m,) diagonals or (m, m) matrices.
    x0, xf : (2m,)
        Initial and final states [q, v] (Eq. 12–13) [rad, rad/s].
    final_time : float [s]
    bound_sensitivity
        Include the active-bound term in the costate equation (module doc).
    sharpness
        None for the exact clip of Eq. 32; a positive number for a smooth
        saturation (softplus of width ``1/sharpness`` in torque units) used
        for continuation.  With the base bound, the slab's multiplier is that of
        the exact minimiser and the smooth clip is applied to the shifted torque.
    limit_penalty
        A joint-limit penalty P(q, v) added to L (:mod:`maxload.indirect.limits`);
        its gradient enters the costate equations.  None: none.
    base_bounds
        The base drive's DC-motor bounds as a constraint of the minimum principle
        (module doc); None: the base drive is not part of the problem (it may be
        checked after solving).  Needs ``bounds`` and one base coordinate.
    """

    def __init__(
        self,
        dynamics: ReducedDynamics,
        bounds: DCMotorBounds | None,
        W1,
        W2,
        R,
        x0: np.ndarray,
        xf: np.ndarray,
        final_time: float,
        bound_sensitivity: bool = True,
        sharpness: float | None = None,
        limit_penalty: LimitPenalty | None = None,
        base_bounds: DCMotorBounds | None = None,
    ) -> None:
        m = dynamics.m
        self.dynamics = dynamics
        self.m = m
        if bounds is not None and bounds.n != m:
            raise InvalidValueError("actuators", bounds.n, f"{m} arm actuators")
        self.bounds = bounds
        self.W1 = _weight("W1", W1, m, positive=False)
        self.W2 = _weight("W2", W2, m, positive=False)
        self.R = _weight("R", R, m, positive=True)
        if bounds is not None:
            diagonal_matrix_required("R", self.R)  # Eq. 32 clips each torque on its own
        self.scale = float(np.mean(np.diag(self.R)))
        self._W1 = self.W1 / self.scale
        self._W2 = self.W2 / self.scale
        self._R = self.R / self.scale
        self._Rinv = np.linalg.inv(self._R)
        self.x0 = np.asarray(x0, dtype=float)
        self.xf = np.asarray(xf, dtype=float)
        for name, x in (("x0", self.x0), ("xf", self.xf)):
            if x.shape != (2 * m,) or not np.all(np.isfinite(x)):
                raise InvalidValueError(name, x.tolist(), f"{2 * m} finite numbers")
        if not (np.isfinite(final_time) and final_time > 0):
            raise InvalidValueError("final_time", final_time, "a time > 0 [s]")
        self.final_time = float(final_time)
        self.bound_sensitivity = bound_sensitivity
        self.sharpness = sharpness
        self.limit_penalty = limit_penalty
        if base_bounds is not None:
            robot = getattr(dynamics, "robot", None)
            n_base = 0 if robot is None else int(robot.n_base)
            if bounds is None:
                raise InvalidValueError("bounds", None, "arm torque bounds with a base-drive bound")
            if base_bounds.n != 1 or n_base != 1:
                raise InvalidValueError(
                    "base_bounds",
                    f"{base_bounds.n} bounded of {n_base} base coordinates",
                    "one bounded base coordinate (a track) for base_constraint = 'pmp'; "
                    "use 'post-check' for other bases",
                )
        self.base_bounds = base_bounds
        #: evaluation counters, shared with the copies made by :meth:`with_options`
        self.counters = {"rhs": 0, "jac": 0, "rhs_nodes": 0}
        # the last two right-hand-side evaluations (solve_bvp evaluates f at the nodes and
        # the midpoints, then asks for the Jacobian at the same two point sets)
        self._recent: list[tuple[np.ndarray, np.ndarray, tuple, np.ndarray]] = []
        # dynamics objects of other kinds (the closed-form benchmark model) may not take it
        self._reuse_mass = isinstance(dynamics, ReducedDynamics)
        #: how :meth:`jac` differences the right-hand side (:data:`JACOBIAN_METHODS`)
        self.jacobian_method = JACOBIAN_METHOD

    @property
    def payload(self) -> float:
        """Payload of the dynamics [kg]."""
        return float(getattr(self.dynamics, "payload", 0.0))

    @property
    def n_rhs(self) -> int:
        """Right-hand-side evaluations so far."""
        return self.counters["rhs"]

    @property
    def n_jac(self) -> int:
        """Jacobian evaluations so far."""
        return self.counters["jac"]

    # ------------------------------------------------------------ control law
    @property
    def base_constrained(self) -> bool:
        """The base drive's bound is a constraint of the minimum principle."""
        return self.base_bounds is not None

    def base_rows(self, t: np.ndarray, Z: np.ndarray, tau0: np.ndarray, base) -> BaseRows:
        """F_b = c + G u and its bounds at N nodes from ``base = (M_ba, τ0_base)``.

        Parameters
        ----------
        t : (N,) [s]
        Z : (N, m, m)
        tau0 : (m, N) [N·m]
        base : ((N, n_base, m), (n_base, N))
            What :meth:`ReducedDynamics.evaluate` gives with ``base_rows=True``.
        """
        M_ba, tau0_b = base
        G = np.matmul(M_ba, Z)  # (N, n_base, m)
        c = tau0_b - np.einsum("kbi,ik->bk", G, tau0)
        vr = self.dynamics.base_states(np.atleast_1d(t))[1]
        return BaseRows(
            np.moveaxis(G, 0, -1), c, self.base_bounds.lower(vr), self.base_bounds.upper(vr)
        )

    def control(
        self, Z: np.ndarray, p2: np.ndarray, v: np.ndarray, base: BaseRows | None = None
    ) -> ControlLaw:
        """Eq. 32 at N nodes: Z (N, m, m), p₂ (m, N) scaled costate, v (m, N).

        With the base bound a constraint (:attr:`base_constrained`), ``base``
        (:meth:`base_rows`) is required and the control is the minimiser of H over
        the torque box and the base-drive slab (module doc).
        """
        ZT_p2 = np.einsum("kji,jk->ik", Z, p2)  # Zᵀ p₂, (m, N)
        u_free = -self._Rinv @ ZT_p2
        if self.bounds is None:
            inf = np.full_like(u_free, np.inf)
            return ControlLaw(u_free, u_free, inf, -inf, np.zeros(u_free.shape, bool))
        up = self.bounds.upper(v)
        lo = self.bounds.lower(v)
        nu = G = infeasible = None
        if self.base_bounds is not None:
            if base is None:
                raise InvalidValueError(
                    "base", None, "the base force's rows (PMPProblem.base_rows) with the base bound"
                )
            sol = minimise_on_slab(
                u_free, lo, up, np.diag(self._R), base.G[0], base.c[0], base.lower[0], base.upper[0]
            )
            u_free, nu, G, infeasible = sol.shifted, sol.nu[None], base.G, sol.infeasible
        if self.sharpness is None:
            u = np.clip(u_free, lo, up)
        else:
            u = smooth_clip(u_free, lo, up, self.sharpness)
        sat = (u_free > up) | (u_free < lo)
        return ControlLaw(u, u_free, up, lo, sat, nu, G, infeasible)

    def control_callback(self, t: np.ndarray, p2: np.ndarray, out: list[ControlLaw]):
        """The ``control`` argument of :meth:`ReducedDynamics.evaluate` for this law.

        It evaluates :meth:`control` (with the base rows when the base bound is a
        constraint) and appends the law to ``out``.
        """

        def control(Z, tau0, v_nr, base=None):
            rows = None if base is None else self.base_rows(t, Z, tau0, base)
            out.append(self.control(Z, p2, v_nr, rows))
            return out[-1].u

        return control

    # ------------------------------------------------------------------- ODE
    def _split(self, y: np.ndarray):
        m = self.m
        return y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]

    def _evaluate(self, t: np.ndarray, y: np.ndarray, reuse=None, reuse_mass=None):
        q, v, p1, p2 = self._split(y)
        law: list[ControlLaw] = []
        kw = {} if reuse_mass is None else {"reuse_mass": reuse_mass}
        if self.base_bounds is not None:
            kw["base_rows"] = True
        ev = self.dynamics.evaluate(
            t,
            q,
            v,
            None,
            derivatives=True,
            control=self.control_callback(t, p2, law),
            reuse=reuse,
            **kw,
        )
        return q, v, p1, p2, ev, law[0]

    def _rhs_from(self, q, v, p1, p2, ev, law) -> np.ndarray:
        cq = np.einsum("kji,jk->ik", ev.da_dq, p2)  # (∂a/∂q)ᵀ p₂
        cv = np.einsum("kji,jk->ik", ev.da_dv, p2)
        lam = np.einsum("kji,jk->ik", ev.Z, p2)  # Zᵀ p₂
        return self._rhs_contracted(q, v, p1, p2, ev.a, lam, cq, cv, law, ev)

    def _rhs_contracted(self, q, v, p1, p2, a, lam, cq, cv, law, ev=None) -> np.ndarray:
        """dy/dt from the dynamics' products with the costate (Eq. 30 with the module's terms).

        ``cq``, ``cv`` (m, N): (∂a/∂q)ᵀ p₂ and (∂a/∂v)ᵀ p₂; ``lam`` (m, N): Zᵀ p₂;
        ``ev`` (the evaluation) is needed only with the base slab's multiplier.
        """
        dp1 = -(self._W1 @ q) - cq
        dp2 = -(self._W2 @ v) - p1 - cv
        if self.bounds is not None and self.bound_sensitivity:
            # total derivative of H*: −(∂u*/∂v)ᵀ ∂H/∂u with ∂u*/∂v = −K₂ on active bounds;
            # with the base slab, ∂H/∂u + Gᵀν = −μ (the box multipliers, module doc)
            g = self._R @ law.u + lam
            if law.nu is not None:
                g = g + np.einsum("bin,bn->in", law.G, law.nu)
            dudv = self._dudv(law)
            dp2 = dp2 - dudv * g
        if self.limit_penalty is not None:  # −∂P/∂x of the joint-limit penalty in L
            gq, gv = self.limit_penalty.gradient(q, v)
            dp1 = dp1 - gq / self.scale
            dp2 = dp2 - gv / self.scale
        if law.nu is not None:
            # −(∂F_b/∂x)ᵀ ν: the mixed constraint's term (exactly zero where ν = 0)
            dp1 = dp1 - np.einsum("kbi,bk->ik", ev.dfb_dq, law.nu)
            dp2 = dp2 - np.einsum("kbi,bk->ik", ev.dfb_dv, law.nu)
        return np.concatenate([v, a, dp1, dp2])

    def _dudv(self, law: ControlLaw) -> np.ndarray:
        """Diagonal ∂u*_i/∂v_i (m, N) of the applied control through the bounds."""
        k2 = self.bounds.k2[:, None]
        if self.sharpness is None:
            return np.where(law.saturated, -k2, 0.0)
        # smooth clip: du/dv = −K₂ (∂u/∂lo + ∂u/∂up)
        w_lo, w_up = smooth_clip_weights(law.u_free, law.lower, law.upper, self.sharpness)
        return -k2 * (w_lo + w_up)

    def rhs(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """dy/dt at N nodes: t (N,), y (4m, N) → (4m, N).

        A call at exactly the (t, y) of one of the last two is answered from
        them (solve_bvp evaluates its initial guess twice: a shape check, then
        the first Newton residual); the counters count evaluations.
        """
        t = np.atleast_1d(t)
        recalled = self._recall(t, y)
        if recalled is not None:
            return recalled[1].copy()
        self.counters["rhs"] += 1
        self.counters["rhs_nodes"] += np.size(t)
        base = self._evaluate(t, y)
        f = self._rhs_from(*base)
        self._recent = [*self._recent[-1:], (t.copy(), np.array(y, dtype=float), base, f)]
        return f

    def forget(self) -> None:
        """Drop the remembered evaluations (benchmarks time evaluations, not recalls)."""
        self._recent = []

    def _recall(self, t: np.ndarray, y: np.ndarray):
        """The evaluation and right-hand side at exactly (t, y) if one of the last two."""
        for tt, yy, base, f in self._recent:
            if tt.shape == t.shape and yy.shape == y.shape and np.array_equal(tt, t):
                if np.array_equal(yy, y):
                    return base, f
        return None

    def jac(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """∂(dy/dt)/∂y at N nodes, (4m, 4m, N).

        The right-hand side is built from the analytic first derivatives of
        the dynamics (RNEA derivatives); its Jacobian needs their derivatives
        in turn.  Columns of q, v and p₂ are forward differences of the
        analytic right-hand side, vectorised over the nodes (p₂ enters the first
        derivatives through the control, hence through the acceleration at which
        ∂τ/∂q is taken); the p₁ columns are exact (dy/dt is linear in p₁:
        ∂ṗ₂/∂p₁ = −I).  :attr:`jacobian_method` ``"linearised"`` (the default, on
        Pinocchio dynamics without the base slab): :mod:`maxload.indirect.jacobian`;
        ``"differences"`` (and any other problem): the dynamics re-evaluated per column.
        """
        self.counters["jac"] += 1
        t = np.atleast_1d(t)
        m = self.m
        n = 4 * m
        N = t.size
        recalled = self._recall(t, y)
        base = self._evaluate(t, y) if recalled is None else recalled[0]
        if self.jacobian_method == "linearised" and self._reuse_mass and self.base_bounds is None:
            # its own f0, through the same products as its columns
            return linearised_jacobian(
                self.dynamics, self.control, self._rhs_contracted, t, base, FD_STEP
            )
        f0 = self._rhs_from(*base) if recalled is None else recalled[1]
        J = np.zeros((n, n, N))
        for j in (*range(2 * m), *range(3 * m, 4 * m)):
            h = FD_STEP * np.maximum(1.0, np.abs(y[j]))
            yp = y.copy()
            yp[j] += h
            # a costate column leaves (q, v) and hence M and τ₀ unchanged; a velocity
            # column leaves q and hence M unchanged
            fp = self._rhs_from(
                *self._evaluate(
                    t,
                    yp,
                    reuse=base[4] if j >= 3 * m else None,
                    reuse_mass=base[4] if m <= j < 2 * m and self._reuse_mass else None,
                )
            )
            J[:, j, :] = (fp - f0) / h
        J[3 * m :, 2 * m : 3 * m, :] = -np.eye(m)[:, :, None]
        return J

    # ------------------------------------------------------------------- BCs
    def bc(self, ya: np.ndarray, yb: np.ndarray) -> np.ndarray:
        """Boundary residuals (Eq. 12–13): x(0) − x₀ and x(t_f) − x_f, (4m,)."""
        m2 = 2 * self.m
        return np.concatenate([ya[:m2] - self.x0, yb[:m2] - self.xf])

    def bc_jac(self, ya: np.ndarray, yb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Constant Jacobians of :meth:`bc` with respect to y(0) and y(t_f)."""
        n = 4 * self.m
        m2 = 2 * self.m
        dA = np.zeros((n, n))
        dB = np.zeros((n, n))
        dA[:m2, :m2] = np.eye(m2)
        dB[m2:, :m2] = np.eye(m2)
        return dA, dB

    def with_options(self, **changes) -> PMPProblem:
        """A copy with some constructor arguments changed (R, sharpness, ...)."""
        args = dict(
            dynamics=self.dynamics,
            bounds=self.bounds,
            W1=self.W1,
            W2=self.W2,
            R=self.R,
            x0=self.x0,
            xf=self.xf,
            final_time=self.final_time,
            bound_sensitivity=self.bound_sensitivity,
            sharpness=self.sharpness,
            limit_penalty=self.limit_penalty,
            base_bounds=self.base_bounds,
        )
        args.update(changes)
        other = PMPProblem(**args)
        other.counters = self.counters
        other.jacobian_method = self.jacobian_method
        return other


def build_problem(
    task: Task,
    payload: float,
    final_time: float | None = None,
    *,
    bounds: bool = True,
    **options,
) -> PMPProblem:
    """The PMP problem of a task at a payload (Eq. 25–32).

    Nothing is changed on the task or its robot: the dynamics carry their own
    copy of the robot at ``payload``, so problems at different payloads can be
    built and evaluated side by side.

    Parameters
    ----------
    task
        The task (robot, base motion, boundary states, actuators, weights).
    payload
        Point mass at the payload frame [kg].
    final_time
        Another t_f [s] (the base motion is re-timed); None: the task's.
    bounds
        Apply the arm's DC-motor bounds (False: the unconstrained problem).
    **options
        ``bound_sensitivity`` and ``base_constraint`` (defaults: the task's
        ``[solver]`` settings; one of :data:`BASE_CONSTRAINTS`, ``"pmp"`` makes
        the base drive's bound a constraint of the problem when the task gives
        one), ``sharpness`` and ``limit_penalty`` (default: the task's ``[limits]``,
        :func:`~maxload.indirect.limits.task_penalty`) of :class:`PMPProblem`.
    """
    motion = task.base_motion
    tf = task.final_time if final_time is None else float(final_time)
    if abs(tf - motion.duration) > RETIME_THRESHOLD:
        motion = motion.with_duration(tf)
    if task.dynamics is None:
        dynamics = ReducedDynamics(task.robot, motion, payload=payload)
    else:
        dynamics = task.dynamics(task.robot, motion, float(payload))
    rule = options.pop("base_constraint", task.solver.base_constraint)
    if rule not in BASE_CONSTRAINTS:
        raise InvalidValueError("base_constraint", rule, f"one of {list(BASE_CONSTRAINTS)}")
    base_bounds = task.base_actuators if bounds and rule == "pmp" else None
    return PMPProblem(
        dynamics,
        task.actuators if bounds else None,
        task.W1,
        task.W2,
        task.R,
        task.x0,
        task.xf,
        tf,
        bound_sensitivity=options.pop("bound_sensitivity", task.solver.bound_sensitivity),
        limit_penalty=options.pop("limit_penalty", task_penalty(task)),
        base_bounds=base_bounds,
        **options,
    )
