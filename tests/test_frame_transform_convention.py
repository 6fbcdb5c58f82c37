"""The frame-transform convention: proper (the paper) or mirrored (the authors' code)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import (
    FRAME_TRANSFORMS,
    decode_from_frame,
    encode_in_frame,
    frame_transform_parameters,
    from_frame,
    rpy_to_matrix,
    task_parameters,
    to_frame,
)


def random_poses(rng, n):
    return np.column_stack(
        [
            rng.normal(size=(n, 3)),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-1.4, 1.4, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
    )


@pytest.fixture
def rng():
    return np.random.default_rng(14)


def test_proper_is_the_existing_transform_bit_for_bit(rng):
    x, f = random_poses(rng, 50), random_poses(rng, 50)
    np.testing.assert_array_equal(encode_in_frame(x, f), to_frame(x, f))
    np.testing.assert_array_equal(encode_in_frame(x[0], f[0], "proper"), to_frame(x[0], f[0]))
    np.testing.assert_array_equal(decode_from_frame(x, f), from_frame(x, f))
    for with_time in (True, False):
        A, b = frame_transform_parameters(f, with_time=with_time)
        A0, b0 = task_parameters(f, with_time=with_time)
        np.testing.assert_array_equal(A, A0)
        np.testing.assert_array_equal(b, b0)


def test_mirrored_matches_an_independent_rotation_library(rng):
    """The authors' transform_matrix_3D / inv_for_lintrans, written with scipy's Rotation
    (extrinsic x-y-z = sxyz): encode R (x - p), decode R^-1 x_j + p."""
    x, f = random_poses(rng, 40), random_poses(rng, 40)
    for xi, fi in zip(x, f):
        R = Rotation.from_euler("xyz", fi[3:])
        local = encode_in_frame(xi, fi, "mirrored")
        np.testing.assert_allclose(local[:3], R.apply(xi[:3] - fi[:3]), atol=1e-12)
        back = decode_from_frame(local, fi, "mirrored")
        np.testing.assert_allclose(back[:3], R.inv().apply(local[:3]) + fi[:3], atol=1e-12)
        A, b = frame_transform_parameters(fi, "mirrored", with_time=False)
        np.testing.assert_allclose(A[:3, :3], np.linalg.inv(R.as_matrix()), atol=1e-14)
        np.testing.assert_array_equal(A[3:, 3:], np.eye(3))
        np.testing.assert_array_equal(b, fi)
        np.testing.assert_allclose(A @ local + b, back, atol=1e-13)


def test_seven_d_parameters_act_on_time_and_pose(rng):
    f = random_poses(rng, 5)
    A, b = frame_transform_parameters(f, "mirrored")
    A6, b6 = frame_transform_parameters(f, "mirrored", with_time=False)
    assert A.shape == (5, 7, 7) and b.shape == (5, 7)
    np.testing.assert_array_equal(A[:, 0, 0], 1.0)
    np.testing.assert_array_equal(A[:, 0, 1:], 0.0)
    np.testing.assert_array_equal(A[:, 1:, 1:], A6)
    np.testing.assert_array_equal(b[:, 0], 0.0)
    np.testing.assert_array_equal(b[:, 1:], b6)


def test_mirrored_changes_positions_only(rng):
    x, f = random_poses(rng, 100), random_poses(rng, 100)
    m, p = encode_in_frame(x, f, "mirrored"), encode_in_frame(x, f, "proper")
    np.testing.assert_array_equal(m[:, 3:], p[:, 3:])
    np.testing.assert_allclose(np.linalg.norm(m[:, :3], axis=1), np.linalg.norm(p[:, :3], axis=1), rtol=1e-12)
    assert np.max(np.abs(m[:, :3] - p[:, :3])) > 0.1
    local = random_poses(rng, 100)
    np.testing.assert_array_equal(
        decode_from_frame(local, f, "mirrored")[:, 3:], decode_from_frame(local, f, "proper")[:, 3:]
    )


def test_mirrored_is_proper_for_a_frame_without_rotation(rng):
    """The harmless case: zero frame rotation, mirrored reproduces proper exactly."""
    x = random_poses(rng, 30)
    f = np.column_stack([rng.normal(size=(30, 3)), np.zeros((30, 3))])
    np.testing.assert_array_equal(encode_in_frame(x, f, "mirrored"), encode_in_frame(x, f, "proper"))
    np.testing.assert_array_equal(decode_from_frame(x, f, "mirrored"), decode_from_frame(x, f, "proper"))


def test_decoding_with_the_encoding_rotation_reproduces_proper(rng):
    """Encoded in a frame (p0, R0) and decoded in a frame (p1, R0) at another place: the
    mirrored pair lands where the proper pair does."""
    x, f0 = random_poses(rng, 60), random_poses(rng, 60)
    f1 = f0.copy()
    f1[:, :3] = rng.normal(size=(60, 3))
    mir = decode_from_frame(encode_in_frame(x, f0, "mirrored"), f1, "mirrored")
    prop = decode_from_frame(encode_in_frame(x, f0, "proper"), f1, "proper")
    np.testing.assert_allclose(mir, prop, atol=1e-12)


def _chord_error(R0, R1, y):
    """Exact size of the mirrored error: 2 sin(phi/2) |y_perp| for Q = R0 R1^T R1^T R0."""
    Q = Rotation.from_matrix(R0 @ R1.T @ R1.T @ R0)
    rv = Q.as_rotvec()
    phi = np.linalg.norm(rv)
    n = rv / phi
    y_perp = y - (y @ n) * n
    return 2.0 * np.sin(phi / 2.0) * np.linalg.norm(y_perp)


def test_mirrored_position_error_for_a_rotation_offset(rng):
    for x, f0, f1 in zip(random_poses(rng, 50), random_poses(rng, 50), random_poses(rng, 50)):
        mir = decode_from_frame(encode_in_frame(x, f0, "mirrored"), f1, "mirrored")
        prop = decode_from_frame(encode_in_frame(x, f0, "proper"), f1, "proper")
        y = x[:3] - f0[:3]
        R0, R1 = rpy_to_matrix(f0[3:]), rpy_to_matrix(f1[3:])
        np.testing.assert_allclose(np.linalg.norm(mir[:3] - prop[:3]), _chord_error(R0, R1, y), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("theta", [0.05, 0.45, 1.0])
def test_offset_about_the_frames_own_axis_costs_two_r_sin_theta(theta):
    """Yaw-only frames (the goal's yaw 1.46 and a yaw oscillation): R1 = R0 Rz(theta)
    gives |error| = 2 sin(theta) |r_xy|, r the offset normal to z."""
    r = np.array([0.03, -0.12, 0.07])
    f0 = np.array([0.2, 0.1, -0.3, 0.0, 0.0, 1.4632])
    f1 = f0 + np.array([0.05, 0.0, 0.0, 0.0, 0.0, theta])
    x = np.r_[f0[:3] + rpy_to_matrix(f0[3:]) @ r, 0.1, -0.2, 0.3]
    mir = decode_from_frame(encode_in_frame(x, f0, "mirrored"), f1, "mirrored")
    prop = decode_from_frame(encode_in_frame(x, f0, "proper"), f1, "proper")
    np.testing.assert_allclose(
        np.linalg.norm(mir[:3] - prop[:3]), 2.0 * np.sin(theta) * np.hypot(r[0], r[1]), rtol=1e-12
    )
    np.testing.assert_array_equal(mir[3:], prop[3:])


def test_unknown_transform_is_one_clear_error():
    for fn in (
        lambda: encode_in_frame(np.zeros(6), np.zeros(6), "mirror"),
        lambda: decode_from_frame(np.zeros(6), np.zeros(6), "Mirrored"),
        lambda: frame_transform_parameters(np.zeros(6), "x"),
    ):
        with pytest.raises(ValueError, match="frame transform must be one of proper, mirrored"):
            fn()
    assert FRAME_TRANSFORMS == ("proper", "mirrored")
