"""Warm starts between the two methods: a TPBVP guess from a direct solution, and back.

The indirect method (:mod:`maxload.indirect`) knows nothing of the direct one;
a :class:`~maxload.direct.solve.DirectResult` offers itself as a guess through its
``tpbvp_guess(problem)`` method, which calls :func:`guess_from_direct` here.
:func:`transcription_guess` is the other way: the NLP's starting point from a TPBVP
solution, another direct solution, or the quintic rest-to-rest motion.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maxload.base_motion import quintic
from maxload.errors import InvalidValueError
from maxload.indirect.bvp import TPBVPResult, solution_control
from maxload.indirect.pmp import PMPProblem, build_problem
from maxload.trajectory import Trajectory, same_time

#: Nodes of a guess built from a direct solution (:func:`guess_from_direct`).
DIRECT_GUESS_NODES = 41


def transcription_guess(prob: Any, warm_start: Trajectory | None = None) -> np.ndarray:
    """w₀ of a transcription: the rest-to-rest quintic from x₀ to x_f at m_p,min, or a solution.

    ``prob`` is the :class:`~maxload.direct.transcription.DirectTranscription` (not
    imported here: it imports this module).

    A :class:`~maxload.indirect.bvp.TPBVPResult` is interpolated with solve_bvp's
    interpolant; its torque (Eq. 32) is turned into accelerations by the
    reduced dynamics at its payload.  A
    :class:`~maxload.direct.solve.DirectResult` (``kind == "direct"``: another
    mesh or scheme) is interpolated by its ``state`` and ``acceleration``.
    """
    task, m, t = prob.task, prob.m, prob.t
    if warm_start is None:
        s, ds, dds = quintic(t, prob.final_time)
        q0, qf = task.x0[:m], task.xf[:m]
        d = (qf - q0)[:, None]
        return prob.pack(task.search.payload_min, q0[:, None] + d * s, d * ds, d * dds)
    if isinstance(warm_start, Trajectory) and warm_start.kind == "direct":
        x = warm_start.state(t)
        return prob.pack(warm_start.payload, x[:m], x[m:], warm_start.acceleration(t))
    if isinstance(warm_start, TPBVPResult):
        if not same_time(warm_start.final_time, prob.final_time):
            raise InvalidValueError(
                "warm_start.final_time", warm_start.final_time, f"{prob.final_time} s"
            )
        y = warm_start.raw.sol(t)
        q, v = y[:m], y[m : 2 * m]
        u = solution_control(task, warm_start, t)
        problem = build_problem(task, warm_start.payload)
        a = problem.dynamics.evaluate(t, q, v, u, derivatives=False).a
        return prob.pack(warm_start.payload, q, v, a)
    raise InvalidValueError(
        "warm_start", type(warm_start).__name__, "a TPBVPResult, a DirectResult or None"
    )


def guess_from_direct(
    problem: PMPProblem, direct: Trajectory, nodes: int = DIRECT_GUESS_NODES
) -> tuple[np.ndarray, np.ndarray]:
    """A TPBVP guess ``(t, y)`` (solver scaling) from a direct solution.

    States: the direct solution's cubic Hermite interpolant
    (:meth:`maxload.direct.solve.DirectResult.state`).  Costates, from the control
    law and the costate equation along that motion:

    * ψ₂ so that Eq. 31's unconstrained torque equals the direct torque,
      −R⁻¹ Zᵀ ψ₂ = u, i.e. ψ₂ = −Z⁻ᵀ R u (on saturated arcs the torque then
      sits exactly on its bound);
    * ψ₁ from ψ̇₂ = −∂H/∂v (Eq. 30), which is linear in ψ₁: ψ₁ = −ψ̇₂ −
      ∂H/∂v|_{ψ₁=0}, with ψ̇₂ by finite differences on the mesh.

    The alternative, integrating the costate equations backwards along the
    direct motion (trapezoidal rule, terminal costate fitted to the stationarity
    condition at the unsaturated nodes), was measured and converged less often
    (Case 1 at 10 and 23.875 kg: 0 of 2 against 2 of 2; puma-track: 2 of 2 both).
    The NLP's multipliers are no costates here: the direct method maximises the
    payload, it does not minimise Eq. 11's cost.

    Parameters
    ----------
    problem
        The PMP problem at the payload to solve (its weights and scaling).
    direct : maxload.direct.solve.DirectResult
        A direct solution (at that payload or near it).
    nodes
        Uniform mesh nodes of the guess [1].  Coarse is better: ψ̇₂ by finite
        differences on a fine mesh amplifies the kinks of the direct torque, and
        solve_bvp then refines far more (Case 1 at 23.875 kg: 41 nodes → 0.42 s,
        225 nodes; 164 nodes → 1.45 s, 936 nodes).

    Returns
    -------
    t : (nodes,) [s], y : (4m, nodes)
    """
    m = problem.m
    t = np.linspace(0.0, problem.final_time, nodes)
    tt = np.clip(t * direct.final_time / problem.final_time, 0.0, direct.final_time)
    x = direct.state(tt)
    q, v = x[:m], x[m:] * direct.final_time / problem.final_time
    u = direct.torque(tt)
    ev = problem.dynamics.evaluate(t, q, v, u, derivatives=False)
    R = problem.R / problem.scale
    p2 = -np.linalg.solve(np.transpose(ev.Z, (0, 2, 1)), (R @ u).T[:, :, None])[:, :, 0].T
    y = np.vstack([q, v, np.zeros((m, nodes)), p2])
    dp2_at_zero_p1 = problem.rhs(t, y)[3 * m :]
    y[2 * m : 3 * m] = dp2_at_zero_p1 - np.gradient(p2, t, axis=1)
    # the boundary states exactly (the direct solution meets them to its tolerance)
    y[: 2 * m, 0] = problem.x0
    y[: 2 * m, -1] = problem.xf
    return t, y


__all__ = [
    "DIRECT_GUESS_NODES",
    "guess_from_direct",
    "transcription_guess",
]
