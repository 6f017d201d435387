"""The min-cost direct pre-solve (maxload.direct.min_cost) against the converged TPBVP.

Tolerances, each with its reason:

* J: the NLP's cost within 1e-3 relative of the TPBVP's at 100 nodes (the issue's
  target; measured 3.6e-4 at 100 nodes, 9e-5 at 200: second order);
* costates: the largest error of the multiplier estimate, relative to max |ψ|, below
  5 % at 50 nodes and falling by at least 1.6× when the mesh is doubled (first order
  expected, 2×; measured 3.4 % → 1.7 % → 0.87 % at 50, 100, 200 nodes);
* derivatives: the objective's gradient and Hessian within 1e-5 relative of central
  differences (forward-difference Hessian inside, step 1e-7);
* guess: solve_bvp from the min-cost guess converges with no continuation.
"""

from __future__ import annotations

import numpy as np
import pytest

import maxload
from maxload.direct import MinCostResult, solve_min_cost
from maxload.direct.transcription import DirectTranscription
from maxload.errors import InvalidValueError

PAYLOAD = 10.0
#: NLP's J against the TPBVP's [1].
COST_RTOL = 1e-3
#: Costate estimate at 50 nodes, relative to max |ψ| [1].
COSTATE_RTOL_50 = 5e-2
#: Least factor by which the costate error falls when the mesh is doubled [1].
COSTATE_ORDER_FACTOR = 1.6
#: Gradient and Hessian against central differences [1].
DERIVATIVE_RTOL = 1e-5


@pytest.fixture(scope="module")
def case1() -> maxload.Task:
    return maxload.load_task("wheeled-2link")


@pytest.fixture(scope="module")
def tpbvp(case1: maxload.Task) -> maxload.TPBVPResult:
    sol = maxload.solve_tpbvp(case1, PAYLOAD)
    assert sol.success
    return sol


@pytest.fixture(scope="module")
def min_cost(case1: maxload.Task) -> dict[int, MinCostResult]:
    out = {n: solve_min_cost(case1, PAYLOAD, nodes=n) for n in (50, 100)}
    assert all(r.success for r in out.values())
    return out


def _costate_error(sol: maxload.TPBVPResult, r: MinCostResult) -> float:
    m = sol.q.shape[0]
    psi = sol.state_costate(r.t)[2 * m :]
    return float(np.max(np.abs(r.costate - psi)) / np.max(np.abs(psi)))


def test_cost_matches_tpbvp(tpbvp, min_cost) -> None:
    r = min_cost[100]
    assert r.payload == PAYLOAD
    assert abs(r.cost - tpbvp.cost) <= COST_RTOL * tpbvp.cost


def test_costates_first_order(tpbvp, min_cost) -> None:
    e50 = _costate_error(tpbvp, min_cost[50])
    e100 = _costate_error(tpbvp, min_cost[100])
    assert e50 <= COSTATE_RTOL_50
    assert e100 * COSTATE_ORDER_FACTOR <= e50


def test_guess_converges_tpbvp(case1, min_cost) -> None:
    sol = maxload.solve_tpbvp(case1, PAYLOAD, guess=min_cost[50], continuation=False)
    assert sol.success
    assert sol.attempts[0]["success"]


def test_summary_has_cost(min_cost) -> None:
    s = min_cost[50].summary()
    assert s["cost"] == pytest.approx(min_cost[50].cost)


def test_derivatives_against_differences(case1) -> None:
    prob = DirectTranscription(case1, 5, objective="cost", payload=PAYLOAD)
    rng = np.random.default_rng(0)
    w = prob.initial_guess() + 0.1 * rng.standard_normal(prob.n_w)
    w[0] = PAYLOAD
    f, g = prob.objective_gradient(w)
    assert f == pytest.approx(prob.objective_value(w), rel=1e-12)
    step = 1e-6
    num = np.empty(prob.n_w)
    for i in range(prob.n_w):
        e = np.zeros(prob.n_w)
        e[i] = step
        num[i] = (prob.objective_value(w + e) - prob.objective_value(w - e)) / (2 * step)
    assert np.max(np.abs(g - num)) <= DERIVATIVE_RTOL * np.max(np.abs(num))
    # Hessian of the objective alone (λ_g = 0, λ_f = 1) against differences of the gradient
    vals = prob.hessian(w, np.zeros(prob.n_g), 1.0)
    H = np.zeros((prob.n_w, prob.n_w))
    np.add.at(H, (prob.hess_rows, prob.hess_cols), vals)
    H = np.triu(H) + np.triu(H, 1).T
    Hn = np.empty_like(H)
    for i in range(prob.n_w):
        e = np.zeros(prob.n_w)
        e[i] = step
        Hn[:, i] = (prob.objective_gradient(w + e)[1] - prob.objective_gradient(w - e)[1]) / (
            2 * step
        )
    Hn = 0.5 * (Hn + Hn.T)
    Hn[0, :] = Hn[:, 0] = H[0, :] = H[:, 0] = 0.0  # m_p is fixed (its (m_p, m_p) entry unused)
    assert np.max(np.abs(H - Hn)) <= DERIVATIVE_RTOL * np.max(np.abs(Hn))


def test_bad_payload(case1) -> None:
    with pytest.raises(InvalidValueError, match="payload"):
        DirectTranscription(case1, 5, objective="cost", payload=-1.0)
    with pytest.raises(InvalidValueError, match="objective"):
        DirectTranscription(case1, 5, objective="energy")
