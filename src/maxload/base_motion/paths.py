"""Prescribed base motion (paper §2.1, Eq. 1–3, 37–39).

The base coordinates ``q_r`` are fixed in time by holonomic constraints
``X_z(t)`` (a rest-to-rest quintic of the base point F along a straight
segment, or of a prismatic track) and, for a differential drive, by the
nonholonomic rolling constraint ``J_c q̇ = 0`` (Eq. 37), which is integrated
accurately for the heading θ₀ (not with the paper's Euler step, Eq. 39).

A :class:`BaseMotion` is a callable: ``motion(t)`` returns ``(q_r, v_r, a_r)``
at a time or an array of times.  The augmented Jacobian of Eq. 4–6 and the
inverse kinematics of tool boundary points are in
:mod:`maxload.base_motion.kinematics`.
"""

from __future__ import annotations

import copy
import logging
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from maxload._checks import finite_scalar, finite_vector
from maxload.errors import InvalidValueError

log = logging.getLogger(__name__)

#: Relative and absolute tolerance of the heading integration [1, rad].
HEADING_RTOL = 1e-12
HEADING_ATOL = 1e-13
#: |end − start| / L₀ beyond which the heading equation is integrated with Radau [1].
HEADING_STIFF = 100.0
#: Relative tolerance of that implicit integration [1].
HEADING_RTOL_STIFF = 1e-10
#: |end − start| / L₀ beyond which the heading spline gets a finer grid near s = 0 [1].
HEADING_LAYER = 5.0
#: Largest |end − start| / L₀ accepted [1].
HEADING_MAX_STIFFNESS = 1e9
#: Admissible durations of a base motion [s] (outside, the quintic's 1/T² over- or underflows).
DURATION_MIN = 1e-9
DURATION_MAX = 1e9
#: Intervals of the spline through the integrated heading.
HEADING_SAMPLES = 2000


def quintic(t: np.ndarray | float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest quintic s(t) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t / duration, held outside [0, T].

    Returns
    -------
    s, ds, dds
        Path parameter [1] and its first and second time derivatives [1/s, 1/s²].
    """
    t = np.asarray(t, dtype=float)
    tau = np.clip(t / duration, 0.0, 1.0)
    inside = (t >= 0.0) & (t <= duration)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = np.where(inside, 30.0 * tau**2 * (1.0 - tau) ** 2 / duration, 0.0)
    dds = np.where(inside, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration**2, 0.0)
    return s, ds, dds


def _cubic_at(breaks: list[float], coeffs: np.ndarray, s: float) -> float:
    """A scalar cubic ``PPoly`` at one point, bit for bit as ``scipy`` evaluates it.

    Parameters
    ----------
    breaks : list of n + 1 floats
        Breakpoints, ascending.
    coeffs : (n, 4) array
        ``PPoly.c.T``: per interval the coefficients of (s − s_i)³, ², ¹, ⁰.
    s : float
        Where to evaluate; outside the breakpoints the end polynomials extrapolate.

    Notes
    -----
    ``PPoly.__call__`` costs ~4 µs for one point, this ~0.5 µs.  The interval is the one
    scipy's ``find_interval`` picks (s_i ≤ s < s_{i+1}, the last one closed) and the sum
    is formed in scipy's order, c₃ + c₂h + c₁h² + c₀h³ with h² = h·h and h³ = h²·h.
    """
    i = min(max(bisect_right(breaks, s) - 1, 0), len(breaks) - 2)
    c0, c1, c2, c3 = coeffs[i].tolist()
    h = s - breaks[i]
    h2 = h * h
    return c3 + c2 * h + c1 * h2 + c0 * (h2 * h)


class BaseMotion(ABC):
    """A prescribed motion of the ``n`` base coordinates ``q_r(t)``."""

    #: number of base coordinates
    n: int
    #: duration of the motion [s]
    duration: float

    @abstractmethod
    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_r, v_r, a_r)``, each (n,) for a scalar t or (n, N) for N times [m, rad, ...]."""

    @abstractmethod
    def with_duration(self, duration: float) -> BaseMotion:
        """The same path travelled in ``duration`` [s] (for minimum-time searches)."""

    def describe(self) -> dict:
        """JSON-friendly description."""
        return {"type": type(self).__name__, "duration": self.duration}


@dataclass
class NoBaseMotion(BaseMotion):
    """A fixed-base manipulator: no base coordinates."""

    duration: float = 1.0
    n: int = 0

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = (0, *np.shape(t))
        z = np.zeros(shape)
        return z, z.copy(), z.copy()

    def with_duration(self, duration: float) -> NoBaseMotion:
        return NoBaseMotion(duration)


@dataclass
class QuinticTrack(BaseMotion):
    """Rest-to-rest quintic of prismatic (or any 1-DoF) base joints from ``start`` to ``end``.

    Parameters
    ----------
    start, end : (n,) arrays [m or rad]
    duration : float [s]
    """

    start: np.ndarray
    end: np.ndarray
    duration: float
    n: int = field(init=False)

    def __post_init__(self) -> None:
        self.start = np.atleast_1d(np.asarray(self.start, dtype=float))
        self.end = np.atleast_1d(np.asarray(self.end, dtype=float))
        if self.start.shape != self.end.shape or self.start.ndim != 1:
            raise InvalidValueError("base_motion.end", self.end, f"shape {self.start.shape}")
        _check_duration(self.duration)
        self.n = self.start.size

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if isinstance(t, float) or np.ndim(t) == 0:
            return self._scalar(float(t))
        s, ds, dds = quintic(t, self.duration)
        d = (self.end - self.start).reshape((-1,) + (1,) * np.ndim(s))
        q = self.start.reshape(d.shape) + d * s
        return q, d * ds, d * dds

    def _scalar(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fast path of ``__call__`` for one time (forward simulations call it per step).

        :func:`quintic` in Python floats: for one time numpy computes on scalars too (the
        same operations and ``pow``), so the numbers are the same, at a third of the cost.
        """
        T = float(self.duration)
        tau = min(max(t / T, 0.0), 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        inside = 0.0 <= t <= T
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T if inside else 0.0
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2 if inside else 0.0
        d = self.end - self.start
        return self.start + d * s, d * ds, d * dds

    def with_duration(self, duration: float) -> QuinticTrack:
        return QuinticTrack(self.start, self.end, duration)

    def describe(self) -> dict:
        return {
            "type": "track",
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "duration": self.duration,
        }


@dataclass
class DifferentialDrive(BaseMotion):
    """Differential-drive base: F on a straight quintic line, heading from Eq. 37.

    The holonomic constraints (Eq. 38) fix ``x_f(t), y_f(t)``: a rest-to-rest
    quintic along the straight segment ``start → end``.  The rolling constraint
    (Eq. 37) ``ẋ_f sin θ₀ − ẏ_f cos θ₀ + L₀ θ̇₀ = 0`` gives

        θ̇₀ = (ẏ_f cos θ₀ − ẋ_f sin θ₀) / L₀                         (Eq. 39)

    With ``(ẋ_f, ẏ_f) = d ṡ`` (``d = end − start``, ``s`` the quintic path
    parameter) this is ``θ̇₀ = ṡ dθ₀/ds`` with

        dθ₀/ds = (d_y cos θ₀ − d_x sin θ₀) / L₀,

    which does not depend on the timing: it is integrated once over
    s ∈ [0, 1] with ``solve_ivp`` from ``heading`` (DOP853, rtol = 1e-12; the
    implicit Radau method, rtol = 1e-10, when ``|d| / L₀`` makes the equation
    stiff), and θ₀(t) = θ₀(s(t)).  Finally

        θ̈₀ = (ÿ_f cos θ₀ − ẍ_f sin θ₀ − θ̇₀ (ẏ_f sin θ₀ + ẋ_f cos θ₀)) / L₀

    from the time derivative of Eq. 39.  ``q_r = [x_f, y_f, θ₀]``.

    Parameters
    ----------
    start, end : (2,) [m]
        Base point F at t = 0 and t = duration.
    duration : float [s]
    offset : float [m]
        L₀, distance from the wheel axle midpoint (base centre of mass) to F;
        ``|end − start| / L₀`` at most 1e9.
    heading : float [rad]
        θ₀(0).

    Raises
    ------
    InvalidValueError
        A start or end that is not two finite numbers, a duration outside
        [1e-9, 1e9] s, an offset that is not > 0 or too small for the segment,
        a heading that is not finite.
    """

    start: np.ndarray
    end: np.ndarray
    duration: float
    offset: float = 0.4
    heading: float = 0.0
    n: int = field(init=False, default=3)

    def __post_init__(self) -> None:
        self.start = finite_vector("base_motion.start", self.start, 2, "two finite numbers [m]")
        self.end = finite_vector("base_motion.end", self.end, 2, "two finite numbers [m]")
        _check_duration(self.duration)
        self.offset = finite_scalar("base_motion.offset", self.offset, "L0 > 0 [m]")
        if not self.offset > 0:
            raise InvalidValueError("base_motion.offset", self.offset, "L0 > 0 [m]")
        self.heading = finite_scalar("base_motion.heading", self.heading, "a finite angle [rad]")
        self.n = 3
        with np.errstate(over="ignore"):
            d = self.end - self.start
            stiffness = float(np.hypot(d[0], d[1])) / self.offset
        if not (np.isfinite(stiffness) and stiffness <= HEADING_MAX_STIFFNESS):
            raise InvalidValueError(
                "base_motion.offset",
                self.offset,
                f"L0 ≥ |end − start| / {HEADING_MAX_STIFFNESS:g} [m] (|end − start| = "
                f"{float(np.hypot(d[0], d[1])):.6g} m)",
            )
        L0 = self.offset

        def slope(th: np.ndarray) -> np.ndarray:  # dθ₀/ds
            return (d[1] * np.cos(th) - d[0] * np.sin(th)) / L0

        def rhs(_s: float, th: np.ndarray) -> np.ndarray:
            return slope(th)

        if stiffness <= HEADING_STIFF:
            options = dict(method="DOP853", rtol=HEADING_RTOL, atol=HEADING_ATOL)
        else:
            # dθ₀/ds relaxes to the line's direction at the rate |d| / L₀: an explicit
            # method needs of the order of |d| / L₀ steps, an implicit one a few hundred.
            def jac(_s: float, th: np.ndarray) -> np.ndarray:
                return np.array([[-(d[1] * np.sin(th[0]) + d[0] * np.cos(th[0])) / L0]])

            options = dict(method="Radau", rtol=HEADING_RTOL_STIFF, atol=HEADING_ATOL, jac=jac)
        sol = solve_ivp(rhs, (0.0, 1.0), [self.heading], dense_output=True, **options)
        if not sol.success:  # pragma: no cover - smooth scalar ODE, bounded stiffness
            raise RuntimeError(f"heading integration failed: {sol.message}")
        # Evaluating solve_ivp's dense output loops over its steps in Python; a cubic
        # Hermite spline through θ₀ and dθ₀/ds (exact, from Eq. 39) on a fine grid is
        # vectorised and agrees with it to ~1e-13 rad: its error is ~(h |d| / L₀)⁴ / 384
        # for intervals h.  A heading that relaxes quickly (|d| / L₀ large) turns within
        # s ≲ 80 L₀ / |d|, even from nearly backwards; a second grid resolves that layer.
        ss = np.linspace(0.0, 1.0, HEADING_SAMPLES + 1)
        if stiffness > HEADING_LAYER:
            layer = np.linspace(0.0, min(1.0, 80.0 / stiffness), 4 * HEADING_SAMPLES + 1)
            ss = np.union1d(ss, layer)
        th = sol.sol(ss)[0]
        self._heading = CubicHermiteSpline(ss, th, slope(th))
        # the same spline for one s at a time (see _scalar): breakpoints as a list for bisect,
        # one row of coefficients per interval
        self._heading_s = ss.tolist()
        self._heading_c = np.ascontiguousarray(self._heading.c.T)
        # start, end − start and L₀ as Python floats: their arithmetic is several times
        # cheaper than numpy scalars' and gives the same numbers
        self._line = (*self.start.tolist(), *d.tolist(), self.offset)
        self.final_heading = float(sol.y[0, -1])

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if isinstance(t, float) or np.ndim(t) == 0:
            return self._scalar(float(t))
        t = np.asarray(t, dtype=float)
        s, ds, dds = quintic(t, self.duration)
        d = self.end - self.start
        x = self.start[0] + d[0] * s
        y = self.start[1] + d[1] * s
        xd, yd = d[0] * ds, d[1] * ds
        xdd, ydd = d[0] * dds, d[1] * dds
        th = self._heading(s)
        c, sn = np.cos(th), np.sin(th)
        thd = (yd * c - xd * sn) / self.offset
        thdd = (ydd * c - xdd * sn - thd * (yd * sn + xd * c)) / self.offset
        return np.stack([x, y, th]), np.stack([xd, yd, thd]), np.stack([xdd, ydd, thdd])

    def _scalar(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fast path of ``__call__`` for one time (forward simulations call it per step)."""
        T = self.duration
        tau = min(max(t / T, 0.0), 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        inside = 0.0 <= t <= T
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2 / T if inside else 0.0
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2 if inside else 0.0
        x0, y0, dx, dy, L0 = self._line
        th = _cubic_at(self._heading_s, self._heading_c, s)
        c, sn = float(np.cos(th)), float(np.sin(th))
        xd, yd, xdd, ydd = dx * ds, dy * ds, dx * dds, dy * dds
        thd = (yd * c - xd * sn) / L0
        thdd = (ydd * c - xdd * sn - thd * (yd * sn + xd * c)) / L0
        return (
            np.array([x0 + dx * s, y0 + dy * s, th]),
            np.array([xd, yd, thd]),
            np.array([xdd, ydd, thdd]),
        )

    def constraint_row(self, q_r: np.ndarray) -> np.ndarray:
        """J_c restricted to the base coordinates: [sin θ₀, −cos θ₀, L₀] (Eq. 37)."""
        th = float(q_r[2])
        return np.array([np.sin(th), -np.cos(th), self.offset])

    def with_duration(self, duration: float) -> DifferentialDrive:
        # θ₀(s) does not depend on the timing: share the integrated heading.
        _check_duration(duration)
        out = copy.copy(self)
        out.duration = float(duration)
        return out

    def describe(self) -> dict:
        return {
            "type": "differential-drive",
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "duration": self.duration,
            "offset": self.offset,
            "heading": self.heading,
            "final_heading": self.final_heading,
        }


@dataclass
class CallableBaseMotion(BaseMotion):
    """A user-supplied base motion.

    Parameters
    ----------
    function
        ``function(t) -> (q_r, v_r, a_r)`` for a scalar ``t`` [s], each (n,).
    n
        Number of base coordinates.
    duration
        Duration [s].
    """

    function: Callable[[float], tuple[Sequence[float], Sequence[float], Sequence[float]]]
    n: int
    duration: float

    def __post_init__(self) -> None:
        _check_duration(self.duration)
        out = self.function(0.0)
        if len(out) != 3 or any(np.shape(o) != (self.n,) for o in out):
            raise InvalidValueError(
                "base_motion.function", "its return value", f"three arrays of shape ({self.n},)"
            )

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        vals = [tuple(np.asarray(x, dtype=float) for x in self.function(float(ti))) for ti in flat]
        q, v, a = (np.array([val[k] for val in vals]).T for k in range(3))
        shape = (self.n, *t.shape)
        return q.reshape(shape), v.reshape(shape), a.reshape(shape)

    def with_duration(self, duration: float) -> CallableBaseMotion:
        scale = self.duration / duration

        def scaled(t: float):
            q, v, a = self.function(t * scale)
            return q, np.asarray(v) * scale, np.asarray(a) * scale**2

        return CallableBaseMotion(scaled, self.n, duration)


def _check_duration(duration: float) -> None:
    try:
        ok = DURATION_MIN <= float(duration) <= DURATION_MAX
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InvalidValueError(
            "duration", duration, f"a final time > 0 [s] in [{DURATION_MIN:g}, {DURATION_MAX:g}]"
        )
