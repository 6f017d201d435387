"""Switching structures of Eq. 32: which torque rides on which bound, and when.

Near the payload limit the control of Eq. 32, ``u = clip(−R⁻¹Zᵀψ₂, U⁻(v), U⁺(v))``, is
saturated almost everywhere, and the multi-arc TPBVP of :mod:`maxload.indirect.multiarc`
solves it arc by arc.  A :class:`SwitchingStructure` is what that solve needs to know
beforehand: per joint, the sequence of its modes (``+1`` on U⁺(v), ``−1`` on U⁻(v), ``0``
free, Eq. 32's unclipped law) and the times [s] between them.
:func:`switching_structure` reads it off a solution:

* a direct one (:class:`maxload.direct.DirectResult`, a min-cost result): a torque within
  :data:`SATURATION_TOLERANCE` × K₁ of a bound is on it, and a switch lies between the two
  collocation points where the mode changes, extrapolated from the free side's approach
  to the bound; a run of a single point at t = 0 or t_f joins its neighbour's (the end
  points' torques are the least determined of a transcription: one interval each, and
  the multi-arc check finds an end arc that is really there);
* a TPBVP one (:class:`maxload.indirect.bvp.TPBVPResult`): the unclipped law on the
  solution's interpolant against the bounds, the switches where it crosses them
  (linear interpolation between the points of a fine grid).

Two rules make any such reading a structure the multi-arc TPBVP can solve:

* the unclipped torque is continuous, so it cannot jump from one bound to the other: a
  direct ``+1 → −1`` change gets a free arc between (its ends
  :data:`INSERTED_ARC` of the local spacing either side of the estimated switch);
* each switch time carries one switching condition, so no two joints may switch at the
  same instant: coinciding estimates are moved apart by :data:`MIN_SEPARATION` × t_f.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np

from maxload.errors import InvalidValueError

if TYPE_CHECKING:
    from maxload.indirect.pmp import PMPProblem

#: Modes of a joint on an arc: on its lower bound U⁻(v), free (Eq. 32 unclipped), on U⁺(v).
LOWER, FREE, UPPER = -1, 0, 1
#: A direct torque within this fraction of its stall torque K₁ of a bound is on it [1].
SATURATION_TOLERANCE = 1e-3
#: Smallest separation of two switch times, relative to t_f [1].
MIN_SEPARATION = 1e-4
#: A free arc inserted between opposite bounds spans this fraction of the local spacing
#: of the solution's points on either side of the estimated switch [1].
INSERTED_ARC = 0.25
#: Points of the fine grid per mesh interval of a TPBVP solution read by
#: :func:`switching_structure` [1].
GRID_SPLIT = 4

_SYMBOL = {LOWER: "-", FREE: ".", UPPER: "+"}


@dataclass(frozen=True)
class SwitchingStructure:
    """The arcs of Eq. 32's control, joint by joint.

    Parameters
    ----------
    final_time : float [s]
    modes : sequence of m sequences of int
        Per joint, the mode of each of its arcs in time order: ``+1`` on U⁺(v), ``−1`` on
        U⁻(v), ``0`` free.  Consecutive modes differ, and a free arc separates opposite
        bounds.
    switches : sequence of m sequences of float [s]
        Per joint, the times between its arcs (one fewer than its modes), increasing in
        (0, t_f).  Switch times of different joints are at least
        :data:`MIN_SEPARATION` × t_f apart.

    Raises
    ------
    InvalidValueError
        Any of the rules above broken, naming the joint and what was expected.
    """

    final_time: float
    modes: tuple[tuple[int, ...], ...]
    switches: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        tf = self.final_time
        if not (isinstance(tf, (int, float)) and np.isfinite(tf) and tf > 0):
            raise InvalidValueError("structure.final_time", tf, "a time > 0 [s]")
        modes = _int_rows("structure.modes", self.modes)
        switches = _float_rows("structure.switches", self.switches)
        if not modes:
            raise InvalidValueError("structure.modes", self.modes, "one mode sequence per joint")
        if len(switches) != len(modes):
            raise InvalidValueError(
                "structure.switches", len(switches), f"{len(modes)} sequences, one per joint"
            )
        for j, (mj, sj) in enumerate(zip(modes, switches, strict=True)):
            _check_joint(j, mj, sj, float(tf))
        object.__setattr__(self, "final_time", float(tf))
        object.__setattr__(self, "modes", modes)
        object.__setattr__(self, "switches", switches)
        t = np.sort(np.concatenate([np.asarray(s, float) for s in switches] + [np.zeros(0)]))
        if t.size > 1 and np.min(np.diff(t)) < MIN_SEPARATION * tf:
            k = int(np.argmin(np.diff(t)))
            raise InvalidValueError(
                "structure.switches",
                [float(t[k]), float(t[k + 1])],
                f"switch times of different joints at least {MIN_SEPARATION * tf:.3g} s apart "
                "(each switch time carries one switching condition)",
            )

    @property
    def m(self) -> int:
        """Number of joints."""
        return len(self.modes)

    @property
    def times(self) -> np.ndarray:
        """The K switch times of all joints, sorted, (K,) [s]."""
        return np.sort(np.array([t for s in self.switches for t in s], dtype=float))

    @property
    def switch_joint(self) -> np.ndarray:
        """Which joint switches at each of :attr:`times`, (K,) int."""
        owner = [(t, j) for j, s in enumerate(self.switches) for t in s]
        return np.array([j for _t, j in sorted(owner)], dtype=int)

    @property
    def arc_modes(self) -> np.ndarray:
        """The mode of every joint on each of the K + 1 arcs between :attr:`times`, (K+1, m)."""
        times = self.times
        edges = np.concatenate([[0.0], times, [self.final_time]])
        mid = 0.5 * (edges[:-1] + edges[1:])
        out = np.empty((mid.size, self.m), dtype=int)
        for j, (mj, sj) in enumerate(zip(self.modes, self.switches, strict=True)):
            out[:, j] = np.asarray(mj)[np.searchsorted(np.asarray(sj, float), mid)]
        return out

    @property
    def bound_side(self) -> np.ndarray:
        """The bound (+1 U⁺, −1 U⁻) the switching joint joins or leaves at each switch, (K,)."""
        modes = self.arc_modes
        j = self.switch_joint
        k = np.arange(j.size)
        return modes[k, j] + modes[k + 1, j]  # one of the two is 0

    def with_times(self, times: np.ndarray) -> SwitchingStructure:
        """The same modes with new switch times (K,) [s], in the order of :attr:`times`."""
        times = np.asarray(times, dtype=float)
        if times.shape != (self.times.size,):
            raise InvalidValueError("times", times.shape, f"({self.times.size},) switch times")
        owner = self.switch_joint
        switches = tuple(tuple(times[owner == j].tolist()) for j in range(self.m))
        return SwitchingStructure(self.final_time, self.modes, switches)

    def merged(self, times: np.ndarray) -> SwitchingStructure | None:
        """The structure with the arcs that vanish at switch times ``times`` (K,) [s] removed.

        A joint's arc whose end comes before its start is dropped and its two neighbours
        joined (they must have the same mode: None when they are opposite bounds); a first
        or last arc that ends before 0 or starts after t_f is dropped; the other times are
        kept.  None when nothing vanished or what remains is no valid structure.
        """
        times = np.asarray(times, dtype=float)
        owner = self.switch_joint
        tf = self.final_time
        modes, switches, changed = [], [], False
        for j in range(self.m):
            mj, tj = list(self.modes[j]), times[owner == j].tolist()
            while tj and tj[0] <= 0.0:
                mj, tj, changed = mj[1:], tj[1:], True
            while tj and tj[-1] >= tf:
                mj, tj, changed = mj[:-1], tj[:-1], True
            k = next((i for i in range(len(tj) - 1) if tj[i + 1] <= tj[i]), None)
            while k is not None:
                if mj[k] != mj[k + 2]:
                    return None
                mj, tj, changed = mj[: k + 1] + mj[k + 3 :], tj[:k] + tj[k + 2 :], True
                k = next((i for i in range(len(tj) - 1) if tj[i + 1] <= tj[i]), None)
            modes.append(mj)
            switches.append(tj)
        if not changed:
            return None
        _separate(switches, tf)
        try:
            return SwitchingStructure(tf, tuple(map(tuple, modes)), tuple(map(tuple, switches)))
        except InvalidValueError:
            return None

    def describe(self) -> str:
        """One line per joint: its modes (``+ . -``) with the switch times between [s]."""
        lines = []
        for j, (mj, sj) in enumerate(zip(self.modes, self.switches, strict=True)):
            parts = [_SYMBOL[mj[0]]]
            for t, mode in zip(sj, mj[1:], strict=True):
                parts.append(f"|{t:.4g}|{_SYMBOL[mode]}")
            lines.append(f"joint {j}: {' '.join(parts)}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {
            "final_time": self.final_time,
            "modes": [list(m) for m in self.modes],
            "switches": [list(s) for s in self.switches],
        }


def _int_rows(name: str, rows: object) -> tuple[tuple[int, ...], ...]:
    try:
        out = tuple(tuple(int(x) for x in row) for row in rows)  # type: ignore[union-attr]
        raw = [list(row) for row in rows]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidValueError(name, rows, "one sequence of integer modes per joint") from None
    for j, (row, given) in enumerate(zip(out, raw, strict=True)):
        if any(isinstance(x, float) and not float(x).is_integer() for x in given):
            raise InvalidValueError(f"{name}[{j}]", given, "integer modes −1, 0 or +1")
        if not row or any(x not in (LOWER, FREE, UPPER) for x in row):
            raise InvalidValueError(f"{name}[{j}]", given, "a non-empty sequence of −1, 0, +1")
    return out


def _float_rows(name: str, rows: object) -> tuple[tuple[float, ...], ...]:
    try:
        out = tuple(tuple(float(x) for x in row) for row in rows)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidValueError(name, rows, "one sequence of switch times per joint [s]") from None
    for j, row in enumerate(out):
        if not np.all(np.isfinite(row)):
            raise InvalidValueError(f"{name}[{j}]", list(row), "finite switch times [s]")
    return out


def _check_joint(j: int, modes: tuple[int, ...], switches: tuple[float, ...], tf: float) -> None:
    if len(switches) != len(modes) - 1:
        raise InvalidValueError(
            f"structure.switches[{j}]",
            list(switches),
            f"{len(modes) - 1} switch times for the {len(modes)} arcs of joint {j}",
        )
    for a, b in pairwise(modes):
        if a == b:
            raise InvalidValueError(
                f"structure.modes[{j}]", list(modes), "consecutive arcs of different modes"
            )
        if a == -b:
            raise InvalidValueError(
                f"structure.modes[{j}]",
                list(modes),
                "a free arc (0) between opposite bounds (the unclipped torque is continuous)",
            )
    s = np.asarray(switches, dtype=float)
    if s.size and (s[0] <= 0.0 or s[-1] >= tf or np.any(np.diff(s) <= 0.0)):
        raise InvalidValueError(
            f"structure.switches[{j}]", list(switches), f"increasing times in (0, {tf:g}) [s]"
        )


# ------------------------------------------------------------------ reading a solution
def switching_structure(
    solution, problem: PMPProblem, *, tolerance: float = SATURATION_TOLERANCE
) -> SwitchingStructure:
    """The switching structure of a solution (module docstring).

    Parameters
    ----------
    solution
        A direct solution (a :class:`~maxload.trajectory.Trajectory` of ``kind
        "direct"``: its torques ``u`` against ``upper``/``lower`` on ``t``) or a TPBVP
        solution (``kind "indirect"``, read through its interpolant ``raw.sol``).
    problem
        The PMP problem the structure is for (its bounds, weights and final time).
    tolerance
        Direct solutions: a torque within ``tolerance`` × K₁ of a bound is on it [1].

    Returns
    -------
    SwitchingStructure
    """
    if problem.bounds is None:
        raise InvalidValueError("problem.bounds", None, "DC-motor bounds to switch on")
    if not (np.isfinite(tolerance) and 0.0 <= tolerance < 1.0):
        raise InvalidValueError("tolerance", tolerance, "a fraction of K₁ in [0, 1)")
    kind = getattr(solution, "kind", "")
    if kind == "indirect" and getattr(solution, "raw", None) is not None:
        x = np.asarray(solution.raw.x, dtype=float)
        sub = np.linspace(0.0, 1.0, GRID_SPLIT + 1)[:-1]
        grid = np.append((x[:-1, None] + np.diff(x)[:, None] * sub).ravel(), x[-1])
        return structure_from_interpolant(problem, solution.raw.sol, grid)
    if kind != "direct":
        raise InvalidValueError(
            "solution", type(solution).__name__, "a direct or a TPBVP solution (a Trajectory)"
        )
    t = np.asarray(solution.t, dtype=float) * problem.final_time / float(solution.final_time)
    k1 = problem.bounds.k1[:, None]
    u = np.asarray(solution.u, dtype=float)
    up = np.asarray(solution.upper, dtype=float)
    lo = np.asarray(solution.lower, dtype=float)
    mode = np.where(u >= up - tolerance * k1, UPPER, np.where(u <= lo + tolerance * k1, LOWER, 0))
    # a run of one collocation point at either end takes its neighbour's mode: the end
    # points' torques are the least determined of the transcription (one interval each)
    for end, inner in ((0, 1), (-1, -2)):
        if mode.shape[1] > 2:
            lone = mode[:, end] != mode[:, inner]
            lone &= mode[:, inner] == mode[:, inner - 1 if end else inner + 1]
            mode[lone, end] = mode[lone, inner]
    # distance of a free torque from the bound it approaches, in units of K₁
    gap = {UPPER: (up - u) / k1, LOWER: (u - lo) / k1}
    return _assemble(t, mode, gap, problem.final_time)


def structure_from_interpolant(problem: PMPProblem, sol, grid: np.ndarray) -> SwitchingStructure:
    """The structure of a state–costate interpolant ``sol(t) -> y`` (solver scaling).

    Eq. 32's unclipped torque −R⁻¹Zᵀψ₂ on ``grid`` [s] against U±(v); a switch where it
    crosses a bound, by linear interpolation between grid points.
    """
    law = free_control(problem, sol, grid)
    mode = np.where(law.u_free > law.upper, UPPER, np.where(law.u_free < law.lower, LOWER, 0))
    k1 = problem.bounds.k1[:, None]
    gap = {UPPER: (law.upper - law.u_free) / k1, LOWER: (law.u_free - law.lower) / k1}
    return _assemble(grid, mode, gap, problem.final_time, signed=True)


def free_control(problem: PMPProblem, sol, t: np.ndarray):
    """:class:`~maxload.indirect.pmp.ControlLaw` of Eq. 32 on ``sol`` at times t [s]."""
    m = problem.m
    y = sol(t)
    ev = problem.dynamics.evaluate(t, y[:m], y[m : 2 * m], np.zeros((m, t.size)), False)
    return problem.control(ev.Z, y[3 * m :], y[m : 2 * m])


def _assemble(
    t: np.ndarray, mode: np.ndarray, gap: dict, tf: float, signed: bool = False
) -> SwitchingStructure:
    """Runs of equal modes → arcs; switch times between runs; the two rules (module doc)."""
    m = mode.shape[0]
    modes: list[list[int]] = []
    switches: list[list[float]] = []
    for j in range(m):
        change = np.nonzero(np.diff(mode[j]))[0]  # mode changes between points i and i+1
        mj = [int(mode[j, 0])]
        sj: list[float] = []
        for i in change:
            a, b = int(mode[j, i]), int(mode[j, i + 1])
            lo_t, hi_t = float(t[i]), float(t[i + 1])
            if a == -b:  # opposite bounds: a free arc between
                mid = 0.5 * (lo_t + hi_t)
                half = INSERTED_ARC * (hi_t - lo_t)
                mj += [FREE, b]
                sj += [mid - half, mid + half]
                continue
            side = a + b
            sj.append(_switch_time(t, gap[side][j], i, a == FREE, signed))
            mj.append(b)
        modes.append(mj)
        switches.append(sj)
    _separate(switches, tf)
    return SwitchingStructure(tf, tuple(map(tuple, modes)), tuple(map(tuple, switches)))


def _switch_time(t: np.ndarray, gap: np.ndarray, i: int, free_left: bool, signed: bool) -> float:
    """Where the gap to the bound reaches 0 between t[i] and t[i+1] [s].

    ``signed``: the gap changes sign across the switch (the unclipped law), linear
    interpolation.  Otherwise (a direct torque, which stays on the bound) the free side's
    last two points are extrapolated; the midpoint when they do not approach the bound.
    """
    lo_t, hi_t = t[i], t[i + 1]
    if signed:
        g0, g1 = gap[i], gap[i + 1]
        if g0 != g1:
            return float(np.clip(lo_t + g0 * (hi_t - lo_t) / (g0 - g1), lo_t, hi_t))
        return float(0.5 * (lo_t + hi_t))
    if free_left and i >= 1:
        g_prev, g_last, t_prev, t_last = gap[i - 1], gap[i], t[i - 1], t[i]
        if g_prev > g_last > 0:
            est = t_last + g_last * (t_last - t_prev) / (g_prev - g_last)
            return float(np.clip(est, lo_t, hi_t))
    if not free_left and i + 2 < t.size:
        g_first, g_next, t_first, t_next = gap[i + 1], gap[i + 2], t[i + 1], t[i + 2]
        if g_next > g_first > 0:
            est = t_first - g_first * (t_next - t_first) / (g_next - g_first)
            return float(np.clip(est, lo_t, hi_t))
    return float(0.5 * (lo_t + hi_t))


def _separate(switches: list[list[float]], tf: float) -> None:
    """Keep every switch time in [sep, t_f − sep] and the times of all joints 1.5 sep apart
    (sep = :data:`MIN_SEPARATION` × t_f): an estimate may land on 0 or t_f, and two joints'
    estimates may coincide.  Moves keep the time order, hence each joint's own order."""
    sep = MIN_SEPARATION * tf
    owner = sorted((t, j, k) for j, s in enumerate(switches) for k, t in enumerate(s))
    t = np.clip(np.array([o[0] for o in owner], dtype=float), sep, tf - sep)
    for i in range(1, t.size):  # forward: apart from the one before
        t[i] = max(t[i], t[i - 1] + 1.5 * sep)
    for i in range(t.size - 2, -1, -1):  # backward: none past t_f − sep
        t[i + 1] = min(t[i + 1], tf - sep)
        t[i] = min(t[i], t[i + 1] - 1.5 * sep)
    if t.size:
        t[-1] = min(t[-1], tf - sep)
    for (_t, j, k), new in zip(owner, t, strict=True):
        switches[j][k] = float(new)


__all__ = [
    "FREE",
    "LOWER",
    "MIN_SEPARATION",
    "SATURATION_TOLERANCE",
    "UPPER",
    "SwitchingStructure",
    "free_control",
    "structure_from_interpolant",
    "switching_structure",
]
