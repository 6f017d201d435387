"""Tests of :mod:`maxload.show.motion`: the trajectory interface is all the viewer reads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from maxload.errors import InvalidValueError
from maxload.show import motion
from maxload.task import Task, load_task
from maxload.trajectory import Trajectory

#: Grid nodes of the coarse test trajectory: linear interpolation on it is visibly off [1].
COARSE_NODES = 3
#: A linear interpolant between 3 nodes of a sine misses it by more than this [rad].
INTERPOLATION_GAP = 1e-2


@dataclass
class SineTrajectory(Trajectory):
    """A made-up Trajectory: q_i(t) = x0_i + sin(πt/t_f) on a coarse grid, exact in state(t)."""

    task: Task
    payload: float = 1.0

    def __post_init__(self) -> None:
        self.final_time = self.task.final_time
        self.t = np.linspace(0.0, self.final_time, COARSE_NODES)
        x = self.state(self.t)
        m = self.task.m
        self.q, self.v = x[:m], x[m:]
        self.u = self.upper = self.lower = np.zeros_like(self.q)
        self.base_force = np.zeros((self.task.robot.n_base, COARSE_NODES))
        self.base_upper = self.base_lower = None

    def state(self, t):
        t = np.asarray(t, dtype=float)
        w = np.pi / self.final_time
        x0 = self.task.x0[: self.task.m].reshape(-1, *([1] * t.ndim))
        q = x0 + np.sin(w * t)
        v = np.broadcast_to(w * np.cos(w * t), q.shape)
        return np.concatenate([q, v])

    def torque(self, t):
        return np.zeros((self.task.m, *np.shape(t)))


@pytest.fixture(scope="module")
def task() -> Task:
    return load_task("wheeled-2link")


def test_configurations_evaluate_the_trajectory_state(task: Task) -> None:
    traj = SineTrajectory(task)
    times, Q = motion.trajectory_configurations(traj, task, fps=20)
    exact = traj.state(times)[: task.m].T
    np.testing.assert_allclose(Q[:, task.robot.arm_q], exact, atol=1e-12)
    linear = np.vstack([np.interp(times, traj.t, row) for row in traj.q]).T
    assert np.abs(linear - exact).max() > INTERPOLATION_GAP  # so the test can tell them apart


def test_missing_fields_are_named(task: Task) -> None:
    class Partial:
        t = np.zeros(2)
        q = np.zeros((2, 2))

    with pytest.raises(InvalidValueError, match="missing v, u, upper"):
        motion.as_trajectory(Partial())


def test_task_at_retimes_only_when_the_final_time_differs(task: Task) -> None:
    assert motion.task_at(task, task.final_time) is task
    longer = motion.task_at(task, 2 * task.final_time)
    assert longer.final_time == pytest.approx(2 * task.final_time)
    assert longer.base_motion.duration == pytest.approx(2 * task.final_time)
