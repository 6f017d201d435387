"""Open-loop verification of a solution: every reported payload passes it.

One replay core (:func:`_replay`, :func:`_measure`) serves both methods: the
solution's torque drives the reduced dynamics forward from x₀, and the final
state and the torque bounds on a fine grid are checked.  The two differ only in
how the torque at t is produced and in the tolerances.

TPBVP solutions (:func:`verify`): the solution's control ``u(t)`` (Eq. 32
evaluated on solve_bvp's continuous state–costate interpolant) is applied open
loop: the reduced dynamics are integrated forward from the initial state with
``solve_ivp`` (DOP853, rtol = 1e-8, atol = 1e-10: far below the 1e-3
acceptance), and we report the final-state error against the target and the
worst violation of the speed-dependent torque bounds on a fine time grid,
evaluated both with the solution's own velocities and with the simulated ones.

The right-hand side (:func:`open_loop_rhs`) is the cost of a verification: ~1400 calls
for Case 1.  It evaluates the base motion once per call for control and dynamics and
uses scalar fast paths that give the same numbers as the plain version bit for bit.

Direct solutions (:func:`verify_direct`): the torque the scheme assumes between the
collocation points, integrated interval by interval.  Both methods are judged by one
criterion (:func:`maxload.replay.segmented_replay`): on an open-loop unstable arm the
replay restarts from the solution's state where the linearised growth since the last
restart reaches :data:`~maxload.replay.SEGMENT_GROWTH` (:mod:`maxload.replay` says why);
below it (the paper's cases) it is the replay from x₀.

Both also check the answer's own motion (the solution's q, v on the grid) against
the arm's joint position and speed limits (the URDF's or the task's ``[limits]``):
the worst excursion of each joint (how far, when) is reported in ``joint_limits``.
The paper's problem does not impose these limits (the direct NLP does by default,
:mod:`maxload.direct.limits`), so they do not decide ``passed``; ``limits_respected``
says whether the motion stays within them.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.interpolate import PPoly

from maxload.dynamics import _index_slice, _solve
from maxload.indirect.bvp import TPBVPResult, solution_control
from maxload.indirect.control import point_control
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.model.joint_limits import LimitViolation, limit_violations
from maxload.replay import Replay, replay_from, segmented_replay
from maxload.task import limit_settings

if TYPE_CHECKING:
    from maxload.direct.solve import DirectResult
    from maxload.task import Task

#: A reported payload's open-loop final-state error must not exceed this [rad, rad/s, m, m/s].
FINAL_ERROR_TOLERANCE = 1e-3
#: ... its torques must respect the bounds along its own motion within this, relative to the
#: stall torque [1] ...
BOUND_TOLERANCE = 1e-6
#: ... and along the simulated motion within this [1]: the simulated velocity differs from the
#: solution's by the collocation error, which shifts the speed-dependent bound by K₂·Δv.
SIMULATED_BOUND_TOLERANCE = 1e-4
#: Integration tolerances of the forward simulation.
VERIFY_RTOL = 1e-8
VERIFY_ATOL = 1e-10

#: Integration tolerances of :func:`verify_direct`.
DIRECT_REPLAY_RTOL = 1e-10
DIRECT_REPLAY_ATOL = 1e-12


@dataclass
class Verification:
    """Outcome of :func:`verify`.

    Attributes
    ----------
    passed : bool
        Segment error ≤ :data:`FINAL_ERROR_TOLERANCE` and bound violation ≤ :data:`BOUND_TOLERANCE`.
    final_error : float
        Largest |x(t_f) − x_f| component of the state simulated from x₀ [rad, rad/s].
    final_state : (2m,) array
    bound_violation : float
        Largest relative violation max(u − U⁺(v), U⁻(v) − u, 0) / K₁ on the fine grid, with
        v the solution's own velocity [1].
    simulated_bound_violation : float
        The same with v the simulated velocity (of the segmented replay where it has
        more than one segment) [1].
    base_bound_violation : float
        The same for the base drive when the task gives its bounds (else 0).
    grid_points : int
    message : str
    joint_limits : list of LimitViolation
        The worst excursion of each joint beyond its position and speed limits
        along the solution's motion (empty: within every limit).
    segment_error : float [rad, rad/s, m, m/s]
        The largest end error of the replay segments (:mod:`maxload.replay`): the
        replay from x₀ (``final_error``) when the arm's linearised growth over the
        motion stays below :data:`~maxload.replay.SEGMENT_GROWTH`; what ``passed`` judges.
    segments : int
        Replay segments (1: the plain replay from x₀).
    growth : float [1]
        ‖Φ(t_f, 0)‖₂, the linearised open-loop growth along the solution.
    unstable_rate : float [1/s]
        The largest real part of an eigenvalue of ∂f/∂x along the solution.
    predicted_error, max_defect : float [rad, rad/s, m, m/s]
        The plain replay's first-order final error from the defects and the growth
        (:mod:`maxload.replay`, Eq. 1); the largest defect of one mesh interval (NaN
        where the defects were not measured: :func:`verify`).
    """

    passed: bool
    final_error: float
    final_state: np.ndarray
    bound_violation: float
    simulated_bound_violation: float
    base_bound_violation: float
    grid_points: int
    message: str
    joint_limits: list[LimitViolation] = field(default_factory=list)
    segment_error: float = np.inf
    segments: int = 0
    growth: float = np.nan
    unstable_rate: float = np.nan
    predicted_error: float = np.nan
    max_defect: float = np.nan

    @property
    def limits_respected(self) -> bool:
        """Whether the motion stays within every joint position and speed limit."""
        return not self.joint_limits

    def to_dict(self) -> dict:
        return {
            "limits_respected": self.limits_respected,
            "joint_limits": [v.to_dict() for v in self.joint_limits],
            "passed": bool(self.passed),
            "final_error": float(self.final_error),
            "final_state": self.final_state.tolist(),
            "bound_violation": float(self.bound_violation),
            "simulated_bound_violation": float(self.simulated_bound_violation),
            "base_bound_violation": float(self.base_bound_violation),
            "grid_points": int(self.grid_points),
            "message": self.message,
            "segment_error": float(self.segment_error),
            "segments": int(self.segments),
            "growth": float(self.growth),
            "unstable_rate": float(self.unstable_rate),
            "predicted_error": float(self.predicted_error),
            "max_defect": float(self.max_defect),
        }


def interpolant_at(sol: Callable[[float], np.ndarray]) -> Callable[[float], np.ndarray]:
    """``sol(t)`` for one time t, fast for a cubic ``PPoly`` such as solve_bvp's ``sol``.

    Parameters
    ----------
    sol
        The interpolant; for a ``PPoly`` of cubics with vector values (solve_bvp's, whose
        ``c`` is (4, n, k)) a faster scalar evaluator is returned, otherwise ``sol`` itself.

    Returns
    -------
    Callable
        ``t [s] → (k,) array``, bit for bit ``sol(t)``: the interval is the one scipy's
        ``find_interval`` picks (x_i ≤ t < x_{i+1}, the end ones extrapolating) and the sum
        is formed in scipy's order, c₃ + c₂h + c₁h² + c₀h³ with h² = h·h, h³ = h²·h.  One
        call costs ~2.5 µs instead of ~5.5 µs.
    """
    cubic = isinstance(sol, PPoly) and sol.c.ndim == 3 and sol.c.shape[0] == 4
    if not (cubic and sol.extrapolate is True and sol.x[-1] > sol.x[0]):
        return sol
    breaks = sol.x.tolist()
    last = len(breaks) - 2
    rows = [tuple(sol.c[:, i]) for i in range(sol.c.shape[1])]

    def at(t: float) -> np.ndarray:
        i = bisect_right(breaks, t) - 1
        i = 0 if i < 0 else last if i > last else i
        c0, c1, c2, c3 = rows[i]
        h = t - breaks[i]
        h2 = h * h
        return c3 + c2 * h + c1 * h2 + c0 * (h2 * h)

    return at


def open_loop_control(task, problem: PMPProblem, result: TPBVPResult) -> Callable:
    """The solution's torque u(t, base) of Eq. 32, fast, for one time t.

    ``u = clip(−R⁻¹ M_nr,nr⁻¹(q_r(t), q(t)) p₂(t), U⁻(v(t)), U⁺(v(t)))`` with q, v, p₂
    from ``result.raw.sol(t)`` (a function of time only) and q_r(t) from ``base``, the
    base motion at t (computed once per right-hand-side call and shared with the
    dynamics).  The numbers of :meth:`PMPProblem.control` (the one control law): bit for
    bit where the torque is clipped, to rounding (≤ 1e-13 of the stall torque; measured
    1.5e-14) where it is free (``tests/test_verification.py`` holds them to that).  The
    difference: the law forms M⁻¹ explicitly, this solves M z = p₂ by a direct LAPACK
    call (as the textbook simulation does; calling the law here moves a replay's final
    state by ~5e-6 through the step-size control at the torque switches), and the
    diagonal −R⁻¹ is a product with its diagonal.

    Parameters
    ----------
    task
        The task (its arm actuator bounds clip u).
    problem
        ``build_problem(task, result.payload, final_time=result.final_time)``.
    result
        The TPBVP solution.

    Returns
    -------
    Callable
        ``control(t [s], base) → u (m,) [N·m or N]``, ``base = motion(t)``.

    With the base drive's bound a constraint of the problem (``base_constraint =
    "pmp"``), the control is the law's minimiser over the torque box and the
    base-drive slab at t (:func:`~maxload.indirect.control.point_control`).
    """
    m = problem.m
    if problem.base_constrained:
        return point_control(problem, interpolant_at(result.raw.sol))
    robot = problem.dynamics.robot
    model, data = robot.model, robot.data
    crba = pin.crba
    y_at = interpolant_at(result.raw.sol)
    base_q, arm_q, arm = (_index_slice(i) for i in (robot.base_q, robot.arm_q, robot.arm_v))
    block = (arm, arm) if isinstance(arm, slice) else np.ix_(robot.arm_v, robot.arm_v)
    q = np.zeros(robot.nq)
    neg_rinv = -problem._Rinv
    # −R⁻¹ z as a product with the diagonal when R is diagonal (it must be with bounds):
    # the same numbers as the matrix product, whose other terms are exact zeros
    diagonal = not np.any(neg_rinv - np.diag(np.diag(neg_rinv)))
    gain = np.diag(neg_rinv).copy()
    bounds = task.actuators
    k1, k2 = bounds.k1, bounds.k2
    neg_k1 = -k1
    v_part, p2_part = slice(m, 2 * m), slice(3 * m, 4 * m)

    def control(t: float, base: tuple) -> np.ndarray:
        y = y_at(t)
        q[base_q] = base[0]
        q[arm_q] = y[:m]
        z = _solve(crba(model, data, q)[block], y[p2_part])  # M_nr,nr⁻¹ p₂ (pin.crba: M whole)
        u = gain * z if diagonal else neg_rinv @ z
        k2v = k2 * y[v_part]
        return np.minimum(np.maximum(u, neg_k1 - k2v), k1 - k2v)  # clip to [U⁻(v), U⁺(v)]

    return control


def open_loop_rhs(task, problem: PMPProblem, result: TPBVPResult) -> Callable:
    """ẋ(t, x) of the open-loop simulation: Eq. 32 on the solution's interpolant, then f.

    The torque of :func:`open_loop_control` at t is applied to the reduced dynamics at the
    simulated state x; the base motion is evaluated once per call and shared by the two.
    Buffers, slices, scalar fast paths of the interpolant and the base motion and a direct
    LAPACK solve make one call ~4× cheaper than the textbook version (~18 µs against
    ~75 µs for Case 1, ``benchmarks/bench_verify.py``) while doing the same floating-point
    operations: the simulation turns rhs differences of 1e-16 into final-state differences
    of ~1e-6 through the step-size control at the torque switches, so anything else would
    change the verification's numbers.

    Parameters
    ----------
    task
        The task (its arm actuator bounds clip u).
    problem
        ``build_problem(task, result.payload, final_time=result.final_time)``.
    result
        The TPBVP solution.

    Returns
    -------
    Callable
        ``rhs(t [s], x (2m,)) → (2m,)``.
    """
    dyn = problem.dynamics
    base_motion = dyn.base_motion
    f = dyn.f
    control = open_loop_control(task, problem, result)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        base = base_motion(t)
        return f(t, x, control(t, base), base)

    return rhs


# ------------------------------------------------------------ the replay core
@dataclass
class _Measured:
    """What the replay core measures: final error and the bound violations on the grid."""

    final_error: float
    bound_violation: float
    simulated_bound_violation: float
    base_bound_violation: float


def _measure(
    task: Task,
    problem: PMPProblem,
    replay: Replay,
    grid: np.ndarray,
    u: np.ndarray,
    own_v: np.ndarray,
) -> _Measured:
    """Final-state error and relative bound violations of the torques ``u`` on ``grid``,
    with the solution's own velocities ``own_v`` and with the simulated ones."""
    m = problem.m
    xs = replay.states
    final_error = float(np.max(np.abs(replay.final_state - problem.xf)))
    viol = float(np.max(task.actuators.violation(u, own_v)))
    sim_viol = float(np.max(task.actuators.violation(u, xs[m:])))
    base_viol = 0.0
    if task.base_actuators is not None and task.robot.n_base:
        dyn = problem.dynamics
        bf = dyn.base_force(grid, xs[:m], xs[m:], u)
        base_viol = float(np.max(task.base_actuators.violation(bf, dyn.base_states(grid)[1])))
    return _Measured(final_error, viol, sim_viol, base_viol)


def _limits_along(task: Task, t: np.ndarray, q: np.ndarray, v: np.ndarray) -> list:
    """The worst joint-limit excursions of the motion (q, v) (m, N) at ``t`` (N,) [s]."""
    return limit_violations(limit_settings(task).limits, t, q, v)


def _limits_note(found: list[LimitViolation]) -> str:
    """The message's clause on the joint limits."""
    if not found:
        return "; joint limits respected"
    return "; joint limits left: " + ", ".join(v.describe() for v in found)


def _failed(m: int, grid_points: int, message: str) -> tuple:
    """The fields of a :class:`Verification` whose forward integration failed."""
    return (False, np.inf, np.full(2 * m, np.nan), np.inf, np.inf, np.inf, grid_points, message)


def verify(result: TPBVPResult, task: Task, grid_points: int = 2001) -> Verification:
    """Integrate the dynamics open loop with the solution's control and check it.

    The torque of Eq. 32 on the solution's interpolant drives the reduced dynamics from
    x₀ (``final_error``, ``final_state``).  ``passed`` applies the criterion of
    :func:`verify_direct` (:func:`maxload.replay.segmented_replay`): on an open-loop
    unstable arm the replay restarts from the solution's state at solve_bvp's mesh nodes
    wherever the linearised growth since the last restart would exceed
    :data:`~maxload.replay.SEGMENT_GROWTH`, every segment must end within
    :data:`FINAL_ERROR_TOLERANCE` (``segment_error``, ``segments``, ``growth``), and the
    bounds along the simulated motion are checked on the segmented replay.  With growth
    below that over the whole motion (the paper's cases) this is the replay from x₀,
    bit for bit; the UR5 on its track (growth 5e5–2e6 at 14–22 kg) is not (the replay
    from x₀ ends 5e-3–5e-2 away, its segments within 4e-5).  ``docs/direct-replay.md``.

    Parameters
    ----------
    result
        A TPBVP solution.
    task
        The task the result solves (its robot, base motion, boundary states and
        bounds); the result's payload and final time are applied to it by value.
    grid_points
        Points of the fine time grid for the bound check.

    Returns
    -------
    Verification
        ``predicted_error`` and ``max_defect`` are NaN: the defects are not measured.
    """
    tf = result.final_time
    problem = build_problem(task, result.payload, final_time=tf)
    m = problem.m
    grid = np.linspace(0.0, tf, grid_points)
    nodes = np.union1d(grid, result.t)
    u_nodes = solution_control(task, result, nodes, problem)
    # open-loop control: Eq. 32 on the solution's state–costate interpolant at time t — a
    # function of time only, smooth between switches (a piecewise-linear interpolation of
    # u on a grid would put a kink at every grid point and cost the integrator ~5× the steps)
    rhs = open_loop_rhs(task, problem, result)
    replay = replay_from(rhs, np.array([0.0, tf]), problem.x0, VERIFY_RTOL, VERIFY_ATOL, nodes)
    if not isinstance(replay, Replay):
        return Verification(*_failed(m, grid_points, f"forward integration failed: {replay[1]}"))
    dyn, control = problem.dynamics, open_loop_control(task, problem, result)

    def linearisation(t: float) -> np.ndarray:
        return dyn.jacobians(t, result.state(t), control(t, dyn.base_motion(t)))[0]

    seg = segmented_replay(
        result,
        rhs,
        linearisation,
        np.unique(result.t),
        replay.final_state,
        VERIFY_RTOL,
        VERIFY_ATOL,
        target=problem.xf,
        defects=False,
        grid=nodes,
    )
    if seg.states is not None:  # the simulated motion checked: the segmented replay's
        replay = Replay(replay.final_state, seg.states)
    own = result.raw.sol(nodes)
    own_v = own[m : 2 * m]
    got = _measure(task, problem, replay, nodes, u_nodes, own_v)
    limits = _limits_along(task, nodes, own[:m], own_v)
    final_error, viol, sim_viol = (
        got.final_error,
        got.bound_violation,
        got.simulated_bound_violation,
    )
    passed = (
        seg.segment_error <= FINAL_ERROR_TOLERANCE
        and viol <= BOUND_TOLERANCE
        and sim_viol <= SIMULATED_BOUND_TOLERANCE
    )
    msg = (
        seg.describe(FINAL_ERROR_TOLERANCE, final_error) + ", "
        f"bound violation {viol:.2e} (≤ {BOUND_TOLERANCE:g}) on the solution, "
        f"{sim_viol:.2e} (≤ {SIMULATED_BOUND_TOLERANCE:g}) on the simulated motion"
        + _limits_note(limits)
    )
    return Verification(
        passed,
        final_error,
        replay.final_state,
        viol,
        sim_viol,
        got.base_bound_violation,
        nodes.size,
        msg,
        limits,
        **seg.fields(),
    )


@dataclass
class DirectVerification(Verification):
    """Outcome of :func:`verify_direct`: :class:`~maxload.verification.Verification` plus
    the bound checks at the collocation points.

    The NLP imposes the torque bounds at its collocation points only; between
    them the scheme's torque (linear or quadratic) may leave the bounds.  The
    inherited ``bound_violation``, ``simulated_bound_violation`` and
    ``base_bound_violation`` are measured on the fine grid (between points too);
    the fields below at the collocation points.

    Attributes
    ----------
    point_bound_violation : float
        Largest relative violation max(u − U⁺(v), U⁻(v) − u, 0) / K₁ of the arm
        torques at the collocation points [1].
    point_base_bound_violation : float
        The same for the base drive (0 when the task gives no base bounds) [1].
    """

    point_bound_violation: float = 0.0
    point_base_bound_violation: float = 0.0

    def to_dict(self) -> dict:
        out = super().to_dict()
        for key in ("point_bound_violation", "point_base_bound_violation"):
            out[key] = float(getattr(self, key))
        return out


def verify_direct(
    result: DirectResult,
    task: Task,
    grid_points: int = 2001,
    *,
    final_tolerance: float = FINAL_ERROR_TOLERANCE,
) -> DirectVerification:
    """Replay a direct solution open loop and check it (the counterpart of :func:`~maxload.verify`).

    The torque the scheme assumes (:meth:`DirectResult.torque`: linear or
    quadratic between collocation points) drives the reduced dynamics at the
    result's payload from x₀, integrated interval by interval with DOP853
    (rtol :data:`DIRECT_REPLAY_RTOL`), so the kinks of the control never fall inside
    a step.  The final-state error against x_f shrinks with the mesh (second
    order for the trapezoidal scheme; faster for Hermite–Simpson away from
    switches).

    The tolerance on an open-loop unstable arm.  Gravity makes an arm open-loop
    unstable: the replay leaves the solution by the scheme's local errors (its
    *defects*), which grow like exp(∫λ dt) for the unstable eigenvalues λ of ∂f/∂x —
    for any solution, the exact one included.  ``final_tolerance`` is therefore
    applied to replay *segments* (:mod:`maxload.replay`): the replay restarts from the
    solution's state wherever the linearised growth since the last restart would exceed
    :data:`~maxload.replay.SEGMENT_GROWTH`, and each segment must end within it.  With
    growth below that over the whole motion (Case 1: 12, Case 2: 20) this is the plain
    replay from x₀, still reported (``final_error``) beside its first-order prediction
    from the defects and the growth (``predicted_error``); ``docs/direct-replay.md``.

    Parameters
    ----------
    result
        A direct solution.
    task
        The task the result solves (applied at the result's payload, by value).
    grid_points
        Points of the fine time grid for the bound checks between collocation points.
    final_tolerance
        Largest admissible final-state error [rad, rad/s, m, m/s].

    Returns
    -------
    DirectVerification
        ``passed`` when every replay segment ends within ``final_tolerance`` (the
        final error itself on an arm of growth below
        :data:`~maxload.replay.SEGMENT_GROWTH`) and the arm and base bounds hold at the
        collocation points within
        :data:`~maxload.verification.BOUND_TOLERANCE` of the stall torque (the
        fine-grid violations are reported, not judged: they are the
        discretisation's, and shrink with the mesh for the trapezoidal scheme).
    """
    m = result.q.shape[0]
    problem = build_problem(task, result.payload, final_time=result.final_time)
    dyn = problem.dynamics
    breaks = result.t if result.method == "trapezoidal" else result.t[::2]

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return dyn.f(t, x, result.torque(t))

    grid = np.union1d(np.linspace(0.0, result.final_time, grid_points), result.t)
    replay = replay_from(
        rhs, breaks, problem.x0.copy(), DIRECT_REPLAY_RTOL, DIRECT_REPLAY_ATOL, grid
    )
    if not isinstance(replay, Replay):
        t_k, why = replay
        message = f"forward integration failed at t = {t_k:.4g} s: {why}"
        return DirectVerification(
            *_failed(m, grid_points, message),
            point_bound_violation=np.inf,
            point_base_bound_violation=np.inf,
        )
    seg = segmented_replay(
        result,
        rhs,
        lambda t: dyn.jacobians(t, result.state(t), result.torque(t))[0],
        breaks,
        replay.final_state,
        DIRECT_REPLAY_RTOL,
        DIRECT_REPLAY_ATOL,
    )
    seg_error = seg.segment_error
    u = result.torque(grid)
    own = result.state(grid)
    own_v = own[m:]
    got = _measure(task, problem, replay, grid, u, own_v)
    limits = _limits_along(task, grid, own[:m], own_v)
    final_error, viol, sim_viol = (
        got.final_error,
        got.bound_violation,
        got.simulated_bound_violation,
    )
    base_viol = got.base_bound_violation
    point_viol = float(np.max(task.actuators.violation(result.u, result.v)))
    point_base = 0.0
    if task.base_actuators is not None and task.robot.n_base:
        vr = dyn.base_states(result.t)[1]
        point_base = float(np.max(task.base_actuators.violation(result.base_force, vr)))
    passed = (
        seg_error <= final_tolerance
        and point_viol <= BOUND_TOLERANCE
        and point_base <= BOUND_TOLERANCE
    )
    msg = (
        seg.describe(final_tolerance, final_error) + "; bound violation at the "
        f"collocation points {point_viol:.2e} (arm), {point_base:.2e} (base) "
        f"(≤ {BOUND_TOLERANCE:g}); between them {viol:.2e} on the solution, {sim_viol:.2e} "
        f"on the simulated motion, {base_viol:.2e} for the base drive" + _limits_note(limits)
    )
    return DirectVerification(
        passed,
        final_error,
        replay.final_state,
        viol,
        sim_viol,
        base_viol,
        grid.size,
        msg,
        limits,
        point_bound_violation=point_viol,
        point_base_bound_violation=point_base,
        **seg.fields(),
    )
