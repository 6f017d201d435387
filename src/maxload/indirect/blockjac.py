"""solve_bvp's collocation Jacobian for a block-diagonal ODE (the stacked multi-arc system).

scipy's ``solve_bvp`` treats ∂f/∂y as a dense n × n matrix at every node: its global
Jacobian (``scipy.integrate._bvp.construct_global_jac``) multiplies the n × n blocks of
neighbouring nodes and stores every entry, zeros included, for its sparse LU.  The
stacked multi-arc ODE of :mod:`maxload.indirect.multiarc` has n = (K+1)·4m but is block
diagonal (arc a's right-hand side depends on arc a's state–costate only), so the dense
treatment costs O(N n³) products and an LU with (K+1)² times the true fill: on a
three-link arm with 12 arcs (n = 144) two thirds of a solve's time went there.

:func:`block_jacobian` is a context in which a solve_bvp call whose ``fun_jac`` returns
∂f/∂y in the compact form ``(A, b, b, N)`` (A diagonal blocks of size b) gets the same
collocation Jacobian, the same formulas of Kierzenka and Shampine per block, built
without the zero blocks.  The replacement is installed once in scipy's module as a
dispatcher that calls scipy's own function unless a block size is set for the current
context (a :class:`contextvars.ContextVar`), so every other solve_bvp call, in this or
another thread, runs scipy's code unchanged.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator

import numpy as np
from scipy.integrate import _bvp
from scipy.sparse import coo_matrix, csc_matrix

#: The diagonal block size of the solve_bvp call running in this context (None: dense).
_BLOCKS: contextvars.ContextVar[int | None] = contextvars.ContextVar("_BLOCKS", default=None)
_ORIGINAL = getattr(_bvp, "construct_global_jac", None)


def _dispatch(n, m, k, i_jac, j_jac, h, df_dy, df_dy_middle, df_dp, df_dp_middle, *bc):
    if _BLOCKS.get() is None:
        return _ORIGINAL(n, m, k, i_jac, j_jac, h, df_dy, df_dy_middle, df_dp, df_dp_middle, *bc)
    return block_global_jac(n, m, k, h, df_dy, df_dy_middle, df_dp, df_dp_middle, *bc)


def available() -> bool:
    """Whether the installed scipy has the function this module stands in for."""
    return _ORIGINAL is not None


@contextlib.contextmanager
def block_jacobian(block: int) -> Iterator[None]:
    """A context in which solve_bvp takes ∂f/∂y as (A, block, block, N) diagonal blocks."""
    if not available():
        raise RuntimeError("scipy.integrate._bvp.construct_global_jac not found")
    if _bvp.construct_global_jac is not _dispatch:
        _bvp.construct_global_jac = _dispatch
    token = _BLOCKS.set(int(block))
    try:
        yield
    finally:
        _BLOCKS.reset(token)


def _nonzero(values: np.ndarray, row0: int, col0: int):
    r, c = np.nonzero(values)
    return values[r, c], r + row0, c + col0


def block_global_jac(
    n: int,
    m: int,
    k: int,
    h: np.ndarray,
    df_dy: np.ndarray,
    df_dy_middle: np.ndarray,
    df_dp: np.ndarray | None,
    df_dp_middle: np.ndarray | None,
    dbc_dya: np.ndarray,
    dbc_dyb: np.ndarray,
    dbc_dp: np.ndarray | None,
) -> csc_matrix:
    """scipy's ``construct_global_jac`` for block-diagonal ∂f/∂y (module docstring).

    Parameters
    ----------
    n, m, k
        ODE dimension, mesh nodes, parameters.
    h : (m − 1,)
        Mesh steps.
    df_dy : (A, b, b, m), df_dy_middle : (A, b, b, m − 1)
        ∂f/∂y's diagonal blocks at the nodes and the interval midpoints (A·b = n).
    df_dp : (n, k, m), df_dp_middle : (n, k, m − 1), or None when k = 0
    dbc_dya, dbc_dyb : (n + k, n); dbc_dp : (n + k, k) or None

    Returns
    -------
    csc_matrix, (n m + k, n m + k)
        The Jacobian of the collocation system, entry for entry scipy's.
    """
    A, b = df_dy.shape[0], df_dy.shape[1]
    J = np.transpose(df_dy, (3, 0, 1, 2))  # (m, A, b, b)
    Jm = np.transpose(df_dy_middle, (3, 0, 1, 2))  # (m − 1, A, b, b)
    hh = h[:, None, None, None]
    eye = np.identity(b)
    d0 = -eye - hh / 6 * (J[:-1] + 2 * Jm) - hh**2 / 12 * (Jm @ J[:-1])
    d1 = eye - hh / 6 * (J[1:] + 2 * Jm) + hh**2 / 12 * (Jm @ J[1:])
    # block (i, a): rows i n + a b + r; columns i n + a b + c (d0) and one node on (d1)
    start = (np.arange(m - 1)[:, None] * n + np.arange(A)[None, :] * b)[:, :, None, None]
    r = np.arange(b)[None, None, :, None]
    c = np.arange(b)[None, None, None, :]
    rows = np.broadcast_to(start + r, d0.shape)
    cols = np.broadcast_to(start + c, d0.shape)
    vals = [d0.ravel(), d1.ravel()]
    ii = [rows.ravel(), rows.ravel()]
    jj = [cols.ravel(), (cols + n).ravel()]
    for values, col0 in ((dbc_dya, 0), (dbc_dyb, (m - 1) * n)):
        v, i, j = _nonzero(values, (m - 1) * n, col0)
        vals.append(v)
        ii.append(i)
        jj.append(j)
    if k > 0:
        dp = np.transpose(df_dp, (2, 0, 1))  # (m, n, k)
        dpm = np.transpose(df_dp_middle, (2, 0, 1)).copy()  # (m − 1, n, k)
        diff = (dp[:-1] - dp[1:]).reshape(m - 1, A, b, k)
        dpm += 0.125 * h[:, None, None] * (Jm @ diff).reshape(m - 1, n, k)
        dphi = -h[:, None, None] / 6 * (dp[:-1] + dp[1:] + 4 * dpm)  # (m − 1, n, k)
        v, i, j = _nonzero(dphi.reshape((m - 1) * n, k), 0, m * n)
        vals.append(v)
        ii.append(i)
        jj.append(j)
        v, i, j = _nonzero(dbc_dp, (m - 1) * n, m * n)
        vals.append(v)
        ii.append(i)
        jj.append(j)
    size = n * m + k
    J_all = coo_matrix(
        (np.concatenate(vals), (np.concatenate(ii), np.concatenate(jj))), shape=(size, size)
    )
    return csc_matrix(J_all)


__all__ = ["available", "block_global_jac", "block_jacobian"]
