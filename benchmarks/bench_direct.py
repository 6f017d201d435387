"""Benchmark of the direct method's NLP callbacks: the vectorised ones against the per-point loops.

Usage::

    python benchmarks/bench_direct.py [--repeats 7] [--nodes 100] [--inner 5]

The old implementation of :class:`~maxload.direct.transcription.DirectTranscription`'s
``inverse_dynamics``, ``constraints``, ``jacobian`` and ``hessian`` (a Python
loop over the collocation points, fancy-indexing each Pinocchio output, and
for the Hessian a nested ``grad`` helper called 2 + 2m times per point) and
the old CasADi glue (callbacks that build a DM from each output) are kept
here, verbatim in what they compute, as the baseline.  Not a pytest test.

The script first checks that old and new agree (and says whether bit for bit):
constraints, Jacobian and Hessian of the Lagrangian on random points and at the
solution, to ≤ 1e-10 of the largest entry; one full ``max_payload_direct`` solve
per task to ≤ 1e-9 relative in the payload with the same IPOPT iteration count.
Then it times, old and new interleaved (alternating which goes first; the
machine is shared and noisy, so only the ratios of one run mean anything):

* ``jacobian`` at the solution;
* ``hessian`` at the solution with the solution's multipliers, "cold" (the new
  one without the derivatives its ``jacobian`` keeps) and "after jacobian"
  (what IPOPT does at every iterate: the new one reuses them);
* one full ``max_payload_direct`` solve (build, IPOPT, packaging);

and prints the minimum and median of ``--repeats`` runs of each, with the
ratios new/old, as a markdown table.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pinocchio as pin

import maxload
import maxload.direct.solve as direct
from maxload.direct.solve import DirectResult, max_payload_direct
from maxload.direct.transcription import FD_STEP, DirectTranscription

#: Tasks timed (Case 1 and Case 2 of the paper).
TASKS = ("wheeled-2link", "puma-track")
#: Largest admissible |old − new| of a callback output, relative to its largest entry [1].
CALLBACK_AGREEMENT = 1e-10
#: Largest admissible relative difference of the payloads [1].
PAYLOAD_AGREEMENT = 1e-9
#: Fewest timed runs per figure.
MIN_REPEATS = 7


# --------------------------------------------------------------- the baseline
class OldDirectTranscription(DirectTranscription):
    """:class:`~maxload.direct.transcription.DirectTranscription` with its evaluation as it was."""

    def __init__(
        self, task: maxload.Task, nodes: int = 100, method: str = "trapezoidal", **_: object
    ) -> None:
        # the plain −m_p objective: the evaluation compared here predates the smoothing
        super().__init__(task, nodes, method, torque_smoothing=0.0)
        # flat indices of the (bounded rows × arm columns) blocks of the nv × nv derivatives
        nv = task.robot.nv
        r, c = np.meshgrid(self.rows, task.robot.arm_v, indexing="ij")
        self._rc = (r * nv + c).ravel()
        self._rc_sym = (np.minimum(r, c) * nv + np.maximum(r, c)).ravel()
        self._rc_shape = (self.n_c, self.m)

    def inverse_dynamics(self, w: np.ndarray) -> np.ndarray:
        """RNEA(q, v, a; m_p) at every collocation point, (P, nv) [N·m or N]."""
        w = np.asarray(w, dtype=float)
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        tau = np.empty((self.P, self._V.shape[1]))
        mp = float(w[0])
        for j in range(self.P):
            t0 = pin.rnea(r0.model, r0.data, Q[j], V[j], A[j])
            t1 = pin.rnea(r1.model, r1.data, Q[j], V[j], A[j])
            tau[j] = t0 + mp * (t1 - t0)
        return tau

    def constraints(self, w: np.ndarray) -> np.ndarray:
        """g(w), (n_g,): collocation residuals / h, then (τ + K₂ v) / K₁ per point."""
        self.n_constraint_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        lin = np.bincount(
            self._lin_rows, weights=self._lin_vals * w[self._lin_cols], minlength=self.n_lin
        )
        tau = self.inverse_dynamics(w)[:, self.rows]
        tau[:, : self.m] += self.k2[: self.m] * w[self.iv]
        return np.concatenate([lin, (tau / self.k1).ravel()])

    def _derivatives(
        self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """τ[rows], ∂τ/∂q, ∂τ/∂v, ∂τ/∂a = M, each (n_c, m): bounded rows × arm columns."""
        dq, dv, M = pin.computeRNEADerivatives(model, data, q, v, a)
        shape = self._rc_shape
        return (
            data.tau[self.rows],
            dq.ravel()[self._rc].reshape(shape),
            dv.ravel()[self._rc].reshape(shape),
            M.ravel()[self._rc_sym].reshape(shape),  # Pinocchio fills M's upper triangle
        )

    def jacobian(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g(w), ∂g/∂w values in the order of ``jac_rows``, ``jac_cols``)."""
        self.n_jacobian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        m, P, n_c = self.m, self.P, self.n_c
        mp = float(w[0])
        Q, V, A = self._configurations(w)
        r0, r1 = self._robots[0], self._robots[1]
        blocks = np.empty((P, n_c, 1 + 3 * m))
        tau = np.empty((P, n_c))
        for j in range(P):
            t0, q0, v0, a0 = self._derivatives(r0.model, r0.data, Q[j], V[j], A[j])
            t1, q1, v1, a1 = self._derivatives(r1.model, r1.data, Q[j], V[j], A[j])
            tau[j] = t0 + mp * (t1 - t0)
            blocks[j, :, 0] = t1 - t0
            blocks[j, :, 1 : 1 + m] = q0 + mp * (q1 - q0)
            blocks[j, :, 1 + m : 1 + 2 * m] = v0 + mp * (v1 - v0)
            blocks[j, :, 1 + 2 * m :] = a0 + mp * (a1 - a0)
        idx = np.arange(m)
        blocks[:, idx, 1 + m + idx] += self.k2[:m]
        tau[:, :m] += self.k2[:m] * w[self.iv]
        blocks /= self.k1[None, :, None]
        lin = np.bincount(
            self._lin_rows, weights=self._lin_vals * w[self._lin_cols], minlength=self.n_lin
        )
        g = np.concatenate([lin, (tau / self.k1).ravel()])
        return g, np.concatenate([self._lin_vals, blocks.ravel()])

    def hessian(self, w: np.ndarray, lam_g: np.ndarray) -> np.ndarray:
        """Upper triangle of ∇²(λ_gᵀ g) in the order of ``hess_rows``, ``hess_cols``."""
        self.n_hessian_evals += 1
        w = np.asarray(w, dtype=float).ravel()
        lam = np.asarray(lam_g, dtype=float).ravel()[self.n_lin :].reshape(self.P, self.n_c)
        mu = lam / self.k1
        m, P = self.m, self.P
        mp = float(w[0])
        self._set_payload(mp)
        Q, V, A = self._configurations(w)
        r0, r1, rm = self._robots
        cross = np.empty((P, 3 * m))
        block = np.empty((P, self._hb_i.size))
        arm_q, arm_v = self._arm_q, self._arm_v

        def grad(
            model: pin.Model,
            data: pin.Data,
            q: np.ndarray,
            v: np.ndarray,
            a: np.ndarray,
            mu_j: np.ndarray,
        ) -> np.ndarray:
            _, dq, dv, M = self._derivatives(model, data, q, v, a)
            return np.concatenate([dq.T @ mu_j, dv.T @ mu_j, M.T @ mu_j])

        H = np.empty((3 * m, 3 * m))
        for j in range(P):
            mu_j = mu[j]
            if not np.any(mu_j):
                cross[j] = 0.0
                block[j] = 0.0
                continue
            q, v, a = Q[j], V[j], A[j]
            g0 = grad(r0.model, r0.data, q, v, a, mu_j)
            g1 = grad(r1.model, r1.data, q, v, a, mu_j)
            cross[j] = g1 - g0
            gm = g0 + rm.payload * cross[j]
            for k in range(m):
                qk = q.copy()
                dk = FD_STEP * max(1.0, abs(qk[arm_q[k]]))
                qk[arm_q[k]] += dk
                H[:, k] = (grad(rm.model, rm.data, qk, v, a, mu_j) - gm) / dk
                vk = v.copy()
                dk = FD_STEP * max(1.0, abs(vk[arm_v[k]]))
                vk[arm_v[k]] += dk
                H[:, m + k] = (grad(rm.model, rm.data, q, vk, a, mu_j) - gm) / dk
            H[: 2 * m, 2 * m :] = H[2 * m :, : 2 * m].T
            H[: 2 * m, : 2 * m] = 0.5 * (H[: 2 * m, : 2 * m] + H[: 2 * m, : 2 * m].T)
            block[j] = H[self._hb_i, self._hb_j]
        return np.hstack([cross, block]).ravel()


def old_casadi_functions(prob: DirectTranscription) -> tuple[Any, Any, Any, None]:
    """``maxload.direct.solve._casadi_functions`` as it was (a DM built from every output)."""
    import casadi as ca

    def ccs(rows: np.ndarray, cols: np.ndarray, nrow: int, ncol: int) -> tuple[Any, np.ndarray]:
        order = np.lexsort((rows, cols))
        colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=ncol))])
        sp = ca.Sparsity(nrow, ncol, colind.tolist(), rows[order].tolist())
        return sp, order

    jac_sp, jac_order = ccs(prob.jac_rows, prob.jac_cols, prob.n_g, prob.n_w)
    hess_sp, hess_order = ccs(prob.hess_rows, prob.hess_cols, prob.n_w, prob.n_w)
    x_sp = ca.Sparsity.dense(prob.n_w, 1)
    g_sp = ca.Sparsity.dense(prob.n_g, 1)
    p_sp = ca.Sparsity.dense(0, 1)
    f_sp = ca.Sparsity.dense(1, 1)

    class _Numpy(ca.Callback):
        def __init__(
            self, name: str, ins: list, outs: list, fn: Callable, jacobian: Any = None
        ) -> None:
            ca.Callback.__init__(self)
            self._ins, self._outs, self._fn, self._jacobian = ins, outs, fn, jacobian
            self.construct(name, {})

        def has_jacobian(self) -> bool:
            return self._jacobian is not None

        def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> Any:
            xs = ca.MX.sym(inames[0], x_sp)
            gs = ca.MX.sym(inames[1], g_sp)
            jac = self._jacobian(xs, ca.MX(0, 1))[1]
            return ca.Function(name, [xs, gs], [jac], inames, onames, opts)

        def get_n_in(self) -> int:
            return len(self._ins)

        def get_n_out(self) -> int:
            return len(self._outs)

        def get_sparsity_in(self, i: int) -> Any:
            return self._ins[i]

        def get_sparsity_out(self, i: int) -> Any:
            return self._outs[i]

        def eval(self, args: list) -> list:
            arrays = [np.asarray(a.nonzeros(), dtype=float) for a in args]
            return [ca.DM(sp, out) for sp, out in zip(self._outs, self._fn(*arrays), strict=True)]

    def g_fn(x: np.ndarray) -> list[np.ndarray]:
        return [prob.constraints(x)]

    def jac_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        g, vals = prob.jacobian(x)
        return [g, vals[jac_order]]

    def hess_fn(
        x: np.ndarray, _p: np.ndarray, _lam_f: np.ndarray, lam_g: np.ndarray
    ) -> list[np.ndarray]:
        return [prob.hessian(x, lam_g)[hess_order]]

    jac_cb = _Numpy("direct_jac_g", [x_sp, p_sp], [g_sp, jac_sp], jac_fn)
    g_cb = _Numpy("direct_g", [x_sp], [g_sp], g_fn, jacobian=jac_cb)
    hess_cb = _Numpy("direct_hess_lag", [x_sp, p_sp, f_sp, g_sp], [hess_sp], hess_fn)
    return g_cb, jac_cb, hess_cb, None  # no objective callback: the payload's is −m_p


@contextlib.contextmanager
def _old_library() -> Iterator[None]:
    """Let ``max_payload_direct`` build the old problem and the old CasADi glue."""
    saved = direct.DirectTranscription, direct._casadi_functions
    direct.DirectTranscription = OldDirectTranscription  # type: ignore[misc]
    direct._casadi_functions = old_casadi_functions
    try:
        yield
    finally:
        direct.DirectTranscription, direct._casadi_functions = saved


def old_max_payload_direct(task: maxload.Task, nodes: int) -> DirectResult:
    """``max_payload_direct`` with the old evaluation and glue."""
    with _old_library():
        return max_payload_direct(task, nodes, torque_smoothing=0.0)


# ----------------------------------------------------------------- measuring
def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| / max(|a|, tiny) [1]."""
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(a))), 1e-300))


def solution_point(prob: DirectTranscription, res: DirectResult) -> tuple[np.ndarray, np.ndarray]:
    """The solution w and its constraint multipliers λ_g (CasADi's layout) from a result."""
    w = prob.pack(res.payload, res.q, res.v, res.a)
    mult = res.multipliers
    torque = mult["torque"].T
    if mult["base"] is not None:
        torque = np.hstack([torque, mult["base"].T])
    lam = np.concatenate([mult["collocation"].T.ravel(), (torque * prob.k1).ravel()])
    return w, lam


def check_callbacks(
    task: maxload.Task, nodes: int, res: DirectResult, rng: np.random.Generator
) -> tuple[float, bool]:
    """Largest relative |old − new| of the callbacks over random points and the solution.

    Returns
    -------
    worst : float [1]
    identical : bool
        Every output bit for bit the same.
    """
    worst, identical = 0.0, True
    for method in ("trapezoidal", "hermite-simpson"):
        old = OldDirectTranscription(task, nodes, method)
        new = DirectTranscription(task, nodes, method, torque_smoothing=0.0)
        points = []
        for trial in range(3):
            w = old.initial_guess() + 0.3 * rng.standard_normal(old.n_w)
            w[0] = 10.0 * trial
            lam = rng.standard_normal(old.n_g)
            lam[old.n_lin : old.n_lin + 3 * old.n_c] = 0.0  # three points without multipliers
            points.append((w, lam))
        if method == "trapezoidal" and nodes == res.nodes:
            points.append(solution_point(new, res))
        for w, lam in points:
            pairs = [
                (old.constraints(w), new.constraints(w)),
                (old.inverse_dynamics(w), new.inverse_dynamics(w)),
                *zip(old.jacobian(w), new.jacobian(w), strict=True),
                (old.hessian(w, lam), new.hessian(w, lam)),  # after the jacobian, as in IPOPT
            ]
            new._jac_cache = None
            pairs.append((old.hessian(w, lam), new.hessian(w, lam)))  # cold
            for a, b in pairs:
                worst = max(worst, _relative_difference(a, b))
                identical = identical and np.array_equal(a, b)
    return worst, identical


Timed = Callable[[], Any] | tuple[Callable[[], Any], Callable[[], Any]]


def _interleaved(fns: dict[str, Timed], repeats: int, inner: int) -> dict[str, list[float]]:
    """Wall times [s] per call of each fn: ``repeats`` samples of ``inner`` calls, interleaved.

    A ``(setup, fn)`` pair runs ``setup`` untimed before every call of ``fn``.  The
    order alternates between samples, so that neither side always goes first.
    """
    times: dict[str, list[float]] = {name: [] for name in fns}
    names = list(fns)
    for i in range(repeats):
        for name in names if i % 2 == 0 else names[::-1]:
            setup, fn = fns[name] if isinstance(fns[name], tuple) else (None, fns[name])
            total = 0.0
            for _ in range(inner):
                if setup is not None:
                    setup()
                t0 = time.perf_counter()
                fn()
                total += time.perf_counter() - t0
            times[name].append(total / inner)
    return times


def time_callbacks(
    task: maxload.Task, nodes: int, res: DirectResult, repeats: int, inner: int
) -> dict[str, dict[str, list[float]]]:
    """Old and new ``jacobian`` and ``hessian`` (cold and after jacobian) at the solution [s]."""
    old = OldDirectTranscription(task, nodes)
    new = DirectTranscription(task, nodes, torque_smoothing=0.0)
    w, lam = solution_point(new, res)

    def forget() -> None:
        new._jac_cache = None

    return {
        "jacobian": _interleaved(
            {"old": lambda: old.jacobian(w), "new": lambda: new.jacobian(w)}, repeats, inner
        ),
        "hessian (cold)": _interleaved(
            {"old": lambda: old.hessian(w, lam), "new": (forget, lambda: new.hessian(w, lam))},
            repeats,
            inner,
        ),
        "hessian (after jacobian)": _interleaved(
            {
                "old": (lambda: old.jacobian(w), lambda: old.hessian(w, lam)),
                "new": (lambda: new.jacobian(w), lambda: new.hessian(w, lam)),
            },
            repeats,
            inner,
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=MIN_REPEATS)
    parser.add_argument("--nodes", type=int, default=100)
    parser.add_argument("--inner", type=int, default=5, help="callback calls per timed sample")
    args = parser.parse_args()
    if args.repeats < MIN_REPEATS:
        parser.error(f"--repeats must be ≥ {MIN_REPEATS}")
    rng = np.random.default_rng(2026)

    rows: list[tuple[str, str, list[float], list[float]]] = []
    for name in TASKS:
        task = maxload.load_task(name)
        # agreement (the first solves also warm up CasADi, IPOPT and the caches)
        res_old = old_max_payload_direct(task, args.nodes)
        res_new = max_payload_direct(task, args.nodes, torque_smoothing=0.0)
        d_payload = abs(res_new.payload - res_old.payload) / abs(res_old.payload)
        print(
            f"{name}, {args.nodes} nodes: payload old {res_old.payload!r} kg, new "
            f"{res_new.payload!r} kg (relative difference {d_payload:.1e}); IPOPT iterations "
            f"old {res_old.iterations}, new {res_new.iterations}"
        )
        assert res_old.success and res_new.success, (res_old.message, res_new.message)
        assert d_payload <= PAYLOAD_AGREEMENT, d_payload
        assert res_new.iterations == res_old.iterations
        for field in ("q", "v", "a", "u", "base_force"):
            d = _relative_difference(getattr(res_old, field), getattr(res_new, field))
            assert d <= PAYLOAD_AGREEMENT, (field, d)
        worst, identical = check_callbacks(task, 12, res_new, rng)
        worst_s, identical_s = check_callbacks(task, args.nodes, res_new, rng)
        worst, identical = max(worst, worst_s), identical and identical_s
        print(
            f"  callbacks (constraints, inverse dynamics, jacobian, hessian cold and after "
            f"jacobian; random points and the solution): largest relative |old − new| "
            f"{worst:.1e} (≤ {CALLBACK_AGREEMENT:g}), bit for bit identical: {identical}"
        )
        assert worst <= CALLBACK_AGREEMENT, worst

        # timing
        for what, t in time_callbacks(task, args.nodes, res_new, args.repeats, args.inner).items():
            rows.append((name, what, t["old"], t["new"]))
        solves = _interleaved(
            {
                "old": lambda task=task: old_max_payload_direct(task, args.nodes),
                "new": lambda task=task: max_payload_direct(task, args.nodes, torque_smoothing=0.0),
            },
            args.repeats,
            1,
        )
        rows.append((name, "max_payload_direct", solves["old"], solves["new"]))

    print(
        f"\n{args.repeats} runs each, old and new interleaved; callbacks at the solution "
        f"({args.nodes} nodes, trapezoidal), {args.inner} calls per run; times in ms\n"
    )
    print(
        "| task | call | old min | old median | new min | new median "
        "| new/old (min) | new/old (median) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, what, t_old, t_new in rows:
        o_min, o_med = min(t_old), statistics.median(t_old)
        n_min, n_med = min(t_new), statistics.median(t_new)
        print(
            f"| {name} | {what} | {1e3 * o_min:.2f} | {1e3 * o_med:.2f} | {1e3 * n_min:.2f} "
            f"| {1e3 * n_med:.2f} | {n_min / o_min:.2f} | {n_med / o_med:.2f} |"
        )


if __name__ == "__main__":
    main()
