"""EM's starting parameters: the paper's k-bins start and pbdlib's random start.

Both return weights (K,), means (K, D) and covariances (K, D, D), each covariance
regularised by ``reg`` on its diagonal; :func:`~drake_duallqr.learning.tpgmm.fit_tpgmm`
passes them to scikit-learn's EM (see :mod:`drake_duallqr.learning.tpgmm` for when each
is used).
"""

from __future__ import annotations

import numpy as np

from drake_duallqr.learning.gaussians import regularize

__all__ = ["DEFAULT_REG", "kbins_init", "random_init"]

DEFAULT_REG = 1e-8  # diagonal regularisation: the value the authors passed (see tpgmm.AUTHORS_FIT_OPTIONS)


def kbins_init(X, n_demos: int, n_components: int, reg: float = DEFAULT_REG):
    """k-bins start: each demonstration split into K equal time bins.

    X (n_demos * N, D) stacked demonstrations of equal length N, time in column 0.
    Returns weights (K,), means (K, D), covariances (K, D, D).
    """
    X = np.asarray(X, dtype=float)
    N = X.shape[0] // n_demos
    if N * n_demos != X.shape[0]:
        raise ValueError(f"{X.shape[0]} rows are not {n_demos} demonstrations of equal length")
    if not 1 <= n_components <= N // 2:
        raise ValueError(
            f"number of components must be in 1..{N // 2} for {N} samples per demonstration, got {n_components}"
        )
    bins = np.minimum((np.arange(N) * n_components) // N, n_components - 1)
    labels = np.tile(bins, n_demos)
    D = X.shape[1]
    weights = np.empty(n_components)
    means = np.empty((n_components, D))
    covs = np.empty((n_components, D, D))
    for k in range(n_components):
        Xk = X[labels == k]
        weights[k] = len(Xk) / len(X)
        means[k] = Xk.mean(axis=0)
        covs[k] = regularize(np.cov(Xk, rowvar=False, bias=True), reg)
    return weights, means, covs


def random_init(X, n_components: int, reg: float = DEFAULT_REG, rng=None):
    """pbdlib's random EM start (``init_params_random``): the data's mean and covariance
    ``C`` (divided by n - 1), K means drawn from ``N(mean, C)``, every covariance
    ``C + reg I``, equal weights.

    X (n, D); rng a ``numpy.random.Generator`` (or a seed). Returns weights (K,),
    means (K, D), covariances (K, D, D).
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] < 2:
        raise ValueError(f"random_init needs data of shape (n >= 2, D), got {X.shape}")
    if not 1 <= n_components <= X.shape[0]:
        raise ValueError(
            f"number of components must be in 1..{X.shape[0]} for {X.shape[0]} samples, got {n_components}"
        )
    rng = np.random.default_rng(rng)
    mean = X.mean(axis=0)
    C = regularize(np.cov(X, rowvar=False), reg)
    means = rng.multivariate_normal(mean, C, size=n_components, method="cholesky")
    return np.full(n_components, 1.0 / n_components), means, np.broadcast_to(C, (n_components,) + C.shape).copy()
