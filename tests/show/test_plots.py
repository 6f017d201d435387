"""Tests of :mod:`maxload.show.plots`: files, units on every axis, robot drawings, atomic writes.

The path figures of the wheeled and PUMA robots use made-up trajectories
(straight lines between the boundary configurations): drawing needs no solve.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from maxload.indirect.bvp import solve_tpbvp
from maxload.results import report
from maxload.show import plots
from maxload.task import load_task

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
UNIT_MARK = "["  # every axis label carries its unit in brackets


@pytest.fixture(scope="module")
def single():
    task = load_task("single-link")
    sol = solve_tpbvp(task, 0.5)
    assert sol.success
    return task, sol


def fake_trajectory(task, nodes: int = 41, base_bounds: bool = False) -> SimpleNamespace:
    """A straight-line motion between the task's boundary states, with made-up torques."""
    m = task.m
    t = np.linspace(0.0, task.final_time, nodes)
    s = t / task.final_time
    q = task.x0[:m, None] + (task.xf[:m] - task.x0[:m])[:, None] * s
    v = np.gradient(q, t, axis=1)
    u = np.sin(2 * np.pi * s)[None, :] * task.actuators.k1[:, None] * 0.8
    up, lo = task.actuators.upper(v), task.actuators.lower(v)
    nb = task.robot.n_base
    traj = SimpleNamespace(
        t=t,
        q=q,
        v=v,
        u=u,
        upper=up,
        lower=lo,
        base_force=np.cos(t)[None].repeat(nb, 0),
        base_upper=None,
        base_lower=None,
        payload=1.0,
        final_time=task.final_time,
    )
    if base_bounds:
        traj.base_upper = np.full((nb, nodes), 2.0)
        traj.base_lower = np.full((nb, nodes), -2.0)
    return traj


def labels_have_units(fig) -> None:
    for ax in fig.axes:
        assert UNIT_MARK in ax.get_ylabel(), ax.get_ylabel()
        if ax.get_xlabel():
            assert UNIT_MARK in ax.get_xlabel(), ax.get_xlabel()
    # shared time axes: the bottom one names it
    assert any(ax.get_xlabel() for ax in fig.axes)


def test_write_figures_png_and_svg(tmp_path, single):
    task, sol = single
    files = plots.write_figures(sol, task, tmp_path)
    names = sorted(f.name for f in files)
    expected = sorted(
        f"{s}.{e}" for s in ("angles", "velocities", "torques", "path") for e in "png svg".split()
    )
    assert names == expected  # single-link has no bounded base drive: no base_force figure
    for f in files:
        data = f.read_bytes()
        assert data.startswith(PNG_MAGIC) if f.suffix == ".png" else b"<svg" in data[:2000]
    assert [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_saved_trajectory_plots_like_the_live_one(tmp_path, single):
    task, sol = single
    report.write_result(tmp_path, sol, task)
    saved = report.load_result(tmp_path)
    files = plots.write_figures(saved.trajectory(), saved.task(), tmp_path)
    assert len(files) == 8


@pytest.mark.parametrize(
    "make", [plots.angles_figure, plots.velocities_figure, plots.torques_figure]
)
def test_time_figures_one_subplot_per_joint_with_units(make):
    task = load_task("puma-track")
    fig = make(fake_trajectory(task), task)
    assert len(fig.axes) == task.m
    labels_have_units(fig)
    assert fig.axes[-1].get_xlabel() == "time t [s]"


def test_torque_figure_shows_both_bounds():
    task = load_task("wheeled-2link")
    fig = plots.torques_figure(fake_trajectory(task), task)
    for ax in fig.axes:
        labels = [line.get_label() for line in ax.get_lines()]
        assert any("U⁺" in s for s in labels) and any("U⁻" in s for s in labels)
        assert "[N·m]" in ax.get_ylabel()


def test_base_force_figure_only_with_bounds():
    task = load_task("puma-track")
    assert plots.base_force_figure(fake_trajectory(task), task) is None
    fig = plots.base_force_figure(fake_trajectory(task, base_bounds=True), task)
    assert len(fig.axes) == task.robot.n_base
    labels_have_units(fig)
    assert fig.axes[0].get_ylabel() == "track [N]"  # a prismatic drive: a force


def test_path_figure_planar_robot_in_xy():
    task = load_task("wheeled-2link")
    fig = plots.path_figure(fake_trajectory(task), task)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    labels = [line.get_label() for line in ax.get_lines()]
    assert sum(lab.startswith("t = ") for lab in labels) == len(plots.SNAPSHOT_FRACTIONS)
    assert "base" in labels and "tool" in labels
    assert ax.patches or ax.collections  # the base's box outline
    # the robot at t = 0 starts at the base's start and ends at the tool's first point
    snap0 = next(line for line in ax.get_lines() if line.get_label() == "t = 0 s")
    x, y = snap0.get_data()
    start = np.asarray(task.base_motion.describe()["start"])
    np.testing.assert_allclose([x[0], y[0]], start, atol=1e-9)


def test_path_figure_spatial_robot_in_two_projections():
    task = load_task("puma-track")
    fig = plots.path_figure(fake_trajectory(task), task)
    assert len(fig.axes) == 2
    labels_have_units(fig)
    assert [(a.get_xlabel(), a.get_ylabel()) for a in fig.axes] == [
        ("x [m]", "y [m]"),
        ("y [m]", "z [m]"),
    ]


def test_payload_time_figure_marks_infeasible(tmp_path):
    files = plots.write_time_study_figure([1.0, 1.2, 0.8], [5.0, 6.5, None], tmp_path, "t")
    assert sorted(f.name for f in files) == [
        "payload_vs_final_time.png",
        "payload_vs_final_time.svg",
    ]
    fig = plots.payload_time_figure([1.0, 1.2, 0.8], [5.0, 6.5, None])
    ax = fig.axes[0]
    assert ax.get_xlabel() == "final time $t_f$ [s]"
    assert ax.get_ylabel() == "maximum payload $m_p$ [kg]"
    assert [line.get_label() for line in ax.get_lines()] == ["maximum payload", "infeasible"]


def test_failed_figure_write_keeps_old_file(tmp_path, single, monkeypatch):
    task, sol = single
    old = tmp_path / "angles.png"
    old.write_bytes(b"old figure")

    def boom(src, dst):
        raise OSError("simulated failure of os.replace")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="simulated"):
        plots.save_figure(plots.angles_figure(sol, task), tmp_path, "angles")
    monkeypatch.undo()
    assert old.read_bytes() == b"old figure"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["angles.png"]


def test_import_is_light():
    code = (
        "import sys, maxload.show.plots, maxload.results.report; "
        "sys.exit('matplotlib' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parent).returncode == 0


def legend_count(fig) -> int:
    """Legends of a figure: its own and those of its axes."""
    return len(fig.legends) + sum(ax.get_legend() is not None for ax in fig.axes)


def test_saved_figures_have_one_legend_and_math_text_titles(tmp_path, single, monkeypatch):
    task, sol = single
    saved = []
    real_save = plots.save_figure

    def spy(fig, directory, stem, formats=plots.FORMATS):
        saved.append((stem, fig))
        return real_save(fig, directory, stem, formats)

    monkeypatch.setattr(plots, "save_figure", spy)
    plots.write_figures(sol, task, tmp_path)
    plots.write_time_study_figure([1.0, 1.2], [5.0, None], tmp_path, "single-link")
    puma = load_task("puma-track")  # three joints, a bounded base drive, two path views
    fake = fake_trajectory(puma, base_bounds=True)
    plots.write_figures(fake, puma, tmp_path / "puma")
    stems = [stem for stem, _ in saved]
    assert stems == [
        "angles",
        "velocities",
        "torques",
        "path",
        plots.TIME_STUDY_FIGURE,
        "angles",
        "velocities",
        "torques",
        "base_force",
        "path",
    ]
    for stem, fig in saved:
        assert legend_count(fig) == 1, stem
        title = fig.get_suptitle()
        assert "$m_p$" in title, (stem, title)
        assert "m_p" not in title.replace("$m_p$", ""), (stem, title)  # no ASCII m_p
        if stem != plots.TIME_STUDY_FIGURE:
            assert "$t_f$ = " in title and "t_f =" not in title.replace("$t_f$ =", "")
