"""The record of a multistarted direct solve: every local optimum found, and what they claim.

The maximum-payload NLP (:mod:`maxload.direct.transcription`) is not convex: IPOPT
finds a local optimum near its guess, and different guesses end in different
basins (on ``puma-track`` the straight-line guess gives one folding of the arm,
guesses through other mid-course configurations others).
:func:`maxload.direct.multistart.multistart_direct` solves from k guesses and keeps
the best; this module holds what it records (:class:`LocalOptimum`,
:class:`MultistartRecord`, on :attr:`maxload.direct.solve.DirectResult.multistart`)
and the one wording of what a direct limit is (:func:`direct_claim`): the best of
k local optima, never a bound on the true maximum.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maxload.errors import InvalidValueError

#: Relative payload difference below which two local optima count as one basin [1].
SAME_BASIN = 1e-3

#: The multistart solver :func:`maxload.direct.solve.max_payload_direct` hands
#: ``starts`` > 1 to, registered by :mod:`maxload.direct.multistart` (which imports
#: the solve module, so that one cannot import it).
_MULTISTART: Callable[..., Any] | None = None


def register_multistart(solver: Callable[..., Any]) -> None:
    """Make ``solver`` the multistart of ``max_payload_direct(..., starts=k > 1)``."""
    global _MULTISTART
    _MULTISTART = solver


def multistart_solver() -> Callable[..., Any]:
    """The registered multistart solver (``import maxload.direct`` registers it)."""
    if _MULTISTART is None:  # pragma: no cover - maxload.direct imports the multistart
        raise RuntimeError("maxload.direct.multistart is not imported")
    return _MULTISTART


def check_starts(starts: object, fewest: int = 1, name: str = "starts") -> int:
    """``starts`` as an int ≥ ``fewest``, or an :class:`InvalidValueError` naming ``name``."""
    if (
        isinstance(starts, bool)
        or not isinstance(starts, int | np.integer)
        or int(starts) < max(1, fewest)
    ):
        raise InvalidValueError(name, starts, f"an integer ≥ {max(1, fewest)}")
    return int(starts)


def direct_claim(starts: int) -> str:
    """What a direct limit found from ``starts`` guesses is, in words.

    ``"one local optimum of the direct NLP"`` (k = 1) or ``"the best of k local
    optima of the direct NLP"``: the NLP is solved by a local method, so its
    maximum bounds the true one only as far as that optimum is global.
    """
    k = int(starts)
    if k <= 1:
        return "one local optimum of the direct NLP"
    return f"the best of {k} local optima of the direct NLP"


@dataclass(frozen=True)
class LocalOptimum:
    """One solve of a multistart: its start, its mesh and where IPOPT ended.

    Attributes
    ----------
    label : str
        The start: ``"straight line"`` (the quintic rest-to-rest guess),
        ``"min-cost"``, ``"guess i"`` (the caller's), ``"via i"`` (a spline through a
        via configuration at t_f / 2).
    stage : str
        ``"coarse"`` (the screening mesh) or ``"fine"`` (the task's mesh).
    nodes : int
        Mesh nodes of the solve.
    payload : float [kg]
        m_p where IPOPT stopped (a local maximum when ``success``).
    success : bool
    status : int
        :attr:`~maxload.direct.solve.DirectResult.status`.
    message : str
        IPOPT's return status (or why the start was not solved).
    iterations : int
    time : float [s]
        Wall time of the solve (in the process that ran it).
    process_time : float [s]
        Its processor time there (what it costs on an unloaded machine).
    via : tuple of float or None [rad or m]
        The via configuration of a ``"via"`` start.
    """

    label: str
    stage: str
    nodes: int
    payload: float
    success: bool
    status: int
    message: str
    iterations: int
    time: float
    process_time: float = math.nan
    via: tuple[float, ...] | None = None

    def summary(self) -> dict:
        """JSON-friendly dict."""
        out = {
            "label": self.label,
            "stage": self.stage,
            "nodes": int(self.nodes),
            "payload": float(self.payload),
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "iterations": int(self.iterations),
            "time": float(self.time),
            "process_time": float(self.process_time),
        }
        if self.via is not None:
            out["via"] = [float(x) for x in self.via]
        return out


@dataclass
class MultistartRecord:
    """Every local optimum of a multistarted direct solve (scipy-style record).

    Attributes
    ----------
    starts : int
        k, the number of guesses.
    seed : int
        Seed of the via configurations' generator.
    nodes, coarse_nodes : int
        The task's mesh and the screening mesh (equal when no screening).
    optima : list of LocalOptimum
        Every solve, in start order: the screening solves, then the refined ones.
    best : str
        Label of the start the returned solution came from.
    time : float [s]
        Wall time of the whole multistart.
    executor : str
        Where the solves ran: ``"serial"`` or the executor's class name.
    """

    starts: int
    seed: int
    nodes: int
    coarse_nodes: int
    optima: list[LocalOptimum] = field(default_factory=list)
    best: str = ""
    time: float = 0.0
    executor: str = "serial"

    def stage(self, stage: str) -> list[LocalOptimum]:
        """The solves of one stage (``"coarse"`` or ``"fine"``)."""
        return [o for o in self.optima if o.stage == stage]

    def payloads(self, stage: str = "fine") -> list[float]:
        """The converged payloads of a stage [kg], in start order."""
        return [float(o.payload) for o in self.stage(stage) if o.success]

    def spread(self, stage: str = "fine") -> float:
        """Largest minus smallest converged payload of a stage [kg] (nan when none)."""
        p = self.payloads(stage)
        return float(max(p) - min(p)) if p else math.nan

    def basins(self, stage: str = "coarse") -> list[float]:
        """The distinct converged payloads of a stage, largest first [kg].

        Payloads within :data:`SAME_BASIN` (relative) of a larger one count as the
        same local optimum.
        """
        out: list[float] = []
        for p in sorted(self.payloads(stage), reverse=True):
            if not out or out[-1] - p > SAME_BASIN * max(abs(out[-1]), 1.0):
                out.append(p)
        return out

    @property
    def claim(self) -> str:
        """:func:`direct_claim` of :attr:`starts`."""
        return direct_claim(self.starts)

    def summary(self) -> dict:
        """JSON-friendly dict: k, the spreads, the basins and every local optimum."""

        def num(x: float) -> float | None:
            return None if math.isnan(x) else float(x)

        return {
            "starts": int(self.starts),
            "seed": int(self.seed),
            "claim": self.claim,
            "nodes": int(self.nodes),
            "coarse_nodes": int(self.coarse_nodes),
            "best": self.best,
            "spread": num(self.spread("fine")),
            "coarse_spread": num(self.spread("coarse")),
            "coarse_basins": self.basins("coarse"),
            "time": float(self.time),
            "executor": self.executor,
            "optima": [o.summary() for o in self.optima],
        }


__all__ = [
    "SAME_BASIN",
    "LocalOptimum",
    "MultistartRecord",
    "check_starts",
    "direct_claim",
    "multistart_solver",
    "register_multistart",
]
