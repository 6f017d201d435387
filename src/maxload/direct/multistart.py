"""Multistart of the maximum-payload NLP: k guesses, a coarse screening, the best refined.

The direct NLP (:mod:`maxload.direct.transcription`) is not convex and IPOPT is a
local method: from one guess it finds one local optimum, and a different guess
can end in a different basin with another payload.  :func:`multistart_direct`
(``max_payload_direct(task, starts=k)``) solves from k guesses, in this order:

1. ``"straight line"``: the quintic rest-to-rest guess of ``starts=1``, solved
   directly on the task's mesh (so the best of k is never below the k = 1 answer);
2. ``"guess i"``: the caller's solutions (a TPBVP or a direct solution; this layer
   only interpolates them);
3. ``"min-cost"``: the min-cost direct NLP (Eq. 26 at the task's m_p,min,
   :func:`~maxload.direct.min_cost.solve_min_cost`), a smooth motion shaped by the
   dynamics rather than by geometry;
4. ``"via i"``: cubic splines from x₀ through a via configuration at t_f / 2 to
   x_f (the boundary velocities as end slopes), the via configurations a scrambled
   Halton sequence seeded by ``seed`` (so a larger k adds starts and keeps the
   first ones) within :func:`via_ranges`.

Every start but the first is screened on a coarse mesh (:data:`COARSE_NODES`); the
best :data:`REFINE` distinct basins are solved again on the task's mesh from
their coarse solutions.  The answer is the best converged solve on the task's
mesh, with every solve on :attr:`~maxload.direct.solve.DirectResult.multistart`
(:class:`~maxload.direct.optima.MultistartRecord`).  What it is: the best of k
local optima of the direct NLP, not a bound on the true maximum.

The coarse mesh only ranks the basins: too coarse a mesh ranks them wrongly (its
best basin refines back to the straight line's optimum), hence 25 nodes and the few
best refined.  The measurements behind that choice, and the hit rate of the via
starts over seeds, are in BENCHMARKS.md ("Multistart direct limit",
``benchmarks/bench_multistart.py``).

Parallel: with an ``executor`` (any :class:`concurrent.futures.Executor`) every
solve is a job; a job carries the task's document (as
:class:`maxload.search.sweep.SweepPoint` does: the worker rebuilds the task,
re-timed to its final time and with its m_p,max; a task changed in code after
loading cannot travel and is refused), the start vector w₀ and the IPOPT
settings.  The solves are the same in any process, so a parallel multistart
gives the serial one's answer.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.stats import qmc

from maxload.direct.min_cost import solve_min_cost
from maxload.direct.optima import (
    SAME_BASIN,
    LocalOptimum,
    MultistartRecord,
    check_starts,
    register_multistart,
)
from maxload.direct.solve import DIRECT_TOLERANCE, DirectResult, max_payload_direct
from maxload.direct.solve import solve_transcription as _solve_transcription
from maxload.direct.transcription import (
    DEFAULT_NODES,
    DEFAULT_TORQUE_SMOOTHING,
    DirectTranscription,
)
from maxload.errors import InvalidValueError
from maxload.trajectory import Trajectory, same_time

if TYPE_CHECKING:
    from maxload.task import Task

log = logging.getLogger(__name__)

#: Mesh nodes of the screening solves [1] (see the module docstring for why 25).
COARSE_NODES = 25
#: Distinct coarse basins solved again on the task's mesh [1] (two: one round on two
#: workers, beside the straight line's solve that runs with the screening).
REFINE = 2
#: IPOPT tolerance of the screening solves [1].
COARSE_TOLERANCE = 1e-6
#: IPOPT iteration limit of the screening solves (a start still wandering after
#: this many is not among the best basins) [1].
COARSE_MAX_ITER = 200
#: Via configurations reach this far beyond the boundary configurations [rad]
#: (rotary joints) ...
VIA_MARGIN = math.pi / 2
#: ... and [m] (prismatic joints).
VIA_MARGIN_PRISMATIC = 0.25

STRAIGHT = "straight line"
MIN_COST = "min-cost"


# ------------------------------------------------------------------ the guesses
def via_ranges(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """Where the via configurations are drawn: ``(lower, upper)`` (m,) [rad or m].

    Per arm joint, the span of its boundary values widened by :data:`VIA_MARGIN`
    (rotary) or :data:`VIA_MARGIN_PRISMATIC` (prismatic) on each side, within the
    URDF's ``<limit lower upper>`` where it gives a range (lower < upper).  The URDF
    range alone is no sampling range: rotary joints are written with wide limits
    (±4π on ``puma_track.urdf``) so that they are not ``continuous``.
    """
    robot, m = task.robot, task.m
    model = robot.model
    prismatic = np.array(
        [
            model.joints[model.getJointId(n)].shortname().startswith("JointModelP")
            for n in robot.arm_joints
        ]
    )
    margin = np.where(prismatic, VIA_MARGIN_PRISMATIC, VIA_MARGIN)
    q0, qf = task.x0[:m], task.xf[:m]
    lo = np.minimum(q0, qf) - margin
    hi = np.maximum(q0, qf) + margin
    urdf_lo = model.lowerPositionLimit[robot.arm_q]
    urdf_hi = model.upperPositionLimit[robot.arm_q]
    limited = urdf_lo < urdf_hi
    lo = np.where(limited, np.maximum(lo, urdf_lo), lo)
    hi = np.where(limited, np.minimum(hi, urdf_hi), hi)
    return lo, hi


def via_configurations(task: Task, count: int, seed: int = 0) -> np.ndarray:
    """``count`` via configurations (count, m) [rad or m]: scrambled Halton in :func:`via_ranges`.

    The first n of ``count`` are the same for any ``count`` ≥ n and the same seed.
    """
    lo, hi = via_ranges(task)
    if count <= 0:
        return np.zeros((0, task.m))
    engine = qmc.Halton(task.m, scramble=True, seed=np.random.default_rng(seed))
    return qmc.scale(engine.random(count), lo, np.maximum(hi, lo + 1e-12))


def spline_guess(prob: DirectTranscription, via: np.ndarray) -> np.ndarray:
    """w₀ of ``prob``: the cubic spline x₀ → via at t_f / 2 → x_f, at m_p,min.

    Clamped at the ends to the boundary velocities; its first and second
    derivatives are the guess's v and a.
    """
    task, m, tf = prob.task, prob.m, prob.final_time
    spline = CubicSpline(
        [0.0, 0.5 * tf, tf],
        np.vstack([task.x0[:m], via, task.xf[:m]]),
        axis=0,
        bc_type=((1, task.x0[m:]), (1, task.xf[m:])),
    )
    t = prob.t
    return prob.pack(task.search.payload_min, spline(t).T, spline(t, 1).T, spline(t, 2).T)


# ------------------------------------------------------------ jobs and workers
@dataclass(frozen=True)
class _Shipped:
    """A task as it travels to a worker: its document, final time and m_p,max."""

    document: dict
    source: str
    base_dir: str | None
    final_time: float
    payload_max: float

    @classmethod
    def of(cls, task: Task) -> _Shipped:
        if not task.document or task.dynamics is not None:
            raise InvalidValueError(
                "task",
                task.name,
                "a task loaded from a TOML document (with an executor the document "
                "travels to the workers; this task has none, or its own dynamics)",
            )
        base_dir = None
        if task.source and Path(task.source).is_file():
            base_dir = str(Path(task.source).resolve().parent)
        shipped = cls(
            task.document,
            task.source or "<multistart>",
            base_dir,
            float(task.final_time),
            float(task.search.payload_max),
        )
        if not _same_problem(shipped.task(), task):
            raise InvalidValueError(
                "task",
                task.name,
                "a task its document describes (it was changed in code after loading, "
                "so it cannot travel to the executor's workers)",
            )
        return shipped

    def task(self) -> Task:
        """The task, rebuilt once per process."""
        key = (
            json.dumps(self.document, sort_keys=True, default=repr),
            self.source,
            self.base_dir,
            self.final_time,
            self.payload_max,
        )
        if key not in _TASKS:
            from maxload.task import task_at, task_from_dict

            base = Path(self.base_dir) if self.base_dir else None
            task = task_at(
                task_from_dict(self.document, source=self.source, base_dir=base), self.final_time
            )
            search = dataclasses.replace(task.search, payload_max=self.payload_max)
            _TASKS[key] = dataclasses.replace(task, search=search)
        return _TASKS[key]


#: Tasks rebuilt in this process, by their shipped form.
_TASKS: dict[tuple, Task] = {}


def _same_problem(a: Task, b: Task) -> bool:
    """Whether two tasks state the same maximum-payload NLP (what a job relies on)."""
    if not same_time(a.final_time, b.final_time) or a.search.payload_min != b.search.payload_min:
        return False
    if (a.base_actuators is None) != (b.base_actuators is None):
        return False
    if a.direct != b.direct:  # the NLP's joint limits (the [direct] table)
        return False
    arrays = [
        (a.x0, b.x0),
        (a.xf, b.xf),
        (a.actuators.k1, b.actuators.k1),
        (a.actuators.k2, b.actuators.k2),
        (a.robot.gravity_vector, b.robot.gravity_vector),
    ]
    if a.base_actuators is not None:
        arrays += [
            (a.base_actuators.k1, b.base_actuators.k1),
            (a.base_actuators.k2, b.base_actuators.k2),
        ]
    return all(np.shape(x) == np.shape(y) and np.array_equal(x, y) for x, y in arrays)


@dataclass(frozen=True)
class _Job:
    """One solve of a multistart (picklable: it may run in another process)."""

    label: str
    kind: str  # "straight" (max_payload_direct as starts=1), "w0", "min-cost"
    stage: str
    nodes: int
    settings: dict
    initial: np.ndarray | None = None
    via: tuple[float, ...] | None = None
    task: Task | None = None  # serial runs: the task itself
    shipped: _Shipped | None = None


def run_job(job: _Job) -> DirectResult:
    """Solve one job in whatever process this is (module level: picklable).

    The processor time of the solve goes into ``stats["process_time"]`` [s].
    """
    cpu = time.process_time()
    res = _solve_job(job)
    res.stats["process_time"] = time.process_time() - cpu
    return res


def _solve_job(job: _Job) -> DirectResult:
    task = job.task if job.task is not None else job.shipped.task()
    s = job.settings
    if job.kind == "straight":
        return max_payload_direct(task, job.nodes, **s)
    smooth = {k: s[k] for k in ("torque_smoothing", "smoothing")}
    prob = DirectTranscription(task, job.nodes, s["method"], **smooth)
    ipopt = {k: s[k] for k in ("tol", "max_iter", "hessian", "ipopt_options")}
    t0 = time.perf_counter()
    if job.kind == "min-cost":
        guess = solve_min_cost(
            task,
            task.search.payload_min,
            job.nodes,
            s["method"],
            tol=s["tol"],
            max_iter=s["max_iter"],
        )
        if not guess.success:
            guess.message = f"min-cost guess not solved: {guess.message}"
            return guess
        res = _solve_transcription(prob, guess, **ipopt)
    else:
        res = _solve_transcription(prob, initial=job.initial, **ipopt)
    res.solve_time = time.perf_counter() - t0
    return res


def _optimum(job: _Job, res: DirectResult) -> LocalOptimum:
    return LocalOptimum(
        label=job.label,
        stage=job.stage,
        nodes=int(job.nodes),
        payload=float(res.payload),
        success=bool(res.success),
        status=int(res.status),
        message=res.message,
        iterations=int(res.iterations),
        time=float(res.solve_time),
        process_time=float(res.stats.get("process_time", math.nan)),
        via=job.via,
    )


def _run_all(jobs: Sequence[_Job], executor: Executor | None) -> list[DirectResult]:
    """The jobs' results in the jobs' order (on ``executor`` when given)."""
    if executor is None:
        return [run_job(j) for j in jobs]
    futures: list[Future] = []
    try:
        futures = [executor.submit(run_job, j) for j in jobs]
        return [f.result() for f in futures]
    except BaseException:
        for f in futures:
            f.cancel()
        raise


def _distinct_best(
    results: list[tuple[_Job, DirectResult]], count: int
) -> list[tuple[_Job, DirectResult]]:
    """The ``count`` best converged results of distinct basins (:data:`SAME_BASIN`)."""
    ranked = sorted((r for r in results if r[1].success), key=lambda r: -r[1].payload)
    out: list[tuple[_Job, DirectResult]] = []
    for job, res in ranked:
        if all(
            abs(res.payload - o.payload) > SAME_BASIN * max(abs(o.payload), 1.0) for _j, o in out
        ):
            out.append((job, res))
        if len(out) == count:
            break
    return out


# --------------------------------------------------------------- the multistart
def multistart_direct(
    task: Task,
    starts: int,
    nodes: int = DEFAULT_NODES,
    *,
    method: str = "trapezoidal",
    tol: float = DIRECT_TOLERANCE,
    max_iter: int = 3000,
    hessian: str = "finite-difference",
    ipopt_options: dict[str, Any] | None = None,
    executor: Executor | None = None,
    seed: int = 0,
    guesses: Sequence[Trajectory] = (),
    coarse_nodes: int = COARSE_NODES,
    refine: int = REFINE,
    torque_smoothing: float = DEFAULT_TORQUE_SMOOTHING,
    smoothing: str = "rate",
) -> DirectResult:
    """The best of ``starts`` local optima of the maximum-payload NLP (module docstring).

    Parameters
    ----------
    task
        The task.
    starts
        k ≥ 1 + len(guesses): the straight line, the guesses, the min-cost guess,
        then via splines up to k.
    nodes
        The task's mesh nodes (the answer's mesh).
    method, tol, max_iter, hessian, ipopt_options
        As :func:`~maxload.direct.solve.max_payload_direct` (the screening solves
        use :data:`COARSE_TOLERANCE` and :data:`COARSE_MAX_ITER` when tighter).
    executor
        Where the solves run (None: in this process, one after the other).  Not
        shut down here.
    seed
        Seed of the via configurations (:func:`via_configurations`).
    guesses
        TPBVP or direct solutions to start from too.
    coarse_nodes
        Screening mesh; no screening when ``nodes`` ≤ this.
    refine
        Distinct coarse basins solved again on the task's mesh, ≥ 1.
    torque_smoothing, smoothing
        The objective of every solve, as :func:`~maxload.direct.solve.max_payload_direct`.

    Returns
    -------
    DirectResult
        The best converged solve on the task's mesh (else the straight line's), its
        :attr:`~maxload.direct.solve.DirectResult.multistart` the record of every
        solve; ``solve_time`` the wall time of the whole multistart.
    """
    t_start = time.perf_counter()
    guesses = list(guesses)
    k = check_starts(starts, 1 + len(guesses))
    nodes = check_starts(nodes, 3, "nodes")
    refine = check_starts(refine, 1, "refine")
    coarse_nodes = check_starts(coarse_nodes, 3, "coarse_nodes")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidValueError("seed", seed, "an integer ≥ 0")
    for i, g in enumerate(guesses):
        if not isinstance(g, Trajectory):
            raise InvalidValueError(f"guesses[{i}]", type(g).__name__, "a TPBVP or direct solution")
    settings = dict(
        method=method, tol=tol, max_iter=max_iter, hessian=hessian, ipopt_options=ipopt_options
    )
    objective = dict(torque_smoothing=torque_smoothing, smoothing=smoothing)
    settings.update(objective)
    screen = nodes > coarse_nodes
    c_nodes = int(coarse_nodes) if screen else int(nodes)
    c_settings = settings
    if screen:
        c_settings = {
            **settings,
            "tol": max(tol, COARSE_TOLERANCE),
            "max_iter": min(max_iter, COARSE_MAX_ITER),
        }
    place: dict[str, Any] = {"task": task} if executor is None else {"shipped": _Shipped.of(task)}
    stage = "coarse" if screen else "fine"
    straight = _Job(STRAIGHT, "straight", "fine", int(nodes), settings, **place)
    jobs: list[_Job] = []
    coarse_prob = DirectTranscription(task, c_nodes, method, **objective)
    for i, g in enumerate(guesses):
        w0 = coarse_prob.initial_guess(g)
        jobs.append(_Job(f"guess {i + 1}", "w0", stage, c_nodes, c_settings, w0, **place))
    if len(jobs) + 1 < k:
        jobs.append(_Job(MIN_COST, "min-cost", stage, c_nodes, c_settings, **place))
    vias = via_configurations(task, k - 1 - len(jobs), seed)
    for i, via in enumerate(vias):
        w0 = spline_guess(coarse_prob, via)
        jobs.append(
            _Job(
                f"via {i + 1}",
                "w0",
                stage,
                c_nodes,
                c_settings,
                w0,
                tuple(map(float, via)),
                **place,
            )
        )
    log.info(
        "direct multistart on %s: %d starts, screened on %d nodes, refined on %d",
        task.name,
        k,
        c_nodes,
        nodes,
    )
    results = _run_all([straight, *jobs], executor)
    first, screened = results[0], list(zip(jobs, results[1:], strict=True))
    optima = [_optimum(j, r) for j, r in screened]
    fine: list[tuple[_Job, DirectResult]] = [(straight, first)]
    if screen:
        fine_prob = DirectTranscription(task, int(nodes), method, **objective)
        chosen = _distinct_best(screened, refine)
        again = [
            dataclasses.replace(
                j,
                kind="w0",  # from the coarse solution (a min-cost start is not solved again)
                stage="fine",
                nodes=int(nodes),
                settings=settings,
                initial=fine_prob.initial_guess(r),
            )
            for j, r in chosen
        ]
        fine += list(zip(again, _run_all(again, executor), strict=True))
    else:
        fine += screened
        optima = []
    optima += [_optimum(j, r) for j, r in fine]
    ok = [(j, r) for j, r in fine if r.success]
    best_job, best = max(ok, key=lambda jr: jr[1].payload) if ok else (straight, first)
    record = MultistartRecord(
        starts=k,
        seed=int(seed),
        nodes=int(nodes),
        coarse_nodes=c_nodes,
        optima=optima,
        best=best_job.label,
        executor="serial" if executor is None else type(executor).__name__,
    )
    record.time = time.perf_counter() - t_start
    best = dataclasses.replace(best, multistart=record, solve_time=record.time)
    log.info(
        "direct multistart: best %.5g kg from %r of %d starts (fine spread %.3g kg, %.2f s)",
        best.payload,
        best_job.label,
        k,
        record.spread("fine"),
        record.time,
    )
    return best


register_multistart(multistart_direct)

__all__ = [
    "COARSE_MAX_ITER",
    "COARSE_NODES",
    "COARSE_TOLERANCE",
    "REFINE",
    "VIA_MARGIN",
    "VIA_MARGIN_PRISMATIC",
    "multistart_direct",
    "run_job",
    "spline_guess",
    "via_configurations",
    "via_ranges",
]
