"""Certification of the payload search against the direct method (``certify=True``).

After the Fig. 1 search, :func:`certify_search` compares its payload with the direct NLP's
limit; when that is more than :data:`CERTIFY_GAP` (or the accuracy e) above, the
indirect search resumes upward from the direct solution (a bisection between the two,
each probe also tried from a guess built from the direct solution), and the result
reports both figures, the gap left and its cause (joint limits only the NLP keeps,
the base drive, the solver, or a mix).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from maxload.search.bracket import GRID_DECIMALS, Fig1Bracket
from maxload.search.direct_start import Prober
from maxload.search.outcomes import BASE_OVER, INFEASIBLE, UNPROVEN
from maxload.search.proofs import (
    describe_limits_left,
    limits_only_the_nlp_keeps,
    stiffness_note,
)

if TYPE_CHECKING:
    from maxload.search.proofs import DirectLimit

log = logging.getLogger(__name__)

#: certify: a direct limit more than this fraction above the indirect result resumes the
#: search and is reported as a gap [1].
CERTIFY_GAP = 0.02
#: certify: the resumed bisection between the indirect result and the direct limit ends
#: when its bracket is at most this many accuracies e wide [1].
CERTIFY_WIDTH = 0.25


def certify_search(direct: DirectLimit, bracket: Fig1Bracket, prober: Prober | None) -> dict:
    """Compare with the direct method, resume upward from it, and explain what gap is left.

    Parameters
    ----------
    direct
        The search's direct limit.
    bracket
        The finished Fig. 1 bracket (its best solution and probes).
    prober
        The search's oracle; its ``at(mp, resumed=True)`` probes the resumed bisection.

    Returns
    -------
    dict
        The :class:`~maxload.search.outcomes.PayloadResult` fields of the certificate:
        ``direct_payload``, ``gap``, ``gap_relative``, ``certified``, ``gap_cause``,
        ``gap_message`` (and the direct solution and its multistart figures).
    """
    probes = bracket.history
    e = bracket.accuracy
    indirect = bracket.best
    d = direct.update(bracket.solution)
    if d is None:
        return {
            "certified": False,
            "gap_cause": "direct method failed",
            "gap_message": "not certified: the direct method did not converge",
        }
    resumed_from = len(probes)
    if direct.payload > indirect * (1.0 + CERTIFY_GAP) or direct.payload - indirect > e:
        log.info(
            "certify: direct %.4g kg > indirect %.4g kg; resuming from the direct solution",
            direct.payload,
            indirect,
        )
        # bisection between the indirect result and the direct limit, from the top down:
        # each probe warm-started from the best TPBVP solution, then from the direct one
        lo, hi = indirect, direct.payload
        trial = round(hi - 0.5 * e, GRID_DECIMALS)
        while trial > lo and hi - lo > CERTIFY_WIDTH * e:
            if prober.at(trial, resumed=True):
                lo = trial
            else:
                hi = trial
            trial = round(0.5 * (lo + hi), GRID_DECIMALS)
    payload = bracket.best
    gap = float(direct.payload - payload)
    rel = gap / payload
    out = {
        "direct_payload": direct.payload,
        "direct": direct.result,
        "direct_starts": direct.starts,
        "direct_spread": direct.spread,
        "gap": gap,
        "gap_relative": rel,
    }
    left = limits_only_the_nlp_keeps(bracket.verification, direct.result)
    if rel <= CERTIFY_GAP and left:
        out.update(
            certified=False,
            gap_cause="joint limits",
            gap_message=(
                f"not certified: within {100 * CERTIFY_GAP:g} % ({100 * rel:+.2f} %) of "
                f"{direct.claim}, {direct.payload:.4g} kg, but that NLP keeps the URDF's joint "
                f"limits and this TPBVP answer leaves them ({describe_limits_left(left)}): "
                'the two answer different problems ([limits] indirect = "penalty" brings '
                "the TPBVP's closer)"
            ),
        )
        return out
    if rel <= CERTIFY_GAP:
        gained = (
            f" (the resumed search gained {payload - indirect:.3g} kg)"
            if payload > indirect
            else ""
        )
        out.update(
            certified=True,
            gap_cause=None,
            gap_message=(
                f"certified: within {100 * CERTIFY_GAP:g} % ({100 * rel:+.2f} %) of "
                f"{direct.claim}, {direct.payload:.4g} kg{gained}"
            ),
        )
        return out
    above = [
        p
        for p in probes
        if not p.feasible and payload < p.value <= direct.bound and p.outcome != INFEASIBLE
    ]
    outcomes = {p.outcome for p in above}
    resumed = len(probes) - resumed_from
    if above and outcomes == {BASE_OVER}:
        cause = "base drive"
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg: "
            f"every probe above {payload:.4g} kg ({len(above)}, {resumed} of them resumed from "
            "the direct solution) converged and failed only the base-drive check. "
        )
        if direct.task.solver.base_constraint == "pmp":
            text += (
                "The base bound is a constraint of the TPBVP, but along these motions some "
                "states admit no torque that keeps the base force within it"
            )
        else:
            text += (
                "The base drive is a path constraint of the direct NLP but only a post-check "
                "of the TPBVP, whose penalty-optimal motion does not keep the base force "
                "within its bound; more solver effort cannot close this gap"
            )
    elif above and outcomes <= set(UNPROVEN):
        cause = "solver"
        n_retries = sum(p.retries for p in above)
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg: "
            f"the TPBVP did not converge or verify above {payload:.4g} kg ({len(above)} probes, "
            f"{n_retries} retries); the limit of the indirect method here is the solver's"
        ) + stiffness_note(direct.task, bracket.solution)
    else:
        cause = "mixed"
        counts = {o: sum(p.outcome == o for p in above) for o in sorted(outcomes)}
        text = (
            f"gap {gap:.3g} kg ({100 * rel:.1f} %) to the direct limit {direct.payload:.4g} kg; "
            "probes above the result: " + ", ".join(f"{n} {o}" for o, n in counts.items())
        )
    out.update(certified=False, gap_cause=cause, gap_message="not certified: " + text)
    return out


__all__ = ["CERTIFY_GAP", "CERTIFY_WIDTH", "certify_search"]
