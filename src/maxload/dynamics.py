"""Reduced dynamics of the arm given the prescribed base motion (Eq. 7–10, 41–44).

With the base coordinates ``q_r(t)`` known, the arm rows of Eq. 7 read

    u = M_nr,nr(q) q̈_nr + M_nr,r(q) q̈_r + h_nr(q, q̇)                    (Eq. 8)

so with the state x = [q_nr, v_nr] (Eq. 9)

    ẋ = f(t, x, u) = [v_nr;  M_nr,nr⁻¹ (u − M_nr,r a_r − h_nr)]            (Eq. 10)

``N(x) = −M_nr,nr⁻¹ (M_nr,r a_r + h_nr)`` and ``Z(x) = M_nr,nr⁻¹``.  Every
quantity comes from Pinocchio: ``τ₀ = RNEA(q, v, [a_r, 0])`` gives the arm rows
``M_nr,r a_r + h_nr``, CRBA gives ``M``, and the derivatives follow from
``computeRNEADerivatives`` by implicit differentiation of ``RNEA_nr(q, v, a) = u``:

    ∂a_nr/∂x = −M_nr,nr⁻¹ ∂τ_nr/∂x   (arm columns),    ∂a_nr/∂u = M_nr,nr⁻¹.

The base rows of RNEA along the motion are the force/torque the base drive
must supply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from maxload.base_motion import BaseMotion, NoBaseMotion
from maxload.errors import InvalidValueError
from maxload.model.robot import Robot


def _index_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as a slice when it is a contiguous ascending range (basic indexing is cheaper)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size == 0:
        return slice(0, 0)
    if np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = A⁻¹ b for a small square A by LAPACK ``dgesv``, the routine behind ``np.linalg.solve``.

    The same numbers (with the bundled OpenBLAS builds) at a sixth of the cost: for the few
    arm joints the cost of ``np.linalg.solve`` is call overhead.

    Raises
    ------
    numpy.linalg.LinAlgError
        A is singular.
    """
    _, _, x, info = dgesv(A, b)
    if info != 0:
        raise np.linalg.LinAlgError("Singular matrix")
    return x


def gravity_free(model: pin.Model) -> tuple[pin.Model, pin.Data]:
    """A copy of ``model`` without gravity, and its data (for :func:`mass_derivative`)."""
    free = pin.Model(model)
    free.gravity = pin.Motion.Zero()
    return free, free.createData()


def mass_derivative(free: tuple[pin.Model, pin.Data], Q: np.ndarray, W: np.ndarray) -> np.ndarray:
    """∂(M(q) w)/∂q at N configurations, (N, nv, nv): B[k, i, l] = ∂(M w)_i/∂q_l.

    RNEA's ∂τ/∂q at zero velocity with accelerations w, on the gravity-free copy
    ``free`` (:func:`gravity_free`): one ``computeRNEADerivatives`` per configuration.
    Q (N, nq) [rad, m], W (N, nv) [any unit].
    """
    model, data = free
    zero = np.zeros(W.shape[1])
    out = np.empty((Q.shape[0], W.shape[1], W.shape[1]))
    derivatives = pin.computeRNEADerivatives
    for k in range(Q.shape[0]):
        out[k] = derivatives(model, data, Q[k], zero, W[k])[0]
    return out


def mass_along(
    model: pin.Model, data: pin.Data, Q: np.ndarray, W: np.ndarray, step: float
) -> np.ndarray:
    """M's derivative along w, Σᵢ wᵢ ∂M/∂qᵢ, at N configurations, (N, nv, nv), symmetric.

    Central CRBA differences along w/‖w‖∞ with step ``step · max(1, ‖q‖∞)`` [rad or m]
    (truncation O(step²)); the joints are 1-DoF, so q and v share their indices.  With
    B = :func:`mass_derivative`, the Christoffel symbols Γᵣⱼₖ = ½(∂Mᵣⱼ/∂qₖ + ∂Mᵣₖ/∂qⱼ −
    ∂Mⱼₖ/∂qᵣ) of τ's velocity terms C(q, v) v = Σ Γᵣⱼₖ vⱼ vₖ give the Hessian in v of
    wᵀτ exactly: ``∂²(wᵀτ)/∂v² = B + Bᵀ − mass_along``.
    """
    size = np.maximum(np.max(np.abs(W), axis=1), np.finfo(float).tiny)
    eps = step * np.maximum(1.0, np.max(np.abs(Q), axis=1))
    D = (eps / size)[:, None] * W
    out = np.empty((Q.shape[0], W.shape[1], W.shape[1]))
    crba = pin.crba
    for k in range(Q.shape[0]):
        out[k] = crba(model, data, Q[k] + D[k])
        out[k] -= crba(model, data, Q[k] - D[k])
    upper = np.triu(out)  # the triangle CRBA always fills
    return (upper + np.triu(out, 1).transpose(0, 2, 1)) * (0.5 * size / eps)[:, None, None]


@dataclass
class DynamicsEvaluation:
    """Reduced dynamics at N nodes (node index last for vectors, first for matrices).

    Attributes
    ----------
    a : (m, N) [rad/s²]
        Arm accelerations.
    Z : (N, m, m) [1/(kg·m²)]
        M_nr,nr⁻¹.
    tau0 : (m, N) [N·m]
        M_nr,r a_r + h_nr, the torque the arm needs for zero arm acceleration.
    da_dq, da_dv : (N, m, m) or None
        ∂a_nr/∂q_nr and ∂a_nr/∂v_nr at fixed u.
    base_force : (n_base, N) or None [N or N·m]
        Base rows of RNEA at the actual accelerations.
    M_ba : (N, n_base, m) or None [kg·m² or kg·m]
        ``base_rows``: the base–arm block of M, so that the base force is
        ``τ0_base + M_ba a`` (affine in u through a = Z (u − τ₀)).
    tau0_base : (n_base, N) or None [N or N·m]
        ``base_rows``: base rows of RNEA at zero arm acceleration.
    dfb_dq, dfb_dv : (N, n_base, m) or None
        ``base_rows`` with ``derivatives``: ∂F_b/∂q_nr and ∂F_b/∂v_nr at fixed u.
    M : (N, m, m) or None [kg·m²]
        M_nr,nr (symmetric), when it was computed or reused.
    dtau_dq, dtau_dv : (N, m, m) or None
        ``derivatives``: the arm block of ∂τ/∂q and ∂τ/∂v of RNEA at the actual
        accelerations [N·m/rad, N·m·s/rad] (∂a/∂x = −Z ∂τ/∂x).
    """

    a: np.ndarray
    Z: np.ndarray
    tau0: np.ndarray
    da_dq: np.ndarray | None = None
    da_dv: np.ndarray | None = None
    base_force: np.ndarray | None = None
    M_ba: np.ndarray | None = None
    tau0_base: np.ndarray | None = None
    dfb_dq: np.ndarray | None = None
    dfb_dv: np.ndarray | None = None
    M: np.ndarray | None = None
    dtau_dq: np.ndarray | None = None
    dtau_dv: np.ndarray | None = None


class ReducedDynamics:
    """Arm dynamics f(t, x, u) along a prescribed base motion.

    Parameters
    ----------
    robot
        The robot.
    base_motion
        Prescribed base motion; must have ``robot.n_base`` coordinates.
    payload
        Point mass at the payload frame [kg]; None: the one ``robot`` carries.
        The dynamics use their own copy of the robot at that payload
        (:meth:`Robot.at_payload`); ``robot`` itself is never changed.

    Attributes
    ----------
    robot : Robot
        The robot at :attr:`payload` (owned by this object).
    payload : float [kg]
    """

    def __init__(
        self, robot: Robot, base_motion: BaseMotion | None = None, payload: float | None = None
    ) -> None:
        if payload is not None:
            robot = robot.at_payload(payload)
        if base_motion is None:
            base_motion = NoBaseMotion()
        if base_motion.n != robot.n_base:
            raise InvalidValueError(
                "base_motion", type(base_motion).__name__, f"{robot.n_base} base coordinates"
            )
        self.robot = robot
        self.payload = robot.payload
        self.base_motion = base_motion
        self.m = robot.n_arm
        self._arm_q = robot.arm_q
        self._arm_v = robot.arm_v
        self._base_q = robot.base_q
        self._base_v = robot.base_v
        self._ix = np.ix_(robot.arm_v, robot.arm_v)
        self._triu = np.triu_indices(self.m, 1)
        arm = robot.arm_v
        contiguous = arm.size and np.array_equal(arm, np.arange(arm[0], arm[0] + arm.size))
        self._arm_sel = slice(int(arm[0]), int(arm[0]) + arm.size) if contiguous else arm
        # buffers and index slices of the single-point f (forward simulations call it per step)
        self._q1 = np.zeros(robot.nq)
        self._v1 = np.zeros(robot.nv)
        self._a1 = np.zeros(robot.nv)
        self._sel1 = tuple(
            _index_slice(i) for i in (robot.base_q, robot.arm_q, robot.base_v, robot.arm_v)
        )
        arm1 = self._sel1[3]
        self._block1 = (arm1, arm1) if isinstance(arm1, slice) else self._ix
        self._free: tuple[pin.Model, pin.Data] | None = None  # gravity-free copy
        self._cache_t: np.ndarray | None = None
        self._cache_base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def base_states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_r, v_r, a_r at the times t, each (n_base, N); cached for repeated meshes."""
        t = np.asarray(t, dtype=float)
        if (
            self._cache_t is not None
            and self._cache_t.shape == t.shape
            and np.array_equal(self._cache_t, t)
        ):
            return self._cache_base  # type: ignore[return-value]
        out = self.base_motion(t)
        self._cache_t = t.copy()
        self._cache_base = out
        return out

    def evaluate(
        self,
        t: np.ndarray,
        q_nr: np.ndarray,
        v_nr: np.ndarray,
        u: np.ndarray | None,
        derivatives: bool = True,
        base_force: bool = False,
        control: object | None = None,
        reuse: DynamicsEvaluation | None = None,
        reuse_mass: DynamicsEvaluation | None = None,
        base_rows: bool = False,
    ) -> DynamicsEvaluation:
        """Evaluate the reduced dynamics at N nodes.

        Parameters
        ----------
        t : (N,) [s]
        q_nr, v_nr : (m, N) [rad, rad/s]
        u : (m, N) [N·m] or None
            Arm torques.  When None, ``control(Z, tau0, v_nr)`` is called
            with the node-stacked Z and τ₀ and must return u (m, N): this lets
            the PMP control law (which depends on Z) be evaluated before the
            accelerations without a second pass over the nodes.
        derivatives
            Also compute ∂a/∂q and ∂a/∂v (one ``computeRNEADerivatives`` per node).
        base_force
            Also return the base rows of RNEA at the actual accelerations.
        reuse
            An evaluation at the same (t, q_nr, v_nr): its Z and τ₀ are reused
            (only the torques differ), saving the CRBA and RNEA passes.
        reuse_mass
            An evaluation at the same (t, q_nr) (v_nr may differ): its Z is
            reused (M depends on q only), saving the CRBA pass.
        base_rows
            Also return the affine map of the base force in u (``M_ba``,
            ``tau0_base``), and with ``derivatives`` its derivatives at fixed u;
            ``control`` is then called as ``control(Z, tau0, v_nr, base=(M_ba, tau0_base))``.
        """
        robot = self.robot
        model, data = robot.model, robot.data
        t = np.atleast_1d(np.asarray(t, dtype=float))
        N = t.size
        # full configurations, velocities and accelerations (arm's zero), one row per node
        Q, V, A = self._stacks(t, q_nr, v_nr, None)
        arm = self._arm_sel
        nv = robot.nv
        rnea, crba = pin.rnea, pin.crba
        # Pinocchio's outputs are copied whole into node stacks and the arm blocks are
        # cut out afterwards in one vectorised operation: per-node fancy indexing would
        # cost several times the Pinocchio calls themselves.
        base_v = self._base_v
        base_rows = base_rows and base_v.size > 0
        M_ba = tau0_base = Mnn = None
        if reuse is not None:
            Z, tau0, Mnn = reuse.Z, reuse.tau0, reuse.M
            M_ba, tau0_base = reuse.M_ba, reuse.tau0_base
        elif reuse_mass is not None:
            Z, M_ba, Mnn = reuse_mass.Z, reuse_mass.M_ba, reuse_mass.M
            T = np.empty((N, nv))
            for k in range(N):
                T[k] = rnea(model, data, Q[k], V[k], A[k])
            tau0 = T[:, arm].T
            if base_rows:
                tau0_base = T[:, base_v].T.copy()
        else:
            T = np.empty((N, nv))
            Mf = np.empty((N, nv, nv))
            for k in range(N):
                T[k] = rnea(model, data, Q[k], V[k], A[k])
                Mf[k] = crba(model, data, Q[k])
            tau0 = T[:, arm].T
            if base_rows:
                tau0_base = T[:, base_v].T.copy()
                # CRBA fills the upper triangle: the base–arm block from whichever holds it
                Mu = np.triu(Mf)
                M_ba = (Mu + np.swapaxes(np.triu(Mf, 1), 1, 2))[:, base_v][:, :, self._arm_v]
            Mnn = Mf[:, arm][:, :, arm]
            iu = self._triu
            Mnn[:, iu[1], iu[0]] = Mnn[:, iu[0], iu[1]]  # CRBA fills the upper triangle
            Z = np.linalg.inv(Mnn)
        if base_rows and (M_ba is None or tau0_base is None):
            raise InvalidValueError("reuse", None, "an evaluation made with base_rows=True")
        if u is None:
            if control is None:
                raise InvalidValueError("u", None, "torques or a control law")
            if base_rows:
                u = control(Z, tau0, v_nr, base=(M_ba, tau0_base))
            else:
                u = control(Z, tau0, v_nr)
        a = np.einsum("kij,jk->ik", Z, u - tau0)
        out = DynamicsEvaluation(a=a, Z=Z, tau0=tau0, M_ba=M_ba, tau0_base=tau0_base, M=Mnn)
        if derivatives or base_force:
            A[:, self._arm_v] = a.T
            if derivatives:
                Dq = np.empty((N, nv, nv))
                Dv = np.empty((N, nv, nv))
                derivs = pin.computeRNEADerivatives
                if base_force:
                    T = np.empty((N, nv))
                    for k in range(N):
                        Dq[k], Dv[k], _ = derivs(model, data, Q[k], V[k], A[k])
                        T[k] = data.tau
                else:
                    for k in range(N):
                        Dq[k], Dv[k], _ = derivs(model, data, Q[k], V[k], A[k])
                out.dtau_dq = Dq[:, arm][:, :, arm]
                out.dtau_dv = Dv[:, arm][:, :, arm]
                out.da_dq = -np.matmul(Z, out.dtau_dq)
                out.da_dv = -np.matmul(Z, out.dtau_dv)
                if base_rows:
                    # F_b = RNEA_b(q, v, [a_r, a(x, u)]): ∂F_b/∂x = ∂τ_b/∂x|_a + M_ba ∂a/∂x
                    out.dfb_dq = Dq[:, base_v][:, :, arm] + np.matmul(M_ba, out.da_dq)
                    out.dfb_dv = Dv[:, base_v][:, :, arm] + np.matmul(M_ba, out.da_dv)
            elif base_force:
                T = np.empty((N, nv))
                for k in range(N):
                    T[k] = rnea(model, data, Q[k], V[k], A[k])
            if base_force:
                out.base_force = T[:, base_v].T.copy()
        return out

    def _stacks(
        self, t: np.ndarray, q_nr: np.ndarray, v_nr: np.ndarray, a_nr: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, nq), (N, nv), (N, nv) node stacks: the base's prescribed motion and the arm's
        (``a_nr`` None: zero arm accelerations)."""
        robot = self.robot
        t = np.atleast_1d(np.asarray(t, dtype=float))
        qr, vr, ar = self.base_states(t)
        Q = np.empty((t.size, robot.nq))
        V = np.empty((t.size, robot.nv))
        A = np.zeros((t.size, robot.nv))
        Q[:, self._base_q] = qr.T
        Q[:, self._arm_q] = np.asarray(q_nr).T
        V[:, self._base_v] = vr.T
        V[:, self._arm_v] = np.asarray(v_nr).T
        A[:, self._base_v] = ar.T
        if a_nr is not None:
            A[:, self._arm_v] = np.asarray(a_nr).T
        return Q, V, A

    def rnea_derivatives(
        self, t: np.ndarray, q_nr: np.ndarray, v_nr: np.ndarray, a_nr: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One ``computeRNEADerivatives`` per node at given arm accelerations.

        Parameters
        ----------
        t : (N,) [s]
        q_nr, v_nr, a_nr : (m, N) [rad, rad/s, rad/s²]
            The base follows its prescribed motion (q_r, v_r, a_r at t).

        Returns
        -------
        dtau_dq, dtau_dv : (N, m, m) [N·m/rad, N·m·s/rad]
            The arm blocks of ∂τ/∂q and ∂τ/∂v.
        tau : (m, N) [N·m]
            The arm rows of RNEA(q, v, a), so that τ₀ = tau − M a.
        M : (N, m, m) [kg·m²]
            M_nr,nr (the derivatives' ∂τ/∂a, symmetric).
        """
        model, data = self.robot.model, self.robot.data
        Q, V, A = self._stacks(t, q_nr, v_nr, a_nr)
        N, nv = Q.shape[0], self.robot.nv
        full = np.empty((N, 3, nv, nv))
        T = np.empty((N, nv))
        derivs = pin.computeRNEADerivatives
        for k in range(N):
            full[k, 0], full[k, 1], full[k, 2] = derivs(model, data, Q[k], V[k], A[k])
            T[k] = data.tau
        arm = self._arm_sel
        blocks = full[:, :, arm][:, :, :, arm]
        M = blocks[:, 2]
        iu = self._triu
        M[:, iu[1], iu[0]] = M[:, iu[0], iu[1]]  # the upper triangle is the one always filled
        return blocks[:, 0], blocks[:, 1], T[:, arm].T, M

    def mass_derivative(self, t: np.ndarray, q_nr: np.ndarray, w: np.ndarray) -> np.ndarray:
        """B = ∂(M_nr,nr(q) w)/∂q_nr at N nodes for arm vectors w (m, N), (N, m, m).

        B[k, i, l] = ∂(M w)_i/∂q_l (:func:`mass_derivative`).  M being symmetric, for
        any λ ``λᵀ ∂(M δa)/∂q = δaᵀ B(λ)``: the change of λᵀ ∂τ/∂q when the
        accelerations change by δa (∂τ/∂q is affine in a), without a derivative pass per δa.
        """
        if self._free is None:
            self._free = gravity_free(self.robot.model)
        Q, W = self._weights(t, q_nr, w)
        arm = self._arm_sel
        return mass_derivative(self._free, Q, W)[:, arm][:, :, arm]

    def mass_along(self, t: np.ndarray, q_nr: np.ndarray, w: np.ndarray, step: float) -> np.ndarray:
        """Σᵢ wᵢ ∂M_nr,nr/∂qᵢ at N nodes for arm vectors w (m, N), (N, m, m) [kg·m²/rad]
        (:func:`mass_along`, relative step ``step``)."""
        Q, W = self._weights(t, q_nr, w)
        arm = self._arm_sel
        return mass_along(self.robot.model, self.robot.data, Q, W, step)[:, arm][:, :, arm]

    def _weights(
        self, t: np.ndarray, q_nr: np.ndarray, w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Full configurations (N, nq) and arm weights w put in full velocity rows (N, nv)."""
        Q = self._stacks(t, q_nr, w, w)[0]
        W = np.zeros((Q.shape[0], self.robot.nv))
        W[:, self._arm_v] = np.asarray(w).T
        return Q, W

    def f(
        self,
        t: float,
        x: np.ndarray,
        u: np.ndarray,
        base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """ẋ = f(t, x, u) at one time.

        Parameters
        ----------
        t : float [s]
        x : (2m,) [rad, rad/s]
            [q_nr, v_nr].
        u : (m,) [N·m]
        base : (q_r, v_r, a_r), each (n_base,), optional
            ``base_motion(t)`` when the caller has evaluated it already.

        Returns
        -------
        (2m,) [rad/s, rad/s²]
        """
        m = self.m
        model, data = self.robot.model, self.robot.data
        x = np.asarray(x, dtype=float)
        qr, vr, ar = self.base_motion(t) if base is None else base
        q, v, a = self._q1, self._v1, self._a1
        base_q, arm_q, base_v, arm_v = self._sel1
        q[base_q] = qr
        q[arm_q] = x[:m]
        v[base_v] = vr
        v[arm_v] = x[m:]
        a[base_v] = ar
        tau0 = pin.rnea(model, data, q, v, a)[arm_v]
        # pin.crba returns M whole: its Python binding copies the upper triangle CRBA fills
        # into the lower one (no symmetrisation needed here, unlike on data.M)
        Mnn = pin.crba(model, data, q)[self._block1]
        out = np.empty(2 * m)
        out[:m] = x[m:]
        out[m:] = _solve(Mnn, np.asarray(u, dtype=float) - tau0)
        return out

    def jacobians(self, t: float, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∂f/∂x (2m, 2m) and ∂f/∂u (2m, m) at one time."""
        m = self.m
        x = np.asarray(x, dtype=float)
        ev = self.evaluate(np.array([t]), x[:m, None], x[m:, None], np.asarray(u, float)[:, None])
        fx = np.zeros((2 * m, 2 * m))
        fx[:m, m:] = np.eye(m)
        fx[m:, :m] = ev.da_dq[0]
        fx[m:, m:] = ev.da_dv[0]
        fu = np.zeros((2 * m, m))
        fu[m:] = ev.Z[0]
        return fx, fu

    def base_force(self, t: np.ndarray, q_nr: np.ndarray, v_nr: np.ndarray, u: np.ndarray):
        """Base drive force/torque along a motion, (n_base, N) [N or N·m]."""
        return self.evaluate(t, q_nr, v_nr, u, derivatives=False, base_force=True).base_force
