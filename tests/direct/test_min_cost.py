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

from importlib import resources
from types import SimpleNamespace

import numpy as np
import pytest

import maxload
from maxload.direct import MinCostResult, solve_min_cost, solve_min_cost_guess
from maxload.direct import min_cost as min_cost_module
from maxload.direct.min_cost import GUESS_NODES_MAX, guess_nodes
from maxload.direct.transcription import DirectTranscription
from maxload.errors import InvalidValueError
from maxload.task import task_from_toml

PAYLOAD = 10.0
#: NLP's J against the TPBVP's [1].
COST_RTOL = 1e-3
#: Costate estimate at 50 nodes, relative to max |ψ| [1].
COSTATE_RTOL_50 = 5e-2
#: Least factor by which the costate error falls when the mesh is doubled [1].
COSTATE_ORDER_FACTOR = 1.6
#: Gradient and Hessian against central differences [1].
DERIVATIVE_RTOL = 1e-5
#: The single link's speed limit in the penalty tests, below the free motion's peak [rad/s].
TIGHT_SPEED = 2.0
#: Peak speed of the single link's minimum-energy quarter turn in 1 s, 1.5 Δθ / T [rad/s].
CUBIC_PEAK = 1.5 * (np.pi / 2) / 1.0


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


def _penalty_task() -> maxload.Task:
    """The single link with its speed limited to 2 rad/s and the TPBVP's barrier on it."""
    text = resources.files("maxload.tasks").joinpath("single-link.toml").read_text("utf-8")
    limits = f'[limits]\nindirect = "penalty"\nvelocity = {{ joint1 = {TIGHT_SPEED} }}\n'
    return task_from_toml(text + "\n" + limits, source="single-link-penalty")


def test_derivatives_against_differences(case1) -> None:
    _check_derivatives(case1, PAYLOAD)


def test_derivatives_with_the_limit_penalty() -> None:
    task = _penalty_task()
    prob = DirectTranscription(task, 5, objective="cost", payload=0.5)
    assert prob.limit_penalty is not None
    w = prob.initial_guess()
    # the quintic's peak speed (2.9 rad/s) is beyond the barrier's start: the term is live
    assert prob.penalty_cost(w) > 0.0
    _check_derivatives(task, 0.5)


def test_penalty_min_cost_is_the_tpbvps_problem() -> None:
    """With the barrier in its objective the NLP stands for the TPBVP that has it."""
    task = _penalty_task()
    sol = maxload.solve_tpbvp(task, 0.5)
    assert sol.success
    # second order in h with the barrier too: 1.0e-3 at 100 nodes, 2.5e-4 at 200
    r = solve_min_cost(task, 0.5, nodes=200)
    assert r.success
    assert r.cost == pytest.approx(sol.cost, rel=COST_RTOL)  # Eq. 26's J alone, both
    peak = float(np.max(np.abs(r.v)))
    assert peak == pytest.approx(float(np.max(np.abs(sol.v))), abs=0.01)
    assert peak < CUBIC_PEAK - 0.3  # the barrier holds it well below the free motion's peak
    plain = solve_min_cost(maxload.load_task("single-link"), 0.5, nodes=200)
    assert float(np.max(np.abs(plain.v))) == pytest.approx(CUBIC_PEAK, abs=0.01)
    assert plain.cost < r.cost * (1.0 - 0.1)  # the free motion is cheaper by far (15 %)
    guessed = maxload.solve_tpbvp(task, 0.5, r, strategy="direct guess")
    assert guessed.success


def _check_derivatives(task: maxload.Task, payload: float) -> None:
    prob = DirectTranscription(task, 5, objective="cost", payload=payload)
    rng = np.random.default_rng(0)
    w = prob.initial_guess() + 0.1 * rng.standard_normal(prob.n_w)
    w[0] = payload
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


def test_guess_mesh_resolves_the_fastest_mode(case1, min_cost) -> None:
    """The paper's arm keeps its 100 nodes; a UR5 with its rotor inertia gets more."""
    assert guess_nodes(case1, PAYLOAD, min_cost[100]) == 100
    ur5 = maxload.load_task("ur5-track-gravity")
    coarse = solve_min_cost(ur5, 5.0)
    assert coarse.success
    n = guess_nodes(ur5, 5.0, coarse)
    # λ·t_f ≈ 540 there (0.1 kg·m² on each joint, λ ≈ √(W₂/R)/I): about that many nodes
    assert 400 <= n <= GUESS_NODES_MAX


def test_the_fine_guess_is_warm_started_and_falls_back(monkeypatch, case1) -> None:
    calls: list[tuple[int, object]] = []
    outcome = {"fine": True}

    def fake(task, payload, nodes=100, *, warm_start=None, **kwargs):
        calls.append((nodes, warm_start))
        ok = nodes == 100 or outcome["fine"]
        return SimpleNamespace(success=ok, nodes=nodes, payload=payload)

    monkeypatch.setattr(min_cost_module, "solve_min_cost", fake)
    monkeypatch.setattr(min_cost_module, "guess_nodes", lambda task, payload, coarse: 300)
    fine = solve_min_cost_guess(case1, 5.0)
    assert fine.nodes == 300
    assert [c[0] for c in calls] == [100, 300] and calls[1][1].nodes == 100
    outcome["fine"] = False
    calls.clear()
    assert solve_min_cost_guess(case1, 5.0).nodes == 100  # the coarse one when the fine fails
