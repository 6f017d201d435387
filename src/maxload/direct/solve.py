"""The direct method's solver: CasADi glue, :class:`DirectResult` and :func:`max_payload_direct`.

:class:`~maxload.direct.transcription.DirectTranscription` states the NLP (see
that module for the problem and its discretisation); this module hands it to IPOPT.

Solver
------
IPOPT (interior point, sparse MUMPS factorisation, exact or quasi-Newton
Hessian) through CasADi, whose PyPI wheels bundle IPOPT: no compiler and no
system library needed.  The pip wheels of Pinocchio do not ship
``pinocchio.casadi``, so the NLP is given to ``casadi.nlpsol`` as numpy
callbacks (``casadi.Callback``) with its own constraint Jacobian (``jac_g``,
analytic, from ``computeRNEADerivatives``) and Hessian of the Lagrangian
(``hess_lag``).  Pinocchio's Python bindings do not expose second-order RNEA
derivatives, so the Hessian is the forward difference of the analytic first
derivatives contracted with the multipliers (``hessian="finite-difference"``,
the default: block diagonal per collocation point, 2m extra
``computeRNEADerivatives`` calls per point); ``hessian="limited-memory"``
uses IPOPT's L-BFGS instead (it needs hundreds of iterations on Case 1 where
the default needs about 20, and does not converge on the single link in 3000).
The callbacks loop over the collocation points only to call Pinocchio (one
call per point and perturbation, the outputs copied whole into stacks); the
cutting, the products with the multipliers, the differences and the
symmetrisation are vectorised over the points, the 0 kg and 1 kg derivatives of
the last Jacobian are reused by the Hessian at the same iterate, and CasADi
hands its buffers over without building DMs (``benchmarks/bench_direct.py``
times this against the per-point loops and checks that the values are
unchanged).
scipy's ``trust-constr`` would also serve, but it is a pure-Python trust-region
interior point with projected conjugate gradients, much slower on NLPs of a few
thousand variables; SLSQP factors dense matrices.  CasADi is imported only when
a problem is solved, so ``import maxload.direct`` stays light.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from maxload.direct.interrupt import deferred_interrupt, stop_callback
from maxload.direct.optima import MultistartRecord, check_starts, direct_claim, multistart_solver
from maxload.direct.transcription import DEFAULT_NODES, DirectTranscription
from maxload.direct.warm_start import guess_from_direct
from maxload.errors import InvalidValueError
from maxload.trajectory import Trajectory, short_repr

if TYPE_CHECKING:
    from maxload.indirect.bvp import TPBVPResult
    from maxload.indirect.pmp import PMPProblem
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Hessian options.
HESSIANS = ("finite-difference", "limited-memory")
#: Default IPOPT tolerance (``tol`` and ``constr_viol_tol``; constraints scaled as above) [1].
DIRECT_TOLERANCE = 1e-8

#: IPOPT return statuses → (status code, success).
_IPOPT_STATUS: dict[str, tuple[int, bool]] = {
    "Solve_Succeeded": (0, True),
    "Solved_To_Acceptable_Level": (1, True),
    "Infeasible_Problem_Detected": (2, False),
    "Maximum_Iterations_Exceeded": (3, False),
    "Maximum_CpuTime_Exceeded": (3, False),
    "Maximum_WallTime_Exceeded": (3, False),
}


# ---------------------------------------------------------------------- result
@dataclass(repr=False)
class DirectResult(Trajectory):
    """Result of :func:`max_payload_direct` (scipy ``OptimizeResult`` habits).

    A :class:`~maxload.trajectory.Trajectory` (``kind = "direct"``): ``result(t)``
    and :meth:`state` give the arm state [q, v] at any t, :meth:`torque` the
    scheme's torque there.

    Attributes
    ----------
    success : bool
        IPOPT converged (to its tolerance, or to its acceptable level).
    status : int
        0 solved, 1 solved to the acceptable level, 2 infeasible problem
        detected, 3 iteration or time limit, 4 any other IPOPT failure.
    message : str
        IPOPT's return status.
    payload : float [kg]
        The maximum payload m_p of the discrete problem.
    final_time : float [s]
    method : str
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    nodes : int
        Mesh nodes (``points`` counts the collocation points: nodes, plus the
        midpoints for Hermite–Simpson).
    t : (P,) [s]
        Collocation points.
    q, v : (m, P) [rad, rad/s]
        Arm positions and velocities.
    a : (m, P) [rad/s²]
        Arm accelerations.
    u : (m, P) [N·m]
        Arm torques, RNEA_nr(q, v, a; m_p).
    upper, lower : (m, P) [N·m]
        Torque bounds U±(v).
    base_force : (n_base, P) [N or N·m]
        Base rows of RNEA: what the base drive supplies.
    base_upper, base_lower : (n_base, P) or None
        The base drive's bounds when the task gives them.
    iterations : int
        IPOPT iterations.
    solve_time : float [s]
        Wall time of the whole call (building, solving, packaging).
    constraint_violation : float
        Largest violation of the scaled NLP constraints at the solution [1].
    multipliers : dict
        NLP multipliers (CasADi's sign convention: the Lagrangian is
        ``−m_p + λ_gᵀ g + λ_xᵀ w``): ``"collocation"`` (rows per interval,
        nodes − 1), on the collocation residuals divided by h [kg·s/rad,
        kg·s²/rad], rows ``[q, v]`` (trapezoidal) or ``[q Simpson, q Hermite,
        v Simpson, v Hermite]`` (m each); ``"torque"`` (m, P) [kg/(N·m)] and ``"base"`` (n_base, P)
        or None [kg/N], on the unscaled torque bounds (> 0: upper bound
        active, < 0: lower); ``"x"`` (n_w,) on the variable bounds.
    n_variables, n_constraints : int
    hessian : str
    stats : dict
        IPOPT's statistics (iteration counts, timings, return status).
    task_name : str
    multistart : MultistartRecord or None
        Every local optimum of a multistarted solve (``starts`` > 1 in
        :func:`max_payload_direct`); None for a single start.
    """

    kind: ClassVar[str] = "direct"

    success: bool
    status: int
    message: str
    payload: float
    final_time: float
    method: str
    nodes: int
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    iterations: int
    solve_time: float
    constraint_violation: float
    multipliers: dict[str, Any] = field(default_factory=dict)
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    n_variables: int = 0
    n_constraints: int = 0
    hessian: str = "finite-difference"
    stats: dict[str, Any] = field(default_factory=dict)
    task_name: str = ""
    multistart: MultistartRecord | None = None

    def __repr__(self) -> str:
        return short_repr(self, ("success", "status", "payload", "final_time", "method", "nodes"))

    @property
    def starts(self) -> int:
        """k, the guesses the NLP was solved from (1 without a multistart)."""
        return 1 if self.multistart is None else int(self.multistart.starts)

    @property
    def claim(self) -> str:
        """What :attr:`payload` is: one local optimum, or the best of k (:func:`direct_claim`)."""
        return direct_claim(self.starts)

    @property
    def points(self) -> int:
        """Number of collocation points P."""
        return int(self.t.size)

    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """The transcription's torque at times t, (m,) or (m, N) [N·m].

        Piecewise linear between the nodes (trapezoidal), piecewise quadratic
        through node, midpoint and node (Hermite–Simpson): the control the
        scheme assumes, and the one :func:`verify_direct` applies open loop.
        """
        return _piecewise(self.t, self.u, self.method, t)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """The arm acceleration interpolated like :meth:`torque`, (m,) or (m, N) [rad/s²]."""
        return _piecewise(self.t, self.a, self.method, t)

    def tpbvp_guess(self, problem: PMPProblem) -> tuple[np.ndarray, np.ndarray]:
        """A TPBVP guess ``(t, y)`` in ``problem``'s scaling from this solution.

        See :func:`maxload.direct.warm_start.guess_from_direct`.
        """
        return guess_from_direct(problem, self)

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """x = [q, v] at times t by cubic Hermite interpolation, (2m,) or (2m, N)."""
        spline = CubicHermiteSpline(
            self.t, np.vstack([self.q, self.v]), np.vstack([self.v, self.a]), axis=1
        )
        return spline(np.clip(t, self.t[0], self.t[-1]))

    def summary(self) -> dict:
        """JSON-friendly summary (no arrays)."""
        return {
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "payload": float(self.payload),
            "final_time": float(self.final_time),
            "method": self.method,
            "nodes": int(self.nodes),
            "points": self.points,
            "iterations": int(self.iterations),
            "solve_time": float(self.solve_time),
            "constraint_violation": float(self.constraint_violation),
            "n_variables": int(self.n_variables),
            "n_constraints": int(self.n_constraints),
            "hessian": self.hessian,
            "starts": self.starts,
            "claim": self.claim,
            **({} if self.multistart is None else {"multistart": self.multistart.summary()}),
        }


def _piecewise(tp: np.ndarray, y: np.ndarray, method: str, t: float | np.ndarray) -> np.ndarray:
    """Evaluate node values y (k, P) as the scheme's control interpolant at times t."""
    scalar = np.ndim(t) == 0
    tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), tp[0], tp[-1])
    if method == "trapezoidal":
        k = np.clip(np.searchsorted(tp, tt, side="right") - 1, 0, tp.size - 2)
        w = (tt - tp[k]) / (tp[k + 1] - tp[k])
        out = y[:, k] * (1.0 - w) + y[:, k + 1] * w
    else:
        nodes = tp[::2]
        k = np.clip(np.searchsorted(nodes, tt, side="right") - 1, 0, nodes.size - 2)
        s = (tt - nodes[k]) / (nodes[k + 1] - nodes[k])  # in [0, 1]; midpoint at 1/2
        l0 = 2.0 * (s - 0.5) * (s - 1.0)
        lc = -4.0 * s * (s - 1.0)
        l1 = 2.0 * s * (s - 0.5)
        out = y[:, 2 * k] * l0 + y[:, 2 * k + 1] * lc + y[:, 2 * k + 2] * l1
    return out[:, 0] if scalar else out


# ------------------------------------------------------------- CasADi glue
def _casadi_functions(prob: DirectTranscription) -> tuple[Any, Any, Any, Any]:
    """CasADi callbacks for g, jac_g, hess_lag and f (imported here: casadi is heavy).

    f is the transcription's objective with its gradient
    (:meth:`DirectTranscription.objective_gradient`).
    """
    import casadi as ca

    def ccs(rows: np.ndarray, cols: np.ndarray, nrow: int, ncol: int) -> tuple[Any, np.ndarray]:
        order = np.lexsort((rows, cols))
        colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=ncol))])
        sp = ca.Sparsity(nrow, ncol, colind.tolist(), rows[order].tolist())
        return sp, order

    jac_sp, jac_order = ccs(prob.jac_rows, prob.jac_cols, prob.n_g, prob.n_w)
    hess_sp, hess_order = ccs(prob.hess_rows, prob.hess_cols, prob.n_w, prob.n_w)
    x_sp = ca.Sparsity.dense(prob.n_w, 1)
    g_sp = ca.Sparsity.dense(prob.n_g, 1)
    p_sp = ca.Sparsity.dense(0, 1)
    f_sp = ca.Sparsity.dense(1, 1)

    class _Numpy(ca.Callback):
        def __init__(
            self, name: str, ins: list, outs: list, fn: Callable, jacobian: Any = None
        ) -> None:
            ca.Callback.__init__(self)
            self._ins, self._outs, self._fn, self._jacobian = ins, outs, fn, jacobian
            self.construct(name, {})

        def has_jacobian(self) -> bool:
            return self._jacobian is not None

        def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> Any:
            # CasADi asks for d(output)/d(input) of the one-input, one-output g callback
            xs = ca.MX.sym(inames[0], x_sp)
            gs = ca.MX.sym(inames[1], self._outs[0])
            jac = self._jacobian(xs, ca.MX(0, 1))[1]
            return ca.Function(name, [xs, gs], [jac], inames, onames, opts)

        def get_n_in(self) -> int:
            return len(self._ins)

        def get_n_out(self) -> int:
            return len(self._outs)

        def get_sparsity_in(self, i: int) -> Any:
            return self._ins[i]

        def get_sparsity_out(self, i: int) -> Any:
            return self._outs[i]

        def eval(self, args: list) -> list:
            arrays = [np.asarray(a.nonzeros(), dtype=float) for a in args]
            return [ca.DM(sp, out) for sp, out in zip(self._outs, self._fn(*arrays), strict=True)]

        def has_eval_buffer(self) -> bool:
            return True

        def eval_buffer(self, args: list, res: list) -> int:
            # CasADi's nonzero buffers (memoryviews; None for an empty input or an output
            # nobody asked for): no DM built from, or read into, Python lists
            arrays = [
                np.zeros(sp.nnz()) if a is None else np.frombuffer(a, dtype=float)
                for sp, a in zip(self._ins, args, strict=True)
            ]
            for buf, out in zip(res, self._fn(*arrays), strict=True):
                if buf is not None:
                    np.frombuffer(buf, dtype=float)[:] = out
            return 0

    def g_fn(x: np.ndarray) -> list[np.ndarray]:
        return [prob.constraints(x)]

    def jac_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        g, vals = prob.jacobian(x)
        return [g, vals[jac_order]]

    def hess_fn(
        x: np.ndarray, _p: np.ndarray, _lam_f: np.ndarray, lam_g: np.ndarray
    ) -> list[np.ndarray]:
        return [prob.hessian(x, lam_g, float(_lam_f[0]))[hess_order]]

    def f_fn(x: np.ndarray) -> list[np.ndarray]:
        return [np.array([prob.objective_value(x)])]

    def grad_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        f, grad = prob.objective_gradient(x)
        return [np.array([f]), grad]

    jac_cb = _Numpy("direct_jac_g", [x_sp, p_sp], [g_sp, jac_sp], jac_fn)
    g_cb = _Numpy("direct_g", [x_sp], [g_sp], g_fn, jacobian=jac_cb)
    hess_cb = _Numpy("direct_hess_lag", [x_sp, p_sp, f_sp, g_sp], [hess_sp], hess_fn)
    grad_cb = _Numpy("direct_grad_f", [x_sp, p_sp], [f_sp, ca.Sparsity.dense(1, prob.n_w)], grad_fn)
    f_cb = _Numpy("direct_f", [x_sp], [f_sp], f_fn, jacobian=grad_cb)
    return g_cb, jac_cb, hess_cb, f_cb


# ------------------------------------------------------------------- solve
def max_payload_direct(
    task: Task,
    nodes: int = DEFAULT_NODES,
    *,
    method: Literal["trapezoidal", "hermite-simpson"] = "trapezoidal",
    tol: float = DIRECT_TOLERANCE,
    max_iter: int = 3000,
    warm_start: TPBVPResult | DirectResult | None = None,
    hessian: Literal["finite-difference", "limited-memory"] = "finite-difference",
    verbose: bool = False,
    ipopt_options: dict[str, Any] | None = None,
    starts: int = 1,
    executor: Executor | None = None,
    seed: int = 0,
    guesses: Sequence[Trajectory] = (),
) -> DirectResult:
    """The maximum payload by direct transcription and IPOPT (see the module docstring).

    ``starts=1`` (the default) solves once, from ``warm_start`` or the straight line:
    one local optimum of the NLP.  ``starts=k > 1`` is
    :func:`maxload.direct.multistart.multistart_direct` (k guesses, coarse screening,
    the best refined; ``warm_start`` then counts as one of ``guesses``): the best of
    k local optima, with all of them on :attr:`DirectResult.multistart`.

    Parameters
    ----------
    task
        The task.
    nodes
        Mesh nodes (uniform), ≥ 3.
    method
        ``"trapezoidal"`` or ``"hermite-simpson"``.
    tol
        IPOPT's ``tol`` and ``constr_viol_tol`` [1] (constraints scaled: torque
        bounds by the stall torques, collocation residuals divided by h).
    max_iter
        IPOPT iteration limit.
    warm_start
        A TPBVP solution (interpolated: q, v, and the torques turned into
        accelerations) or a previous direct solution; default the quintic
        rest-to-rest guess at ``task.search.payload_min``.
    hessian
        ``"finite-difference"`` (of the analytic Jacobian; default) or
        ``"limited-memory"`` (IPOPT's L-BFGS).
    verbose
        Let IPOPT print its iterations.
    ipopt_options
        Extra IPOPT options (e.g. ``{"mu_strategy": "monotone"}``).
    starts
        k, the number of guesses: an integer ≥ 1, and with ``guesses`` ≥ 1 + the
        guesses given (``warm_start`` included).
    executor
        With ``starts`` > 1: a :class:`concurrent.futures.Executor` the solves run on
        (None: one after the other).
    seed
        With ``starts`` > 1: seed of the via configurations.
    guesses
        With ``starts`` > 1: more guesses (TPBVP or direct solutions).

    Returns
    -------
    DirectResult
        Non-convergence is a status (``success = False``), never an exception.
    """
    given = [*([] if warm_start is None else [warm_start]), *guesses]
    k = check_starts(starts, 1 + len(given) if guesses or starts != 1 else 1)
    if k > 1:  # the solver maxload.direct.multistart registered (it imports this module)
        more = dict(method=method, tol=tol, max_iter=max_iter, hessian=hessian, seed=seed)
        return multistart_solver()(
            task, k, nodes, ipopt_options=ipopt_options, executor=executor, guesses=given, **more
        )
    t_start = time.perf_counter()
    if hessian not in HESSIANS:
        raise InvalidValueError("hessian", hessian, f"one of {list(HESSIANS)}")
    if not (np.isfinite(tol) and tol > 0):
        raise InvalidValueError("tol", tol, "a tolerance > 0")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise InvalidValueError("max_iter", max_iter, "an integer ≥ 1")
    prob = DirectTranscription(task, nodes, method)
    result = solve_transcription(
        prob,
        warm_start,
        tol=tol,
        max_iter=max_iter,
        hessian=hessian,
        verbose=verbose,
        ipopt_options=ipopt_options,
    )
    result.solve_time = time.perf_counter() - t_start
    log.info(
        "direct %s, %d nodes: m_p = %.5g kg, %s (%d iterations, %.2f s)",
        method,
        prob.nodes,
        result.payload,
        result.message,
        result.iterations,
        result.solve_time,
    )
    return result


def solve_transcription(
    prob: DirectTranscription,
    warm_start: Trajectory | None = None,
    *,
    tol: float = DIRECT_TOLERANCE,
    max_iter: int = 3000,
    hessian: str = "finite-difference",
    verbose: bool = False,
    ipopt_options: dict[str, Any] | None = None,
    result_type: type[DirectResult] | None = None,
    initial: np.ndarray | None = None,
) -> DirectResult:
    """Solve a built transcription (either objective) with IPOPT and package the result.

    Parameters as :func:`max_payload_direct`; ``result_type`` is the
    :class:`DirectResult` subclass to build (default DirectResult); ``initial`` a
    ready (n_w,) starting point w₀ (instead of ``warm_start``).
    """
    import casadi as ca

    w0 = prob.initial_guess(warm_start) if initial is None else np.array(initial, dtype=float)
    if w0.shape != (prob.n_w,):
        raise InvalidValueError("initial", w0.shape, f"a vector of {prob.n_w} values")
    w0 = np.clip(w0, prob.lbw, prob.ubw)
    if prob.objective == "cost":
        w0[0] = prob.lbw[0]
    g_cb, jac_cb, hess_cb, f_cb = _casadi_functions(prob)
    x = ca.MX.sym("w", prob.n_w)
    opts: dict[str, Any] = {
        "jac_g": jac_cb,
        "print_time": False,
        "calc_lam_p": False,
        "ipopt": {
            "tol": tol,
            "constr_viol_tol": tol,
            "max_iter": max_iter,
            "print_level": 5 if verbose else 0,
            "sb": "yes",
            "mu_strategy": "adaptive",
        },
    }
    if hessian == "finite-difference":
        opts["hess_lag"] = hess_cb
    else:
        opts["ipopt"]["hessian_approximation"] = "limited-memory"
    opts["ipopt"].update(ipopt_options or {})
    # the payload objective stays CasADi's own expression (−m_p), the cost is a callback
    f = -x[0] if prob.objective == "payload" else f_cb(x)
    name = "max_payload_direct" if prob.objective == "payload" else "min_cost_direct"
    with deferred_interrupt() as interrupt:  # Ctrl-C stops IPOPT, then raises KeyboardInterrupt
        opts["iteration_callback"] = stop_callback(interrupt, prob.n_w, prob.n_g)
        try:
            solver = ca.nlpsol(name, "ipopt", {"x": x, "f": f, "g": g_cb(x)}, opts)
        except RuntimeError as exc:  # an option IPOPT does not know, or a wrong value
            reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
            raise InvalidValueError(
                "ipopt_options", sorted(ipopt_options or {}), f"options IPOPT accepts ({reason})"
            ) from None
        sol = solver(x0=w0, lbx=prob.lbw, ubx=prob.ubw, lbg=prob.lbg, ubg=prob.ubg)
    stats = solver.stats()
    w = np.asarray(sol["x"]).ravel()
    lam_g = np.asarray(sol["lam_g"]).ravel()
    lam_x = np.asarray(sol["lam_x"]).ravel()
    return_status = str(stats.get("return_status", "unknown"))
    status, success = _IPOPT_STATUS.get(return_status, (4, False))
    return _package(
        prob, w, lam_g, lam_x, stats, status, success, return_status, hessian, result_type
    )


def _package(
    prob: DirectTranscription,
    w: np.ndarray,
    lam_g: np.ndarray,
    lam_x: np.ndarray,
    stats: dict,
    status: int,
    success: bool,
    message: str,
    hessian: str,
    result_type: type[DirectResult] | None = None,
) -> DirectResult:
    task, m = prob.task, prob.m
    robot = task.robot
    mp, q, v, a = prob.unpack(w)
    tau = prob.inverse_dynamics(w)
    u = tau[:, robot.arm_v].T.copy()
    base_force = tau[:, robot.base_v].T.copy()
    base_up = base_lo = None
    if task.base_actuators is not None and robot.n_base:
        base_up = task.base_actuators.upper(prob.v_base)
        base_lo = task.base_actuators.lower(prob.v_base)
    lam_c = lam_g[prob.n_lin :].reshape(prob.P, prob.n_c) / prob.k1
    multipliers = {
        "collocation": lam_g[: prob.n_lin].reshape(prob.nodes - 1, prob.collocation_rows).T,
        "torque": lam_c[:, :m].T.copy(),
        "base": lam_c[:, m:].T.copy() if prob.bounded_base else None,
        "x": lam_x,
    }
    keep = ("iter_count", "return_status", "success", "t_wall_total", "n_call_nlp_f")
    return (result_type or DirectResult)(
        success=bool(success),
        status=int(status),
        message=message,
        payload=mp,
        final_time=prob.final_time,
        method=prob.method,
        nodes=prob.nodes,
        t=prob.t.copy(),
        q=q,
        v=v,
        a=a,
        u=u,
        upper=task.actuators.upper(v),
        lower=task.actuators.lower(v),
        base_force=base_force,
        base_upper=base_up,
        base_lower=base_lo,
        iterations=int(stats.get("iter_count", 0)),
        solve_time=0.0,
        constraint_violation=prob.violation(w),
        multipliers=multipliers,
        n_variables=prob.n_w,
        n_constraints=prob.n_g,
        hessian=hessian,
        stats={k: stats[k] for k in keep if k in stats},
        task_name=task.name,
    )


__all__ = [
    "DIRECT_TOLERANCE",
    "HESSIANS",
    "DirectResult",
    "max_payload_direct",
    "solve_transcription",
]
