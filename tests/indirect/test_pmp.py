"""Tests of :mod:`maxload.indirect.pmp`: the control law (Eq. 32), the state–costate ODE (Eq. 29–30)
and its Jacobian.

Conventions of :class:`maxload.indirect.pmp.PMPProblem`: the weights are divided by
``s = problem.scale = mean(diag R)`` and the costates are ``p = ψ / s``, so the
scaled Hamiltonian is

    H_s(x, u, p) = ½ qᵀ(W₁/s)q + ½ vᵀ(W₂/s)v + ½ uᵀ(R/s)u + p₁ᵀ v + p₂ᵀ a(x, u)

and the unconstrained control ``−(R/s)⁻¹ Zᵀ p₂ = −R⁻¹ Zᵀ ψ₂``.  References here
are computed independently: Z from the robot's mass matrix, the clip by hand,
∂H/∂x and ∂(rhs)/∂y by central finite differences.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from maxload.errors import InvalidValueError
from maxload.indirect.pmp import PMPProblem, build_problem, smooth_clip, smooth_clip_weights
from maxload.task import load_task

TASKS = ("wheeled-2link", "puma-track", "single-link")
N_STATES = 8  # random states per (task, option) check
REL_TOL_H = 1e-6  # costate rate vs FD of the Hamiltonian
REL_TOL_JAC = 1e-5  # jac vs FD of rhs
SAT_MARGIN = 0.4  # saturated controls overshoot their bound by this fraction of K₁
FREE_RANGE = (0.2, 0.8)  # free controls sit in this fraction of [U⁻, U⁺]


def rel_err(a, b, floor: float = 0.0) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), floor))


@pytest.fixture(scope="module")
def problems() -> dict[str, PMPProblem]:
    # Eq. 32's box clip: puma-track's base drive checked after solving (the paper's rule;
    # the base bound inside the PMP is tested in test_base_constraint.py)
    return {
        name: build_problem(load_task(name), payload=3.0, base_constraint="post-check")
        for name in TASKS
    }


# ------------------------------------------------------------ independent pieces
def arm_inertia_inverse(prob: PMPProblem, t: float, q: np.ndarray) -> np.ndarray:
    """Z = M_nr,nr⁻¹ from the robot's mass matrix at the full configuration."""
    robot = prob.dynamics.robot
    qfull = np.empty(robot.nq)
    qfull[robot.base_q] = prob.dynamics.base_motion(t)[0]
    qfull[robot.arm_q] = q
    return np.linalg.inv(robot.mass_matrix(qfull)[np.ix_(robot.arm_v, robot.arm_v)])


def bounds_by_hand(prob: PMPProblem, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    k1, k2 = prob.bounds.k1, prob.bounds.k2
    return -k1 - k2 * v, k1 - k2 * v  # Eq. 24 / 51


def control_by_hand(prob: PMPProblem, t: float, q, v, p2) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 32 with ψ₂ = s p₂: (u*, u_free)."""
    Z = arm_inertia_inverse(prob, t, q)
    psi2 = prob.scale * np.asarray(p2)
    u_free = -np.linalg.solve(prob.R, Z.T @ psi2)
    lo, up = bounds_by_hand(prob, v)
    return np.clip(u_free, lo, up), u_free


def hamiltonian(prob: PMPProblem, t: float, y: np.ndarray, u: np.ndarray | None = None) -> float:
    """H_s(x, u, p); u = u*(x, p) of Eq. 32 when not given."""
    m = prob.m
    q, v, p1, p2 = y[:m], y[m : 2 * m], y[2 * m : 3 * m], y[3 * m :]
    if u is None:
        u = control_by_hand(prob, t, q, v, p2)[0]
    s = prob.scale
    a = prob.dynamics.f(t, y[: 2 * m], u)[m:]
    return float(
        0.5 * q @ (prob.W1 / s) @ q
        + 0.5 * v @ (prob.W2 / s) @ v
        + 0.5 * u @ (prob.R / s) @ u
        + p1 @ v
        + p2 @ a
    )


def make_state(
    prob: PMPProblem, rng: np.random.Generator, pattern: str, near: float | None = None
) -> tuple[float, np.ndarray]:
    """A time and y = [q, v, p₁, p₂] whose unconstrained torques follow ``pattern``.

    ``pattern[i]`` is ``"+"`` (above U⁺), ``"-"`` (below U⁻) or ``"0"`` (inside).  With
    ``near`` the saturated ones overshoot by ``near`` [N·m] instead of SAT_MARGIN·K₁.
    """
    m = prob.m
    t = float(rng.uniform(0.1, 0.9) * prob.final_time)
    q = rng.uniform(-math.pi, math.pi, m)
    if m >= 2:
        q[1] = math.copysign(rng.uniform(0.4, 2.6), rng.uniform(-1, 1))  # a bent elbow
    v = rng.uniform(-1.0, 1.0, m)
    lo, up = bounds_by_hand(prob, v)
    k1 = prob.bounds.k1
    target = np.empty(m)
    for i, c in enumerate(pattern):
        over = SAT_MARGIN * k1[i] if near is None else near
        if c == "+":
            target[i] = up[i] + over
        elif c == "-":
            target[i] = lo[i] - over
        else:
            target[i] = lo[i] + rng.uniform(*FREE_RANGE) * (up[i] - lo[i])
    Z = arm_inertia_inverse(prob, t, q)
    psi2 = -np.linalg.solve(Z.T, prob.R @ target)  # so that −R⁻¹ Zᵀ ψ₂ = target
    p2 = psi2 / prob.scale
    p1 = rng.uniform(-1.0, 1.0, m) * np.abs(p2).max()
    return t, np.concatenate([q, v, p1, p2])


def patterns(m: int) -> list[str]:
    if m == 1:
        return ["+", "-", "0"]
    if m == 2:
        return ["+0", "0-", "00", "+-"]
    return ["+0-", "0+0", "000", "-0+"]


# ------------------------------------------------------------- control law
def test_scale_is_mean_diagonal_of_r(problems) -> None:
    for prob in problems.values():
        assert prob.scale == pytest.approx(float(np.mean(np.diag(prob.R))), rel=1e-15)
    assert problems["wheeled-2link"].scale == pytest.approx(1e-5)


@pytest.mark.parametrize("name", TASKS)
def test_control_law_is_clipped_unconstrained_control(problems, name: str) -> None:
    prob = problems[name]
    m = prob.m
    rng = np.random.default_rng(32)
    n_sat = 0
    for pattern in patterns(m) * 2:
        t, y = make_state(prob, rng, pattern)
        q, v, p2 = y[:m], y[m : 2 * m], y[3 * m :]
        u_ref, free_ref = control_by_hand(prob, t, q, v, p2)
        Z = arm_inertia_inverse(prob, t, q)
        law = prob.control(Z[None], p2[:, None], v[:, None])
        np.testing.assert_allclose(law.u_free[:, 0], free_ref, rtol=1e-10)
        np.testing.assert_allclose(law.u[:, 0], u_ref, rtol=1e-10, atol=1e-12)
        lo, up = bounds_by_hand(prob, v)
        np.testing.assert_allclose(law.upper[:, 0], up, rtol=1e-15)
        np.testing.assert_allclose(law.lower[:, 0], lo, rtol=1e-15)
        expect_sat = np.array([c != "0" for c in pattern])
        np.testing.assert_array_equal(law.saturated[:, 0], expect_sat)
        n_sat += int(expect_sat.sum())
    assert n_sat > 0


def test_control_law_unbounded(problems) -> None:
    prob = problems["puma-track"].with_options(bounds=None)
    rng = np.random.default_rng(3)
    t, y = make_state(problems["puma-track"], rng, "+-0")
    m = prob.m
    Z = arm_inertia_inverse(prob, t, y[:m])
    law = prob.control(Z[None], y[3 * m :, None], y[m : 2 * m, None])
    free = -np.linalg.solve(prob.R, Z.T @ (prob.scale * y[3 * m :]))
    np.testing.assert_allclose(law.u[:, 0], free, rtol=1e-10)
    assert not law.saturated.any()


@pytest.mark.parametrize("name", TASKS)
def test_rhs_state_rows_are_reduced_dynamics(problems, name: str) -> None:
    prob = problems[name]
    m = prob.m
    rng = np.random.default_rng(29)
    states = [make_state(prob, rng, p) for p in patterns(m) * 2]
    t = np.array([s[0] for s in states])
    Y = np.stack([s[1] for s in states], axis=1)
    rhs = prob.rhs(t, Y)
    assert rhs.shape == (4 * m, len(states))
    for k, (tk, y) in enumerate(states):
        u = control_by_hand(prob, tk, y[:m], y[m : 2 * m], y[3 * m :])[0]
        f = prob.dynamics.f(tk, y[: 2 * m], u)
        np.testing.assert_array_equal(rhs[:m, k], y[m : 2 * m])
        np.testing.assert_allclose(rhs[m : 2 * m, k], f[m:], rtol=1e-9, atol=1e-9)


# --------------------------------------------------- costate rates vs ∂H/∂x
def fd_hamiltonian_gradient(prob, t, y, fixed_u: bool) -> np.ndarray:
    m = prob.m
    u = control_by_hand(prob, t, y[:m], y[m : 2 * m], y[3 * m :])[0] if fixed_u else None
    grad = np.empty(2 * m)
    for j in range(2 * m):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        grad[j] = (hamiltonian(prob, t, yp, u) - hamiltonian(prob, t, ym, u)) / (2 * h)
    return grad


@pytest.mark.parametrize("name", TASKS)
def test_costate_rates_are_total_derivative_of_minimised_hamiltonian(problems, name) -> None:
    prob = problems[name]
    assert prob.bound_sensitivity
    m = prob.m
    rng = np.random.default_rng(30)
    worst = 0.0
    for pattern in patterns(m) * 2:
        t, y = make_state(prob, rng, pattern)
        rhs = prob.rhs(np.array([t]), y[:, None])[:, 0]
        grad = fd_hamiltonian_gradient(prob, t, y, fixed_u=False)
        err = rel_err(rhs[2 * m :], -grad)
        worst = max(worst, err)
        assert err <= REL_TOL_H, (pattern, rhs[2 * m :], -grad)
    print(f"{name}: worst relative error of psi_dot vs -dH*/dx: {worst:.2e}")


@pytest.mark.parametrize("name", TASKS)
def test_paper_costate_rates_are_partial_derivative_at_fixed_u(problems, name) -> None:
    prob = problems[name].with_options(bound_sensitivity=False)
    m = prob.m
    rng = np.random.default_rng(31)
    for pattern in patterns(m) * 2:
        t, y = make_state(prob, rng, pattern)
        rhs = prob.rhs(np.array([t]), y[:, None])[:, 0]
        grad = fd_hamiltonian_gradient(prob, t, y, fixed_u=True)
        assert rel_err(rhs[2 * m :], -grad) <= REL_TOL_H, pattern


def test_non_diagonal_r_with_bounds_is_refused(problems) -> None:
    """With a non-diagonal R the componentwise clip of Eq. 32 is not the minimiser of H over
    the box of bounds, so the costate equation documented in pmp.py would not hold: refused."""
    with pytest.raises(InvalidValueError, match="R"):
        problems["wheeled-2link"].with_options(R=[[1e-5, 4e-6], [4e-6, 1e-5]])
    # without bounds the unconstrained law −R⁻¹Zᵀψ₂ is exact for any SPD R
    free = problems["wheeled-2link"].with_options(bounds=None, R=[[1e-5, 4e-6], [4e-6, 1e-5]])
    assert free.bounds is None


def test_bound_sensitivity_term_is_active_only_on_sloped_saturated_bounds(problems) -> None:
    """The two costate equations differ by K₂ ∂H/∂u on saturated joints, and nowhere else."""
    prob = problems["wheeled-2link"]
    paper = prob.with_options(bound_sensitivity=False)
    m = prob.m
    rng = np.random.default_rng(33)
    for pattern in ("+0", "0-", "00"):
        t, y = make_state(prob, rng, pattern)
        a = prob.rhs(np.array([t]), y[:, None])[:, 0]
        b = paper.rhs(np.array([t]), y[:, None])[:, 0]
        np.testing.assert_array_equal(a[: 3 * m], b[: 3 * m])
        diff = a[3 * m :] - b[3 * m :]
        u, u_free = control_by_hand(prob, t, y[:m], y[m : 2 * m], y[3 * m :])
        # ∂H_s/∂u = (R/s)(u − u_free) for diagonal R
        dH_du = (prob.R / prob.scale) @ (u - u_free)
        np.testing.assert_allclose(diff, prob.bounds.k2 * dH_du, rtol=1e-8, atol=1e-8)
        sat = np.array([c != "0" for c in pattern])
        assert np.all(np.abs(diff[sat]) > 1e-3)
        np.testing.assert_allclose(diff[~sat], 0.0, atol=1e-9)
    # constant bounds (single-link): no difference even when saturated
    single = problems["single-link"]
    t, y = make_state(single, rng, "+")
    np.testing.assert_array_equal(
        single.rhs(np.array([t]), y[:, None]),
        single.with_options(bound_sensitivity=False).rhs(np.array([t]), y[:, None]),
    )


def test_only_weight_ratios_matter(problems) -> None:
    prob = problems["wheeled-2link"]
    c = 1e3
    scaled = prob.with_options(W1=prob.W1 * c, W2=prob.W2 * c, R=prob.R * c)
    assert scaled.scale == pytest.approx(prob.scale * c)
    rng = np.random.default_rng(34)
    t, y = make_state(prob, rng, "+0")
    np.testing.assert_allclose(
        scaled.rhs(np.array([t]), y[:, None]), prob.rhs(np.array([t]), y[:, None]), rtol=1e-12
    )


# -------------------------------------------------------------- Jacobian vs FD
def fd_rhs_jacobian(prob: PMPProblem, t: float, y: np.ndarray) -> np.ndarray:
    n = y.size
    J = np.empty((n, n))
    tt = np.array([t])
    for j in range(n):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        J[:, j] = (prob.rhs(tt, yp[:, None])[:, 0] - prob.rhs(tt, ym[:, None])[:, 0]) / (2 * h)
    return J


def blocks(m: int) -> dict[str, tuple[slice, slice]]:
    s, c = slice(0, 2 * m), slice(2 * m, 4 * m)
    p1, p2 = slice(2 * m, 3 * m), slice(3 * m, 4 * m)
    return {
        "all rows, state columns": (slice(0, 4 * m), s),
        "state rows, costate columns": (s, c),
        "psi1 rows, p1 columns": (p1, p1),
        "psi1 rows, p2 columns": (p1, p2),
        "psi2 rows, costate columns": (p2, c),
    }


def jac_block_errors(prob: PMPProblem, t: float, y: np.ndarray) -> dict[str, float]:
    m = prob.m
    Ja = prob.jac(np.array([t]), y[:, None])
    assert Ja.shape == (4 * m, 4 * m, 1)
    Ja = Ja[:, :, 0]
    Jf = fd_rhs_jacobian(prob, t, y)
    floor = 1e-9 * np.linalg.norm(Jf)
    return {k: rel_err(Ja[r, c], Jf[r, c], floor) for k, (r, c) in blocks(m).items()}


OPTIONS = {
    "exact clip": {},
    "exact clip, paper costates": {"bound_sensitivity": False},
    "smooth clip": {"sharpness": 50.0},
}


@pytest.mark.parametrize("option", list(OPTIONS))
@pytest.mark.parametrize("name", TASKS)
def test_jac_matches_finite_differences(problems, name: str, option: str) -> None:
    """Every block of jac, for random y with saturated and free torques."""
    prob = problems[name].with_options(**OPTIONS[option])
    rng = np.random.default_rng(35)
    worst: dict[str, float] = {}
    for pattern in patterns(prob.m):
        t, y = make_state(prob, rng, pattern)
        for k, err in jac_block_errors(prob, t, y).items():
            worst[k] = max(worst.get(k, 0.0), err)
    print(name, option, {k: f"{v:.1e}" for k, v in worst.items()})
    for k, err in worst.items():
        assert err <= REL_TOL_JAC, (k, err)


def test_jac_vectorised_over_nodes(problems) -> None:
    prob = problems["puma-track"]
    rng = np.random.default_rng(45)
    states = [make_state(prob, rng, p) for p in patterns(prob.m)]
    t = np.array([s[0] for s in states])
    Y = np.stack([s[1] for s in states], axis=1)
    J = prob.jac(t, Y)
    assert J.shape == (12, 12, len(states))
    for k, (tk, y) in enumerate(states):
        np.testing.assert_allclose(J[:, :, k], prob.jac(np.array([tk]), y[:, None])[:, :, 0])


def case1_nodes(seed: int) -> tuple[PMPProblem, np.ndarray, np.ndarray]:
    """A fresh Case 1 problem at 3 kg and random nodes (t, Y) over the saturation patterns."""
    rng = np.random.default_rng(seed)
    prob = build_problem(load_task("wheeled-2link"), payload=3.0)
    states = [make_state(prob, rng, p) for p in patterns(prob.m)]
    return prob, np.array([s[0] for s in states]), np.stack([s[1] for s in states], axis=1)


def test_jac_reuses_the_last_rhs_only_at_the_same_point() -> None:
    """jac after rhs at the same (t, y) recalls that evaluation; the numbers are unchanged."""
    prob, t, Y = case1_nodes(46)
    fresh = build_problem(load_task("wheeled-2link"), payload=3.0).jac(t, Y)  # nothing to recall
    f = prob.rhs(t, Y)
    before = dict(prob.counters)
    np.testing.assert_array_equal(prob.jac(t, Y), fresh)
    np.testing.assert_array_equal(prob.rhs(t, Y), f)
    # a different point (a changed entry of y) is evaluated, not recalled
    Y2 = Y.copy()
    Y2[1, 0] += 1e-3
    J2 = prob.jac(t, Y2)
    assert not np.array_equal(J2[:, :, 0], fresh[:, :, 0])
    np.testing.assert_array_equal(J2[:, :, 1:], fresh[:, :, 1:])
    assert prob.counters["jac"] == before["jac"] + 2


def test_rhs_at_a_recent_point_is_recalled_not_evaluated() -> None:
    """solve_bvp evaluates its initial guess twice; the second call is answered from memory."""
    prob, t, Y = case1_nodes(47)
    f = prob.rhs(t, Y)
    n = prob.counters["rhs"]
    again = prob.rhs(t, Y.copy())
    np.testing.assert_array_equal(again, f)
    assert prob.counters["rhs"] == n  # recalled
    again[0, 0] += 1.0  # the caller owns what it gets: the memory is not changed through it
    np.testing.assert_array_equal(prob.rhs(t, Y), f)
    Y2 = Y.copy()
    Y2[4, 1] += 1e-6
    assert not np.array_equal(prob.rhs(t, Y2), f)
    assert prob.counters["rhs"] == n + 1  # a changed point is evaluated


def psi1_p2_acceleration_term(prob: PMPProblem, t: float, y: np.ndarray) -> np.ndarray:
    """The part of ∂ψ̇₁/∂p₂ that comes from ∂a/∂q depending on u, hence on p₂.

    ∂(∂a_k/∂q_i)/∂u_l = ∂Z_kl/∂q_i, so the term is −Σ_kl p₂_k (∂Z_kl/∂q_i)(∂u_l/∂p₂_j),
    from Z(q) of the robot's mass matrix by central differences (exact clip).
    """
    m = prob.m
    q, v, p2 = y[:m], y[m : 2 * m], y[3 * m :]
    Z = arm_inertia_inverse(prob, t, q)
    u, u_free = control_by_hand(prob, t, q, v, p2)
    free = (u == u_free).astype(float)
    du_dp2 = free[:, None] * (-np.linalg.solve(prob.R / prob.scale, Z.T))
    term = np.zeros((m, m))
    for i in range(m):
        e = np.zeros(m)
        e[i] = 1e-6
        dZ = (arm_inertia_inverse(prob, t, q + e) - arm_inertia_inverse(prob, t, q - e)) / 2e-6
        term[i] = -(p2 @ dZ) @ du_dp2
    return term


@pytest.mark.parametrize("name", ["wheeled-2link", "puma-track"])
def test_jac_psi1_p2_block_includes_the_acceleration_dependence(problems, name: str) -> None:
    """∂ψ̇₁/∂p₂ is not just −(∂a/∂q)ᵀ: ∂a/∂q is taken at a = Z(u − τ₀), and u depends on p₂.

    jac = −(∂a/∂q)ᵀ + the term of :func:`psi1_p2_acceleration_term`, which is large
    wherever a torque is free and M_nr,nr depends on q (an earlier analytic jac left it out).
    """
    prob = problems[name]
    m = prob.m
    rng = np.random.default_rng(38)
    for pattern in patterns(m):
        t, y = make_state(prob, rng, pattern)
        Ja = prob.jac(np.array([t]), y[:, None])[2 * m : 3 * m, 3 * m :, 0]
        u = control_by_hand(prob, t, y[:m], y[m : 2 * m], y[3 * m :])[0]
        ev = prob.dynamics.evaluate(np.array([t]), y[:m, None], y[m : 2 * m, None], u[:, None])
        naive = -ev.da_dq[0].T
        extra = psi1_p2_acceleration_term(prob, t, y)
        assert rel_err(Ja, naive + extra) <= REL_TOL_JAC
        if "0" in pattern:
            assert np.linalg.norm(extra) > 0.1 * np.linalg.norm(naive)
            assert rel_err(Ja, naive) > 1e-2


#: Loosened tolerance of the ψ̇₂ rows / costate columns of jac with the smooth clip within
#: ~1/sharpness of a bound: jac's forward difference (step 1e-7·|p₂| ≈ 5e-6) meets the
#: softplus curvature (≈ k²/4 over a width 1/k in torque), a truncation error of ~1e-4.
REL_TOL_JAC_SMOOTH_BOUND = 2e-3


def test_jac_smooth_clip_near_the_bound(problems) -> None:
    """Within ~1/sharpness of a sloped bound the bound weights depend on p₂ strongly.

    Every block is within REL_TOL_JAC except the ψ̇₂ rows' costate columns, which carry the
    smooth clip's curvature and are checked to REL_TOL_JAC_SMOOTH_BOUND.
    """
    prob = problems["wheeled-2link"].with_options(sharpness=50.0)
    rng = np.random.default_rng(39)
    worst = 0.0
    for near in (0.0, 0.01, -0.01, 0.03):
        t, y = make_state(prob, rng, "+0", near=near)
        for key, err in jac_block_errors(prob, t, y).items():
            if key == "psi2 rows, costate columns":
                worst = max(worst, err)
                assert err <= REL_TOL_JAC_SMOOTH_BOUND, (near, key, err)
            else:
                assert err <= REL_TOL_JAC, (near, key, err)
    print(f"smooth clip near the bound: psi2/costate block of jac vs FD {worst:.1e}")


# ------------------------------------------------------------------- smooth clip
def test_smooth_clip_tends_to_clip() -> None:
    rng = np.random.default_rng(40)
    x = rng.uniform(-30.0, 30.0, 2000)
    lo, up = np.full_like(x, -10.0), np.full_like(x, 5.0)
    exact = np.clip(x, lo, up)
    errors = []
    for k in (1.0, 10.0, 100.0, 1e3, 1e4):
        err = np.abs(smooth_clip(x, lo, up, k) - exact)
        assert err.max() <= math.log(2.0) / k + 1e-12  # the softplus gap is at most ln 2 / k
        errors.append(err.max())
        far = (np.abs(x - lo) > 1.0) & (np.abs(x - up) > 1.0)
        assert err[far].max() <= 2 * math.exp(-k) / k + 1e-13
    assert all(a > b for a, b in itertools.pairwise(errors))
    assert errors[-1] < 1e-4


def test_smooth_clip_weights_are_its_derivatives() -> None:
    rng = np.random.default_rng(41)
    x = rng.uniform(-12.0, 7.0, 50)
    lo, up, k, h = np.full(50, -10.0), np.full(50, 5.0), 3.0, 1e-6
    w_lo, w_up = smooth_clip_weights(x, lo, up, k)
    d_lo = (smooth_clip(x, lo + h, up, k) - smooth_clip(x, lo - h, up, k)) / (2 * h)
    d_up = (smooth_clip(x, lo, up + h, k) - smooth_clip(x, lo, up - h, k)) / (2 * h)
    d_x = (smooth_clip(x + h, lo, up, k) - smooth_clip(x - h, lo, up, k)) / (2 * h)
    np.testing.assert_allclose(w_lo, d_lo, atol=1e-8)
    np.testing.assert_allclose(w_up, d_up, atol=1e-8)
    np.testing.assert_allclose(1.0 - w_lo - w_up, d_x, atol=1e-8)


def test_sharp_smooth_clip_rhs_tends_to_exact_rhs(problems) -> None:
    prob = problems["wheeled-2link"]
    rng = np.random.default_rng(42)
    t, y = make_state(prob, rng, "+0", near=0.05)  # 0.05 N·m beyond U⁺ on joint 1
    exact = prob.rhs(np.array([t]), y[:, None])
    errs = [
        rel_err(prob.with_options(sharpness=k).rhs(np.array([t]), y[:, None]), exact)
        for k in (1.0, 10.0, 100.0, 1e4)
    ]
    assert errs[0] > errs[1] > errs[2] > errs[3]
    assert errs[3] < 1e-8


# --------------------------------------------------------------- boundary values
def test_boundary_conditions_and_their_jacobians(problems) -> None:
    prob = problems["puma-track"]
    m = prob.m
    rng = np.random.default_rng(43)
    ya = np.concatenate([prob.x0, rng.normal(size=2 * m)])
    yb = np.concatenate([prob.xf, rng.normal(size=2 * m)])
    np.testing.assert_array_equal(prob.bc(ya, yb), 0.0)
    da, db = prob.bc_jac(ya, yb)
    dya, dyb = rng.normal(size=4 * m), rng.normal(size=4 * m)
    np.testing.assert_allclose(
        prob.bc(ya + dya, yb + dyb) - prob.bc(ya, yb), da @ dya + db @ dyb, atol=1e-12
    )
    assert np.abs(prob.bc(ya + dya, yb)[: 2 * m]).max() > 0


# ------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"W1": [[0.0, 1.0], [0.0, 0.0]]}, "W1"),  # not symmetric
        ({"W2": [[1.0, 2.0], [0.5, 1.0]]}, "W2"),
        ({"R": [-1e-5, 1e-5]}, "R"),  # negative
        ({"R": [0.0, 1e-5]}, "R"),  # not positive definite
        ({"R": [[1.0, 2.0], [2.0, 1.0]]}, "R"),  # symmetric, indefinite
        ({"W2": [-0.01, 0.01]}, "W2"),  # not semidefinite
        ({"W1": [1.0, 1.0, 1.0]}, "W1"),  # wrong length
        ({"R": np.eye(3)}, "R"),  # wrong shape
        ({"R": [math.nan, 1.0]}, "R"),
        ({"W2": np.ones((2, 2, 2))}, "W2"),
        ({"x0": np.zeros(3)}, "x0"),
        ({"xf": [0.0, 0.0, math.inf, 0.0]}, "xf"),
        ({"final_time": 0.0}, "final_time"),
        ({"final_time": -1.0}, "final_time"),
    ],
)
def test_bad_problem_input(problems, changes: dict, field: str) -> None:
    with pytest.raises(InvalidValueError) as info:
        problems["wheeled-2link"].with_options(**changes)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}:")


def test_bounds_for_the_wrong_number_of_joints(problems) -> None:
    three = problems["puma-track"].bounds
    with pytest.raises(InvalidValueError) as info:
        problems["wheeled-2link"].with_options(bounds=three)
    assert info.value.field == "actuators"


def test_scalar_and_matrix_weights_are_accepted(problems) -> None:
    prob = problems["wheeled-2link"].with_options(W1=0.5, R=[[2e-5, 0.0], [0.0, 1e-5]])
    np.testing.assert_array_equal(prob.W1, 0.5 * np.eye(2))
    assert prob.scale == pytest.approx(1.5e-5)
    # a full (non-diagonal) R matrix is accepted when the torques are unbounded
    free = problems["wheeled-2link"].with_options(bounds=None, R=[[2e-5, 1e-6], [1e-6, 1e-5]])
    assert free.R[0, 1] == pytest.approx(1e-6)
