"""Numerical edge cases not covered by tests/test_properties.py and tests/learning/ (N-rows).

Already there: products of factors with condition numbers up to 1e6 (property test),
GMR far outside the model's time span with uncorrelated components.
"""

import numpy as np
import pytest

from drake_duallqr.learning.gaussians import gmr, product_of_gaussians
from drake_duallqr.learning.tpgmm import load_model


def _rotation(seed, d):
    return np.linalg.qr(np.random.default_rng(seed).normal(size=(d, d)))[0]


@pytest.mark.parametrize("big, rtol", [(1e10, 1e-3), (1e14, None)], ids=["cond_1e12", "cond_1e16"])
def test_product_of_nearly_singular_complementary_factors(big, rtol):
    """Each factor knows half of the directions (variance 1e-2) and almost nothing about
    the rest (variance ``big``). The product is finite and SPD even at condition number
    1e16; its error grows like cond x eps (measured: 9e-5 relative at 1e12), the rounding
    of the inputs themselves, so the check against the exact answer is at 1e12."""
    V = _rotation(0, 6)
    a = np.array([1e-2, 1e-2, 1e-2, big, big, big])
    covs = np.stack([(V * a) @ V.T, (V * a[::-1]) @ V.T])
    means = np.random.default_rng(1).normal(size=(2, 6))
    mu, S = product_of_gaussians(means, covs)
    assert np.all(np.isfinite(mu)) and np.all(np.isfinite(S))
    assert np.all(np.linalg.eigvalsh(S) > 0)
    s = 1.0 / (1.0 / a + 1.0 / a[::-1])  # exact, per direction of V
    m_eig = (V.T @ means[0] / a + V.T @ means[1] / a[::-1]) * s
    np.testing.assert_allclose(V.T @ mu, m_eig, atol=1e-12)
    if rtol is not None:
        np.testing.assert_allclose(np.linalg.eigvalsh(S), np.sort(s), rtol=rtol)


def test_product_with_a_singular_factor_is_refused_with_a_reason():
    covs = np.stack([np.eye(3), np.diag([1.0, 1.0, 0.0])])
    with pytest.raises(ValueError, match="matrix 1 is not positive definite; cannot invert"):
        product_of_gaussians(np.zeros((2, 3)), covs)


def test_gmr_inside_the_span_where_every_activation_underflows():
    """Time variances of 1e-6: at t = 50, between components at 25 and 75.1, every
    density is exp(-3e8) = 0 in floating point; the nearer component (25) takes over
    instead of 0/0."""
    means = np.array([[25.0, 1.0, -1.0], [75.1, 2.0, 3.0]])
    covs = np.stack([np.array([[1e-6, 1e-5, 0.0], [1e-5, 0.5, 0.0], [0.0, 0.0, 0.2]])] * 2)
    priors = np.array([0.5, 0.5])
    from scipy.stats import norm

    assert norm(25.0, 1e-3).pdf(50.0) == 0.0 and norm(75.1, 1e-3).pdf(50.0) == 0.0
    mu, sigma = gmr(priors, means, covs, 50.0)
    expect = means[0, 1:] + covs[0, 1:, 0] / covs[0, 0, 0] * (50.0 - 25.0)
    np.testing.assert_allclose(mu[0], expect)
    assert np.all(np.isfinite(sigma)) and np.all(np.linalg.eigvalsh(sigma[0]) > 0)


@pytest.mark.parametrize("t", [-1e6, 1e6])
def test_gmr_of_the_shipped_model_far_outside_its_span(t):
    """Correlated 13-D components, every activation underflowing: finite, SPD, and the
    regression of the single nearest (largest log-activation) component."""
    m = load_model()
    for j in range(m.n_frames):
        means, covs = m.marginal(j)
        mu, sigma = gmr(m.priors, means, covs, t)
        assert np.all(np.isfinite(mu)) and np.all(np.isfinite(sigma))
        assert np.all(np.linalg.eigvalsh(sigma[0]) > 0)
        logp = np.log(m.priors) - 0.5 * (np.log(2 * np.pi * covs[:, 0, 0]) + (t - means[:, 0]) ** 2 / covs[:, 0, 0])
        k = int(np.argmax(logp))
        mu_k, sigma_k = gmr(np.ones(1), means[k : k + 1], covs[k : k + 1], t)
        np.testing.assert_allclose(mu[0], mu_k[0], rtol=1e-12)
        np.testing.assert_allclose(sigma[0], sigma_k[0], rtol=1e-12)
