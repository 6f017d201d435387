"""Figures of a solution like the paper's Figs. 3–14, as PNG and SVG.

* ``angles``: arm joint positions against time (Figs. 4, 10);
* ``velocities``: arm joint velocities (Figs. 5, 11);
* ``torques``: each actuator's torque with its speed-dependent bounds
  U±(v) = ±K₁ − K₂ v (Figs. 6–7, 12), one subplot per joint;
* ``base_force``: the base drive's force or torque with its bound (Case 2,
  only when the task bounds the base drive);
* ``path``: the Cartesian path of the base and the tool, with the robot drawn
  at t = 0, t_f/4, t_f/2, 3t_f/4 and t_f (Figs. 3, 9); a planar robot is shown
  in x–y, a spatial one in two projections (x–y and y–z);
* ``payload_vs_final_time``: the maximum payload of a time study (Table V).

Every function takes a :class:`~maxload.trajectory.Trajectory` (``t``, ``q``,
``v``, ``u``, ``upper``, ``lower``, ``base_force``, ``base_upper``,
``base_lower``, ``payload``, ``final_time``; a TPBVP or direct solution, or one
read back from a result directory) and the :class:`~maxload.task.Task` it
solves: the joint names, units, boundary values and the robot drawn come from
that task, never from a bundled task of the same name.  Each figure has one
legend (below its subplots), and its title gives the payload and the final
time in math text ($m_p$, $t_f$).

matplotlib is imported inside the functions (``import maxload.show.plots``
stays light and needs no display); figures are :class:`matplotlib.figure.Figure`
objects outside pyplot's registry, and files are written atomically
(:func:`maxload._files.atomic_writer`).
"""

from __future__ import annotations

import logging
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from maxload._files import atomic_writer
from maxload.results.names import FIGURE_FORMATS as FORMATS
from maxload.results.names import SOLUTION_FIGURES, TIME_STUDY_FIGURE, figure_files
from maxload.show.motion import arm_positions, as_trajectory, check_task, task_at

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from maxload.task import Task
    from maxload.trajectory import Trajectory

log = logging.getLogger(__name__)

#: Resolution of the PNG files [dots per inch].
PNG_DPI = 150
#: Fractions of t_f at which the robot is drawn on the path figure [1].
SNAPSHOT_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Samples along the path [1].
PATH_SAMPLES = 201
#: A robot whose frames all stay within this of one height is drawn in x–y [m].
PLANAR_TOLERANCE = 1e-6
#: Width of one subplot row [in] and height of one subplot row [in].
FIG_WIDTH, ROW_HEIGHT = 7.0, 2.0
#: Font size of legends [pt].
LEGEND_FONTSIZE = 8
#: Font size of figure titles [pt].
TITLE_FONTSIZE = 10


def _figure(**kwargs: Any) -> Figure:
    """A new matplotlib Figure (Agg, outside pyplot's registry)."""
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        # headless by default; a session that already runs pyplot keeps its backend
        # (these figures never go through pyplot, so they need none)
        matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(**kwargs)


# ---------------------------------------------------------------- joints
def _is_prismatic(task: Task, joint: str) -> bool:
    model = task.robot.model
    if not model.existJointName(joint):
        return False
    short = model.joints[model.getJointId(joint)].shortname()
    return short.startswith("JointModelP") and not short.startswith("JointModelPlanar")


def _units(task: Task, joint: str) -> tuple[str, str, str]:
    """(position, velocity, effort) units of a joint."""
    if _is_prismatic(task, joint):
        return "m", "m/s", "N"
    return "rad", "rad/s", "N·m"


def _math_safe(text: str) -> str:
    """``text`` with its dollar signs escaped, so matplotlib shows them as they are."""
    return text.replace("$", r"\$")


def _title(traj: Trajectory, task: Task, what: str) -> str:
    """``<task>: <what> ($m_p$ = … kg, $t_f$ = … s)``, in matplotlib's math text."""
    name = _math_safe(task.name or "solution")
    return f"{name}: {what} ($m_p$ = {traj.payload:.4g} kg, $t_f$ = {traj.final_time:.4g} s)"


def _one_legend(fig: Figure, ax: Axes, ncols: int = 3) -> None:
    """One legend for the whole figure, below its subplots, from the handles of ``ax``."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(ncols, len(handles)),
            fontsize=LEGEND_FONTSIZE,
        )


def _stacked(n: int, title: str) -> tuple[Figure, list[Axes]]:
    fig = _figure(figsize=(FIG_WIDTH, ROW_HEIGHT * n + 1.0), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0].tolist()
    fig.suptitle(title, fontsize=TITLE_FONTSIZE)
    axes[-1].set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


# ------------------------------------------------------------- time plots
def angles_figure(traj: Trajectory, task: Task) -> Figure:
    """Arm joint positions q(t) [rad or m], one subplot per joint (Figs. 4, 10)."""
    task = check_task(traj, task)
    names = list(task.robot.arm_joints)
    fig, axes = _stacked(len(names), _title(traj, task, "joint angles"))
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        unit = _units(task, name)[0]
        ax.plot(traj.t, traj.q[i], color="C0", lw=1.6, label="q(t)")
        ax.plot([traj.t[0]], [task.x0[i]], "o", color="k", ms=4, label="boundary values")
        ax.plot([traj.t[-1]], [task.xf[i]], "o", color="k", ms=4)
        ax.set_ylabel(f"{name} [{unit}]")
    _one_legend(fig, axes[0])
    return fig


def velocities_figure(traj: Trajectory, task: Task) -> Figure:
    """Arm joint velocities v(t) [rad/s or m/s], one subplot per joint (Figs. 5, 11)."""
    task = check_task(traj, task)
    names = list(task.robot.arm_joints)
    fig, axes = _stacked(len(names), _title(traj, task, "joint velocities"))
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        unit = _units(task, name)[1]
        ax.plot(traj.t, traj.v[i], color="C2", lw=1.6, label="v(t)")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"{name} [{unit}]")
    _one_legend(fig, axes[0])
    return fig


def _bounded(
    ax: Axes, t: np.ndarray, u: np.ndarray, up: np.ndarray, lo: np.ndarray, label: str
) -> None:
    span = np.concatenate([u, up, lo])
    pad = 0.08 * (np.max(span) - np.min(span) or 1.0)
    top, bottom = np.max(span) + pad, np.min(span) - pad
    ax.fill_between(t, up, top, color="C3", alpha=0.08, lw=0)
    ax.fill_between(t, bottom, lo, color="C3", alpha=0.08, lw=0)
    ax.plot(t, up, "--", color="C3", lw=1.2, label="U⁺(v)")
    ax.plot(t, lo, ":", color="C3", lw=1.4, label="U⁻(v)")
    ax.plot(t, u, color="C0", lw=1.8, label=label)
    ax.set_ylim(bottom, top)


def torques_figure(traj: Trajectory, task: Task) -> Figure:
    """Actuator torques u(t) with their speed-dependent bounds U±(v) (Figs. 6–7, 12)."""
    task = check_task(traj, task)
    names = list(task.robot.arm_joints)
    fig, axes = _stacked(len(names), _title(traj, task, "actuator torques and bounds"))
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        unit = _units(task, name)[2]
        _bounded(ax, traj.t, traj.u[i], traj.upper[i], traj.lower[i], "u(t)")
        ax.set_ylabel(f"{name} [{unit}]")
    _one_legend(fig, axes[0])
    return fig


def base_force_figure(traj: Trajectory, task: Task) -> Figure | None:
    """The base drive's force [N] or torque [N·m] with its bound; None when unbounded."""
    task = check_task(traj, task)
    up, lo, force = traj.base_upper, traj.base_lower, traj.base_force
    if up is None or lo is None or force is None or np.size(force) == 0:
        return None
    names = list(task.robot.base_joints)
    n = np.shape(force)[0]
    if n != len(names):
        raise ValueError(
            f"base_force: expected {len(names)} rows (the base joints of task {task.name!r}), "
            f"got {n}"
        )
    fig, axes = _stacked(n, _title(traj, task, "base drive and its bound"))
    for i, (ax, name) in enumerate(zip(axes, names, strict=True)):
        unit = _units(task, name)[2]
        _bounded(ax, traj.t, force[i], up[i], lo[i], "F(t)")
        ax.set_ylabel(f"{name} [{unit}]")
    _one_legend(fig, axes[0])
    return fig


# ---------------------------------------------------------- Cartesian path
def _chain_frames(task: Task) -> list[str]:
    """Frames drawn as the robot: each arm joint's frame, then the payload frame."""
    frames = list(task.robot.arm_joints)
    if task.robot.payload_frame not in frames:
        frames.append(task.robot.payload_frame)
    return frames


def _box_visuals(task: Task) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Box visuals of the base's links: (link, 4×4 placement in the link, size [m])."""
    import pinocchio as pin

    xml = task.robot.urdf_xml
    if not xml or not task.robot.n_base:
        return []
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return []
    base = set(task.robot.base_joints)
    links = {j.find("child").get("link") for j in root.iter("joint") if j.get("name") in base}
    out = []
    for link in root.iter("link"):
        if link.get("name") not in links:
            continue
        for vis in link.iter("visual"):
            box = vis.find("geometry/box")
            if box is None:
                continue
            origin = vis.find("origin")
            xyz = np.fromstring(origin.get("xyz", "0 0 0"), sep=" ") if origin is not None else None
            rpy = np.fromstring(origin.get("rpy", "0 0 0"), sep=" ") if origin is not None else None
            T = np.eye(4)
            if xyz is not None and xyz.size == 3:
                T[:3, 3] = xyz
            if rpy is not None and rpy.size == 3:
                T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
            size = np.fromstring(box.get("size", "0 0 0"), sep=" ")
            if size.size == 3:
                out.append((link.get("name"), T, size))
    return out


def _box_outline(task: Task, q: np.ndarray, boxes: list, dims: tuple[int, int]) -> list:
    """Outlines (k, 2) of the base's boxes projected on the plane ``dims``, at q."""
    import pinocchio as pin
    from scipy.spatial import ConvexHull, QhullError

    robot = task.robot
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateFramePlacements(robot.model, robot.data)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    outlines = []
    for link, T, size in boxes:
        if not robot.model.existFrame(link):
            continue
        M = robot.data.oMf[robot.model.getFrameId(link)].homogeneous @ T
        pts = (M[:3, :3] @ (0.5 * corners * size).T).T + M[:3, 3]
        p2 = pts[:, list(dims)]
        try:
            hull = ConvexHull(p2)
        except (QhullError, ValueError):
            continue
        outlines.append(p2[hull.vertices])
    return outlines


def path_figure(traj: Trajectory, task: Task) -> Figure:
    """Cartesian path of the base and the tool with the robot at five instants (Figs. 3, 9).

    The robot is drawn through the frames of its arm joints and its payload
    frame, placed by :meth:`Robot.frame_position` on the full configuration
    :func:`maxload.task.configuration` at t = 0, t_f/4, t_f/2, 3t_f/4, t_f; the
    base's box visuals (from the URDF) are outlined at the same instants.
    """
    from maxload.task import configuration

    task = task_at(check_task(traj, task), traj.final_time)
    robot = task.robot
    frames = _chain_frames(task)
    tf = float(traj.final_time)
    ts = np.linspace(0.0, tf, PATH_SAMPLES)
    qs = arm_positions(traj, ts)
    chain = np.empty((ts.size, len(frames), 3))
    for k, t in enumerate(ts):
        q = configuration(task, float(t), qs[:, k])
        for j, f in enumerate(frames):
            chain[k, j] = robot.frame_position(q, f)
    base_path = chain[:, 0]
    tool_path = chain[:, -1]
    planar = np.ptp(chain[..., 2]) < PLANAR_TOLERANCE
    views = [((0, 1), "top view")] if planar else [((0, 1), "top view"), ((1, 2), "side view")]
    axis_names = ("x", "y", "z")
    snap_t = np.array(SNAPSHOT_FRACTIONS) * tf
    snap_k = [int(np.argmin(np.abs(ts - t))) for t in snap_t]
    boxes = _box_visuals(task)

    fig = _figure(
        figsize=(FIG_WIDTH if planar else 2 * FIG_WIDTH * 0.72, 5.6), layout="constrained"
    )
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    fig.suptitle(_title(traj, task, "Cartesian path"), fontsize=TITLE_FONTSIZE)
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"]
    for ax, (dims, label) in zip(axes, views, strict=True):
        a, b = dims
        moving_base = np.ptp(base_path[:, [a, b]], axis=0).max() > PLANAR_TOLERANCE
        if moving_base:
            ax.plot(base_path[:, a], base_path[:, b], "--", color="0.35", lw=1.3, label="base")
        ax.plot(tool_path[:, a], tool_path[:, b], color="C1", lw=2.0, label="tool")
        for n, (k, t) in enumerate(zip(snap_k, snap_t, strict=True)):
            color = cmap(0.1 + 0.8 * n / max(len(snap_k) - 1, 1))
            q = configuration(task, float(ts[k]), qs[:, k])
            if a == 0 and b == 1:
                for outline in _box_outline(task, q, boxes, dims):
                    ax.fill(outline[:, 0], outline[:, 1], color=color, alpha=0.12, lw=0)
                    closed = np.vstack([outline, outline[:1]])
                    ax.plot(closed[:, 0], closed[:, 1], color=color, lw=0.9, alpha=0.7)
            pts = chain[k]
            ax.plot(
                pts[:, a],
                pts[:, b],
                "-o",
                color=color,
                lw=2.4,
                ms=4,
                mfc="white",
                label=f"t = {t:.3g} s",
            )
            ax.plot(pts[-1, a], pts[-1, b], "s", color=color, ms=7)
        ax.plot(tool_path[0, a], tool_path[0, b], "k^", ms=7)
        ax.plot(tool_path[-1, a], tool_path[-1, b], "kv", ms=7)
        ax.annotate("start", tool_path[0, [a, b]], textcoords="offset points", xytext=(6, 6))
        ax.annotate("end", tool_path[-1, [a, b]], textcoords="offset points", xytext=(6, -12))
        ax.set_xlabel(f"{axis_names[a]} [m]")
        ax.set_ylabel(f"{axis_names[b]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        if not planar:
            ax.set_title(f"{label} ({axis_names[a]}–{axis_names[b]})", fontsize=9)
    _one_legend(fig, axes[0], ncols=len(SNAPSHOT_FRACTIONS) + 2)
    return fig


# ----------------------------------------------------------- time study
def payload_time_figure(
    final_times: Sequence[float],
    payloads: Sequence[float | None],
    task_name: str = "",
) -> Figure:
    """Maximum payload $m_p$ [kg] against the final time $t_f$ [s] (the paper's Table V study).

    Final times with no feasible payload (``None`` or NaN) are marked on the time axis.
    """
    tf = np.asarray(final_times, dtype=float)
    mp = np.array([np.nan if p is None else float(p) for p in payloads])
    order = np.argsort(tf)
    tf, mp = tf[order], mp[order]
    fig = _figure(figsize=(FIG_WIDTH * 0.85, 4.2), layout="constrained")
    ax = fig.subplots()
    ok = np.isfinite(mp)
    ax.plot(tf[ok], mp[ok], "-o", color="C0", lw=1.8, ms=5, label="maximum payload")
    for x, y in zip(tf[ok], mp[ok], strict=True):
        ax.annotate(f"{y:.3g}", (x, y), textcoords="offset points", xytext=(0, 7), ha="center")
    if np.any(~ok):
        ax.plot(tf[~ok], np.zeros(np.sum(~ok)), "x", color="C3", ms=8, mew=2, label="infeasible")
    ax.set_xlabel("final time $t_f$ [s]")
    ax.set_ylabel("maximum payload $m_p$ [kg]")
    top = float(np.max(mp[ok])) if np.any(ok) else 1.0
    ax.set_ylim(0.0, 1.15 * top)
    ax.grid(True, alpha=0.3)
    _one_legend(fig, ax)
    title = f"{_math_safe(task_name)}: maximum payload $m_p$ against final time $t_f$"
    fig.suptitle(title.lstrip(": "), fontsize=TITLE_FONTSIZE)
    return fig


# ----------------------------------------------------------------- files
def save_figure(
    fig: Figure,
    directory: str | os.PathLike[str],
    stem: str,
    formats: Sequence[str] = FORMATS,
) -> list[Path]:
    """Write ``fig`` as ``directory/stem.<format>`` for each format, each atomically."""
    out = []
    for ext in formats:
        path = Path(directory) / f"{stem}.{ext}"
        with atomic_writer(path, "wb") as fh:
            fig.savefig(fh, format=ext, dpi=PNG_DPI if ext == "png" else None)
        out.append(path)
    return out


def write_figures(
    traj: Any,
    task: Task,
    directory: str | os.PathLike[str],
    formats: Sequence[str] = FORMATS,
) -> list[Path]:
    """Write every figure of a solution into ``directory``; return the files written.

    Parameters
    ----------
    traj
        A :class:`~maxload.trajectory.Trajectory` (a TPBVP or direct solution,
        or one read back from a result directory), or a search result with a
        ``.solution`` (see :func:`maxload.show.motion.as_trajectory`).
    task
        The task solved (required).

    Raises
    ------
    InvalidValueError
        Not a trajectory, a search result without a solution, or a task whose
        arm does not match.
    """
    traj = as_trajectory(traj)
    task = check_task(traj, task)
    makers = {
        "angles": lambda: angles_figure(traj, task),
        "velocities": lambda: velocities_figure(traj, task),
        "torques": lambda: torques_figure(traj, task),
        "base_force": lambda: base_force_figure(traj, task),
        "path": lambda: path_figure(traj, task),
    }
    written: list[Path] = []
    for stem in SOLUTION_FIGURES:
        fig = makers[stem]()
        if fig is None:
            continue
        written += save_figure(fig, directory, stem, formats)
    log.info("wrote %d figure files into %s", len(written), directory)
    return written


def write_time_study_figure(
    final_times: Sequence[float],
    payloads: Sequence[float | None],
    directory: str | os.PathLike[str],
    task_name: str = "",
    formats: Sequence[str] = FORMATS,
) -> list[Path]:
    """Write the m_p(t_f) figure into ``directory``; return the files written."""
    fig = payload_time_figure(final_times, payloads, task_name)
    return save_figure(fig, directory, TIME_STUDY_FIGURE, formats)


__all__ = [
    "FORMATS",
    "SOLUTION_FIGURES",
    "TIME_STUDY_FIGURE",
    "angles_figure",
    "base_force_figure",
    "figure_files",
    "path_figure",
    "payload_time_figure",
    "save_figure",
    "torques_figure",
    "velocities_figure",
    "write_figures",
    "write_time_study_figure",
]
