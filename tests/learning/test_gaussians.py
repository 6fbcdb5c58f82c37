import numpy as np
import pytest
from scipy.stats import multivariate_normal

from drake_duallqr.learning.gaussians import (
    check_spd,
    gmm_log_likelihood,
    gmr,
    lintrans,
    product_of_gaussians,
    spd_inverse,
)


def random_spd(rng, d, scale=1.0):
    M = rng.normal(size=(d, d))
    return scale * (M @ M.T + d * np.eye(d))


def test_gmr_of_one_gaussian_is_gaussian_conditioning():
    rng = np.random.default_rng(0)
    S = random_spd(rng, 4)
    m = rng.normal(size=4)
    t = np.array([-1.0, 0.3, 2.0])
    mu, sigma = gmr(np.ones(1), m[None], S[None], t)
    for i, ti in enumerate(t):
        expect_mu = m[1:] + S[1:, 0] / S[0, 0] * (ti - m[0])
        expect_S = S[1:, 1:] - np.outer(S[1:, 0], S[0, 1:]) / S[0, 0]
        np.testing.assert_allclose(mu[i], expect_mu, atol=1e-12)
        np.testing.assert_allclose(sigma[i], expect_S, atol=1e-12)


def test_gmr_activations_follow_the_papers_formula():
    rng = np.random.default_rng(1)
    K = 3
    means = np.column_stack([[10.0, 50.0, 90.0], rng.normal(size=(K, 2))])
    covs = np.stack([random_spd(rng, 3) + np.diag([30.0, 0, 0]) for _ in range(K)])
    priors = np.array([0.2, 0.5, 0.3])
    t = 42.0
    w = np.array([priors[k] * multivariate_normal(means[k, 0], covs[k, 0, 0]).pdf(t) for k in range(K)])
    h = w / w.sum()
    exp_mu = sum(h[k] * (means[k, 1:] + covs[k, 1:, 0] / covs[k, 0, 0] * (t - means[k, 0])) for k in range(K))
    exp_S = sum(h[k] * (covs[k, 1:, 1:] - np.outer(covs[k, 1:, 0], covs[k, 0, 1:]) / covs[k, 0, 0]) for k in range(K))
    mu, sigma = gmr(priors, means, covs, t)
    np.testing.assert_allclose(mu[0], exp_mu, atol=1e-12)
    np.testing.assert_allclose(sigma[0], exp_S, atol=1e-12)


def test_gmr_is_safe_far_outside_the_models_span():
    means = np.array([[10.0, 1.0], [90.0, 2.0]])
    covs = np.array([[[1.0, 0.0], [0.0, 0.1]], [[1.0, 0.0], [0.0, 0.2]]])
    mu, sigma = gmr(np.array([0.5, 0.5]), means, covs, np.array([-1e4, 1e4]))
    assert np.all(np.isfinite(mu)) and np.all(np.isfinite(sigma))
    np.testing.assert_allclose(mu[:, 0], [1.0, 2.0])  # the nearest component takes over


def test_product_of_gaussians_matches_the_direct_formula():
    rng = np.random.default_rng(2)
    covs = np.stack([random_spd(rng, 3) for _ in range(2)])
    means = rng.normal(size=(2, 3))
    mu, S = product_of_gaussians(means, covs)
    P = [np.linalg.inv(c) for c in covs]
    S_direct = np.linalg.inv(P[0] + P[1])
    np.testing.assert_allclose(S, S_direct, atol=1e-12)
    np.testing.assert_allclose(mu, S_direct @ (P[0] @ means[0] + P[1] @ means[1]), atol=1e-12)
    # 1-D closed form: precision-weighted mean.
    mu1, s1 = product_of_gaussians(np.array([[0.0], [2.0]]), np.array([[[1.0]], [[3.0]]]))
    np.testing.assert_allclose(mu1, [0.5])
    np.testing.assert_allclose(s1, [[0.75]])


def test_product_is_vectorised_over_components():
    rng = np.random.default_rng(3)
    covs = np.stack([[random_spd(rng, 2) for _ in range(4)] for _ in range(2)])  # (J, K, D, D)
    means = rng.normal(size=(2, 4, 2))
    mu, S = product_of_gaussians(means, covs)
    for k in range(4):
        m_k, S_k = product_of_gaussians(means[:, k], covs[:, k])
        np.testing.assert_allclose(mu[k], m_k)
        np.testing.assert_allclose(S[k], S_k)


def test_lintrans_round_trip():
    rng = np.random.default_rng(4)
    A = np.linalg.qr(rng.normal(size=(3, 3)))[0] @ np.diag([1.0, 2.0, 0.5])
    b = rng.normal(size=3)
    m = rng.normal(size=(5, 3))
    C = np.stack([random_spd(rng, 3) for _ in range(5)])
    m2, C2 = lintrans(m, C, A, b)
    Ai = np.linalg.inv(A)
    m3, C3 = lintrans(m2, C2, Ai, -Ai @ b)
    np.testing.assert_allclose(m3, m, atol=1e-12)
    np.testing.assert_allclose(C3, C, atol=1e-10)


def test_spd_inverse_and_check():
    rng = np.random.default_rng(5)
    S = np.stack([random_spd(rng, 5) for _ in range(3)])
    np.testing.assert_allclose(spd_inverse(S) @ S, np.broadcast_to(np.eye(5), S.shape), atol=1e-10)
    with pytest.raises(ValueError, match="not positive definite"):
        spd_inverse(np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="not positive definite"):
        check_spd(np.diag([1.0, 0.0]))
    with pytest.raises(ValueError, match="not symmetric"):
        check_spd(np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="NaN"):
        check_spd(np.array([[np.nan, 0.0], [0.0, 1.0]]))


def test_log_likelihood_matches_scipy():
    rng = np.random.default_rng(6)
    means = rng.normal(size=(2, 3))
    covs = np.stack([random_spd(rng, 3) for _ in range(2)])
    priors = np.array([0.3, 0.7])
    X = rng.normal(size=(50, 3))
    expect = np.log(sum(priors[k] * multivariate_normal(means[k], covs[k]).pdf(X) for k in range(2))).sum()
    np.testing.assert_allclose(gmm_log_likelihood(X, priors, means, covs), expect, rtol=1e-12)
