"""The base drive's bound as a constraint of the Pontryagin problem (``base_constraint = "pmp"``).

References are independent of the code under test:

* a slider on a track (two prismatic joints along x): the arm row is u = m (ẍ_b + s̈)
  and the base row F_b = (m_c + m) ẍ_b + m s̈ = m_c ẍ_b + u, so the base bound is a
  time-varying bound on u and the maximum payload is a bang-bang closed form (below);
* on ``puma-track``: the minimiser of H over box ∩ slab by enumerating every active
  set of the node's QP, and the KKT conditions checked term by term, the base force
  from Pinocchio's RNEA at the law's torque;
* the costate rates against central differences of the minimised Hamiltonian.

The slider's maximum payload.  With U⁺(t) = min(U, F⁺(t) − m_c ẍ_b(t)) and U⁻(t) =
max(−U, −F⁺... ) the effective bounds, rest-to-rest s: 0 → L needs ∫u dt = 0 (the
base starts and ends at rest) and ∫(t_f − t) u dt = m (L + D) (D the base travel).
The largest m is reached by u = U⁺ before a switch t_s and U⁻ after it (∫(t_f − t) u
is maximised at fixed ∫u by putting the largest torques first), t_s from ∫u = 0.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import maxload
from maxload.errors import InvalidValueError, TaskError
from maxload.indirect import pmp
from maxload.indirect.base_qp import minimise_on_slab, minimise_on_slab_at
from maxload.indirect.bvp import solve_tpbvp
from maxload.indirect.control import control_law_on, point_control
from maxload.indirect.pmp import build_problem
from maxload.model.actuators import DCMotorBounds
from maxload.search.proofs import base_bound_ratio
from maxload.task import load_task, task_from_dict, with_base_constraint
from maxload.verification import verify

#: Slider data: carriage and slider masses [kg], arm box |u| ≤ U [N], base drive
#: F± = ±K1 − K2 v_b [N, N·s/m], base travel D and slider stroke L [m], t_f [s].
MC, MA, U, K1, K2, D, L, TF = 2.0, 0.5, 5.5, 6.0, 2.0, 0.5, 0.4, 2.0
#: Tolerances: KKT residuals relative to the stall torque / force [1].
KKT_TOL = 1e-9
SLOW_ENV = "MAXLOAD_SLOW_TESTS"

SLIDER_URDF = """<?xml version="1.0"?>
<robot name="slider-on-track">
  <link name="world"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="{mc}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="slider">
    <inertial><origin xyz="0 0 0"/><mass value="{ma}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="track" type="prismatic">
    <parent link="world"/><child link="carriage"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="10"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="carriage"/><child link="slider"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="10"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="slider"/><child link="tool"/><origin xyz="0 0 0.1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def slider_urdf(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("slider") / "slider.urdf"
    path.write_text(SLIDER_URDF.format(mc=MC, ma=MA), encoding="utf-8")
    return path


def slider_doc(urdf: Path, rule: str = "pmp") -> dict:
    return {
        "name": "slider",
        "final_time": TF,
        "robot": {"urdf": str(urdf), "payload_frame": "tool", "base_joints": ["track"]},
        "base_motion": {"type": "track", "start": [0.0], "end": [D]},
        "boundary": {"q0": [0.0], "qf": [L]},
        "actuators": {"bound": [U]},
        "base_actuators": {"k1": [K1], "k2": [K2]},
        "cost": {"W1": [0.0], "W2": [0.0], "R": [1e-4]},
        "accuracy": {"epsilon": 1e-6},
        "search": {"payload_min": 0.5, "accuracy": 0.01, "step": 0.5},
        "solver": {"base_constraint": rule},
    }


@pytest.fixture(scope="module")
def slider(slider_urdf) -> maxload.Task:
    return task_from_dict(slider_doc(slider_urdf))


def slider_bounds(task, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The effective bounds on u at t: the box and the base drive through F_b = m_c ẍ_b + u."""
    _, vb, ab = task.base_motion(np.atleast_1d(np.asarray(t, dtype=float)))
    vb, ab = vb[0], ab[0]
    return np.maximum(-U, -K1 - K2 * vb - MC * ab), np.minimum(U, K1 - K2 * vb - MC * ab)


@pytest.fixture(scope="module")
def slider_optimum(slider) -> tuple[float, float]:
    """(t_s [s], m_p* [kg]) of the bang-bang closed form (module doc), by the trapezoidal
    rule on a grid of 2·10⁵ intervals (the bounds have kinks: error ~1e-9 of the values)."""
    t = np.linspace(0.0, TF, 200_001)
    lower, upper = slider_bounds(slider, t)
    cum_up = cumulative_trapezoid(upper, t, initial=0.0)
    cum_lo = cumulative_trapezoid(lower, t, initial=0.0)
    impulse = cum_up + (cum_lo[-1] - cum_lo)  # ∫₀ᵗ U⁺ + ∫ₜ^t_f U⁻, increasing in t
    ts = float(np.interp(0.0, impulse, t))
    w = TF - t
    mom_up = cumulative_trapezoid(w * upper, t, initial=0.0)
    mom_lo = cumulative_trapezoid(w * lower, t, initial=0.0)
    moment = np.interp(ts, t, mom_up) + mom_lo[-1] - np.interp(ts, t, mom_lo)
    return ts, float(moment / (L + D) - MA)


# ------------------------------------------------------------------ the task option
def test_default_rule_is_pmp_and_bad_rules_name_the_field(slider_urdf) -> None:
    assert load_task("puma-track").solver.base_constraint == "pmp"
    with pytest.raises(TaskError, match=r"solver.base_constraint.*'pmp', 'post-check'"):
        task_from_dict(slider_doc(slider_urdf, "inside"))
    doc = slider_doc(slider_urdf)
    doc["solver"]["base_constraint"] = 1
    with pytest.raises(TaskError, match="base_constraint"):
        task_from_dict(doc)
    with pytest.raises(InvalidValueError, match="base_constraint"):
        with_base_constraint(load_task("puma-track"), "both")
    with pytest.raises(InvalidValueError, match="base_constraint"):
        build_problem(load_task("puma-track"), 3.0, base_constraint="both")


def test_rules_build_the_problems_they_name() -> None:
    task = load_task("puma-track")
    assert build_problem(task, 3.0).base_constrained
    assert not build_problem(task, 3.0, base_constraint="post-check").base_constrained
    assert not build_problem(with_base_constraint(task, "post-check"), 3.0).base_constrained
    assert not build_problem(task, 3.0, bounds=False).base_constrained  # the unbounded problem


def test_a_base_with_several_bounded_coordinates_is_refused() -> None:
    task = load_task("wheeled-2link")
    three = DCMotorBounds.constant([50.0, 50.0, 20.0])
    import dataclasses

    task = dataclasses.replace(task, base_actuators=three)
    with pytest.raises(InvalidValueError, match=r"base_bounds.*one bounded base coordinate"):
        build_problem(task, 3.0)
    assert not build_problem(task, 3.0, base_constraint="post-check").base_constrained


# ------------------------------------------------------- the slider: closed forms
def test_slider_base_rows_are_the_closed_form(slider) -> None:
    """G = 1 and c = m_c ẍ_b (the base force's affine map), from Pinocchio's rows."""
    prob = build_problem(slider, 2.0)
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0.0, TF, 9))
    ev = prob.dynamics.evaluate(
        t, rng.normal(size=(1, 9)), rng.normal(size=(1, 9)), rng.normal(size=(1, 9)), base_rows=True
    )
    rows = prob.base_rows(t, ev.Z, ev.tau0, (ev.M_ba, ev.tau0_base))
    ab = slider.base_motion(t)[2][0]
    np.testing.assert_allclose(rows.G[0, 0], 1.0, rtol=1e-12)
    np.testing.assert_allclose(rows.c[0], MC * ab, rtol=1e-12, atol=1e-12)


def test_slider_minimiser_is_the_clip_to_the_effective_bounds(slider) -> None:
    """For one torque the node's QP is a clip to [max(U⁻, F⁻ − c), min(U⁺, F⁺ − c)]."""
    prob = build_problem(slider, 2.0)
    rng = np.random.default_rng(7)
    n = 400
    t = rng.uniform(0.0, TF, n)
    y = np.vstack([rng.normal(size=n), rng.normal(size=n), np.zeros(n), np.zeros(n)])
    m_arm = MA + 2.0
    u_free = rng.uniform(-2.0 * U, 2.0 * U, n)
    y[3] = -m_arm * prob._R[0, 0] * u_free  # −R̃⁻¹ Zᵀ p₂ = u_free with Z = 1 / m
    law = control_law_on(prob, t, y)
    lo, up = slider_bounds(slider, t)
    want = np.clip(u_free, lo, up)
    np.testing.assert_allclose(law.u[0], want, rtol=1e-10, atol=1e-10)
    on_slab = law.nu[0] != 0.0
    box = np.abs(want) == U
    assert on_slab.sum() > 50 and box.sum() > 20  # both kinds of bound are exercised
    assert not law.base_infeasible.any()


def test_slider_payload_and_switch_match_the_closed_form(slider, slider_optimum) -> None:
    """Below m_p* the constrained TPBVP converges, verifies and rides the bounds; above it,
    not; the switch of the torque sits at t_s."""
    ts, m_star = slider_optimum
    assert 4.9 < m_star < 5.0 and 1.0 < ts < 1.1  # the data put both bounds in play
    below, above = 0.995 * m_star, 1.01 * m_star
    guess = None
    for mp in (3.0, 4.5, below):
        guess = solve_tpbvp(slider, mp, guess=guess)
    sol = guess
    assert sol.success
    assert verify(sol, slider).passed
    assert base_bound_ratio(slider, sol) <= 1.0 + 1e-9
    fine = np.linspace(0.0, TF, 4001)
    u = sol.torque(fine)[0]
    switch = fine[np.nonzero(np.diff(np.sign(u)))[0]]
    assert switch.size == 1 and abs(switch[0] - ts) < 0.02 * TF
    lo, up = slider_bounds(slider, fine)
    riding = np.minimum(np.abs(u - up), np.abs(u - lo)) < 1e-3 * U
    assert riding.mean() > 0.8  # near the limit the torque rides its effective bound
    assert not solve_tpbvp(slider, above, guess=sol).success


@pytest.mark.skipif(os.environ.get(SLOW_ENV) != "1", reason=f"slow search: set {SLOW_ENV}=1")
def test_slider_search_finds_the_closed_form(slider, slider_optimum) -> None:
    _, m_star = slider_optimum
    res = maxload.max_payload(slider, robust=False, certify=False)
    assert res.success and res.verification.passed
    assert m_star * (1 - 5e-3) <= res.payload <= m_star
    # the paper's rule: the motion optimal for R alone leaves the base bound far below m_p*
    paper = maxload.max_payload(
        with_base_constraint(slider, "post-check"), robust=False, certify=False
    )
    assert paper.success and paper.payload < 0.85 * m_star
    above = [p for p in paper.history if not p.feasible and p.value == paper.bracket[1]]
    assert above and above[-1].outcome == "base drive over its bound"


# --------------------------------------------------------- puma-track: the QP's KKT
def puma_nodes(n: int, seed: int, payload: float = 16.0):
    """Random nodes on puma-track whose unconstrained torques overshoot the box."""
    task = load_task("puma-track")
    prob = build_problem(task, payload)
    rng = np.random.default_rng(seed)
    m = prob.m
    t = np.sort(rng.uniform(0.05, 0.95, n) * task.final_time)
    q = task.x0[:m, None] + rng.uniform(0, 1, n) * (task.xf - task.x0)[:m, None]
    q = q + rng.normal(scale=0.2, size=(m, n))
    v = rng.normal(scale=1.0, size=(m, n))
    u_free = rng.uniform(-2.0, 2.0, (m, n)) * prob.bounds.k1[:, None]
    ev = prob.dynamics.evaluate(t, q, v, u_free, derivatives=False)
    M = np.linalg.inv(ev.Z)  # p₂ = −M R̃ u_free gives −R̃⁻¹ Zᵀ p₂ = u_free
    p2 = -np.einsum("kij,jk->ik", M, prob._R @ u_free)
    p1 = rng.normal(size=(m, n)) * np.abs(p2).max(axis=0)
    return task, prob, t, np.vstack([q, v, p1, p2])


def brute_force_qp(r, b, lo, up, g, c, flo, fup) -> np.ndarray:
    """min ½ uᵀ diag(r) u + bᵀu over box ∩ slab by enumerating every active set."""
    m = r.size
    best, best_val = None, np.inf
    for box in itertools.product((None, "lo", "up"), repeat=m):
        for slab in (None, "lo", "up"):
            fixed = {i: (lo[i] if s == "lo" else up[i]) for i, s in enumerate(box) if s}
            free = [i for i in range(m) if i not in fixed]
            u = np.zeros(m)
            for i, val in fixed.items():
                u[i] = val
            if slab is None:
                for i in free:
                    u[i] = -b[i] / r[i]
            else:
                if not free or not np.any(g[free]):
                    continue
                target = (flo if slab == "lo" else fup) - c - sum(g[i] * u[i] for i in fixed)
                # min ½Σ r u² + b u on the free ones subject to Σ g u = target
                gf, rf, bf = g[free], r[free], b[free]
                lam = (target + np.sum(gf * bf / rf)) / np.sum(gf**2 / rf)
                u[free] = (lam * gf - bf) / rf
            F = c + g @ u
            tol = 1e-9
            if np.any(u < lo - tol) or np.any(u > up + tol) or F < flo - tol or F > fup + tol:
                continue
            val = 0.5 * np.sum(r * u**2) + b @ u
            if val < best_val:
                best, best_val = u, val
    return best


def test_puma_minimiser_is_the_qp_optimum_and_satisfies_kkt() -> None:
    task, prob, t, y = puma_nodes(200, seed=11)
    m = prob.m
    law = control_law_on(prob, t, y)
    # the base force at the law's torque, from RNEA (not from the affine map)
    F = prob.dynamics.base_force(t, y[:m], y[m : 2 * m], law.u)[0]
    vr = prob.dynamics.base_states(t)[1]
    flo, fup = task.base_actuators.lower(vr)[0], task.base_actuators.upper(vr)[0]
    k1, kb = prob.bounds.k1[:, None], task.base_actuators.k1[0]
    ev = prob.dynamics.evaluate(t, y[:m], y[m : 2 * m], law.u, derivatives=False, base_rows=True)
    rows = prob.base_rows(t, ev.Z, ev.tau0, (ev.M_ba, ev.tau0_base))
    r = np.diag(prob._R)
    grad = r[:, None] * law.u + np.einsum("kji,jk->ik", ev.Z, y[3 * m :])  # ∂H/∂u (scaled)
    nu = law.nu[0]
    mu = -(grad + rows.G[0] * nu)  # box multipliers from stationarity
    at_up = np.isclose(law.u, law.upper, rtol=0, atol=KKT_TOL * k1)
    at_lo = np.isclose(law.u, law.lower, rtol=0, atol=KKT_TOL * k1)
    free = ~(at_up | at_lo)
    scale = r[:, None] * k1  # torque-sized stationarity residuals
    # stationarity on the free torques; dual feasibility and sign on the active ones
    assert np.all(np.abs(mu[free]) <= KKT_TOL * scale.repeat(t.size, 1)[free])
    assert np.all(mu[at_up] >= -KKT_TOL * scale.repeat(t.size, 1)[at_up])
    assert np.all(mu[at_lo] <= KKT_TOL * scale.repeat(t.size, 1)[at_lo])
    # nodes where no torque in the box keeps the force within its bound are flagged, and
    # only those: the force's extremes over the box (by its affine map) are beyond the bound
    G = rows.G[0]
    reach_lo = rows.c[0] + np.sum(np.minimum(G * law.lower, G * law.upper), axis=0)
    reach_up = rows.c[0] + np.sum(np.maximum(G * law.lower, G * law.upper), axis=0)
    np.testing.assert_array_equal(law.base_infeasible, (reach_lo > fup) | (reach_up < flo))
    assert 0 < law.base_infeasible.sum() <= 15
    ok = ~law.base_infeasible
    F, flo, fup, nu = F[ok], flo[ok], fup[ok], nu[ok]
    # primal feasibility (box and slab, the slab by RNEA)
    assert np.all(law.u <= law.upper + KKT_TOL * k1) and np.all(law.u >= law.lower - KKT_TOL * k1)
    assert np.all(F <= fup + KKT_TOL * kb) and np.all(F >= flo - KKT_TOL * kb)
    # complementarity of the slab: ν > 0 only on F⁺, ν < 0 only on F⁻
    on_up, on_lo = np.abs(F - fup) <= KKT_TOL * kb, np.abs(F - flo) <= KKT_TOL * kb
    assert np.all(on_up[nu > 0]) and np.all(on_lo[nu < 0])
    assert (nu > 0).sum() >= 3 and (nu < 0).sum() >= 3 and (nu == 0).sum() >= 3
    # the same point as the QP's optimum found by enumerating every active set
    b = np.einsum("kji,jk->ik", ev.Z, y[3 * m :])
    flo, fup = task.base_actuators.lower(vr)[0], task.base_actuators.upper(vr)[0]
    # (every node on the slab, and every fourth other one: the enumeration is slow)
    pick = ok & ((law.nu[0] != 0) | (np.arange(t.size) % 4 == 0))
    for k in np.nonzero(pick)[0]:
        ref = brute_force_qp(
            r, b[:, k], law.lower[:, k], law.upper[:, k], G[:, k], rows.c[0, k], flo[k], fup[k]
        )
        assert ref is not None
        assert np.all(np.abs(law.u[:, k] - ref) <= 1e-9 * k1[:, 0]), (k, law.u[:, k], ref)


def test_infeasible_nodes_are_flagged_with_the_least_violating_vertex() -> None:
    rng = np.random.default_rng(2)
    m, n = 3, 50
    r = np.array([1.0, 2.0, 0.5])
    g = rng.normal(size=(m, n))
    lo, up = -np.ones((m, n)), np.ones((m, n))
    c = np.full(n, 10.0)  # F = c + gᵀu ≥ 10 − Σ|g| > the bound below: infeasible
    sol = minimise_on_slab(rng.normal(size=(m, n)), lo, up, r, g, c, -np.ones(n), np.ones(n))
    assert sol.infeasible.all()
    np.testing.assert_allclose(sol.u, -np.sign(g), rtol=0, atol=1e-12)  # argmin gᵀu on the box
    assert np.all(sol.nu > 0)


def test_one_node_minimiser_is_the_vectorised_one() -> None:
    rng = np.random.default_rng(3)
    m, n = 3, 300
    r = np.array([1.0, 2.0, 0.5])
    uf = rng.normal(scale=2.0, size=(m, n))
    lo, up = -np.ones((m, n)) - rng.uniform(0, 0.5, (m, n)), np.ones((m, n))
    g = rng.normal(size=(m, n))
    g[1, :20] = 0.0
    c = rng.normal(scale=1.0, size=n)
    flo, fup = -np.full(n, 0.7), np.full(n, 0.9)
    vec = minimise_on_slab(uf, lo, up, r, g, c, flo, fup)
    one = np.stack(
        [
            minimise_on_slab_at(uf[:, k], lo[:, k], up[:, k], r, g[:, k], c[k], flo[k], fup[k])
            for k in range(n)
        ],
        axis=1,
    )
    np.testing.assert_allclose(one, vec.u, rtol=0, atol=1e-13)
    assert (vec.nu != 0).sum() > 100


def test_replay_control_is_the_law() -> None:
    task, prob, t, y = puma_nodes(40, seed=4)
    law = control_law_on(prob, t, y)
    table = {float(tk): y[:, k] for k, tk in enumerate(t)}
    control = point_control(prob, lambda tk: table[float(tk)])
    for k, tk in enumerate(t):
        base = tuple(np.asarray(a)[:, 0] for a in task.base_motion(np.array([tk])))
        np.testing.assert_allclose(control(float(tk), base), law.u[:, k], rtol=0, atol=1e-11)
    assert np.any(law.nu != 0)


# ------------------------------------------------ costates and Jacobian with the slab
def minimised_hamiltonian(prob, t: float, y: np.ndarray) -> float:
    m = prob.m
    law = control_law_on(prob, np.array([t]), y[:, None])
    u = law.u[:, 0]
    q, v, p1, p2 = y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]
    a = prob.dynamics.f(t, y[: 2 * m], u)[m:]
    return float(
        0.5 * q @ prob._W1 @ q + 0.5 * v @ prob._W2 @ v + 0.5 * u @ prob._R @ u + p1 @ v + p2 @ a
    )


def test_costate_rates_are_the_total_derivative_of_the_minimised_hamiltonian() -> None:
    """ψ̇ = −∂H*/∂x with H* the minimum over box ∩ slab: the −(∂F_b/∂x)ᵀν term included."""
    task, prob, t, y = puma_nodes(60, seed=8)
    m = prob.m
    law = control_law_on(prob, t, y)
    f = prob.rhs(t, y)
    checked = 0
    for k in np.nonzero((law.nu[0] != 0) & ~law.base_infeasible)[0][:6]:
        grad = np.empty(2 * m)
        for j in range(2 * m):
            h = 1e-6 * max(1.0, abs(y[j, k]))
            yp, ym = y[:, k].copy(), y[:, k].copy()
            yp[j] += h
            ym[j] -= h
            grad[j] = (
                minimised_hamiltonian(prob, t[k], yp) - minimised_hamiltonian(prob, t[k], ym)
            ) / (2 * h)
        np.testing.assert_allclose(f[2 * m :, k], -grad, rtol=1e-5, atol=1e-6 * np.abs(grad).max())
        checked += 1
    assert checked == 6
    # without the multiplier term the rates differ (the test can fail)
    plain = with_base_constraint(task, "post-check")
    assert not np.allclose(build_problem(plain, 16.0).rhs(t, y)[2 * m :], f[2 * m :], rtol=1e-3)


def test_jacobian_matches_finite_differences_with_the_slab_active() -> None:
    _, prob, t, y = puma_nodes(12, seed=9)
    law = control_law_on(prob, t, y)
    assert np.any(law.nu != 0)
    J = prob.jac(t, y)
    n = y.shape[0]
    for j in range(n):
        h = 1e-6 * np.maximum(1.0, np.abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        prob.forget()
        col = (prob.rhs(t, yp) - prob.rhs(t, ym)) / (2 * h)
        scale = np.abs(col).max() + 1.0
        np.testing.assert_allclose(J[:, j, :], col, rtol=0, atol=1e-5 * scale)


# ---------------------------------------------- the two rules without the base bound
def test_without_a_base_bound_the_two_rules_are_bit_identical() -> None:
    import dataclasses

    task = dataclasses.replace(load_task("puma-track"), base_actuators=None)
    a = solve_tpbvp(task, 10.0)
    b = solve_tpbvp(with_base_constraint(task, "post-check"), 10.0)
    assert a.success and b.success
    for key in ("t", "q", "v", "u", "costate"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_with_an_inactive_base_bound_the_two_rules_agree(monkeypatch) -> None:
    """A base drive far stronger than the motion needs: ν = 0 everywhere, the same solution.

    Both solved with the same Jacobian (the base slab has only plain differences), so
    that the same right-hand side gives the same Newton iterates.
    """
    import dataclasses

    monkeypatch.setattr(pmp, "JACOBIAN_METHOD", "differences")

    task = dataclasses.replace(
        load_task("puma-track"), base_actuators=DCMotorBounds(np.array([1e4]), np.array([6.15]))
    )
    a = solve_tpbvp(task, 10.0)
    b = solve_tpbvp(with_base_constraint(task, "post-check"), 10.0)
    assert a.success and b.success
    assert a.problem.base_constrained and not b.problem.base_constrained
    for key in ("t", "q", "v", "u", "costate", "base_force"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-12, atol=1e-12)
