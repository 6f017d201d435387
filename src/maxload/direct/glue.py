"""CasADi glue of the direct method: the transcription's numpy evaluations as CasADi callbacks.

:func:`_casadi_functions` wraps :class:`~maxload.direct.transcription.DirectTranscription`'s
constraints, Jacobian, Hessian of the Lagrangian and objective as ``casadi.Callback``
objects for ``casadi.nlpsol`` (see :mod:`maxload.direct.solve`, "Solver", for why
callbacks and how the buffers are handed over).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from maxload.direct.transcription import DirectTranscription


def _casadi_functions(prob: DirectTranscription) -> tuple[Any, Any, Any, Any]:
    """CasADi callbacks for g, jac_g, hess_lag and f (imported here: casadi is heavy).

    f is the transcription's objective with its gradient
    (:meth:`DirectTranscription.objective_gradient`).
    """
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
            # CasADi asks for d(output)/d(input) of the one-input, one-output g callback
            xs = ca.MX.sym(inames[0], x_sp)
            gs = ca.MX.sym(inames[1], self._outs[0])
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

        def has_eval_buffer(self) -> bool:
            return True

        def eval_buffer(self, args: list, res: list) -> int:
            # CasADi's nonzero buffers (memoryviews; None for an empty input or an output
            # nobody asked for): no DM built from, or read into, Python lists
            arrays = [
                np.zeros(sp.nnz()) if a is None else np.frombuffer(a, dtype=float)
                for sp, a in zip(self._ins, args, strict=True)
            ]
            for buf, out in zip(res, self._fn(*arrays), strict=True):
                if buf is not None:
                    np.frombuffer(buf, dtype=float)[:] = out
            return 0

    def g_fn(x: np.ndarray) -> list[np.ndarray]:
        return [prob.constraints(x)]

    def jac_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        g, vals = prob.jacobian(x)
        return [g, vals[jac_order]]

    def hess_fn(
        x: np.ndarray, _p: np.ndarray, _lam_f: np.ndarray, lam_g: np.ndarray
    ) -> list[np.ndarray]:
        return [prob.hessian(x, lam_g, float(_lam_f[0]))[hess_order]]

    def f_fn(x: np.ndarray) -> list[np.ndarray]:
        return [np.array([prob.objective_value(x)])]

    def grad_fn(x: np.ndarray, _p: np.ndarray) -> list[np.ndarray]:
        f, grad = prob.objective_gradient(x)
        return [np.array([f]), grad]

    jac_cb = _Numpy("direct_jac_g", [x_sp, p_sp], [g_sp, jac_sp], jac_fn)
    g_cb = _Numpy("direct_g", [x_sp], [g_sp], g_fn, jacobian=jac_cb)
    hess_cb = _Numpy("direct_hess_lag", [x_sp, p_sp, f_sp, g_sp], [hess_sp], hess_fn)
    grad_cb = _Numpy("direct_grad_f", [x_sp, p_sp], [f_sp, ca.Sparsity.dense(1, prob.n_w)], grad_fn)
    f_cb = _Numpy("direct_f", [x_sp], [f_sp], f_fn, jacobian=grad_cb)
    return g_cb, jac_cb, hess_cb, f_cb


__all__ = ["_casadi_functions"]
