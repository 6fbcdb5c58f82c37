"""Training conventions of the TP-GMM: frame transform, EM start, pairing, model file."""

import warnings

import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture

from drake_duallqr.learning.demos import Demonstrations, demonstrations_from_table
from drake_duallqr.learning.em_init import random_init
from drake_duallqr.learning.gaussians import spd_inverse
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import AUTHORS_FIT_OPTIONS, fit_tpgmm, load_model
from drake_duallqr.poses import encode_in_frame


@pytest.fixture(scope="module")
def demos():
    return demonstrations_from_table(generate_demonstrations(6, seed=5), n_samples=24)


def test_defaults_are_the_papers_conventions(demos):
    a = fit_tpgmm(demos, n_components=3, seed=2)
    b = fit_tpgmm(demos, n_components=3, seed=2, frame_transform="proper", init="kbins", pairing="matched")
    for k in ("priors", "means", "covariances"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert a.training_conventions == {"frame_transform": "proper", "em_init": "kbins", "pairing": "matched"}


def test_mirrored_encoding_changes_the_positions_only(demos):
    prop, mir = demos.in_frames(), demos.in_frames(transform="mirrored")
    np.testing.assert_array_equal(mir[..., 3:], prop[..., 3:])
    f = demos.frames()
    np.testing.assert_allclose(
        mir[..., :3], encode_in_frame(demos.x_W[:, None], f[:, :, None], "mirrored")[..., :3], atol=0
    )
    assert np.max(np.abs(mir[..., :3] - prop[..., :3])) > 0.05
    # The end frame is each demonstration's last pose: both put it at the origin.
    np.testing.assert_allclose(mir[:, 1, -1], 0.0, atol=1e-15)


def test_frames_without_rotation_train_the_same_model_either_way(demos):
    x = demos.x_W.copy()
    x[:, :, 3:] -= x[:, :1, 3:]  # start frames without rotation ...
    x[:, -1, 3:] = 0.0  # ... and end frames too
    flat = Demonstrations(x_W=x, time=demos.time, durations=demos.durations, labels=demos.labels)
    a = fit_tpgmm(flat, n_components=3, seed=0)
    b = fit_tpgmm(flat, n_components=3, seed=0, frame_transform="mirrored")
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covariances, b.covariances)


def test_cross_pairing_is_every_start_with_every_end(demos):
    M, N = demos.n_demos, demos.n_samples
    matched = demos.encoding().reshape(M, N, 13)
    cross = demos.encoding(pairing="cross").reshape(M, M, N, 13)  # [end demo, start demo]
    for e in range(M):
        for s in range(M):
            np.testing.assert_array_equal(cross[e, s, :, :7], matched[s, :, :7])
            np.testing.assert_array_equal(cross[e, s, :, 7:], matched[e, :, 7:])
    np.testing.assert_array_equal(cross[np.arange(M), np.arange(M)], matched)
    with pytest.raises(
        ValueError, match="cross pairing pairs start and end frames only; it takes no extra frames \\(got 1\\)"
    ):
        demos.encoding(extra_frames=np.zeros((M, 1, 6)), pairing="cross")
    with pytest.raises(ValueError, match="pairing must be one of matched, cross, got 'all'"):
        demos.encoding(pairing="all")


def test_cross_pairing_fits_m_squared_sequences_from_kbins(demos):
    m = fit_tpgmm(demos, n_components=3, seed=0, pairing="cross", max_iter=5)
    assert m.n_data == demos.n_demos**2 * demos.n_samples
    assert m.pairing == "cross"


def test_random_init_is_pbdlibs_random_start():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(5000, 3)) @ np.array([[1.0, 0.3, 0.0], [0.0, 2.0, 0.5], [0.0, 0.0, 0.5]]) + np.array(
        [1.0, -2.0, 3.0]
    )
    C = (X - X.mean(axis=0)).T @ (X - X.mean(axis=0)) / (len(X) - 1)
    w, m, c = random_init(X, 4000, reg=1e-8, rng=1)
    np.testing.assert_array_equal(w, 1.0 / 4000)
    np.testing.assert_allclose(c, np.broadcast_to(C + 1e-8 * np.eye(3), c.shape), rtol=1e-12)
    # The means are draws from N(mean, C): their own mean and covariance say so.
    np.testing.assert_allclose(m.mean(axis=0), X.mean(axis=0), atol=0.1)
    np.testing.assert_allclose(np.cov(m, rowvar=False), C, atol=0.15)
    np.testing.assert_array_equal(random_init(X, 5, rng=3)[1], random_init(X, 5, rng=3)[1])
    with pytest.raises(ValueError, match="number of components must be in 1..5000"):
        random_init(X, 0)


def test_fit_really_starts_from_the_seeded_random_start(demos):
    """One EM iteration of fit_tpgmm(init="random") equals one hand-written EM step from
    random_init with the same seed."""
    X = demos.encoding()
    w, m, c = random_init(X, 3, 1e-6, np.random.default_rng(4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fitted = fit_tpgmm(demos, n_components=3, seed=4, init="random", max_iter=1, reg_covar=1e-6)
    logp = np.column_stack([np.log(w[k]) + multivariate_normal(m[k], c[k]).logpdf(X) for k in range(3)])
    r = np.exp(logp - logp.max(axis=1, keepdims=True))
    r /= r.sum(axis=1, keepdims=True)
    nk = r.sum(axis=0)
    np.testing.assert_allclose(fitted.means, (r.T @ X) / nk[:, None], rtol=1e-6, atol=1e-8)
    assert fitted.em_init == "random"


def test_random_start_is_seeded(demos):
    a = fit_tpgmm(demos, n_components=3, seed=8, init="random")
    b = fit_tpgmm(demos, n_components=3, seed=8, init="random")
    c = fit_tpgmm(demos, n_components=3, seed=9, init="random")
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covariances, b.covariances)
    assert not np.array_equal(a.means, c.means)
    with pytest.raises(ValueError, match="EM init must be one of kbins, random, got 'kmeans'"):
        fit_tpgmm(demos, n_components=3, init="kmeans")


def test_authors_options_train_and_are_recorded_in_the_model_file(demos, tmp_path):
    model = fit_tpgmm(demos, **AUTHORS_FIT_OPTIONS, seed=0)
    assert model.n_components == 5
    assert model.training_conventions == {"frame_transform": "mirrored", "em_init": "random", "pairing": "cross"}
    back = load_model(model.save(tmp_path / "authors.npz"))
    assert back.training_conventions == model.training_conventions
    np.testing.assert_array_equal(back.means, model.means)


def _resave(src, dst, **changes):
    with np.load(src) as z:
        data = {k: z[k] for k in z.files}
    data.update(changes)
    for k in [k for k, v in changes.items() if v is None]:
        data.pop(k)
    np.savez(dst, **data)
    return dst


def test_model_files_without_conventions_are_the_papers_and_bad_values_are_refused(demos, tmp_path):
    p = fit_tpgmm(demos, n_components=3, seed=0, frame_transform="mirrored").save(tmp_path / "m.npz")
    old = load_model(_resave(p, tmp_path / "old.npz", frame_transform=None, em_init=None, pairing=None))
    assert old.training_conventions == {"frame_transform": "proper", "em_init": "kbins", "pairing": "matched"}
    with pytest.raises(ValueError, match="'frame_transform' must be one of proper, mirrored, got 'sideways'$"):
        load_model(_resave(p, tmp_path / "bad.npz", frame_transform=np.array("sideways")))
    with pytest.raises(ValueError, match="'pairing' must be one of matched, cross"):
        load_model(_resave(p, tmp_path / "bad2.npz", pairing=np.array(3.0)))
    # The shipped model predates the conventions: it is the paper's.
    assert load_model().training_conventions["frame_transform"] == "proper"


def test_gaussian_mixture_from_random_start_converges_like_sklearn_alone(demos):
    """The random start goes through sklearn's own EM: with the start passed in, the
    fit equals sklearn's GaussianMixture given the same start."""
    X = demos.encoding()
    w, m, c = random_init(X, 3, 1e-8, np.random.default_rng(6))
    gm = GaussianMixture(
        3,
        covariance_type="full",
        reg_covar=1e-8,
        max_iter=200,
        tol=1e-6,
        weights_init=w,
        means_init=m,
        precisions_init=spd_inverse(c),
        random_state=6,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm.fit(X)
    fitted = fit_tpgmm(demos, n_components=3, seed=6, init="random")
    np.testing.assert_array_equal(fitted.means, gm.means_)
