"""The best solution of an interrupted search, rebuilt from its checkpointed mesh.

A resumed search replays the probes of the checkpoint without solving, but its
next probes are warm-started from the best solution.  A cold solve at the best
payload converges to another solution than the warm-started chain did (on
``wheeled-3link-strong`` the resumed search then ended 28 % lower), so the
checkpoint keeps the best solution's mesh (solve_bvp's t, y and y' in solver
scaling, :func:`maxload.results.checkpoint.write_best_mesh`) and
:func:`solution_from_mesh` rebuilds the solution from it: the same cubic
interpolant, the same controls and bounds, checked again before it is used.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from maxload.indirect.bvp import TPBVPResult, package_result
from maxload.indirect.pmp import build_problem
from maxload.indirect.status import TPBVPStatus
from maxload.task import Task

log = logging.getLogger(__name__)

#: Relative tolerance when matching a mesh's payload with the best payload [1].
PAYLOAD_MATCH = 1e-9
#: Message of a solution rebuilt from a checkpoint.
REBUILT_MESSAGE = "rebuilt from the checkpoint's mesh of the best solution"


def mesh_matches(mesh: Mapping[str, Any] | None, payload: float | None) -> bool:
    """Whether a checkpointed mesh is that of the solution at ``payload`` [kg]."""
    if mesh is None or payload is None:
        return False
    return math.isclose(float(mesh["payload"]), float(payload), rel_tol=PAYLOAD_MATCH)


def solution_from_mesh(task: Task, mesh: Mapping[str, Any]) -> TPBVPResult:
    """The TPBVP solution a checkpointed mesh was taken from.

    Parameters
    ----------
    task
        The task searched (the checkpoint's).
    mesh
        :func:`maxload.results.checkpoint.read_best_mesh`'s arrays: ``payload``
        [kg], ``final_time`` [s], ``x`` [s], ``y`` and ``yp`` (solver scaling),
        ``rms_residuals``, ``niter``.

    Returns
    -------
    TPBVPResult
        As solve_tpbvp returned it: solve_bvp's cubic Hermite interpolant of
        (x, y, y'), controls, bounds, Eq. 33 error and status evaluated again on
        the problem at that payload (not verified: the caller checks it).
    """
    payload = float(mesh["payload"])
    final_time = float(mesh["final_time"])
    tf = None if math.isclose(final_time, task.final_time) else final_time
    problem = build_problem(task, payload, final_time=tf)
    x = np.asarray(mesh["x"], dtype=float)
    y = np.asarray(mesh["y"], dtype=float)
    yp = np.asarray(mesh["yp"], dtype=float)
    rms = np.asarray(mesh["rms_residuals"], dtype=float)
    raw = SimpleNamespace(
        x=x,
        y=y,
        yp=yp,
        sol=CubicHermiteSpline(x, y, yp, axis=1),
        status=int(TPBVPStatus.CONVERGED),
        message=REBUILT_MESSAGE,
        niter=int(mesh["niter"]),
        rms_residuals=rms if rms.size else None,
        success=True,
    )
    attempts = [{"strategy": "checkpoint", "stage": "checkpoint", "nodes": int(x.size)}]
    res = package_result(task, problem, raw, attempts, payload, 0.0)
    log.info("best solution at %.4g kg rebuilt from the checkpoint (%d nodes)", payload, x.size)
    return res
