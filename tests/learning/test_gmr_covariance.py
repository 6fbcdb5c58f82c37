"""GMR's covariance convention: the paper's eq. gmr-sigma or moment matching (pbdlib)."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from drake_duallqr.learning.gaussians import GMR_COVARIANCES, gmr
from drake_duallqr.learning.tpgmm import load_model


def random_spd(rng, d, scale=1.0):
    M = rng.normal(size=(d, d))
    return scale * (M @ M.T + d * np.eye(d))


@pytest.fixture
def mixture():
    rng = np.random.default_rng(3)
    K = 3
    means = np.column_stack([[10.0, 50.0, 90.0], rng.normal(scale=2.0, size=(K, 3))])
    covs = np.stack([random_spd(rng, 4) + np.diag([300.0, 0, 0, 0]) for _ in range(K)])
    return np.array([0.2, 0.5, 0.3]), means, covs


def test_default_is_the_papers_equation_and_the_means_do_not_change(mixture):
    t = np.linspace(0.0, 100.0, 37)
    mu, sigma = gmr(*mixture, t)
    mu_p, sigma_p = gmr(*mixture, t, covariance="paper")
    mu_m, sigma_m = gmr(*mixture, t, covariance="moment_matched")
    np.testing.assert_array_equal(mu_p, mu)
    np.testing.assert_array_equal(sigma_p, sigma)
    np.testing.assert_array_equal(mu_m, mu)
    # Only a positive semi-definite spread term is added.
    assert np.all(np.linalg.eigvalsh(sigma_m - sigma) > -1e-12)
    assert np.max(np.abs(sigma_m - sigma)) > 0.1


def test_one_component_has_no_spread():
    rng = np.random.default_rng(0)
    S, m = random_spd(rng, 4), rng.normal(size=4)
    t = np.array([-1.0, 0.3, 2.0])
    np.testing.assert_array_equal(
        gmr(np.ones(1), m[None], S[None], t, covariance="moment_matched")[1], gmr(np.ones(1), m[None], S[None], t)[1]
    )


def test_moment_matched_is_the_mixture_covariance(mixture):
    """Second moment minus squared mean of the conditional mixture, written directly."""
    priors, means, covs = mixture
    for t in (5.0, 30.0, 42.0, 71.0):
        w = np.array([priors[k] * multivariate_normal(means[k, 0], covs[k, 0, 0]).pdf(t) for k in range(3)])
        h = w / w.sum()
        m_k = [means[k, 1:] + covs[k, 1:, 0] / covs[k, 0, 0] * (t - means[k, 0]) for k in range(3)]
        S_k = [covs[k, 1:, 1:] - np.outer(covs[k, 1:, 0], covs[k, 0, 1:]) / covs[k, 0, 0] for k in range(3)]
        mean = sum(h[k] * m_k[k] for k in range(3))
        second = sum(h[k] * (S_k[k] + np.outer(m_k[k], m_k[k])) for k in range(3))
        _, sigma = gmr(priors, means, covs, t, covariance="moment_matched")
        np.testing.assert_allclose(sigma[0], second - np.outer(mean, mean), rtol=1e-10, atol=1e-10)


def test_moment_matched_agrees_with_a_monte_carlo_of_the_joint_mixture():
    """Samples of the joint GMM with t in a thin window around t0: their covariance is
    the moment-matched one, not the paper's (which lacks the spread of the means)."""
    rng = np.random.default_rng(7)
    priors = np.array([0.5, 0.5])
    means = np.array([[0.0, -1.0, 0.5], [0.0, 1.0, -0.5]])
    covs = np.array(
        [[[1.0, 0.3, 0.0], [0.3, 0.2, 0.05], [0.0, 0.05, 0.1]], [[1.0, -0.2, 0.1], [-0.2, 0.3, 0.0], [0.1, 0.0, 0.15]]]
    )
    n = 2_000_000
    comp = rng.choice(2, size=n, p=priors)
    X = np.empty((n, 3))
    for k in range(2):
        idx = comp == k
        X[idx] = rng.multivariate_normal(means[k], covs[k], size=int(idx.sum()))
    t0 = 0.4
    near = np.abs(X[:, 0] - t0) < 0.01
    assert near.sum() > 10_000
    mc = np.cov(X[near, 1:], rowvar=False)
    _, mm = gmr(priors, means, covs, t0, covariance="moment_matched")
    _, paper = gmr(priors, means, covs, t0)
    np.testing.assert_allclose(mm[0], mc, atol=0.02)
    assert np.max(np.abs(paper[0] - mc)) > 0.5


def test_on_the_shipped_model_precisions_differ_as_reported():
    """docs/protocol.md (gmr_covariance): precisions differ by ~1.05x median, up to ~8x early in the start frame."""
    model = load_model()
    ratios = []
    for j in range(model.n_frames):
        m, c = model.marginal(j)
        _, paper = gmr(model.priors, m, c, model.time_axis)
        _, mm = gmr(model.priors, m, c, model.time_axis, covariance="moment_matched")
        ratios.append(
            np.diagonal(np.linalg.inv(paper), axis1=1, axis2=2) / np.diagonal(np.linalg.inv(mm), axis1=1, axis2=2)
        )
    r = np.concatenate(ratios).ravel()
    assert np.all(r >= 1.0 - 1e-9)  # moment matching can only widen
    assert 1.0 < np.median(r) < 1.5 and r.max() > 2.0


def test_unknown_covariance_is_one_clear_error(mixture):
    with pytest.raises(ValueError, match="GMR covariance must be one of paper, moment_matched, got 'mm'"):
        gmr(*mixture, 1.0, covariance="mm")
    assert GMR_COVARIANCES == ("paper", "moment_matched")
