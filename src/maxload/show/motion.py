"""What the figures and the viewer read from a solution: one trajectory and its task.

Everything in :mod:`maxload.show` takes a :class:`~maxload.trajectory.Trajectory`
(a TPBVP solution, a direct solution, or one read back from a result directory)
together with the :class:`~maxload.task.Task` it solves, passed explicitly: a
trajectory's task name is never looked up among the bundled tasks, so a user's
task named like a bundled one is drawn with its own robot and boundary values.

:func:`as_trajectory` accepts a trajectory, or a search result
(:class:`~maxload.search.PayloadResult`, :class:`~maxload.search.MinTimeResult`)
whose ``solution`` is one; it checks for the fields of the trajectory
interface, so any object that has them (duck typing) is drawn the same way.
:func:`arm_positions` evaluates the arm at any times through the trajectory's
``state(t)``; :func:`trajectory_configurations` adds the prescribed base motion
to give full robot configurations.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload.errors import InvalidValueError
from maxload.task import task_at

if TYPE_CHECKING:
    from maxload.task import Task
    from maxload.trajectory import Trajectory

#: Frame rate of :func:`maxload.show.viz.play` animations [1/s].
PLAY_FPS = 50.0

#: Fields of :class:`maxload.trajectory.Trajectory` that the figures and the viewer read.
TRAJECTORY_FIELDS = (
    "t",
    "q",
    "v",
    "u",
    "upper",
    "lower",
    "base_force",
    "base_upper",
    "base_lower",
    "payload",
    "final_time",
)

#: Frames are at most ``1/fps`` apart; this slack keeps t_f·fps = an integer from adding one [1].
FRAME_COUNT_SLACK = 1e-9


def as_trajectory(result: Any) -> Trajectory:
    """The trajectory to show: ``result`` itself, or a search result's ``solution``.

    Parameters
    ----------
    result
        A :class:`~maxload.trajectory.Trajectory` (or any object with its
        fields, :data:`TRAJECTORY_FIELDS`), or a
        :class:`~maxload.search.PayloadResult` / :class:`~maxload.search.MinTimeResult`.

    Raises
    ------
    InvalidValueError
        A search result without a solution, or an object that lacks fields of
        the trajectory interface (the message names them).
    """
    from maxload.search import MinTimeResult, PayloadResult

    if isinstance(result, PayloadResult | MinTimeResult):
        if result.solution is None:
            raise InvalidValueError(
                "result.solution", None, "a solution to show (the search found no feasible one)"
            )
        result = result.solution
    missing = [f for f in TRAJECTORY_FIELDS if not hasattr(result, f)]
    if missing:
        raise InvalidValueError(
            "result",
            type(result).__name__,
            "a Trajectory (a TPBVPResult, DirectResult or saved trajectory) or a "
            f"PayloadResult/MinTimeResult with a .solution; missing {', '.join(missing)}",
        )
    return result


def check_task(traj: Trajectory, task: Task | None) -> Task:
    """``task`` if it is a Task whose arm has as many joints as the trajectory.

    Raises
    ------
    InvalidValueError
        No task (``None``: pass the task solved; a trajectory's task name is
        not looked up), or a task whose arm does not match.
    """
    if task is None:
        raise InvalidValueError(
            "task", None, "the Task the result solves (a result's task name is not looked up)"
        )
    m = int(np.shape(traj.q)[0])
    if m != task.robot.n_arm:
        raise InvalidValueError(
            "task",
            task.name,
            f"a task whose arm has {m} joints like the result (it has {task.robot.n_arm})",
        )
    return task


def positive(name: str, value: object) -> float:
    """``value`` as a finite float > 0; InvalidValueError naming ``name`` otherwise."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidValueError(name, value, "a finite number > 0") from None
    if not math.isfinite(x) or x <= 0.0:
        raise InvalidValueError(name, value, "a finite number > 0")
    return x


def arm_positions(traj: Trajectory, times: np.ndarray) -> np.ndarray:
    """Arm positions q(t), (m, N) [rad or m], at ``times`` [s].

    Through the trajectory's ``state(t)`` (calling it is the same by the
    :class:`~maxload.trajectory.Trajectory` protocol); an object that offers
    neither, or whose interpolant is gone (``AttributeError``), is
    interpolated linearly on its own grid ``t``.
    """
    times = np.asarray(times, dtype=float)
    m = int(np.shape(traj.q)[0])
    evaluate = getattr(traj, "state", None)
    if not callable(evaluate) and callable(traj):
        evaluate = traj
    if callable(evaluate):
        try:
            return np.asarray(evaluate(times), dtype=float).reshape(-1, times.size)[:m]
        except AttributeError:  # e.g. a solution whose solver interpolant was dropped
            pass
    t = np.asarray(traj.t, dtype=float)
    q = np.asarray(traj.q, dtype=float)
    return np.vstack([np.interp(times, t, q[i]) for i in range(m)])


def trajectory_configurations(
    result: Any, task: Task, fps: float = PLAY_FPS
) -> tuple[np.ndarray, np.ndarray]:
    """Full robot configurations along a solution, resampled at a frame rate.

    Parameters
    ----------
    result
        A :class:`~maxload.trajectory.Trajectory`, or a search result with a
        ``.solution`` (see :func:`as_trajectory`).
    task
        The task solved (required).  Its base motion is re-timed to the
        result's final time when they differ.
    fps
        Frames per second [1/s]; the frames are evenly spaced from 0 to t_f
        inclusive, at most ``1/fps`` apart.

    Returns
    -------
    times : (N,) array [s]
    Q : (N, nq) array [rad or m]
        Configurations in Pinocchio's order: base coordinates from the task's
        base motion, arm positions from the solution.

    Raises
    ------
    InvalidValueError
        Not a solution, a search result without one, no task or a task whose
        arm does not match, or a bad ``fps``.
    """
    traj = as_trajectory(result)
    task = check_task(traj, task)
    fps = positive("fps", fps)
    tf = positive("result.final_time", traj.final_time)
    n = max(2, math.ceil(tf * fps - FRAME_COUNT_SLACK) + 1)
    times = np.linspace(0.0, tf, n)
    motion = task_at(task, tf).base_motion
    robot = task.robot
    Q = np.zeros((n, robot.nq))
    if robot.n_base:
        Q[:, robot.base_q] = np.asarray(motion(times)[0], dtype=float).reshape(robot.n_base, n).T
    Q[:, robot.arm_q] = arm_positions(traj, times).T
    return times, Q


__all__ = [
    "PLAY_FPS",
    "TRAJECTORY_FIELDS",
    "arm_positions",
    "as_trajectory",
    "check_task",
    "positive",
    "task_at",
    "trajectory_configurations",
]
