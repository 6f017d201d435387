"""The direct-bracketing start of the payload search: probes from the direct limit down.

:func:`direct_bracket` is what ``bracketing="direct"`` (and ``"auto"`` in a robust,
certified search) does before Fig. 1's loop takes over: one probe on Fig. 1's final
grid just below the direct maximum, from the direct solution there, then down the
grid in doubling steps until a probe is feasible.  Each "direct guess" there is built from
the best local optimum of a multistarted direct limit (:func:`default_direct_starts`,
:attr:`maxload.search.proofs.DirectLimit.guess_start`).
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Protocol

from maxload.search.bracket import GRID_DECIMALS, grid_step

if TYPE_CHECKING:
    from maxload.search.proofs import DirectLimit
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Tolerance of grid and bound comparisons [kg].
GRID_TOLERANCE = 1e-9
#: k of the direct multistart by default when the base drive is bounded inside the PMP [1]
#: (:func:`default_direct_starts`; BENCHMARKS.md, "Case 2: the search in the best basin").
BASE_DRIVE_STARTS = 32


def default_direct_starts(task: Task) -> int:
    """k of the search's direct multistart when the caller gives none [1].

    :data:`BASE_DRIVE_STARTS` when the task bounds its base drive inside the PMP
    (``[base_actuators]`` with ``[solver] base_constraint = "pmp"``), else 1.

    With the base force a mixed control–state constraint, the direct NLP's optimum
    keeps the arm's reaction on the base at the drive's bound, and different foldings
    of the arm do that: different local optima (puma-track, 32 starts: 5 coarse basins,
    the best refined 0.93 kg above the straight line's).  The TPBVP then reaches only
    the basin its direct guess starts in, and with one start the search spends its
    probes above that basin's limit, where each fails after solve_bvp's time or node
    limit (the multistart costs ≈ 14 one-start direct solves, a failed probe there
    several times more).  Without a bounded base drive (or under the paper's
    post-check, where the TPBVP and the NLP are different problems) one start.
    """
    bounded = getattr(task, "base_actuators", None) is not None
    return BASE_DRIVE_STARTS if bounded and task.solver.base_constraint == "pmp" else 1


class Prober(Protocol):
    """The feasibility oracle of the search (``payload._Prober``)."""

    def at(self, mp: float, **kwargs) -> bool:
        """Probe ``mp`` [kg] (``first=``: the first attempt, ``scout=``); True when feasible."""
        ...


def direct_bracket(
    direct: DirectLimit,
    mp_min: float,
    jump: float,
    e: float,
    mp_max: float,
    prober: Prober,
) -> bool:
    """The direct-bracketing start of the payload search; True when it found the bracket.

    Probes the largest point of Fig. 1's final grid at or below the direct maximum
    (from the direct solution there), and, when that is feasible, records the
    next grid point as infeasible by proof.  When it is not, grid points 2, 4,
    8, ... steps lower are probed until one is feasible, each from the min-cost
    direct solution at its payload; the Fig. 1 loop then continues from it,
    warm-started, between it and the lowest failure above (False when none down
    to m_p,min is feasible: Fig. 1 then starts at m_p,min).

    A probe that does not converge from its direct guess also sends the search
    lower (it used to hand over to Fig. 1 from m_p,min at once): on the real arms
    the TPBVP near the direct limit does not converge from any guess measured,
    and Fig. 1 from m_p,min then spends its probes far below the limit (UR5: m_p,min
    0.5 kg, a limit near 30 kg).
    """
    if direct.update() is None:
        return False
    h = grid_step(jump, e)
    # at most what the NLP itself carries: the proof bound adds a Richardson estimate and a
    # margin to it (UR5: 30.006 kg on 100 nodes, bound 30.21 kg), and at a payload above the
    # NLP's own maximum the min-cost NLP has no solution to start from
    top = min(direct.payload, direct.bound, mp_max)
    k = math.floor((top - mp_min) / h + GRID_TOLERANCE)
    if k < 1:
        return False
    trial = round(mp_min + k * h, GRID_DECIMALS)
    log.info(
        "direct bracketing: direct maximum %.5g kg (%s; proof bound %.5g kg), first probe %.5g kg",
        direct.payload,
        getattr(direct, "claim", "the direct NLP"),
        direct.bound,
        trial,
    )
    # Each probe here from the direct solution at its payload and without retries: a failure
    # only sends the search lower, and the one that ends up bounding the bracket is
    # confirmed from the best solution, with retries, by the Fig. 1 loop that takes over.
    if prober.at(trial, first="direct guess", scout=True):
        # the lowest grid point above the proof bound (the next one, unless the NLP's own
        # maximum is more than a grid step below its bound): Fig. 1 bisects up to it
        j = math.floor((direct.bound - mp_min) / h + GRID_TOLERANCE) + 1
        above = round(mp_min + max(j, k + 1) * h, GRID_DECIMALS)
        if above <= mp_max:
            prober.at(above, first="proof")
        return True
    # Down from the direct limit in doubling steps of the grid after any failure.
    step = 2
    while k - step >= 1:
        lower = round(mp_min + (k - step) * h, GRID_DECIMALS)
        if prober.at(lower, first="direct guess", scout=True):
            return True
        step *= 2
    return False
