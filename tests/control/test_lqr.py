"""Tests for drake_duallqr.control.lqr: closed-form cases and independent cross-checks
(the DARE of scipy and Drake for a long horizon, a brute-force solve of the whole LQ
problem)."""

import numpy as np
import pytest
import scipy.linalg
from pydrake.systems.controllers import DiscreteTimeLinearQuadraticRegulator

from drake_duallqr.control import FiniteHorizonLqr, finite_horizon_lqr


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


# --- finite horizon: closed forms -------------------------------------------------


def test_scalar_finite_horizon_matches_hand_derivation():
    # D = 1, dt = 1/2, rho = 0 (r = 1), q = 2, mu = [0, 1, 3]. By hand:
    # S2 = 2, v2 = 6; Kp1 = dt S2 / (r + dt^2 S2) = 2/3, ff1 = dt v2 / 1.5 = 2;
    # S1 = S2 (1 - dt Kp1) + q = 10/3, v1 = (1 - dt Kp1) v2 + q mu1 = 6;
    # Kp0 = (5/3) / (11/6) = 10/11, ff0 = 3 / (11/6) = 18/11; row 2 = row 1 (hold);
    # S0 = S1 (1 - dt Kp0) + q = 42/11, v0 = (1 - dt Kp0) v1 + q mu0 = 36/11.
    sigma = np.full((3, 1, 1), 0.5)
    lqr = finite_horizon_lqr(np.array([[0.0], [1.0], [3.0]]), sigma, dt=0.5, rho=0.0)
    np.testing.assert_allclose(lqr.Kp[:, 0, 0], [10 / 11, 2 / 3, 2 / 3], rtol=1e-14)
    np.testing.assert_allclose(lqr.ff[:, 0], [18 / 11, 2.0, 2.0], rtol=1e-14)
    np.testing.assert_allclose(lqr.S[:, 0, 0], [42 / 11, 10 / 3, 2.0], rtol=1e-14)
    np.testing.assert_allclose(lqr.v[:, 0], [36 / 11, 6.0, 6.0], rtol=1e-14)
    np.testing.assert_allclose(lqr.Q[:, 0, 0], [2.0, 2.0, 2.0], rtol=1e-14)
    # u_0 = -Kp0 x + ff0 at x = 1.
    assert lqr.control(0, [1.0])[0] == pytest.approx(18 / 11 - 10 / 11, rel=1e-14)


def test_scalar_two_points_and_single_point():
    # N = 2: one optimal step, Kp0 = dt q / (r + dt^2 q), ff0 = Kp0 mu1.
    dt, rho, q = 0.25, np.log10(3.0), 4.0
    r = 3.0
    lqr = finite_horizon_lqr([[5.0], [-2.0]], np.full((2, 1, 1), 1 / q), dt, rho)
    k = dt * q / (r + dt * dt * q)
    np.testing.assert_allclose(lqr.Kp[:, 0, 0], [k, k], rtol=1e-14)
    np.testing.assert_allclose(lqr.ff[:, 0], [-2.0 * k, -2.0 * k], rtol=1e-14)
    # N = 1: only the hold gain exists.
    one = finite_horizon_lqr([[-2.0]], np.full((1, 1, 1), 1 / q), dt, rho)
    np.testing.assert_allclose(one.Kp[0, 0, 0], k, rtol=1e-14)
    np.testing.assert_allclose(one.ff[0, 0], -2.0 * k, rtol=1e-14)


def test_last_step_rule_holds_final_mean(random_spd):
    rng = np.random.default_rng(1)
    N, D = 12, 3
    mu = rng.standard_normal((N, D))
    sigma = np.stack([np.linalg.inv(random_spd(rng, D)) for _ in range(N)])
    lqr = finite_horizon_lqr(mu, sigma, dt=1 / 6, rho=-1.0)
    assert lqr.Kp.shape == (N, D, D) and lqr.ff.shape == (N, D)
    np.testing.assert_array_equal(lqr.Kp[N - 1], lqr.Kp[N - 2])
    np.testing.assert_array_equal(lqr.ff[N - 1], lqr.ff[N - 2])
    x = rng.standard_normal(D)
    for k in (N - 1, N, 10 * N):
        np.testing.assert_array_equal(lqr.control(k, x), lqr.control(N - 2, x))
    # Past the end the hold rule is u = Kp (mu_{N-1} - x): fixed point mu_{N-1}.
    np.testing.assert_allclose(lqr.control(N + 5, mu[-1]), 0.0, atol=1e-12)
    xs, _ = lqr.rollout(x, n_steps=N + 200)
    np.testing.assert_allclose(xs[-1], mu[-1], atol=1e-9)
    with pytest.raises(ValueError, match="k must be >= 0"):
        lqr.control(-1, x)


def test_controls_vectorised_equals_per_step(random_spd):
    rng = np.random.default_rng(2)
    N, D = 9, 6
    mu = rng.standard_normal((N, D))
    sigma = np.stack([np.linalg.inv(random_spd(rng, D)) for _ in range(N)])
    lqr = finite_horizon_lqr(mu, sigma, dt=1 / 6, rho=0.3)
    xs = rng.standard_normal((N + 3, D))
    u = lqr.controls(xs)
    expected = np.stack([lqr.control(k, xs[k]) for k in range(N + 3)])
    np.testing.assert_allclose(u, expected, rtol=1e-13, atol=1e-13)
    u4 = lqr.controls(xs[4:7], start=4)
    np.testing.assert_allclose(u4, expected[4:7], rtol=1e-13, atol=1e-13)


def test_wrap_angles_uses_representative_nearest_reference(random_spd):
    rng = np.random.default_rng(3)
    N = 5
    mu = np.zeros((N, 6))
    mu[:, 5] = np.pi - 0.01
    sigma = np.stack([np.linalg.inv(random_spd(rng, 6)) for _ in range(N)])
    lqr = finite_horizon_lqr(mu, sigma, dt=1 / 6, rho=0.0)
    x = np.zeros(6)
    x[5] = -np.pi + 0.01  # 0.02 rad from the reference the short way round
    x_near = x.copy()
    x_near[5] += 2 * np.pi
    np.testing.assert_allclose(lqr.control(1, x, wrap_angles=True), lqr.control(1, x_near), atol=1e-12)
    np.testing.assert_allclose(
        lqr.controls(x[None], start=1, wrap_angles=True)[0],
        lqr.control(1, x_near),
        atol=1e-12,
    )
    assert not np.allclose(lqr.control(1, x), lqr.control(1, x_near))


def test_arrays_are_read_only():
    lqr = finite_horizon_lqr(np.zeros((3, 2)), np.tile(np.eye(2), (3, 1, 1)), 0.1, 0.0)
    assert isinstance(lqr, FiniteHorizonLqr)
    with pytest.raises(ValueError):
        lqr.Kp[0, 0, 0] = 1.0
    np.testing.assert_array_equal(lqr.precision_diagonal, np.ones((3, 2)))


# --- finite vs infinite horizon ---------------------------------------------------


def test_long_horizon_first_gain_converges_to_dare(random_spd):
    rng = np.random.default_rng(4)
    D, N, dt, rho = 6, 400, 1 / 6, 0.0
    Q = random_spd(rng, D)
    sigma = np.tile(np.linalg.inv(Q), (N, 1, 1))
    lqr = finite_horizon_lqr(np.zeros((N, D)), sigma, dt, rho)
    A, B, R = np.eye(D), dt * np.eye(D), 10.0**rho * np.eye(D)
    Qs = lqr.Q[0]
    P_scipy = scipy.linalg.solve_discrete_are(A, B, Qs, R)
    K_scipy = np.linalg.solve(R + B.T @ P_scipy @ B, B.T @ P_scipy @ A)
    K_drake, P_drake = DiscreteTimeLinearQuadraticRegulator(A, B, Qs, R)
    assert rel(lqr.S[0], P_scipy) < 1e-10
    assert rel(lqr.Kp[0], K_scipy) < 1e-10
    assert rel(lqr.Kp[0], K_drake) < 1e-10
    assert rel(lqr.S[0], P_drake) < 1e-10
    # ...and the horizon end is visibly different (the test is not vacuous).
    assert rel(lqr.Kp[N - 2], K_scipy) > 1e-2


# --- tracking and optimality ------------------------------------------------------


def test_constant_reference_tight_precision_converges():
    D, N, dt = 6, 60, 1 / 6
    mu = np.tile([0.2, -0.1, 0.3, 0.05, -0.02, 1.4], (N, 1))
    sigma = np.tile(1e-3 * np.eye(D), (N, 1, 1))
    lqr = finite_horizon_lqr(mu, sigma, dt, rho=0.0)
    x0 = np.zeros(D)
    xs, us = lqr.rollout(x0)
    assert xs.shape == (N, D) and us.shape == (N - 1, D)
    err = np.linalg.norm(xs - mu, axis=1)
    assert err[-1] < 1e-6 * err[0]
    # Monotone approach (closed loop I - dt Kp is a symmetric contraction here) until
    # round-off.
    live = err > 1e-12
    assert np.all(np.diff(err)[live[1:]] < 0)


def brute_force_lq(x0, mu, Q, r, dt):
    """Solve the N-point LQ problem as one linear system in u_0..u_{N-2}.

    x_k = x0 + dt sum_{i<k} u_i, cost = sum_k (x_k - mu_k)'Q_k(x_k - mu_k) + r |u|^2.
    """
    N, D = mu.shape
    M = N - 1
    G = np.zeros((N * D, M * D))  # stacked x = x0 + G u
    for k in range(N):
        for i in range(k):
            G[k * D : (k + 1) * D, i * D : (i + 1) * D] = dt * np.eye(D)
    Qbig = scipy.linalg.block_diag(*Q)
    x0s = np.tile(x0, N)
    H = G.T @ Qbig @ G + r * np.eye(M * D)
    g = G.T @ Qbig @ (mu.ravel() - x0s)
    u = np.linalg.solve(H, g)
    e = x0s + G @ u - mu.ravel()
    return u.reshape(M, D), float(e @ Qbig @ e + r * u @ u)


def lq_cost(xs, us, mu, Q, r):
    e = xs - mu
    return float(np.einsum("ki,kij,kj->", e, Q, e) + r * np.sum(us * us))


@pytest.mark.parametrize("rho", [-2.0, 0.0, 1.5])
def test_finite_horizon_is_optimal_against_brute_force(rho, random_spd):
    rng = np.random.default_rng(7 + int(rho))
    N, D, dt = 8, 2, 1 / 6
    t = np.linspace(0, 1, N)
    mu = np.stack([np.sin(3 * t), t**2], axis=1) + 0.1 * rng.standard_normal((N, D))
    sigma = np.stack([np.linalg.inv(random_spd(rng, D, 0.2, 50.0)) for _ in range(N)])
    lqr = finite_horizon_lqr(mu, sigma, dt, rho)
    x0 = np.array([1.0, -0.5])
    r = 10.0**rho
    u_bf, J_bf = brute_force_lq(x0, mu, lqr.Q, r, dt)
    xs, us = lqr.rollout(x0)
    np.testing.assert_allclose(us, u_bf, rtol=1e-9, atol=1e-10)
    assert lq_cost(xs, us, mu, lqr.Q, r) == pytest.approx(J_bf, rel=1e-10)
    assert lqr.cost_to_go(0, x0) == pytest.approx(J_bf, rel=1e-9)
    # A perturbed control sequence costs more (the optimum is strict).
    us_p = us + 1e-2 * rng.standard_normal(us.shape)
    xs_p = np.concatenate([[x0], x0 + dt * np.cumsum(us_p, axis=0)])
    assert lq_cost(xs_p, us_p, mu, lqr.Q, r) > J_bf


def test_precisions_by_cholesky_match_inverse(random_spd):
    rng = np.random.default_rng(8)
    sigma = np.stack([np.linalg.inv(random_spd(rng, 6)) for _ in range(5)])
    lqr = finite_horizon_lqr(np.zeros((5, 6)), sigma, 0.1, 0.0)
    np.testing.assert_allclose(lqr.Q @ sigma, np.tile(np.eye(6), (5, 1, 1)), atol=1e-10)
    np.testing.assert_array_equal(lqr.Q, np.swapaxes(lqr.Q, 1, 2))


def test_non_spd_covariance_raises_helpful_error():
    sigma = np.tile(np.eye(3), (4, 1, 1))
    sigma[2] = np.diag([1.0, -0.25, 2.0])
    with pytest.raises(ValueError, match=r"sigma\[2\].*step 2 of 4.*-0\.25"):
        finite_horizon_lqr(np.zeros((4, 3)), sigma, 0.1, 0.0)
    asym = np.tile(np.eye(2), (3, 1, 1))
    asym[1, 0, 1] = 0.3
    with pytest.raises(ValueError, match="not symmetric"):
        finite_horizon_lqr(np.zeros((3, 2)), asym, 0.1, 0.0)
    with pytest.raises(ValueError, match=r"\(3, 2, 2\)"):
        finite_horizon_lqr(np.zeros((3, 2)), np.tile(np.eye(2), (4, 1, 1)), 0.1, 0.0)
