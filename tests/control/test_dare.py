"""Tests for drake_duallqr.control.dare: the closed-form DARE against scipy's and Drake's,
a Riccati residual, and InfLQR's per-step fast path against the reference."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import DiscreteAlgebraicRiccatiEquation
from pydrake.systems.controllers import DiscreteTimeLinearQuadraticRegulator

from drake_duallqr.control import (
    PoseInfiniteHorizonLqr,
    dare_eigenvalues,
    dare_identity_dynamics,
    infinite_horizon_control,
)


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_dare_eigenvalues_closed_form():
    # q = 2, dt = 1/2, r = 1: dt^2 p^2 - q dt^2 p - q r = p^2/4 - p/2 - 2 = 0 -> p = 4;
    # k = dt p / (r + dt^2 p) = 2 / 2 = 1 (all exact in binary).
    p, k = dare_eigenvalues(2.0, 0.5, 1.0)
    assert (p, k) == (4.0, 1.0)
    q = np.array([1e-3, 1.0, 1e4])
    p, k = dare_eigenvalues(q, 1 / 6, 10.0)
    np.testing.assert_allclose((p / 6) ** 2 - q * p / 36 - 10.0 * q, 0.0, atol=1e-9 * np.max(p) ** 2)
    # The closed loop 1 - dt k = r / (r + dt^2 p) is in (0, 1).
    np.testing.assert_allclose(1 - k / 6, 10.0 / (10.0 + p / 36), rtol=1e-14)


@pytest.mark.parametrize("dt", [1 / 6, 1 / 120])
@pytest.mark.parametrize("rho", [-3.0, -1.5, 0.0, 1.5, 3.0])
def test_closed_form_dare_matches_scipy_and_drake(dt, rho, random_spd):
    rng = np.random.default_rng(int(1000 * dt) + int(10 * rho) + 50)
    D = 6
    # Precisions of realistic GMR covariances (std 1 cm .. 1 m).
    Q = random_spd(rng, D, low=1.0, high=1e4)
    P, K = dare_identity_dynamics(Q, dt, rho)
    A, B, R = np.eye(D), dt * np.eye(D), 10.0**rho * np.eye(D)
    P_scipy = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K_scipy = np.linalg.solve(R + B.T @ P_scipy @ B, B.T @ P_scipy @ A)
    P_drake = DiscreteAlgebraicRiccatiEquation(A, B, Q, R)
    K_drake, _ = DiscreteTimeLinearQuadraticRegulator(A, B, Q, R)
    assert rel(P, P_scipy) < 1e-8
    assert rel(K, K_scipy) < 1e-8
    assert rel(P, P_drake) < 1e-8
    assert rel(K, K_drake) < 1e-8


def test_dare_batch_matches_single(random_spd):
    rng = np.random.default_rng(5)
    Qs = np.stack([random_spd(rng, 6) for _ in range(4)])
    P, K = dare_identity_dynamics(Qs, 1 / 120, -1.2)
    assert P.shape == K.shape == (4, 6, 6)
    for i in range(4):
        P1, K1 = dare_identity_dynamics(Qs[i], 1 / 120, -1.2)
        np.testing.assert_allclose(P[i], P1, rtol=1e-13)
        np.testing.assert_allclose(K[i], K1, rtol=1e-13)


def test_dare_rejects_non_spd():
    Q = np.diag([1.0, 2.0, -0.5])
    with pytest.raises(ValueError, match="smallest eigenvalue -0.5"):
        dare_identity_dynamics(Q, 0.1, 0.0)
    batch = np.stack([np.eye(3), Q])
    with pytest.raises(ValueError, match=r"Q\[1\]"):
        dare_identity_dynamics(batch, 0.1, 0.0)
    with pytest.raises(ValueError, match="not symmetric"):
        dare_identity_dynamics(np.array([[1.0, 0.5], [0.0, 1.0]]), 0.1, 0.0)
    with pytest.raises(ValueError, match="dt"):
        dare_identity_dynamics(np.eye(2), 0.0, 0.0)


def test_infinite_horizon_control_matches_gain_and_wraps(random_spd):
    rng = np.random.default_rng(6)
    dt, rho = 1 / 6, 0.0
    sigma = np.linalg.inv(random_spd(rng, 6, 10.0, 1e3))
    mu, x = rng.standard_normal(6), rng.standard_normal(6)
    _, K = dare_identity_dynamics(np.linalg.inv(sigma), dt, rho)
    u = infinite_horizon_control(mu, sigma, x, dt, rho)
    np.testing.assert_allclose(u, K @ (mu - x), rtol=1e-10, atol=1e-12)
    # Batch over steps.
    ub = infinite_horizon_control(np.stack([mu, x]), np.stack([sigma, sigma]), np.stack([x, mu]), dt, rho)
    np.testing.assert_allclose(ub, np.stack([u, -u]), rtol=1e-10, atol=1e-12)
    # Yaw error across +-pi is 0.02 rad, not 2 pi - 0.02.
    mu_w, x_w = np.zeros(6), np.zeros(6)
    mu_w[5], x_w[5] = np.pi - 0.01, -np.pi + 0.01
    e = np.zeros(6)
    e[5] = -0.02
    u_w = infinite_horizon_control(mu_w, sigma, x_w, dt, rho, wrap_angles=True)
    np.testing.assert_allclose(u_w, K @ e, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="D = 6"):
        infinite_horizon_control(np.zeros(2), np.eye(2), np.zeros(2), dt, rho, wrap_angles=True)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    D=st.integers(1, 6),
    log_low=st.floats(-2.0, 2.0),
    log_span=st.floats(0.0, 4.0),
    rho=st.floats(-3.0, 3.0),
    dt=st.sampled_from([1 / 6, 1 / 30, 1 / 120, 0.5]),
)
def test_closed_form_dare_satisfies_riccati(random_spd, seed, D, log_low, log_span, rho, dt):
    rng = np.random.default_rng(seed)
    Q = random_spd(rng, D, 10.0**log_low, 10.0 ** (log_low + log_span))
    P, K = dare_identity_dynamics(Q, dt, rho)
    A, B, R = np.eye(D), dt * np.eye(D), 10.0**rho * np.eye(D)
    M = R + B.T @ P @ B
    residual = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(M, B.T @ P @ A) + Q
    assert np.linalg.norm(residual) < 1e-8 * np.linalg.norm(P)
    np.testing.assert_allclose(K, np.linalg.solve(M, B.T @ P @ A), rtol=1e-9, atol=1e-12 * np.linalg.norm(K))
    # Stabilising: the closed loop A - B K is a contraction.
    assert np.max(np.abs(np.linalg.eigvalsh(A - B @ K))) < 1.0


def _pose_case(rng, random_spd):
    sigma = np.linalg.inv(random_spd(rng, 6, 1.0, 1e4))
    sigma = 0.5 * (sigma + sigma.T)
    mu = np.r_[rng.normal(0, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)]
    x = np.r_[rng.normal(0, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)]
    return mu, sigma, x


@pytest.mark.parametrize("dt, rho", [(1 / 6, 0.0), (1 / 6, -3.0), (1 / 120, 1.5), (1 / 120, -1.2)])
def test_pose_fast_path_matches_the_reference(random_spd, dt, rho):
    rng = np.random.default_rng(int(1e3 * dt) + int(10 * rho) + 300)
    lqr = PoseInfiniteHorizonLqr(dt, rho)
    for _ in range(50):
        mu, sigma, x = _pose_case(rng, random_spd)
        ref = infinite_horizon_control(mu, sigma, x, dt, rho, wrap_angles=True)
        np.testing.assert_allclose(lqr.control(mu, sigma, x), ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


def test_pose_fast_path_closed_form_for_a_diagonal_covariance():
    # Q diagonal: each coordinate is a scalar DARE, u_i = k_i e_i with the yaw error
    # wrapped across +-pi (0.02 rad, not 2 pi - 0.02).
    dt, rho = 0.5, 0.0
    sigma = np.diag([0.5, 0.25, 1.0, 2.0, 0.125, 0.5])
    mu = np.array([1.0, -2.0, 0.5, 0.1, 0.0, np.pi - 0.01])
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.2, -np.pi + 0.01])
    q = 1.0 / np.diag(sigma)
    p = 0.5 * q + np.sqrt(0.25 * q * q + q / dt**2)
    k = dt * p / (1.0 + dt * dt * p)
    e = np.array([1.0, -2.0, 0.5, 0.1, -0.2, -0.02])
    u = PoseInfiniteHorizonLqr(dt, rho).control(mu, sigma, x)
    np.testing.assert_allclose(u, k * e, rtol=1e-12, atol=1e-14)
    assert k[0] == 1.0  # q = 2: the exact case above


def test_pose_fast_path_rejects_bad_input():
    lqr = PoseInfiniteHorizonLqr(0.1, 0.0)
    with pytest.raises(ValueError, match="positive definite; smallest eigenvalue -1"):
        lqr.control(np.zeros(6), np.diag([1.0, 1, 1, 1, 1, -1]), np.zeros(6))
    with pytest.raises(ValueError, match="positive definite"):
        lqr.control(np.zeros(6), np.full((6, 6), np.nan), np.zeros(6))
    with pytest.raises(ValueError, match="dt must be"):
        PoseInfiniteHorizonLqr(0.0, 0.0)
    with pytest.raises(ValueError, match="rho must be finite"):
        PoseInfiniteHorizonLqr(0.1, np.inf)
    with pytest.raises(ValueError, match="positive definite"):
        infinite_horizon_control(np.zeros(2), np.diag([1.0, 0.0]), np.zeros(2), 0.1, 0.0)
