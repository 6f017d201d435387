"""Trajectory files: one encoder and one decoder for indirect and direct solutions.

:func:`trajectory_arrays` turns a solution into the arrays of a ``.npz`` file,
:func:`load_trajectory` reads one back as a :class:`~maxload.trajectory.Trajectory`
(no solver runs):

both kinds
    ``t`` [s], ``q`` [rad or m], ``v`` [rad/s or m/s], ``u``, ``upper``,
    ``lower`` [N·m or N], ``base_force``, ``base_upper``/``base_lower`` (when
    the task bounds the base drive), the base coordinates ``q_base``,
    ``v_base``, ``payload`` [kg], ``final_time`` [s], ``arm_joints``, ``base_joints``;
indirect (a TPBVP solution)
    ``costate``, ``scale`` (the costates' solver scaling), and solve_bvp's mesh
    ``mesh_t``, ``mesh_y`` (solver scaling), ``mesh_yp``, ``mesh_rms``;
    :class:`SavedTrajectory` evaluates the state at any time with solve_bvp's
    own cubic interpolant rebuilt from the mesh;
direct (a collocation solution)
    ``a`` [rad/s² or m/s²], ``method``, ``nodes``; :class:`SavedDirectTrajectory`
    interpolates like :class:`~maxload.direct.nlp.DirectResult`.
"""

from __future__ import annotations

import dataclasses
import os
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from scipy.interpolate import CubicHermiteSpline, PPoly

from maxload.errors import ResultFileError
from maxload.results.sections import task_at
from maxload.trajectory import Trajectory

if TYPE_CHECKING:
    from maxload.task import Task

#: Arrays every trajectory file holds.
COMMON_KEYS = ("t", "q", "v", "u", "upper", "lower", "base_force", "payload", "final_time")
#: Arrays every indirect ``trajectory.npz`` holds.
TRAJECTORY_KEYS = (*COMMON_KEYS, "costate", "mesh_t", "mesh_y")
#: Arrays every direct ``trajectory.npz`` holds.
DIRECT_TRAJECTORY_KEYS = (*COMMON_KEYS, "a")


def trajectory_arrays(solution: Any, task: Task) -> dict[str, np.ndarray]:
    """The arrays of a trajectory file for a TPBVP or direct solution (module docstring)."""
    task = task_at(task, solution.final_time)
    t = np.asarray(solution.t, dtype=float)
    arrays: dict[str, np.ndarray] = {
        k: np.asarray(getattr(solution, k), dtype=float)
        for k in ("t", "q", "v", "u", "upper", "lower", "base_force")
    }
    arrays["payload"] = np.float64(solution.payload)
    arrays["final_time"] = np.float64(solution.final_time)
    arrays["arm_joints"] = np.array(task.robot.arm_joints, dtype=np.str_)
    arrays["base_joints"] = np.array(task.robot.base_joints, dtype=np.str_)
    if solution.base_upper is not None and solution.base_lower is not None:
        arrays["base_upper"] = np.asarray(solution.base_upper, dtype=float)
        arrays["base_lower"] = np.asarray(solution.base_lower, dtype=float)
    n_base = task.robot.n_base
    if n_base:
        qr, vr, _ar = task.base_motion(t)
        arrays["q_base"] = np.asarray(qr, dtype=float).reshape(n_base, t.size)
        arrays["v_base"] = np.asarray(vr, dtype=float).reshape(n_base, t.size)
    else:
        arrays["q_base"] = arrays["v_base"] = np.zeros((0, t.size))
    if hasattr(solution, "costate"):
        arrays.update(_mesh_arrays(solution, arrays))
    else:
        arrays["a"] = np.asarray(solution.a, dtype=float)
        arrays["method"] = np.str_(solution.method)
        arrays["nodes"] = np.int64(solution.nodes)
    return arrays


def _mesh_arrays(solution: Any, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The costates and solve_bvp's raw mesh of a TPBVP solution."""
    out = {
        "costate": np.asarray(solution.costate, dtype=float),
        "scale": np.float64(getattr(solution, "scale", 1.0)),
    }
    raw = solution.raw
    if raw is None:
        out["mesh_t"] = arrays["t"]
        out["mesh_y"] = np.vstack([arrays["q"], arrays["v"], out["costate"]])
        return out
    out["mesh_t"] = np.asarray(raw.x, dtype=float)
    out["mesh_y"] = np.asarray(raw.y, dtype=float)
    if getattr(raw, "yp", None) is not None:
        out["mesh_yp"] = np.asarray(raw.yp, dtype=float)
    if getattr(raw, "rms_residuals", None) is not None:
        out["mesh_rms"] = np.asarray(raw.rms_residuals, dtype=float)
    return out


# ------------------------------------------------------------------ reading
def read_arrays(
    path: str | os.PathLike[str], required: Sequence[str] = COMMON_KEYS, kind: str = "trajectory"
) -> dict[str, np.ndarray]:
    """The arrays of a trajectory file, with ``required`` among them.

    Raises
    ------
    ResultFileError
        Missing, corrupt, or without one of ``required`` (named as a ``kind``).
    """
    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: missing (the result has no trajectory file)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.array(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise ResultFileError(f"{path}: corrupt trajectory file ({exc})") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise ResultFileError(f"{path}: not a {kind} (missing {missing})")
    return arrays


def _bad(path: Path, key: str, why: str) -> ResultFileError:
    return ResultFileError(f"{path}: wrong contents: {key!r} {why}")


def _numeric(path: Path, arrays: dict[str, np.ndarray], key: str, ndim: int) -> np.ndarray:
    a = arrays[key]
    if a.dtype.kind not in "fiu" or a.ndim != ndim:
        shape = "a number" if ndim == 0 else f"a {ndim}-d array of numbers"
        raise _bad(path, key, f"must be {shape}, got {a.dtype.name} of shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _bad(path, key, "holds a value that is not finite")
    return a


def check_arrays(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], kind: str) -> None:
    """Check the types and shapes of a trajectory file's arrays (module docstring).

    ``kind`` is ``"tpbvp"`` (with costates and the solve_bvp mesh) or ``"direct"``.

    Raises
    ------
    ResultFileError
        An array of the wrong type or shape, a value that is not finite, a
        negative payload, a final time ≤ 0 or times that do not increase.
    """
    path = Path(path)
    for key in ("payload", "final_time", "scale", "nodes"):
        if key in arrays:
            _numeric(path, arrays, key, 0)
    if float(arrays["payload"]) < 0:
        raise _bad(path, "payload", "is negative")
    if float(arrays["final_time"]) <= 0:
        raise _bad(path, "final_time", "is not positive")
    t = _numeric(path, arrays, "t", 1)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise _bad(path, "t", "must hold at least 2 increasing times")
    m = _numeric(path, arrays, "q", 2).shape[0]
    rows = {"q": m, "v": m, "u": m, "upper": m, "lower": m, "base_force": None}
    if kind == "direct":
        rows["a"] = m
    else:
        rows["costate"] = 2 * m
    for key, n in rows.items():
        a = _numeric(path, arrays, key, 2)
        if a.shape[1] != t.size or (n is not None and a.shape[0] != n):
            want = f"({n if n is not None else 'n'}, {t.size})"
            raise _bad(path, key, f"must have shape {want}, got {a.shape}")
    if kind == "direct":
        return
    mesh_t = _numeric(path, arrays, "mesh_t", 1)
    if mesh_t.size < 2 or np.any(np.diff(mesh_t) <= 0):
        raise _bad(path, "mesh_t", "must hold at least 2 increasing times")
    for key in ("mesh_y", "mesh_yp"):
        if key in arrays and _numeric(path, arrays, key, 2).shape != (4 * m, mesh_t.size):
            raise _bad(
                path, key, f"must have shape ({4 * m}, {mesh_t.size}), got {arrays[key].shape}"
            )
    if "mesh_rms" in arrays and _numeric(path, arrays, "mesh_rms", 1).size != mesh_t.size - 1:
        raise _bad(path, "mesh_rms", f"must hold {mesh_t.size - 1} values")


def _names(a: np.ndarray) -> tuple[str, ...]:
    return tuple(str(x) for x in a.tolist())


#: How the scalar and name fields of a saved trajectory are read back from their arrays.
_CONVERSIONS: dict[str, Callable[[np.ndarray], Any]] = {
    "payload": float,
    "final_time": float,
    "scale": float,
    "nodes": int,
    "method": str,
    "arm_joints": _names,
    "base_joints": _names,
}


def _fields(cls: type, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    known = {f.name for f in dataclasses.fields(cls)}
    return {k: _CONVERSIONS.get(k, lambda x: x)(a) for k, a in arrays.items() if k in known}


def hermite_spline(x: np.ndarray, y: np.ndarray, yp: np.ndarray) -> PPoly:
    """solve_bvp's cubic interpolant of (x, y, y') (scipy's ``create_spline``, term by term)."""
    h = np.diff(x)
    slope = (y[:, 1:] - y[:, :-1]) / h
    t = (yp[:, :-1] + yp[:, 1:] - 2 * slope) / h
    c = np.empty((4, y.shape[0], x.size - 1), dtype=y.dtype)
    c[0] = t / h
    c[1] = (slope - yp[:, :-1]) / h - t
    c[2] = yp[:, :-1]
    c[3] = y[:, :-1]
    return PPoly(np.moveaxis(c, 1, 0), x, extrapolate=True, axis=1)


@dataclass(repr=False)
class SavedMesh:
    """solve_bvp's solution rebuilt from a file: the fields of its result that readers use.

    Attributes
    ----------
    x : (K,) [s]
    y, yp : (4m, K) in the solver's scaling
    sol : PPoly
        The cubic interpolant (identical to the one solve_bvp returned).
    rms_residuals : (K-1,) or None
    """

    x: np.ndarray
    y: np.ndarray
    yp: np.ndarray | None
    rms_residuals: np.ndarray | None = None
    status: int = 0
    sol: Any = field(init=False)

    def __post_init__(self) -> None:
        if self.yp is not None:
            self.sol = hermite_spline(self.x, self.y, self.yp)
        else:  # no derivatives stored: piecewise-linear through the mesh values
            self.sol = PPoly.construct_fast(
                np.stack([np.diff(self.y, axis=1) / np.diff(self.x), self.y[:, :-1]]).transpose(
                    0, 2, 1
                ),
                self.x,
                extrapolate=True,
                axis=1,
            )

    def __repr__(self) -> str:
        return f"SavedMesh({self.x.size} nodes)"


class _Saved(Trajectory):
    """Shared behaviour of the saved trajectories: a short repr and torque interpolation."""

    t: np.ndarray

    def torque(self, t: float | np.ndarray) -> np.ndarray:
        """Arm torques at times t, linear between the saved points, (m,) or (m, N) [N·m or N]."""
        tt = np.clip(t, self.t[0], self.t[-1])
        return np.array([np.interp(tt, self.t, row) for row in np.atleast_2d(self.u)])

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(m_p = {self.payload:.6g} kg, t_f = {self.final_time:.6g} s, "
            f"{self.m} joints, {np.size(self.t)} points)"
        )


@dataclass(repr=False)
class SavedTrajectory(_Saved):
    """A TPBVP solution read from ``trajectory.npz`` (the same field names as TPBVPResult).

    ``state(t)`` is solve_bvp's interpolant rebuilt from the stored mesh
    (:attr:`raw`), so it equals the solver's own solution at any time.

    Attributes
    ----------
    t : (N,) [s]
    q, v : (m, N) [rad or m, rad/s or m/s]
    u, upper, lower : (m, N) [N·m or N]
    costate : (2m, N)
    base_force : (n_base, N) [N or N·m]
    base_upper, base_lower : (n_base, N) or None
    q_base, v_base : (n_base, N) [m or rad, m/s or rad/s]
    mesh_t, mesh_y, mesh_yp : solve_bvp's mesh, values and slopes (solver scaling)
    scale : float
        Solver scaling of the costates (ψ = scale · mesh_y[2m:]).
    payload : float [kg]
    final_time : float [s]
    arm_joints, base_joints : tuple of str
    info : dict
        The solver's summary of the run (``summary.json``'s ``solution``).
    """

    kind: ClassVar[str] = "indirect"

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    costate: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    base_force: np.ndarray
    mesh_t: np.ndarray
    mesh_y: np.ndarray
    payload: float
    final_time: float
    mesh_yp: np.ndarray | None = None
    mesh_rms: np.ndarray | None = None
    scale: float = 1.0
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    q_base: np.ndarray | None = None
    v_base: np.ndarray | None = None
    arm_joints: tuple[str, ...] = ()
    base_joints: tuple[str, ...] = ()
    task_name: str = ""
    info: dict = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    raw: SavedMesh = field(init=False)

    def __post_init__(self) -> None:
        self.raw = SavedMesh(self.mesh_t, self.mesh_y, self.mesh_yp, self.mesh_rms)

    @classmethod
    def load(cls, path: str | os.PathLike[str], task_name: str = "") -> SavedTrajectory:
        """Read an indirect ``trajectory.npz``.

        Raises
        ------
        ResultFileError
            Missing, corrupt, or without one of :data:`TRAJECTORY_KEYS`.
        """
        arrays = read_arrays(path, TRAJECTORY_KEYS, "maxload trajectory")
        check_arrays(path, arrays, "tpbvp")
        kw = _fields(cls, arrays)
        kw["extra"] = {k: a for k, a in arrays.items() if k not in kw}
        return cls(task_name=task_name, **kw)

    @property
    def success(self) -> bool:
        """Whether the saved solve converged (as recorded in the summary)."""
        return bool(self.info.get("success", True))

    @property
    def message(self) -> str:
        return str(self.info.get("message", ""))

    @property
    def nodes(self) -> int:
        return int(self.mesh_t.size)

    def summary(self) -> dict:
        """The solver's summary of the saved run."""
        return dict(self.info)

    def y(self, t: float | np.ndarray) -> np.ndarray:
        """State–costate y(t) = [q, v, ψ₁, ψ₂], (4m,) or (4m, N)."""
        y = np.array(self.raw.sol(t), dtype=float)
        y[2 * self.m :] *= self.scale
        return y

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """Arm state x = [q, v] at times t from the mesh's interpolant, (2m,) or (2m, N)."""
        return np.array(self.raw.sol(t), dtype=float)[: 2 * self.m]


@dataclass(repr=False)
class SavedDirectTrajectory(_Saved):
    """A direct solution read from a direct ``trajectory.npz``.

    The fields of :class:`~maxload.direct.nlp.DirectResult` on the collocation
    points (no costate and no solve_bvp mesh).

    Attributes
    ----------
    t : (P,) [s]
    q, v, a : (m, P) [rad or m, rad/s or m/s, rad/s² or m/s²]
    u, upper, lower : (m, P) [N·m or N]
    base_force : (n_base, P) [N or N·m]
    base_upper, base_lower : (n_base, P) or None
    payload : float [kg]
    final_time : float [s]
    method : str
    nodes : int
    info : dict
        The NLP's summary (``summary.json``'s ``solution``).
    """

    kind: ClassVar[str] = "direct"

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    a: np.ndarray
    base_force: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    payload: float
    final_time: float
    method: str = ""
    nodes: int = 0
    base_upper: np.ndarray | None = None
    base_lower: np.ndarray | None = None
    q_base: np.ndarray | None = None
    v_base: np.ndarray | None = None
    arm_joints: tuple[str, ...] = ()
    base_joints: tuple[str, ...] = ()
    task_name: str = ""
    info: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | os.PathLike[str], task_name: str = "") -> SavedDirectTrajectory:
        """Read a direct ``trajectory.npz``.

        Raises
        ------
        ResultFileError
            Missing, corrupt, or without one of :data:`DIRECT_TRAJECTORY_KEYS`.
        """
        arrays = read_arrays(path, DIRECT_TRAJECTORY_KEYS, "direct-method trajectory")
        check_arrays(path, arrays, "direct")
        return cls(task_name=task_name, **_fields(cls, arrays))

    @property
    def success(self) -> bool:
        return bool(self.info.get("success", True))

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """x = [q, v] at times t by cubic Hermite interpolation, (2m,) or (2m, N)."""
        spline = CubicHermiteSpline(
            self.t, np.vstack([self.q, self.v]), np.vstack([self.v, self.a]), axis=1
        )
        return spline(np.clip(t, self.t[0], self.t[-1]))


def load_trajectory(
    path: str | os.PathLike[str], task_name: str = ""
) -> SavedTrajectory | SavedDirectTrajectory:
    """Read a trajectory file of either kind (indirect when it holds a solve_bvp mesh)."""
    arrays = read_arrays(path)
    if "mesh_t" in arrays or "costate" in arrays:
        return SavedTrajectory.load(path, task_name)
    return SavedDirectTrajectory.load(path, task_name)


__all__ = [
    "DIRECT_TRAJECTORY_KEYS",
    "TRAJECTORY_KEYS",
    "SavedDirectTrajectory",
    "SavedMesh",
    "SavedTrajectory",
    "check_arrays",
    "hermite_spline",
    "load_trajectory",
    "read_arrays",
    "trajectory_arrays",
]
