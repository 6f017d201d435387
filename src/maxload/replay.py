"""What an open-loop replay of a solution can show on an open-loop unstable arm.

A replay (:func:`maxload.verification.verify_direct`, :func:`maxload.verification.verify`)
drives the true dynamics, open loop, with the solution's torque (the one the transcription
assumes; Eq. 32 on the TPBVP's interpolant), from x₀.  It leaves the discrete
solution by the scheme's local error on every interval, the *defect*

    d_k = x_sim(t_{k+1}; x_k) − x_{k+1}

(the replay of interval k from the solution's own state x_k; second order in h for the
trapezoidal scheme), and every defect then grows with the linearised dynamics
δẋ = (∂f/∂x) δx along the motion.  To first order the replay ends at

    x_sim(t_f) − x_f ≈ Σ_k Φ(t_f, t_{k+1}) d_k,                  (1)

with Φ the state-transition matrix.  Gravity makes an arm open-loop unstable: ∂f/∂x has
eigenvalues with positive real part λ (a pendulum hanging over its pivot: λ ≈ √(g/ℓ),
larger with a heavy payload on a light wrist), and ‖Φ(t_f, 0)‖ grows like exp(∫λ dt).
This is a property of the arm and the motion, not of the solution: even the exact
continuous optimum, replayed from a state rounded to 1e-16, ends ‖Φ(t_f, 0)‖·1e-16 away.
Measured (100 trapezoidal nodes): Case 1, ‖Φ(t_f, 0)‖ = 12 and (1) predicts the replay's
6.64e-4 to three digits; the UR5 on its track without joint limits, ‖Φ(t_f, 0)‖ ≈ 2e6, so a
final error below 1e-3 would need defects below 5e-10 on every interval — no mesh gives
that (with the limits 2.4e4; Hermite–Simpson on 200 nodes then ends 1.2e-3 away from x₀,
as (1) predicts, and passes the segments with 6.0e-4: ``docs/direct-replay.md``).

The package's criterion (:func:`segmented_replay`, for both methods): the replay restarts
from the solution's own state wherever the linearised growth since the last restart would exceed
:data:`SEGMENT_GROWTH`, and every segment must end within the tolerance of the solution.
On an arm whose growth over the whole motion stays below it (Cases 1 and 2: 12 and 20)
this is the plain replay from x₀.  On an unstable one it asks of each stretch what the
plain replay asks of a stable arm: that the defects, amplified by at most
:data:`SEGMENT_GROWTH`, stay below the tolerance; and it still integrates the true
dynamics open loop over every stretch, so a solution whose torques do not produce its
motion fails there.  (1) is reported beside it (``predicted_error``) for the comparison.

A TPBVP solution (:func:`~maxload.verification.verify`) is judged the same way, its
segments placed on solve_bvp's mesh: its defects are those of solve_bvp's collocation
(the interpolant's residual, below the solver's tolerance) and grow alike (the UR5 on its
track at 14–22 kg: growth 5e5–2e6, replay from x₀ 5e-3–5e-2 away, segments ≤ 4e-5).
:func:`~maxload.verification.verify` does not measure the defects (one more integration
per mesh node; ``predicted_error`` and ``max_defect`` are NaN there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

if TYPE_CHECKING:
    from collections.abc import Callable

    from maxload.trajectory import Trajectory

#: Largest linearised growth ‖Φ(t_b, t_a)‖₂ of a replay segment [1].
SEGMENT_GROWTH = 100.0
#: Terms of the Taylor series of :func:`expm_stack` (after scaling to norm ≤ 1/2) [1].
EXPM_TERMS = 12


def expm_stack(A: np.ndarray) -> np.ndarray:
    """exp(A) of a stack of small matrices (..., n, n): scaling, Taylor series, squaring.

    With ‖A / 2ˢ‖₁ ≤ 1/2 the truncated series errs by < 2⁻¹³/13! ≈ 2e-14 relative; one
    batched call for all mesh intervals (scipy's ``expm`` costs milliseconds per call on
    these 4×4 to 14×14 matrices).
    """
    A = np.asarray(A, dtype=float)
    norm = float(np.max(np.abs(A).sum(axis=-2))) if A.size else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    B = A / 2.0**squarings
    out = np.broadcast_to(np.eye(A.shape[-1]), A.shape).copy()
    term = out.copy()
    for k in range(1, EXPM_TERMS + 1):
        term = np.matmul(term, B) / k
        out += term
    for _ in range(squarings):
        out = np.matmul(out, out)
    return out


@dataclass
class Replay:
    """A forward simulation: x(t_f) and the simulated states on the check grid."""

    final_state: np.ndarray  # (2m,)
    states: np.ndarray  # (2m, G) on the grid


def replay_from(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    breaks: np.ndarray,
    x0: np.ndarray,
    rtol: float,
    atol: float,
    grid: np.ndarray,
) -> Replay | tuple[float, str]:
    """Integrate ``rhs`` from x₀ interval by interval over ``breaks`` (DOP853, dense output).

    The plain replay of both verifications (``breaks``: the direct mesh, or [0, t_f] for a
    TPBVP solution, whose Eq. 32 torque is one function of time).  Returns the replay, or
    ``(t_k [s], solve_ivp's message)`` for the interval that failed.  The states on
    ``grid`` come from the dense output of the interval holding each point.
    """
    x = x0
    pieces = []
    for k in range(breaks.size - 1):
        sol = solve_ivp(
            rhs,
            (breaks[k], breaks[k + 1]),
            x,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            dense_output=True,
        )
        if not sol.success:
            return float(breaks[k]), sol.message
        pieces.append(sol.sol)
        x = sol.y[:, -1]
    k = np.clip(np.searchsorted(breaks, grid, side="right") - 1, 0, breaks.size - 2)
    xs = np.empty((x.size, grid.size))
    for i in np.unique(k):
        sel = k == i
        xs[:, sel] = pieces[i](grid[sel])
    return Replay(x, xs)


@dataclass
class ReplayGrowth:
    """The defects of a solution and their linearised growth (module docstring).

    Attributes
    ----------
    defects : (2m, K) [rad, rad/s]
        d_k per mesh interval (K = nodes − 1).
    max_defect : float [rad, rad/s]
        Largest |d_k| component.
    growth : float [1]
        ‖Φ(t_f, 0)‖₂ of the linearisation along the solution.
    unstable_rate : float [1/s]
        The largest real part of an eigenvalue of ∂f/∂x along the solution.
    predicted_error : float [rad, rad/s]
        The largest component of Eq. (1)'s first-order final replay error.
    starts : (S,) int
        The mesh intervals where the segments of :data:`SEGMENT_GROWTH` start (0 first).
    """

    defects: np.ndarray
    max_defect: float
    growth: float
    unstable_rate: float
    predicted_error: float
    starts: np.ndarray


def replay_growth(
    result: Trajectory,
    rhs: Callable[[float, np.ndarray], np.ndarray],
    linearisation: Callable[[float], np.ndarray],
    breaks: np.ndarray,
    rtol: float,
    atol: float,
    max_growth: float = SEGMENT_GROWTH,
    *,
    defects: bool = True,
) -> ReplayGrowth:
    """Defects, transition matrices and replay segments of a solution.

    Parameters
    ----------
    result
        The solution (its ``state`` interpolant; a direct or a TPBVP solution).
    rhs
        ẋ = f(t, x) with the solution's torque, ``(t [s], x (2m,)) → (2m,)``.
    linearisation
        ∂f/∂x along the solution, ``t [s] → (2m, 2m)``.
    breaks : (K + 1,) [s]
        The mesh nodes (the torque is smooth between them).
    rtol, atol
        Integration tolerances of the interval replays.
    max_growth
        Largest growth of a segment [1].
    defects
        Whether to replay every interval from the solution's own state for the defects
        and Eq. (1)'s prediction (K integrations); without, ``defects`` is (2m, 0) and
        ``max_defect``, ``predicted_error`` are NaN.

    Returns
    -------
    ReplayGrowth
    """
    X = result.state(breaks)
    K = breaks.size - 1
    n = X.shape[0]
    d = np.empty((n, K if defects else 0))
    rates = np.empty((K, n, n))
    rate = -np.inf
    for k in range(K):
        a, b = float(breaks[k]), float(breaks[k + 1])
        if defects:
            sol = solve_ivp(rhs, (a, b), X[:, k], method="DOP853", rtol=rtol, atol=atol)
            d[:, k] = (sol.y[:, -1] if sol.success else np.full(n, np.nan)) - X[:, k + 1]
        fx = linearisation(0.5 * (a + b))
        rate = max(rate, float(np.max(np.linalg.eigvals(fx).real)))
        rates[k] = fx * (b - a)
    transitions = expm_stack(rates)  # Φ(t_{k+1}, t_k) ≈ exp(∂f/∂x(t_mid) h)
    # Eq. (1) backwards, and the growth since the segment's start forwards
    predicted = np.zeros(n)
    total = np.eye(n)
    for k in range(K - 1, -1, -1):
        if defects:
            predicted += total @ d[:, k]
        total = total @ transitions[k]
    starts = [0]
    since = np.eye(n)
    for k in range(K):
        since = transitions[k] @ since
        if k > starts[-1] and np.linalg.norm(since, 2) > max_growth:
            starts.append(k)
            since = transitions[k].copy()
    return ReplayGrowth(
        defects=d,
        max_defect=float(np.nanmax(np.abs(d))) if defects and K else np.nan if K else 0.0,
        growth=float(np.linalg.norm(total, 2)),
        unstable_rate=rate,
        predicted_error=float(np.max(np.abs(predicted))) if defects else np.nan,
        starts=np.asarray(starts, dtype=int),
    )


def segment_replay(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    result: Trajectory,
    breaks: np.ndarray,
    starts: np.ndarray,
    final_state: np.ndarray,
    rtol: float,
    atol: float,
    target: np.ndarray | None = None,
    grid: np.ndarray | None = None,
) -> tuple[float, np.ndarray | None]:
    """The replays restarted at ``breaks[starts]``: largest end error, states on ``grid``.

    Each segment runs, interval by interval (DOP853), from the solution's state at its
    first node to its last node, and is compared with the solution's state there; the
    last one with ``target`` (default: the solution's x(t_f)).  With one segment this is
    the error of ``final_state``, the end of the replay from x₀, against ``target``, and
    nothing is integrated.

    Returns
    -------
    error : float [rad, rad/s, m, m/s]
        The largest end error of a segment (inf when an integration failed).
    states : (2m, G) array or None
        The segmented replay's states on ``grid`` (each point from the segment holding
        it; dense output); None with one segment or without ``grid``.
    """
    target = result.state(breaks[-1]) if target is None else np.asarray(target)
    if starts.size == 1:
        return float(np.max(np.abs(final_state - target))), None
    ends = np.append(starts[1:], breaks.size - 1)
    dense = grid is not None
    pieces = []
    worst = 0.0
    for a, b in zip(starts, ends, strict=True):
        x = result.state(breaks[a])
        for k in range(a, b):
            sol = solve_ivp(
                rhs,
                (breaks[k], breaks[k + 1]),
                x,
                method="DOP853",
                rtol=rtol,
                atol=atol,
                dense_output=dense,
            )
            if not sol.success:
                return np.inf, None
            pieces.append(sol.sol)
            x = sol.y[:, -1]
        end = target if b == breaks.size - 1 else result.state(breaks[b])
        worst = max(worst, float(np.max(np.abs(x - end))))
    if not dense:
        return worst, None
    # the interval holding each grid point, as in replay_from (a segment's last node
    # belongs to the next segment)
    k = np.clip(np.searchsorted(breaks, grid, side="right") - 1, 0, breaks.size - 2)
    xs = np.empty((final_state.size, grid.size))
    for i in np.unique(k):
        sel = k == i
        xs[:, sel] = pieces[i](grid[sel])
    return worst, xs


def segment_error(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    result: Trajectory,
    breaks: np.ndarray,
    starts: np.ndarray,
    final_state: np.ndarray,
    rtol: float,
    atol: float,
    target: np.ndarray | None = None,
) -> float:
    """The largest end error of the replays restarted at ``breaks[starts]`` [rad, rad/s]
    (:func:`segment_replay` without states)."""
    return segment_replay(rhs, result, breaks, starts, final_state, rtol, atol, target)[0]


@dataclass
class SegmentedReplay:
    """The package's replay criterion applied to one solution (module docstring).

    Attributes
    ----------
    growth : ReplayGrowth
        The linearised growth, the segments' starts (and the defects where measured).
    segment_error : float [rad, rad/s, m, m/s]
        The largest end error of the segments: the plain replay's final error when there
        is one segment.
    max_growth : float [1]
        The largest growth of a segment the replay was cut for.
    states : (2m, G) array or None
        The segmented replay's states on the grid asked for (None: one segment, whose
        states are the replay from x₀'s, or no grid asked for).
    """

    growth: ReplayGrowth
    segment_error: float
    max_growth: float = SEGMENT_GROWTH
    states: np.ndarray | None = None

    @property
    def segments(self) -> int:
        """Replay segments (1: the plain replay from x₀)."""
        return int(self.growth.starts.size)

    def fields(self) -> dict:
        """The keyword fields of a :class:`~maxload.verification.Verification`."""
        g = self.growth
        return {
            "segment_error": self.segment_error,
            "segments": self.segments,
            "growth": g.growth,
            "unstable_rate": g.unstable_rate,
            "predicted_error": g.predicted_error,
            "max_defect": g.max_defect,
        }

    def describe(self, tolerance: float, final_error: float) -> str:
        """The verification message's clause on the replay."""
        n = self.segments
        g = self.growth
        predicted = "" if np.isnan(g.predicted_error) else f", predicted {g.predicted_error:.2e}"
        return (
            f"replay error {self.segment_error:.2e} (≤ {tolerance:g}) over {n} segment"
            f"{'s' if n > 1 else ''} of growth ≤ {self.max_growth:g} (from x₀ to t_f: "
            f"{final_error:.2e}{predicted}, growth {g.growth:.3g})"
        )


def segmented_replay(
    result: Trajectory,
    rhs: Callable[[float, np.ndarray], np.ndarray],
    linearisation: Callable[[float], np.ndarray],
    breaks: np.ndarray,
    final_state: np.ndarray,
    rtol: float,
    atol: float,
    *,
    target: np.ndarray | None = None,
    defects: bool = True,
    max_growth: float = SEGMENT_GROWTH,
    grid: np.ndarray | None = None,
) -> SegmentedReplay:
    """The segmented replay of a solution whose replay from x₀ ended at ``final_state``.

    The one implementation of the criterion for both methods: :func:`replay_growth`
    places the segments, :func:`segment_replay` replays them (with one segment it is the
    replay from x₀ already done, ``final_state`` against ``target``, so nothing more is
    integrated) and gives their states on ``grid`` when asked.  Arguments as there.
    """
    growth = replay_growth(
        result, rhs, linearisation, breaks, rtol, atol, max_growth, defects=defects
    )
    error, states = segment_replay(
        rhs, result, breaks, growth.starts, final_state, rtol, atol, target, grid
    )
    return SegmentedReplay(growth, error, max_growth, states)


__all__ = [
    "SEGMENT_GROWTH",
    "Replay",
    "ReplayGrowth",
    "SegmentedReplay",
    "expm_stack",
    "replay_from",
    "replay_growth",
    "segment_error",
    "segment_replay",
    "segmented_replay",
]
