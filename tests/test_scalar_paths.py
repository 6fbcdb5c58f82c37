"""The single-pose (scalar) paths of poses.py agree with the vectorised ones."""

import numpy as np

from drake_duallqr.poses import matrix_to_rpy, rpy_to_matrix, to_frame, wrap_angle


def _poses(n, seed):
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.normal(size=(n, 3)), rng.uniform(-4, 4, (n, 3))])
    # Angles on and near the wrap and gimbal-lock boundaries.
    x[:8, 3:] = [
        [np.pi, 0, -np.pi],
        [-np.pi, np.pi / 2, np.pi],
        [0, -np.pi / 2, 0],
        [3 * np.pi, 1e-17, -3 * np.pi],
        [np.pi - 1e-15, np.pi / 2 + 1e-15, 0],
        [0, 0, 0],
        [-0.0, -0.0, -0.0],
        [7.0, -7.0, 100.0],
    ]
    return x


def test_single_pose_paths_match_the_vectorised_paths():
    x = _poses(400, 0)
    f = _poses(400, 1)[::-1]
    R_all = rpy_to_matrix(x[:, 3:])
    np.testing.assert_allclose(np.stack([rpy_to_matrix(a) for a in x[:, 3:]]), R_all, rtol=0, atol=1e-15)
    rpy_all = matrix_to_rpy(R_all)
    rpy_one = np.stack([matrix_to_rpy(R) for R in R_all])
    # Equal up to the representation of +-pi and the gimbal-lock split (same rotation).
    np.testing.assert_allclose(rpy_to_matrix(rpy_one), rpy_to_matrix(rpy_all), atol=1e-12)
    ok = np.abs(np.abs(rpy_all[:, 1]) - np.pi / 2) > 1e-6
    np.testing.assert_allclose(rpy_one[ok], rpy_all[ok], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.stack([wrap_angle(a) for a in x[:, 3:]]), wrap_angle(x[:, 3:]))
    np.testing.assert_allclose(np.stack([to_frame(a, b) for a, b in zip(x, f)]), to_frame(x, f), rtol=0, atol=1e-13)


def test_wrap_keeps_the_drake_convention_and_non_finite_values():
    np.testing.assert_array_equal(wrap_angle(np.array([np.pi, -np.pi, 3 * np.pi])), [np.pi, np.pi, np.pi])
    out = wrap_angle(np.array([np.nan, np.inf, 0.5]))
    assert np.isnan(out[0]) and np.isnan(out[1]) and out[2] == 0.5
    with np.errstate(invalid="ignore"):
        for bad in ([np.inf, 0.0, 0.0], [0.1, np.nan, -np.inf]):
            np.testing.assert_array_equal(rpy_to_matrix(np.array(bad)), rpy_to_matrix(np.array([bad]))[0])
