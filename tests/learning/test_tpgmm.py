import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture

from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.em_init import kbins_init
from drake_duallqr.learning.gaussians import spd_inverse
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import (
    FORMAT_VERSION,
    default_model_path,
    fit_tpgmm,
    load_model,
    select_components,
)


@pytest.fixture(scope="module")
def demos():
    return demonstrations_from_table(generate_demonstrations(8, seed=11), n_samples=40)


@pytest.fixture(scope="module")
def model(demos):
    return fit_tpgmm(demos, n_components=4, seed=0)


def test_kbins_splits_each_demonstration_in_equal_time_bins(demos):
    X = demos.encoding()
    w, m, c = kbins_init(X, demos.n_demos, 4)
    np.testing.assert_allclose(w, 0.25)
    # Bin k holds samples 10k..10k+9 of every demonstration.
    Xr = X.reshape(demos.n_demos, 40, 13)
    np.testing.assert_allclose(m[1], Xr[:, 10:20].reshape(-1, 13).mean(axis=0))
    assert np.all(np.diff(m[:, 0]) > 0)


def test_em_really_starts_from_kbins(demos):
    """One EM iteration by sklearn equals one hand-written EM step from the k-bins start."""
    X = demos.encoding()
    w, m, c = kbins_init(X, demos.n_demos, 3, reg=1e-6)
    gm = GaussianMixture(
        3,
        covariance_type="full",
        reg_covar=1e-6,
        max_iter=1,
        weights_init=w,
        means_init=m,
        precisions_init=spd_inverse(c),
    )
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm.fit(X)
    # Independent E and M steps with scipy.
    logp = np.column_stack([np.log(w[k]) + multivariate_normal(m[k], c[k]).logpdf(X) for k in range(3)])
    r = np.exp(logp - logp.max(axis=1, keepdims=True))
    r /= r.sum(axis=1, keepdims=True)
    nk = r.sum(axis=0)
    means = (r.T @ X) / nk[:, None]
    np.testing.assert_allclose(gm.means_, means, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(gm.weights_, nk / len(X), rtol=1e-6)


def test_log_likelihood_matches_sklearn_score(demos, model):
    gm = GaussianMixture(model.n_components, covariance_type="full")
    gm.weights_, gm.means_, gm.covariances_ = model.priors, model.means, model.covariances
    gm.precisions_cholesky_ = np.linalg.cholesky(spd_inverse(model.covariances))
    X = demos.encoding()
    np.testing.assert_allclose(model.log_likelihood, gm.score(X) * len(X), rtol=1e-9)


def test_same_seed_gives_identical_model_arrays(demos, model):
    again = fit_tpgmm(demos, n_components=4, seed=0)
    for k in ("priors", "means", "covariances"):
        np.testing.assert_array_equal(getattr(again, k), getattr(model, k))


def test_model_covariances_are_symmetric_positive_definite(model):
    C = model.covariances
    np.testing.assert_array_equal(C, np.swapaxes(C, 1, 2))
    assert np.all(np.linalg.eigvalsh(C) > 0)


def test_frame_marginal_and_gmr_shapes(model):
    assert model.n_frames == 2
    np.testing.assert_array_equal(model.frame_indices(1), [0, 7, 8, 9, 10, 11, 12])
    mu, sigma = model.frame_trajectory(0)
    assert mu.shape == (40, 6) and sigma.shape == (40, 6, 6)
    # Every demonstration starts at the start frame's origin: so does the GMR mean,
    # and the start frame is far more precise at t = 0 than the end frame.
    np.testing.assert_allclose(mu[0], 0.0, atol=0.02)
    mu_end, sigma_end = model.frame_trajectory(1)
    np.testing.assert_allclose(mu_end[-1, :3], 0.0, atol=0.03)
    assert np.trace(sigma[0]) < 0.1 * np.trace(sigma_end[0])
    assert np.trace(sigma_end[-1]) < np.trace(sigma[-1])
    with pytest.raises(ValueError, match="out of range"):
        model.frame_indices(2)


def test_bic_selection_reports_every_k(demos):
    best, rows = select_components(demos, range(2, 5))
    assert [r[0] for r in rows] == [2, 3, 4]
    assert best == min(rows, key=lambda r: r[1])[0]


def test_model_file_round_trip(tmp_path, model):
    p = model.save(tmp_path / "m.npz")
    back = load_model(p)
    for k in ("priors", "means", "covariances", "time_axis"):
        np.testing.assert_array_equal(getattr(back, k), getattr(model, k))
    assert back.rate_hz == model.rate_hz and back.log_likelihood == model.log_likelihood
    with np.load(p, allow_pickle=False) as z:
        assert int(z["format_version"]) == FORMAT_VERSION


def _save_modified(tmp_path, model, **changes):
    p = model.save(tmp_path / "m.npz")
    with np.load(p) as z:
        data = {k: z[k] for k in z.files}
    data.update(changes)
    for k in [k for k, v in changes.items() if v is None]:
        data.pop(k)
    out = tmp_path / "bad.npz"
    np.savez(out, **data)
    return out


def test_bad_model_files_are_rejected(tmp_path, model):
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"definitely not a zip")
    with pytest.raises(ValueError, match="not a valid .npz"):
        load_model(junk)
    with pytest.raises(ValueError, match="format version 99"):
        load_model(_save_modified(tmp_path, model, format_version=np.array(99)))
    bad = model.covariances.copy()
    bad[1] = -np.eye(13)
    with pytest.raises(ValueError, match="not positive definite"):
        load_model(_save_modified(tmp_path, model, covariances=bad))
    with pytest.raises(ValueError, match="lacks arrays: priors"):
        load_model(_save_modified(tmp_path, model, priors=None))
    with pytest.raises(ValueError, match="sum to 1"):
        load_model(_save_modified(tmp_path, model, priors=model.priors * 2))
    nan = model.means.copy()
    nan[0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        load_model(_save_modified(tmp_path, model, means=nan))


def test_shipped_model_is_trained_on_the_shipped_demonstrations():
    from drake_duallqr.learning.demos import load_demonstrations

    shipped = load_model(default_model_path())
    fresh = fit_tpgmm(load_demonstrations(), n_components=shipped.n_components, seed=shipped.seed)
    np.testing.assert_allclose(fresh.means, shipped.means, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fresh.covariances, shipped.covariances, rtol=1e-9, atol=1e-14)


def test_shipped_authors_model_is_trained_on_the_shipped_demonstrations_the_authors_way():
    """drake_duallqr/data/model_authors.npz: the authors' training conventions (5
    components, mirrored transform, pbdlib's random EM start and limits, 40 x 40 cross
    pairing), seed 0. About 30 s: EM over 153,600 rows."""
    from drake_duallqr.conventions import AUTHORS, shipped_model_path
    from drake_duallqr.learning.demos import load_demonstrations

    shipped = load_model(shipped_model_path(AUTHORS))
    assert shipped.training_conventions == {"frame_transform": "mirrored", "em_init": "random", "pairing": "cross"}
    assert shipped.n_components == 5 and shipped.n_data == 40 * 40 * 96
    fresh = fit_tpgmm(load_demonstrations(), seed=shipped.seed, **AUTHORS.fit_options())
    np.testing.assert_allclose(fresh.means, shipped.means, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fresh.covariances, shipped.covariances, rtol=1e-9, atol=1e-14)
