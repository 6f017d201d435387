"""The names of a result directory: schema tags, file names, kinds and statuses.

The one place that says which files a result directory holds, so the code that
writes them (:mod:`maxload.results.directory`, :mod:`maxload.show.plots`) and
the code that clears a directory for a new run agree on them.
"""

from __future__ import annotations

from collections.abc import Sequence

#: Schema tag of ``summary.json``.
SCHEMA = "maxload-result/1"
#: Schema tag of ``probes.json``.
PROBES_SCHEMA = "maxload-probes/1"
SUMMARY_FILE = "summary.json"
TRAJECTORY_FILE = "trajectory.npz"
DIRECT_TRAJECTORY_FILE = "direct_trajectory.npz"
PROBES_FILE = "probes.json"
#: The search checkpoint's best solution mesh (solve_bvp's t, y, y' in solver scaling).
BEST_MESH_FILE = "best_mesh.npz"
PLAYBACK_FILE = "playback.html"
#: The URDF of the run's robot, its meshes named portably (:mod:`maxload.model.portable`).
ROBOT_FILE = "robot.urdf"
#: The lock file of a result directory a run is writing (a dot file: not a result file).
LOCK_FILE = ".maxload.lock"

#: The kinds of run a result directory can hold.
KINDS = ("max-payload", "tpbvp", "min-time", "sweep", "direct")
#: The statuses of a run: finished with an answer, finished without one, in progress, stopped.
COMPLETE, INFEASIBLE, RUNNING, INTERRUPTED = "complete", "infeasible", "running", "interrupted"
STATUSES = (COMPLETE, INFEASIBLE, RUNNING, INTERRUPTED)

#: File formats of the figures written by default.
FIGURE_FORMATS = ("png", "svg")
#: Figures of one solution, in the order they are written.
SOLUTION_FIGURES = ("angles", "velocities", "torques", "base_force", "path")
#: Figure of a time study.
TIME_STUDY_FIGURE = "payload_vs_final_time"


def figure_files(formats: Sequence[str] = FIGURE_FORMATS) -> list[str]:
    """Every file name the figures of a result can have."""
    stems = (*SOLUTION_FIGURES, TIME_STUDY_FIGURE)
    return [f"{s}.{ext}" for s in stems for ext in formats]


__all__ = [
    "COMPLETE",
    "DIRECT_TRAJECTORY_FILE",
    "FIGURE_FORMATS",
    "INFEASIBLE",
    "INTERRUPTED",
    "KINDS",
    "LOCK_FILE",
    "PLAYBACK_FILE",
    "PROBES_FILE",
    "PROBES_SCHEMA",
    "ROBOT_FILE",
    "RUNNING",
    "SCHEMA",
    "SOLUTION_FIGURES",
    "STATUSES",
    "SUMMARY_FILE",
    "TIME_STUDY_FIGURE",
    "TRAJECTORY_FILE",
    "figure_files",
]
