"""What an open-loop replay of a direct solution can show on an open-loop unstable arm.

A replay (:func:`maxload.verification.verify_direct`) drives the true dynamics, open
loop, with the torque the transcription assumes, from x₀.  It leaves the discrete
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

The package's criterion (:func:`replay_segments`): the replay restarts from the solution's
own state wherever the linearised growth since the last restart would exceed
:data:`SEGMENT_GROWTH`, and every segment must end within the tolerance of the solution.
On an arm whose growth over the whole motion stays below it (Cases 1 and 2: 12 and 20)
this is the plain replay from x₀.  On an unstable one it asks of each stretch what the
plain replay asks of a stable arm: that the defects, amplified by at most
:data:`SEGMENT_GROWTH`, stay below the tolerance; and it still integrates the true
dynamics open loop over every stretch, so a solution whose torques do not produce its
motion fails there.  (1) is reported beside it (``predicted_error``) for the comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

if TYPE_CHECKING:
    from collections.abc import Callable

    from maxload.direct.solve import DirectResult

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
class ReplayGrowth:
    """The defects of a direct solution and their linearised growth (module docstring).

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
    result: DirectResult,
    rhs: Callable[[float, np.ndarray], np.ndarray],
    jacobian: Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    breaks: np.ndarray,
    rtol: float,
    atol: float,
    max_growth: float = SEGMENT_GROWTH,
) -> ReplayGrowth:
    """Defects, transition matrices and replay segments of a direct solution.

    Parameters
    ----------
    result
        The direct solution (its ``state`` and ``torque`` interpolants).
    rhs
        ẋ = f(t, x) with the solution's torque, ``(t [s], x (2m,)) → (2m,)``.
    jacobian
        ∂f/∂x ``(t [s], x (2m,), u (m,)) → (2m, 2m)``.
    breaks : (K + 1,) [s]
        The mesh nodes (the torque is smooth between them).
    rtol, atol
        Integration tolerances of the interval replays.
    max_growth
        Largest growth of a segment [1].

    Returns
    -------
    ReplayGrowth
    """
    X = result.state(breaks)
    K = breaks.size - 1
    n = X.shape[0]
    defects = np.empty((n, K))
    rates = np.empty((K, n, n))
    rate = -np.inf
    for k in range(K):
        a, b = float(breaks[k]), float(breaks[k + 1])
        sol = solve_ivp(rhs, (a, b), X[:, k], method="DOP853", rtol=rtol, atol=atol)
        defects[:, k] = (sol.y[:, -1] if sol.success else np.full(n, np.nan)) - X[:, k + 1]
        mid = 0.5 * (a + b)
        fx = jacobian(mid, result.state(mid), result.torque(mid))
        rate = max(rate, float(np.max(np.linalg.eigvals(fx).real)))
        rates[k] = fx * (b - a)
    transitions = expm_stack(rates)  # Φ(t_{k+1}, t_k) ≈ exp(∂f/∂x(t_mid) h)
    # Eq. (1) backwards, and the growth since the segment's start forwards
    predicted = np.zeros(n)
    total = np.eye(n)
    for k in range(K - 1, -1, -1):
        predicted += total @ defects[:, k]
        total = total @ transitions[k]
    starts = [0]
    since = np.eye(n)
    for k in range(K):
        since = transitions[k] @ since
        if k > starts[-1] and np.linalg.norm(since, 2) > max_growth:
            starts.append(k)
            since = transitions[k].copy()
    return ReplayGrowth(
        defects=defects,
        max_defect=float(np.nanmax(np.abs(defects))) if K else 0.0,
        growth=float(np.linalg.norm(total, 2)),
        unstable_rate=rate,
        predicted_error=float(np.max(np.abs(predicted))),
        starts=np.asarray(starts, dtype=int),
    )


def segment_error(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    result: DirectResult,
    breaks: np.ndarray,
    starts: np.ndarray,
    final_state: np.ndarray,
    rtol: float,
    atol: float,
) -> float:
    """The largest end error of the replays restarted at ``breaks[starts]`` [rad, rad/s].

    Each segment runs, interval by interval (DOP853), from the solution's state at its
    first node to its last node; with one segment this is the error of ``final_state``,
    the end of the replay from x₀, against x(t_f).
    """
    if starts.size == 1:
        return float(np.max(np.abs(final_state - result.state(breaks[-1]))))
    ends = np.append(starts[1:], breaks.size - 1)
    worst = 0.0
    for a, b in zip(starts, ends, strict=True):
        x = result.state(breaks[a])
        for k in range(a, b):
            sol = solve_ivp(
                rhs, (breaks[k], breaks[k + 1]), x, method="DOP853", rtol=rtol, atol=atol
            )
            if not sol.success:
                return np.inf
            x = sol.y[:, -1]
        worst = max(worst, float(np.max(np.abs(x - result.state(breaks[b])))))
    return worst


__all__ = ["SEGMENT_GROWTH", "ReplayGrowth", "expm_stack", "replay_growth", "segment_error"]
