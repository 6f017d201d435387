"""The linearised state–costate Jacobian against plain differences and central differences.

The columns of :func:`~maxload.indirect.jacobian.linearised_jacobian` take the dynamics'
derivatives at the base accelerations and correct them through ∂(Mλ)/∂q and the
Christoffel symbols of M; they must agree with re-evaluating the dynamics per column
(``jacobian_method = "differences"``) to the forward differences' own accuracy, on arms
with armature, gravity, a moving base, the joint-limit penalty and the smoothed clip.
"""

from __future__ import annotations

import numpy as np
import pytest

from maxload.indirect.bvp import initial_guess
from maxload.indirect.pmp import JACOBIAN_METHODS, build_problem
from maxload.task import load_task

#: Agreement of the two forward-difference Jacobians, relative to each block row's
#: largest entry [1]: both are O(FD_STEP) from the exact one.
REL_TOL = 1e-5
#: (task, payload [kg], build_problem options)
CASES = [
    ("wheeled-2link", 10.0, {}),
    ("wheeled-2link", 10.0, {"sharpness": 50.0}),
    ("ur5-track-gravity", 20.0, {}),
    ("panda-planar-gravity", 10.0, {"sharpness": 5.0}),
    ("tiago-planar-gravity", 12.0, {}),
]


def _nodes(prob, seed: int, n: int = 40):
    """A quintic guess, stirred, with costates whose free torques reach 1.5× the bounds."""
    m = prob.m
    t, y = initial_guess(prob, n)
    rng = np.random.default_rng(seed)
    y = y + 0.3 * rng.standard_normal(y.shape) * (1.0 + np.abs(y))
    v = y[m : 2 * m]
    lo, up = prob.bounds.lower(v), prob.bounds.upper(v)
    u = 0.5 * (lo + up) + rng.uniform(-1.5, 1.5, v.shape) * 0.5 * (up - lo)
    M = prob.dynamics.rnea_derivatives(t, y[:m], v, np.zeros_like(v))[3]
    y[3 * m :] = -np.einsum("kij,jk->ik", M, prob._R @ u)  # u_free = −R⁻¹ Zᵀ p₂ = u
    return t, y


def _both(prob, t, y):
    prob.jacobian_method = "differences"
    prob.forget()
    plain = prob.jac(t, y)
    prob.jacobian_method = "linearised"
    prob.forget()
    return plain, prob.jac(t, y)


def _rel(a, b):
    """Largest error of an m×m block of a at a node, relative to that block of b (at least
    1e-6 of the node's whole Jacobian: a block of rounding noise is not compared)."""
    m = b.shape[0] // 4
    worst = 0.0
    for k in range(b.shape[2]):
        floor = 1e-6 * np.linalg.norm(b[:, :, k])
        for r in range(4):
            for c in range(4):
                blk = (slice(r * m, (r + 1) * m), slice(c * m, (c + 1) * m), k)
                err = np.linalg.norm(a[blk] - b[blk]) / max(np.linalg.norm(b[blk]), floor)
                worst = max(worst, float(err))
    return worst


def _kink_free(prob, t, y) -> np.ndarray:
    """Nodes whose free torques are clear of both bounds (no difference step crosses a kink)."""
    law = prob._evaluate(t, y)[5]
    margin = np.minimum(np.abs(law.u_free - law.upper), np.abs(law.u_free - law.lower))
    return np.all(margin > 1e-3 * np.abs(law.upper - law.lower), axis=0)


@pytest.mark.parametrize(("name", "payload", "options"), CASES)
def test_linearised_columns_match_plain_differences(name, payload, options) -> None:
    prob = build_problem(load_task(name), payload, **options)
    t, y = _nodes(prob, 3)
    plain, lin = _both(prob, t, y)
    law = prob._evaluate(t, y)[5]
    ok = _kink_free(prob, t, y)
    assert law.saturated[:, ok].any() and (~law.saturated[:, ok]).any()  # both kinds tested
    assert _rel(lin[:, :, ok], plain[:, :, ok]) <= REL_TOL


def test_single_link_columns_match_to_rounding() -> None:
    """The single link's ∂a/∂q is zero: both ways give it as rounding noise, of order
    ε|a|/FD_STEP, which no relative check can judge; every entry agrees to that."""
    prob = build_problem(load_task("single-link"), 1.0)
    t, y = _nodes(prob, 3)
    plain, lin = _both(prob, t, y)
    np.testing.assert_allclose(lin, plain, rtol=1e-6, atol=1e-7)


def test_linearised_columns_match_central_differences() -> None:
    """Against the rhs itself, not the other Jacobian: central differences over every column."""
    prob = build_problem(load_task("tiago-planar-gravity"), 12.0)
    t, y = _nodes(prob, 5, n=12)
    ok = _kink_free(prob, t, y)
    assert ok.sum() >= 6
    lin = _both(prob, t, y)[1]
    cd = np.zeros_like(lin)
    for j in range(y.shape[0]):
        h = 1e-5 * np.maximum(1.0, np.abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        prob.forget()
        fp = prob.rhs(t, yp)
        prob.forget()
        cd[:, j] = (fp - prob.rhs(t, ym)) / (2 * h)
    assert _rel(lin[:, :, ok], cd[:, :, ok]) <= REL_TOL


def test_the_base_slab_keeps_plain_differences() -> None:
    """With the base drive's bound in the PMP the base rows need the full derivatives."""
    prob = build_problem(load_task("puma-track"), 10.0, base_constraint="pmp")
    assert prob.base_constrained
    t, y = _nodes(prob, 7, n=10)
    plain, lin = _both(prob, t, y)
    np.testing.assert_array_equal(lin, plain)


def test_copies_keep_the_method() -> None:
    prob = build_problem(load_task("single-link"), 1.0)
    assert prob.jacobian_method == JACOBIAN_METHODS[0]
    prob.jacobian_method = "differences"
    assert prob.with_options(sharpness=10.0).jacobian_method == "differences"
