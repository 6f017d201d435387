"""The Fig. 1 search as a bracket-state object (paper §4.2).

Fig. 1's rule: start at m_p,min; while the TPBVP at the current payload is
feasible, keep it as the best and grow the payload by the jump Δ; after a
failure go back to the best and halve the jump; stop when the jump is below
the accuracy e.  :class:`Fig1Bracket` holds the state of that search
explicitly — the best feasible value and its solution, the jump, the failures
above the best, the history — and steps it with small methods;
:meth:`Fig1Bracket.run` drives it with a feasibility oracle.  The object knows
nothing of solvers: the oracle evaluates a payload and returns its probe.

Two refinements of the printed rule:

* confirmation (always): when the failure that bounds the bracket was
  warm-started from a smaller payload than the final best, it is tried again
  (``confirm=True`` to the oracle; the robust search then retries) before it is
  accepted; a failure warm-started from the best itself, or proved infeasible,
  is final.  A confirmation that turns out feasible resumes the loop with the
  jump 2e;
* growth (``regrow=True``, the robust search): the jump doubles after every
  feasible probe and halves after every failure, so that a limit many first
  jumps above m_p,min takes a number of probes logarithmic in its size (the
  printed rule keeps the first jump until the first failure).  A trial at or
  above the lowest failure still halves the jump without a probe, so the
  bracket closes as in Fig. 1, and every trial stays on the grid
  m_p,min + k Δ/2^j.  The loop ends, as Fig. 1's, when the jump falls below e,
  which can leave a bracket up to 2e wide; the result's message then says so.
  (Halving on until the bracket is at most e was tried: on Case 1 it puts the
  bracket's upper end below the direct method's proof bound, so the last
  failure cannot be proved and costs retries: 4 retries and ×15 the search time
  for a bracket of 0.0625 instead of 0.125 kg.)  A trial that would reach an
  unproved failure warm-started from below the current best probes that
  failure again from the best (with retries) instead of halving the jump.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from maxload.errors import InvalidValueError
from maxload.search.outcomes import INFEASIBLE, UNPROVEN, Probe

#: Decimals trial values are rounded to, so that the grid m_p,min + k Δ/2^j is exact.
GRID_DECIMALS = 10
#: Tolerance when comparing a trial value with a failed one [kg or s].
VALUE_MATCH = 1e-12
#: Jumps after a confirmation overturned a failure, in units of the accuracy e [1].
RESTART_JUMPS = 2.0
#: Bracketing rules of :func:`maxload.search.payload.max_payload` (:func:`resolve_bracketing`).
BRACKETINGS = ("auto", "fig1", "direct")

#: What an oracle returns: the probe, and the solution and verification to keep
#: when it is the best so far (either may be None).
Evaluation = tuple[Probe, Any, Any]
#: The feasibility oracle of :meth:`Fig1Bracket.run`: ``oracle(value, confirm)``.
Oracle = Callable[[float, bool], Evaluation]
#: Called after every recorded probe with the probe and the bracket (best, failed).
Listener = Callable[[Probe, tuple[float, float]], None]


def grid_step(jump: float, accuracy: float) -> float:
    """The smallest jump of Fig. 1 that is ≥ e: the spacing of its final grid [kg].

    Parameters
    ----------
    jump : float [kg]
        The first jump Δ.
    accuracy : float [kg]
        The accuracy e.
    """
    h = float(jump)
    while h / 2.0 >= accuracy:
        h /= 2.0
    return h


def resolve_bracketing(bracketing: str, robust: bool, certify: bool) -> str:
    """The bracketing rule a search runs: ``"auto"`` resolved, the others as given.

    ``"auto"`` (the default of :func:`~maxload.search.payload.max_payload` and ``maxload solve``) is
    ``"direct"`` for the robust, certified search: certification solves the direct
    NLP anyway, and starting from its limit reaches a limit far above m_p,min in
    a few probes (Case 1: 2 probes instead of 12).  It stays ``"fig1"`` from m_p,min

    * for the plain rule (``robust=False``, ``--plain``): the paper's Fig. 1 exactly;
    * for the uncertified robust search (``certify=False``, ``--no-certify``): the
      search of the paper's reproduction (``examples/reproduce_paper.py``) and of the
      recorded robust searches, which must stay reproducible probe for probe.

    Parameters
    ----------
    bracketing
        One of :data:`BRACKETINGS`.
    robust, certify
        The search's options of the same names.
    """
    if bracketing not in BRACKETINGS:
        expected = " or ".join(f'"{b}"' for b in BRACKETINGS)
        raise InvalidValueError("bracketing", bracketing, expected)
    if bracketing != "auto":
        return bracketing
    return "direct" if robust and certify else "fig1"


class Fig1Bracket:
    """The state of a Fig. 1 search, stepped by small methods.

    Parameters
    ----------
    start : float [kg]
        m_p,min, the first value probed.
    jump : float [kg]
        The first jump Δ.
    accuracy : float [kg]
        The accuracy e: the search stops when the jump is below it.
    ceiling : float [kg]
        payload_max: no trial above it; reaching it feasible ends the search.
    regrow
        Double the jump after every feasible probe (growth; module docstring).
    listener
        Called after every recorded probe with the probe and :attr:`bracket`.

    Attributes
    ----------
    best : float or None [kg]
        The largest feasible value so far.
    solution, verification
        What the oracle returned with the best probe (None after a replayed probe).
    jump : float [kg]
        The current jump.
    failures : dict
        Failed value [kg] → value its probe was warm-started from (None: cold).
    proved : set of float
        Failed values proved infeasible.
    unsolved : set of float
        Failed values whose last probe was a solver failure (not converged or
        verification failed), not a converged answer such as the base drive's.
    history : list of Probe
        Every recorded probe, in order.
    at_ceiling : bool
        A feasible probe reached ``ceiling``.
    regrowing : bool
        A confirmation overturned a failure (the loop resumed with the jump 2e).
    """

    def __init__(
        self,
        start: float,
        jump: float,
        accuracy: float,
        ceiling: float = math.inf,
        *,
        regrow: bool = False,
        listener: Listener | None = None,
    ) -> None:
        self.start = float(start)
        self.first_jump = float(jump)
        self.jump = float(jump)
        self.accuracy = float(accuracy)
        self.ceiling = float(ceiling)
        self.regrow = bool(regrow)
        self.listener = listener
        self.best: float | None = None
        self.solution: Any = None
        self.verification: Any = None
        self.failures: dict[float, float | None] = {}
        self.proved: set[float] = set()
        self.unsolved: set[float] = set()
        self.history: list[Probe] = []
        self.at_ceiling = False
        self.regrowing = False

    def __repr__(self) -> str:
        lo, hi = self.bracket
        return (
            f"Fig1Bracket(bracket=({lo:.6g}, {hi:.6g}), jump={self.jump:.6g}, "
            f"accuracy={self.accuracy:g}, probes={len(self.history)})"
        )

    # ------------------------------------------------------------ state
    @property
    def failed(self) -> float:
        """The smallest failed value above the best [kg] (inf when none)."""
        above = [f for f in self.failures if self.best is None or f > self.best]
        return min(above) if above else math.inf

    @property
    def bracket(self) -> tuple[float, float]:
        """(best feasible, smallest failure above it) [kg]; nan when nothing is feasible."""
        return (self.best if self.best is not None else math.nan, self.failed)

    @property
    def bracket_proved(self) -> bool:
        """The upper end of the bracket is proved infeasible."""
        return self.failed in self.proved

    def record(self, probe: Probe, solution: Any = None, verification: Any = None) -> bool:
        """Add a probe to the history and the bracket; return whether it was feasible.

        A feasible probe becomes the best (with ``solution`` and ``verification``);
        a failed one is kept with the value it was warm-started from.
        """
        self.history.append(probe)
        value = probe.value
        if probe.feasible:
            self.best, self.solution, self.verification = value, solution, verification
        else:
            self.failures[value] = probe.warm_start
            if probe.outcome == INFEASIBLE:
                self.proved.add(value)
            if probe.outcome in UNPROVEN:
                self.unsolved.add(value)
            else:
                self.unsolved.discard(value)
        if self.listener is not None:
            self.listener(probe, self.bracket)
        return probe.feasible

    # ------------------------------------------------------------ stepping
    def next_trial(self) -> float | None:
        """The next value of the Fig. 1 loop, or None when the loop is over.

        Best + jump (capped at the ceiling, rounded to the grid); a trial at or
        above the lowest failure, or not above the best, halves the jump
        without a probe.  None when the jump fell below the accuracy, or the
        ceiling was reached.
        """
        trial, self.jump = self._peek()
        return trial

    def _peek(self) -> tuple[float | None, float]:
        """The next trial and the jump it is made with, without changing the state."""
        jump = self.jump
        if self.at_ceiling or self.best is None:
            return None, jump
        failed = self.failed
        while jump >= self.accuracy:
            trial = round(min(self.best + jump, self.ceiling), GRID_DECIMALS)
            if trial >= failed - VALUE_MATCH and self._stale(failed):
                return failed, jump  # growth: try the failure again from the new best
            if trial >= failed - VALUE_MATCH or trial <= self.best:
                jump /= 2.0
                continue
            return trial, jump
        return None, jump

    def _stale(self, failed: float) -> bool:
        """With ``regrow``: the failure at ``failed`` is a solver's, warm-started below the best.

        A trial that would reach it probes it again from the best (a confirmation
        before the jump halves): a failure warm-started from farther below is
        often the warm start's, not the payload's.
        """
        return (
            self.regrow
            and failed in self.unsolved
            and failed not in self.proved
            and self.failures.get(failed) != self.best
        )

    def after_trial(self, trial: float, feasible: bool) -> None:
        """Fig. 1's step after the probe at ``trial`` [kg] (already recorded).

        Feasible: the ceiling ends the search, else the jump doubles with
        ``regrow``.  Failed: the jump is halved.
        """
        if feasible:
            if trial >= self.ceiling:
                self.at_ceiling = True
            elif self.regrow:
                self.jump = 2.0 * self.jump
        else:
            self.jump /= 2.0

    def to_confirm(self) -> float | None:
        """The failure bounding the bracket that must be tried again, or None to stop.

        None when the search reached the ceiling, no failure bounds the bracket,
        the failure is proved infeasible, or it was warm-started from the best.
        """
        f = self.failed
        if self.at_ceiling or not math.isfinite(f) or f in self.proved:
            return None
        if self.failures.get(f) == self.best:
            return None
        return f

    def after_confirmation(self, value: float, feasible: bool) -> bool:
        """After the confirmation probe at ``value`` [kg]; whether the loop resumes.

        A failure overturned (feasible) resumes Fig. 1 from it with the jump 2e
        (growing with ``regrow``); a confirmed failure ends the search.
        """
        if not feasible:
            return False
        self.jump = RESTART_JUMPS * self.accuracy
        self.regrowing = True
        return True

    def start_on_grid(self) -> None:
        """Continue from a best found elsewhere (direct bracketing): bisect on Fig. 1's grid.

        The jump becomes the grid step (:func:`grid_step`), doubled while twice
        it fits below the lowest failure (or the ceiling, when no failure is above
        the best: the jump stays finite); a best at the ceiling ends the search.
        """
        self.jump = grid_step(self.first_jump, self.accuracy)
        while 2.0 * self.jump < min(self.failed, self.ceiling) - self.best:
            self.jump *= 2.0
        if self.best >= self.ceiling:
            self.at_ceiling = True

    @property
    def done(self) -> bool:
        """No further probe: the jump is below the accuracy, or the ceiling was reached.

        (Confirmation may still resume the loop: see :meth:`to_confirm`.)
        """
        return self._peek()[0] is None

    # ------------------------------------------------------------ driving
    def probe(self, oracle: Oracle, value: float, confirm: bool = False) -> bool:
        """Evaluate ``value`` with the oracle and record it; whether it was feasible."""
        return self.record(*oracle(value, confirm))

    def loop(self, oracle: Oracle) -> None:
        """Fig. 1's inner loop from the best: grow while feasible, halve after a failure.

        With ``regrow``, a trial at a failure tried again from the new best is a
        confirmation (``confirm=True`` to the oracle).
        """
        while (trial := self.next_trial()) is not None:
            again = trial in self.failures
            self.after_trial(trial, self.probe(oracle, trial, confirm=again))

    def run(self, oracle: Oracle, *, from_start: bool = True) -> Fig1Bracket:
        """The whole search: the start, Fig. 1's loop, and confirmations of its failures.

        Parameters
        ----------
        oracle
            ``oracle(value, confirm) -> (probe, solution, verification)``: the
            feasibility test at ``value``; ``confirm`` is True when the value is a
            failure tried again from the best solution.
        from_start
            Probe ``start`` first and stop there when it fails; False: continue
            from the best already recorded.

        Returns
        -------
        Fig1Bracket
            self, with :attr:`best` None when the start failed.
        """
        if from_start and not self.probe(oracle, self.start):
            return self
        while not self.at_ceiling:
            self.loop(oracle)
            target = self.to_confirm()
            if target is None:
                break
            if not self.after_confirmation(target, self.probe(oracle, target, confirm=True)):
                break
        return self
