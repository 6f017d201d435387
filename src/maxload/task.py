"""Tasks: one validated description of a maximum-payload problem (paper §5), from TOML.

A task names the robot (a bundled name or a URDF path), the payload frame,
the prescribed base motion and its nonholonomic model, the arm's boundary
conditions (joint values, or tool points solved by inverse kinematics), the
actuator constants, the weights W₁, W₂, R of Eq. 26, W_p, W_v, ε of Eq. 33,
the final time and the search settings.  Every field is checked on loading
and a wrong one raises :class:`~maxload.errors.TaskError` naming it.  Magnitudes
must be physically sensible: t_f in [1e-3, 1e4] s, coordinates, rates and
gravity at most 1e4 in magnitude, the differential drive's offset L₀ in
[1e-3, 1e4] m, actuator constants and weights at most 1e12.  R must be
diagonal: with actuator bounds, Eq. 32's per-joint clip is the minimiser of H
over the torque box only for a diagonal R.

Example (the bundled ``wheeled-2link`` task)::

    name = "wheeled-2link"
    final_time = 1.9
    [robot]
    name = "wheeled-2link"      # or urdf = "path", or mount = "ur5" with base = "track"
    [base_motion]
    type = "differential-drive"
    start = [0.75, 0.2]
    end = [1.6, 0.5]
    offset = 0.4
    [boundary]
    q0 = [1.554, 1.998]
    qf = [-0.858, 1.09]
    [actuators]                 # omit for the URDF's effort/velocity limits
    k1 = [34.67, 12.21]
    k2 = [6.45, 2.4]
    [cost]
    W1 = [0, 0]
    W2 = [0.01, 0.01]
    R = [1e-5, 1e-5]
    [search]
    payload_min = 2.0
    accuracy = 0.1
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from maxload._checks import (
    ACCURACY_MIN_KG,
    ACCURACY_MIN_S,
    DIAGONAL_R_REASON,
    TableReader,
    check_search_steps,
    is_diagonal,
    printable_string,
    same_time,
)
from maxload.base_motion import (
    BaseMotion,
    DifferentialDrive,
    NoBaseMotion,
    QuinticTrack,
    full_configuration,
)
from maxload.boundary import read_boundary
from maxload.errors import InvalidValueError, TaskError, UnknownNameError
from maxload.model.actuators import DCMotorBounds, bounds_from_table
from maxload.model.robot import Robot
from maxload.task_limits import LimitSettings, read_limits
from maxload.task_robot import read_robot
from maxload.task_settings import (
    BASE_CONSTRAINTS,
    Accuracy,
    DirectSettings,
    SearchSettings,
    SolverSettings,
)

_AXES = {"x": 0, "y": 1, "z": 2}
#: Admissible final times [s].
FINAL_TIME_RANGE = (1e-3, 1e4)
#: Largest magnitude of a coordinate, rate or gravity component [m, rad, m/s, rad/s, m/s²].
MAX_COORDINATE = 1e4
#: Admissible offsets L₀ of a differential drive [m].
OFFSET_RANGE = (1e-3, 1e4)
#: Longest task name and description [characters].
MAX_NAME_LENGTH = 100
MAX_DESCRIPTION_LENGTH = 2000
#: Largest actuator constant or weight [N·m, N·m·s/rad, rad/s, 1].
MAX_CONSTANT = 1e12
_TOP_KEYS = {
    "name",
    "description",
    "final_time",
    "robot",
    "base_motion",
    "boundary",
    "actuators",
    "base_actuators",
    "cost",
    "accuracy",
    "search",
    "solver",
    "direct",
    "limits",
}


def bundled_tasks() -> dict[str, str]:
    """Bundled task names → their one-line descriptions."""
    out = {}
    for entry in sorted(resources.files("maxload.tasks").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            out[entry.name[:-5]] = str(data.get("description", ""))
    return out


# ----------------------------------------------------------------- the task
@dataclass
class Task:
    """A maximum-payload task (see the module docstring for the TOML form).

    Attributes
    ----------
    robot : Robot
        The robot (its payload is set per solve).
    base_motion : BaseMotion
    x0, xf : (2m,) [rad, rad/s]
        Arm boundary states [q_nr, v_nr] at t = 0 and t_f.
    actuators : DCMotorBounds
        Arm torque bounds (the TPBVP's controls).
    base_actuators : DCMotorBounds or None
        Bounds of the base drive (not a control; checked along the motion).
    actuator_sources : tuple of str
        Per arm joint, where its bound came from: ``"task"``, ``"urdf"`` (the
        joint's ``<limit effort velocity>``) or ``"task (per joint)"``.
    base_actuator_sources : tuple of str
        The same for the base drive's bounds (empty without ``[base_actuators]``).
    limits : LimitSettings or None
        The arm's position and speed limits with their sources, and how the
        indirect method treats them (:mod:`maxload.task_limits`); None: the
        URDF's, checked only (see :func:`limit_settings`).
    W1, W2, R : (m, m)
    accuracy : Accuracy
    final_time : float [s]
    search : SearchSettings
    solver : SolverSettings
    direct : DirectSettings
        The direct NLP's joint limits (on by default).
    dynamics : callable or None
        ``dynamics(robot, base_motion, payload)`` builds the reduced dynamics
        the solvers use; None (the default) is
        :class:`~maxload.dynamics.ReducedDynamics` on Pinocchio.  A substitute
        (a closed-form model in a benchmark) must offer the same methods.
    """

    name: str
    description: str
    robot: Robot
    base_motion: BaseMotion
    x0: np.ndarray
    xf: np.ndarray
    actuators: DCMotorBounds
    W1: np.ndarray
    W2: np.ndarray
    R: np.ndarray
    accuracy: Accuracy
    final_time: float
    search: SearchSettings = field(default_factory=SearchSettings)
    solver: SolverSettings = field(default_factory=SolverSettings)
    base_actuators: DCMotorBounds | None = None
    source: str | None = None
    document: dict = field(default_factory=dict)
    tool_points: tuple[np.ndarray, np.ndarray] | None = None
    dynamics: Callable[[Robot, BaseMotion, float], Any] | None = None
    actuator_sources: tuple[str, ...] = ()
    direct: DirectSettings = field(default_factory=DirectSettings)
    base_actuator_sources: tuple[str, ...] = ()
    limits: LimitSettings | None = None

    @property
    def path_name(self) -> str:
        """The name as a safe directory name (:func:`safe_path_name`)."""
        return safe_path_name(self.name)

    @property
    def m(self) -> int:
        """Number of arm joints (controls)."""
        return self.robot.n_arm

    def with_final_time(self, final_time: float) -> Task:
        """A copy with another t_f (base motion re-timed), sharing the robot."""
        return replace(
            self,
            final_time=float(final_time),
            base_motion=self.base_motion.with_duration(final_time),
        )

    def describe(self) -> dict:
        """JSON-friendly summary of the task."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "robot": self.robot.name,
            "arm_joints": list(self.robot.arm_joints),
            "base_joints": list(self.robot.base_joints),
            "gravity": self.robot.gravity_vector.tolist(),
            "armature": {
                j: float(self.robot.model.armature[i])
                for j, i in zip(self.robot.arm_joints, self.robot.arm_v, strict=True)
            },
            "final_time": self.final_time,
            "base_motion": self.base_motion.describe(),
            "x0": self.x0.tolist(),
            "xf": self.xf.tolist(),
            "actuators": self.actuators.to_dict(),
            "actuator_sources": dict(
                zip(self.robot.arm_joints, self.actuator_sources, strict=False)
            ),
            "base_actuators": None
            if self.base_actuators is None
            else self.base_actuators.to_dict(),
            "base_actuator_sources": dict(
                zip(self.robot.base_joints, self.base_actuator_sources, strict=False)
            ),
            "limits": limit_settings(self).describe(),
            "W1": np.diag(self.W1).tolist(),
            "W2": np.diag(self.W2).tolist(),
            "R": np.diag(self.R).tolist(),
            "epsilon": self.accuracy.epsilon,
            "search": {k: getattr(self.search, k) for k in self.search.__dataclass_fields__},
        }


# ------------------------------------------------------------------ loading
def load_task(name_or_path: str | Path) -> Task:
    """Load a bundled task by name, or a task from a ``.toml`` file.

    Raises
    ------
    UnknownNameError
        Neither a bundled name nor an existing file (lists the bundled tasks).
    TaskError
        Unreadable TOML, or a field missing, mistyped or inconsistent (names it).
    """
    text: str
    source: str
    s = str(name_or_path)
    bundled = bundled_tasks()
    base_dir: Path | None = None
    if s in bundled:
        text = resources.files("maxload.tasks").joinpath(f"{s}.toml").read_text("utf-8")
        source = s
    else:
        p = Path(s)
        try:
            is_file = p.is_file()
        except (OSError, ValueError) as exc:  # a name too long for the OS, a NUL byte
            shown = s if len(s) <= 80 else s[:77] + "..."
            if p.suffix == ".toml" or "/" in s:
                reason = getattr(exc, "strerror", None) or exc
                raise TaskError("task", f"cannot access {shown}: {reason}") from None
            raise UnknownNameError("task", shown, bundled) from None
        if not is_file:
            if p.suffix == ".toml" or "/" in s:
                raise TaskError("task", f"file not found: {s}")
            raise UnknownNameError("task", s, bundled)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise TaskError("task", f"cannot read {s}: {exc}") from None
        source = str(p)
        base_dir = p.parent
    return task_from_toml(text, source=source, base_dir=base_dir)


def task_from_toml(text: str, source: str = "<string>", base_dir: Path | None = None) -> Task:
    """Parse and validate a task from TOML text; see :func:`load_task`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskError("toml", f"not valid TOML ({exc})", source) from None
    except ValueError as exc:  # an integer beyond Python's digit limit
        raise TaskError(
            "toml", f"not a usable number ({str(exc).splitlines()[0]})", source
        ) from None
    except RecursionError:
        raise TaskError("toml", "not valid TOML (nested too deeply)", source) from None
    return task_from_dict(doc, source=source, base_dir=base_dir)


def task_from_dict(
    doc: dict, source: str = "<dict>", base_dir: Path | None = None, robot: Robot | None = None
) -> Task:
    """Validate a task given as a (TOML-like) dictionary; see :func:`load_task`.

    ``robot``: use this robot instead of loading the one ``[robot]`` names (a
    result's stored copy of it); the table is still checked and its gravity applied.
    """
    top = TableReader(doc, "", source)
    top.check_unknown(_TOP_KEYS)
    name = printable_string(top, "name", "task", MAX_NAME_LENGTH)
    description = printable_string(top, "description", "", MAX_DESCRIPTION_LENGTH)
    final_time = top.number("final_time", minimum=FINAL_TIME_RANGE[0], maximum=FINAL_TIME_RANGE[1])

    # robot
    rt = top.table_of("robot", required=True)
    robot = read_robot(rt, source, base_dir, robot)
    m = robot.n_arm

    # base motion
    motion = _base_motion(top.table_of("base_motion"), robot, final_time)

    # joint limits, then the boundary conditions within them
    limits = read_limits(top.table_of("limits"), robot)
    x0, xf, tool_points = read_boundary(
        top.table_of("boundary", required=True), robot, motion, source, limits.limits
    )

    # actuators
    actuators, actuator_sources = bounds_from_table(
        top.table_of("actuators"),
        robot.arm_joints,
        robot.model.effortLimit[robot.arm_v],
        robot.model.velocityLimit[robot.arm_v],
        MAX_CONSTANT,
    )
    bat = top.table_of("base_actuators")
    base_act, base_sources = None, ()
    if bat is not None:
        base_act, base_sources = bounds_from_table(
            bat,
            robot.base_joints,
            robot.model.effortLimit[robot.base_v],
            robot.model.velocityLimit[robot.base_v],
            MAX_CONSTANT,
        )

    # cost
    ct = top.table_of("cost", required=True)
    ct.check_unknown({"W1", "W2", "R"})
    W1 = ct.matrix("W1", m, default=0.0, max_abs=MAX_CONSTANT)
    W2 = ct.matrix("W2", m, default=0.0, max_abs=MAX_CONSTANT)
    R = ct.matrix("R", m, max_abs=MAX_CONSTANT)
    for key, W, pd in (("W1", W1, False), ("W2", W2, False), ("R", R, True)):
        eig = np.linalg.eigvalsh(W)
        if (pd and eig.min() <= 0) or eig.min() < -1e-12:
            raise ct.err(
                key,
                "expected a positive "
                + ("definite" if pd else "semidefinite")
                + f" weight, eigenvalues {eig.tolist()}",
            )
    if not is_diagonal(R):
        raise ct.err("R", f"expected a diagonal weight: {DIAGONAL_R_REASON} (give n numbers)")

    # accuracy
    at = top.table_of("accuracy") or TableReader({}, "accuracy", source)
    at.check_unknown({"Wp", "Wv", "epsilon"})
    accuracy = Accuracy(
        Wp=at.vector("Wp", m, default=[1.0] * m, minimum=0.0, max_abs=MAX_CONSTANT),
        Wv=at.vector("Wv", m, default=[1.0] * m, minimum=0.0, max_abs=MAX_CONSTANT),
        epsilon=at.number("epsilon", 1e-4, minimum=0.0, strict=True),
    )

    # search
    st = top.table_of("search") or TableReader({}, "search", source)
    st.check_unknown(set(SearchSettings.__dataclass_fields__))
    d = SearchSettings()
    search = SearchSettings(
        payload_min=st.number("payload_min", d.payload_min, minimum=0.0),
        accuracy=st.number("accuracy", d.accuracy, minimum=0.0, strict=True),
        step=st.number("step", d.step, minimum=0.0, strict=True),
        payload_max=st.number("payload_max", d.payload_max, minimum=0.0, strict=True),
        final_time_max=st.number(
            "final_time_max", None, minimum=0.0, strict=True, maximum=FINAL_TIME_RANGE[1]
        ),
        time_accuracy=st.number("time_accuracy", d.time_accuracy, minimum=0.0, strict=True),
        time_step=st.number("time_step", d.time_step, minimum=0.0, strict=True),
    )
    if search.payload_max <= search.payload_min:
        raise st.err("payload_max", "expected payload_max > payload_min")
    try:
        check_search_steps(search.step, search.accuracy, "step", "accuracy", ACCURACY_MIN_KG)
        check_search_steps(
            search.time_step, search.time_accuracy, "time_step", "time_accuracy", ACCURACY_MIN_S
        )
    except InvalidValueError as exc:
        raise st.err(exc.field, f"expected {exc.expected}, got {exc.value!r}") from None

    sv = top.table_of("solver") or TableReader({}, "solver", source)
    sv.check_unknown(set(SolverSettings.__dataclass_fields__))
    ds = SolverSettings()
    solver = SolverSettings(
        tol=sv.number("tol", ds.tol, minimum=0.0, strict=True),
        max_nodes=sv.integer("max_nodes", ds.max_nodes, minimum=10),
        bound_sensitivity=sv.boolean("bound_sensitivity", ds.bound_sensitivity),
        warm_nodes=sv.integer("warm_nodes", ds.warm_nodes, minimum=10),
        base_constraint=sv.string("base_constraint", ds.base_constraint),
    )
    if solver.base_constraint not in BASE_CONSTRAINTS:
        raise sv.err(
            "base_constraint",
            f"expected one of {list(BASE_CONSTRAINTS)}, got {solver.base_constraint!r}",
        )
    dt = top.table_of("direct") or TableReader({}, "direct", source)
    dt.check_unknown(set(DirectSettings.__dataclass_fields__))
    direct = DirectSettings(
        position_limits=dt.boolean("position_limits", True),
        velocity_limits=dt.boolean("velocity_limits", True),
    )
    return Task(
        name=name,
        description=description,
        robot=robot,
        base_motion=motion,
        x0=x0,
        xf=xf,
        actuators=actuators,
        base_actuators=base_act,
        actuator_sources=actuator_sources,
        base_actuator_sources=tuple(base_sources),
        limits=limits,
        W1=W1,
        W2=W2,
        R=R,
        accuracy=accuracy,
        final_time=final_time,
        search=search,
        solver=solver,
        direct=direct,
        source=source,
        document=copy.deepcopy(doc),
        tool_points=tool_points,
    )


def _base_motion(bt: TableReader | None, robot: Robot, final_time: float) -> BaseMotion:
    if bt is None:
        if robot.n_base:
            raise TaskError(
                "base_motion", f"missing (the robot has base joints {list(robot.base_joints)})"
            )
        return NoBaseMotion(final_time)
    kind = bt.string("type")
    kinds = {"none", "track", "differential-drive"}
    if kind not in kinds:
        raise bt.err("type", f"expected one of {sorted(kinds)}, got {kind!r}")
    if kind == "none":
        bt.check_unknown({"type"})
        if robot.n_base:
            raise bt.err("type", f"'none' but the robot has base joints {list(robot.base_joints)}")
        return NoBaseMotion(final_time)
    if kind == "track":
        bt.check_unknown({"type", "start", "end"})
        n = robot.n_base
        if n == 0:
            raise bt.err("type", "'track' needs base joints on the robot")
        return QuinticTrack(
            bt.vector("start", n, max_abs=MAX_COORDINATE),
            bt.vector("end", n, max_abs=MAX_COORDINATE),
            final_time,
        )
    bt.check_unknown({"type", "start", "end", "offset", "heading"})
    if robot.n_base != 3:
        raise bt.err(
            "type",
            "'differential-drive' needs three base joints [x_f, y_f, theta_0], "
            f"the robot has {list(robot.base_joints)}",
        )
    start = bt.vector("start", 2, max_abs=MAX_COORDINATE)
    end = bt.vector("end", 2, max_abs=MAX_COORDINATE)
    offset = bt.number("offset", minimum=OFFSET_RANGE[0], maximum=OFFSET_RANGE[1])
    heading = bt.number("heading", 0.0, max_abs=MAX_COORDINATE)
    try:
        return DifferentialDrive(start, end, final_time, offset=offset, heading=heading)
    except InvalidValueError as exc:  # pragma: no cover - the ranges above exclude it
        raise TaskError("base_motion", str(exc), bt.source) from None


def limit_settings(task: Task) -> LimitSettings:
    """The task's joint limits and their treatment (the URDF's, checked, when not given)."""
    return task.limits if task.limits is not None else LimitSettings.of_robot(task.robot)


def with_base_constraint(task: Task, rule: str) -> Task:
    """A copy of ``task`` whose base-drive bound follows ``rule`` (:data:`BASE_CONSTRAINTS`).

    ``with_base_constraint(task, "post-check")`` is the paper's rule (§5.2: the TPBVP
    ignores the base drive, the search checks it), which the reproduction of the
    paper's figures requests explicitly; ``"pmp"`` (the default) bounds the base
    force inside the minimum principle.

    Raises
    ------
    InvalidValueError
        ``rule`` is not one of :data:`BASE_CONSTRAINTS`.
    """
    if rule not in BASE_CONSTRAINTS:
        raise InvalidValueError("base_constraint", rule, f"one of {list(BASE_CONSTRAINTS)}")
    return replace(task, solver=replace(task.solver, base_constraint=rule))


def task_at(task: Task, final_time: float) -> Task:
    """The task itself, or a copy re-timed to ``final_time`` [s] when that differs.

    Final times within :data:`~maxload._checks.TIME_MATCH` are the same.
    """
    if same_time(task.final_time, final_time):
        return task
    return task.with_final_time(float(final_time))


def safe_path_name(name: str) -> str:
    """``name`` as one safe path component: letters, digits, ``.``, ``_``, ``-`` only.

    Anything else (separators, ``..``, spaces) becomes ``-``; the result is never
    empty, ``.`` or ``..``, so ``out / safe_path_name(task.name)`` stays inside ``out``.
    """
    slug = re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip(".-")
    return slug[:MAX_NAME_LENGTH] or "task"


def configuration(task: Task, t: float, q_nr: np.ndarray) -> np.ndarray:
    """Full configuration q at time t [s] for arm angles q_nr."""
    return full_configuration(task.robot, task.base_motion(t)[0], q_nr)
