"""Tests for drake_duallqr.learning.product_gmr: closed forms, the reference against
explicit inverses, and InfLQR's fast path against the reference."""

import numpy as np
import pytest

from drake_duallqr.learning.gaussians import gmr, spd_inverse
from drake_duallqr.learning.product_gmr import ProductGmr, product_gmr, spd_inverse_lapack
from drake_duallqr.learning.tpgmm import load_model
from drake_duallqr.poses import task_parameters


def random_spd(rng, D, low=1e-3, high=1.0):
    V, _ = np.linalg.qr(rng.standard_normal((D, D)))
    M = (V * np.exp(rng.uniform(np.log(low), np.log(high), D))) @ V.T
    return 0.5 * (M + M.T)


def random_mixture(rng, J, K):
    """A random J-frame, K-component mixture over [t, pose]: priors, means, covariances."""
    priors = rng.dirichlet(np.ones(K))
    means = np.concatenate(
        [np.broadcast_to(np.linspace(10, 90, K)[:, None], (J, K, 1)), rng.normal(0, 0.3, (J, K, 6))], axis=2
    )
    covs = np.stack([[random_spd(rng, 7) for _ in range(K)] for _ in range(J)])
    covs[..., 0, 0] += 100.0  # time spread of a component, percent^2
    return priors, means, covs


def random_frames(rng, J):
    return np.concatenate([rng.normal(0, 0.5, (J, 3)), rng.uniform(-np.pi, np.pi, (J, 3))], axis=1)


def test_spd_inverse_lapack_is_identical_to_spd_inverse():
    rng = np.random.default_rng(0)
    M = np.stack([random_spd(rng, 7, 1e-4, 1e2) for _ in range(6)])
    np.testing.assert_array_equal(spd_inverse_lapack(M), spd_inverse(M))
    bad = M.copy()
    bad[3] = -np.eye(7)
    with pytest.raises(ValueError, match="matrix 3 is not positive definite"):
        spd_inverse_lapack(bad)


def test_one_frame_one_component_is_the_conditional_gaussian():
    # J = 1 at the world origin, K = 1: the product is the Gaussian itself and GMR its
    # conditional on time, mu = m_o + s_oi (t - m_t) / s_tt, Sigma = S_oo - s_oi s_oi' / s_tt.
    rng = np.random.default_rng(1)
    m = rng.normal(size=7)
    S = random_spd(rng, 7, 0.1, 2.0)
    t = 0.7
    mu_hand = m[1:] + S[1:, 0] * (t - m[0]) / S[0, 0]
    sigma_hand = S[1:, 1:] - np.outer(S[1:, 0], S[1:, 0]) / S[0, 0]
    fast = ProductGmr([1.0], m[None, None], S[None, None])
    for mu, sigma in (
        product_gmr([1.0], m[None, None], S[None, None], np.zeros((1, 6)), t),
        fast.regress(t, np.zeros((1, 6))),
    ):
        np.testing.assert_allclose(mu, mu_hand, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(sigma, sigma_hand, rtol=1e-12, atol=1e-14)


def test_two_equal_frames_halve_the_covariance():
    # The same Gaussians in two frames at the same pose: the product keeps the means and
    # halves the covariances, so GMR gives the same mean and half the covariance.
    rng = np.random.default_rng(2)
    priors, means, covs = random_mixture(rng, 1, 3)
    x = random_frames(rng, 1)
    _, sigma1 = product_gmr(priors, means, covs, x, 42.0)
    two = ProductGmr(priors, np.concatenate([means, means]), np.concatenate([covs, covs]))
    # Half the covariance also halves the time variance: evaluate GMR on those components.
    A, b = task_parameters(x)
    m = means[0] @ A[0].T + b[0]
    c = A[0] @ covs[0] @ A[0].T / 2.0
    mu_h, sigma_h = gmr(priors, m, c, 42.0)
    mu2, sigma2 = two.regress(42.0, np.concatenate([x, x]))
    np.testing.assert_allclose(mu2, mu_h[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sigma2, sigma_h[0], rtol=1e-10, atol=1e-14)
    assert not np.allclose(sigma2, sigma1)  # not vacuous: one frame alone differs


def test_reference_equals_explicit_inverses():
    rng = np.random.default_rng(3)
    priors, means, covs = random_mixture(rng, 2, 4)
    x = random_frames(rng, 2)
    A, b = task_parameters(x)
    lam = np.zeros((4, 7, 7))
    eta = np.zeros((4, 7))
    for j in range(2):
        for k in range(4):
            Pi = np.linalg.inv(A[j] @ covs[j, k] @ A[j].T)
            lam[k] += Pi
            eta[k] += Pi @ (A[j] @ means[j, k] + b[j])
    c = np.linalg.inv(lam)
    mu, sigma = gmr(priors, np.einsum("kab,kb->ka", c, eta), c, 55.0)
    mu_ref, sigma_ref = product_gmr(priors, means, covs, x, 55.0)
    np.testing.assert_allclose(mu_ref, mu[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sigma_ref, sigma[0], rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("J, K", [(2, 3), (3, 6), (1, 2)])
def test_fast_path_matches_the_reference(J, K):
    rng = np.random.default_rng(10 * J + K)
    for _ in range(10):
        priors, means, covs = random_mixture(rng, J, K)
        fast = ProductGmr(priors, means, covs)
        for t in (0.0, 37.5, 100.0, 250.0):  # 250: far outside, every density underflows
            x = random_frames(rng, J)
            mu_ref, sigma_ref = product_gmr(priors, means, covs, x, t)
            mu, sigma = fast.regress(t, list(x))
            np.testing.assert_allclose(mu, mu_ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(sigma, sigma_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(sigma_ref)))


@pytest.mark.parametrize(
    "transform, covariance", [("mirrored", "paper"), ("proper", "moment_matched"), ("mirrored", "moment_matched")]
)
def test_fast_path_matches_the_reference_under_the_authors_conventions(transform, covariance):
    rng = np.random.default_rng(17)
    for J, K in ((2, 5), (3, 2)):
        priors, means, covs = random_mixture(rng, J, K)
        fast = ProductGmr(priors, means, covs, transform, covariance)
        for t in (0.0, 37.5, 100.0):
            x = random_frames(rng, J)
            mu_ref, sigma_ref = product_gmr(priors, means, covs, x, t, transform, covariance)
            mu, sigma = fast.regress(t, list(x))
            np.testing.assert_allclose(mu, mu_ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(sigma, sigma_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(sigma_ref)))


def test_the_conventions_change_nothing_where_they_cannot():
    """Frames without rotation: mirrored is proper exactly. One component: the moment-
    matched covariance is the paper's (no spread of means)."""
    rng = np.random.default_rng(18)
    priors, means, covs = random_mixture(rng, 2, 4)
    x = random_frames(rng, 2)
    x[:, 3:] = 0.0
    for args in ((), ("mirrored",)):
        np.testing.assert_array_equal(
            ProductGmr(priors, means, covs, *args).regress(40.0, x)[1],
            ProductGmr(priors, means, covs).regress(40.0, x)[1],
        )
    one = random_mixture(rng, 2, 1)
    a, b = ProductGmr(*one, covariance="moment_matched").regress(40.0, x), ProductGmr(*one).regress(40.0, x)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[1], b[1], rtol=1e-14, atol=0)
    with pytest.raises(ValueError, match="GMR covariance must be one of paper, moment_matched, got 'mean'"):
        ProductGmr(priors, means, covs, covariance="mean")
    with pytest.raises(ValueError, match="frame transform must be one of proper, mirrored"):
        ProductGmr(priors, means, covs, transform="flipped")


def test_fast_path_on_the_shipped_model():
    model = load_model()
    fast = ProductGmr.from_model(model)
    marg = [model.marginal(j) for j in range(model.n_frames)]
    means, covs = np.stack([m for m, _ in marg]), np.stack([c for _, c in marg])
    rng = np.random.default_rng(4)
    for t in np.linspace(0.0, 100.0, 7):
        x = random_frames(rng, model.n_frames)
        mu_ref, sigma_ref = product_gmr(model.priors, means, covs, x, t)
        mu, sigma = fast.regress(t, x)
        np.testing.assert_allclose(mu, mu_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(sigma, sigma_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(sigma_ref)))


def test_rejects_mismatched_shapes():
    rng = np.random.default_rng(5)
    priors, means, covs = random_mixture(rng, 2, 3)
    with pytest.raises(ValueError, match=r"means \(J, K, 7\)"):
        ProductGmr(priors, means[..., :6], covs)
    with pytest.raises(ValueError, match=r"priors \(K,\)"):
        ProductGmr(priors[:2], means, covs)
