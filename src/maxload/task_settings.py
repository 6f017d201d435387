"""The settings tables of a task: Eq. 33's accuracy, the search, solve_bvp, the direct NLP.

Plain frozen values read by :func:`maxload.task.task_from_dict`; re-exported by
:mod:`maxload.task`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Rules for the base drive's bound (``[solver] base_constraint``): a constraint of the
#: minimum principle, or the paper's check after solving.
BASE_CONSTRAINTS = ("pmp", "post-check")


@dataclass(frozen=True)
class Accuracy:
    """Eq. 33 settings: weights W_p, W_v (m,) and tolerance ε."""

    Wp: np.ndarray
    Wv: np.ndarray
    epsilon: float = 1e-4


@dataclass(frozen=True)
class SearchSettings:
    """Settings of the Fig. 1 search.

    Attributes
    ----------
    payload_min : float [kg]
        m_p,min, the first payload tried.
    accuracy : float [kg]
        e, the width of the final feasible/infeasible bracket.
    step : float [kg]
        First jump of the payload.
    payload_max : float [kg]
        Give up growing beyond this.
    final_time_max : float or None [s]
        t_f,max of the minimum-time search (default: the task's t_f).
    time_accuracy, time_step : float [s]
        Bracket width and first jump of the minimum-time search.
    """

    payload_min: float = 0.0
    accuracy: float = 0.1
    step: float = 2.0
    payload_max: float = 1000.0
    final_time_max: float | None = None
    time_accuracy: float = 0.005
    time_step: float = 0.1


@dataclass(frozen=True)
class SolverSettings:
    """solve_bvp settings.

    Attributes
    ----------
    tol : float
        Relative collocation residual tolerance (solve_bvp's ``tol``).
    max_nodes : int
        Largest mesh.
    bound_sensitivity : bool
        Costate equation with the active-bound term (see :mod:`maxload.indirect.pmp`).
    base_constraint : str
        How the base drive's bound (``[base_actuators]``) is treated, one of
        :data:`BASE_CONSTRAINTS`: ``"pmp"`` (the default) makes it a mixed
        control–state constraint of the minimum principle, so the TPBVP's optimum
        keeps the base force within its bound; ``"post-check"`` is the paper's rule:
        the TPBVP ignores it and the search rejects a solution whose base force
        leaves it (see :mod:`maxload.indirect.pmp`).
    warm_nodes : int
        Warm starts are coarsened to at most this many nodes.  30 by default:
        solve_bvp refines a coarse guess where it needs to, and a fine one costs
        every Newton iteration (Fig. 1 on Case 1: 4.5 s at 300, 3.2 s at 60; with
        the 21-node cold start, 90.7k → 54.1k right-hand-side node evaluations
        from 60 to 30, on puma-track 49.0k → 39.0k; the same brackets).
    """

    tol: float = 1e-3
    max_nodes: int = 1_000
    bound_sensitivity: bool = True
    warm_nodes: int = 30
    base_constraint: str = "pmp"


@dataclass(frozen=True)
class DirectSettings:
    """Settings of the direct NLP (``[direct]`` table; :mod:`maxload.direct.limits`).

    Attributes
    ----------
    position_limits : bool
        Bound the arm's positions by the URDF's ``<limit lower upper>`` at every point.
    velocity_limits : bool
        Bound its speeds by ``<limit velocity>`` where the URDF gives one.
    """

    position_limits: bool = True
    velocity_limits: bool = True


__all__ = ["BASE_CONSTRAINTS", "Accuracy", "DirectSettings", "SearchSettings", "SolverSettings"]
