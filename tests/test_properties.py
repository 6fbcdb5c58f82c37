"""Property-based tests (hypothesis): SPD outputs, convex combination, frame invariance."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drake_duallqr.control import finite_horizon_lqr, precision_weighted_combination
from drake_duallqr.learning.gaussians import gmr, product_of_gaussians
from drake_duallqr.poses import compose_pose, relative_pose, to_frame

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def spd(seed, d, cond=1e4):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    w = np.exp(rng.uniform(0, np.log(cond), d)) * 1e-3
    return (Q * w) @ Q.T


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 4))
def test_product_of_gaussians_is_spd_and_tighter_than_each_factor(seed, J):
    rng = np.random.default_rng(seed)
    covs = np.stack([spd(seed + j, 6, cond=1e6) for j in range(J)])
    means = rng.normal(size=(J, 6))
    mu, S = product_of_gaussians(means, covs)
    np.testing.assert_allclose(S, S.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(S) > 0)
    for c in covs:  # the product is at least as precise as every factor
        assert np.all(np.linalg.eigvalsh(np.linalg.inv(S) - np.linalg.inv(c)) > -1e-6 * np.abs(np.linalg.inv(S)).max())


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 5), st.floats(-50, 150))
def test_gmr_covariance_is_spd_for_any_time(seed, K, t):
    rng = np.random.default_rng(seed)
    covs = np.stack([spd(seed + k, 4) + np.diag([rng.uniform(1, 50), 0, 0, 0]) for k in range(K)])
    means = np.column_stack([np.sort(rng.uniform(0, 100, K)), rng.normal(size=(K, 3))])
    priors = rng.dirichlet(np.ones(K))
    mu, sigma = gmr(priors, means, covs, t)
    assert np.all(np.isfinite(mu))
    np.testing.assert_allclose(sigma[0], sigma[0].T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(sigma[0]) > 0)


@settings(max_examples=100, deadline=None)
@given(arrays(float, (3, 6), elements=finite), arrays(float, (3, 6), elements=st.floats(1e-6, 1e6)))
def test_combiner_is_a_convex_combination(u, d):
    out = precision_weighted_combination(u, d)
    assert np.all(out >= u.min(axis=0) - 1e-9 * (1 + np.abs(u).max()))
    assert np.all(out <= u.max(axis=0) + 1e-9 * (1 + np.abs(u).max()))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31))
def test_frame_change_leaves_local_data_and_controls_unchanged(seed):
    """Demonstrations expressed in a rotated and shifted world give the same local
    trajectories, and a frame LQR then gives the same local command."""
    rng = np.random.default_rng(seed)
    x_W = np.column_stack([rng.normal(0, 0.3, (20, 3)), rng.uniform(-0.4, 0.4, (20, 3))])
    frame = x_W[-1]
    local = to_frame(x_W, frame)
    # A new world W' with X_W'W: re-express poses and the frame (exactly, then compare).
    X = np.r_[
        rng.normal(0, 1, 3), 0.0, 0.0, rng.uniform(-np.pi, np.pi)
    ]  # a yaw-only change keeps the angle offsets exact
    x_W2 = compose_pose(X, x_W)
    local2 = to_frame(x_W2, compose_pose(X, frame))
    np.testing.assert_allclose(local2, local, atol=1e-9)
    # The exact relative pose is invariant under any world change.
    X_any = np.r_[rng.normal(0, 1, 3), rng.uniform(-0.5, 0.5, 3)]
    np.testing.assert_allclose(
        relative_pose(compose_pose(X_any, frame), compose_pose(X_any, x_W)), relative_pose(frame, x_W), atol=1e-9
    )
    mu = local[::2]
    sigma = np.broadcast_to(np.eye(6) * 1e-3, (10, 6, 6))
    lqr = finite_horizon_lqr(mu, sigma, 1 / 6, 0.0)
    np.testing.assert_allclose(
        lqr.control(3, local2[5], wrap_angles=True), lqr.control(3, local[5], wrap_angles=True), atol=1e-6
    )
