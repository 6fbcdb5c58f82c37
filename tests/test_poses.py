import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_duallqr.poses import (
    compose_pose,
    from_frame,
    from_rigid_transform,
    matrix_to_pose,
    matrix_to_rpy,
    pose_difference,
    pose_to_matrix,
    relative_pose,
    rotation_to_quaternion,
    rpy_to_matrix,
    task_parameters,
    to_frame,
    to_rigid_transform,
    unwrap_pose_angles,
    wrap_angle,
)


def random_poses(rng, n):
    return np.column_stack(
        [
            rng.normal(size=(n, 3)),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
    )


def test_pose_conversions_match_drake():
    rng = np.random.default_rng(1)
    for x in random_poses(rng, 200):
        X = RigidTransform(RollPitchYaw(x[3:]), x[:3])
        np.testing.assert_allclose(pose_to_matrix(x), X.GetAsMatrix4(), atol=1e-12)
        np.testing.assert_allclose(
            matrix_to_pose(X.GetAsMatrix4()), np.r_[X.translation(), RollPitchYaw(X.rotation()).vector()], atol=1e-10
        )
        np.testing.assert_allclose(
            from_rigid_transform(to_rigid_transform(x)), matrix_to_pose(pose_to_matrix(x)), atol=1e-10
        )


def test_rpy_round_trip_and_ranges():
    rng = np.random.default_rng(2)
    x = random_poses(rng, 500)
    rpy = matrix_to_rpy(rpy_to_matrix(x[:, 3:]))
    np.testing.assert_allclose(rpy, x[:, 3:], atol=1e-9)
    assert np.all(np.abs(rpy[:, 1]) <= np.pi / 2)


def test_gimbal_lock_keeps_rotation():
    R = rpy_to_matrix(np.array([0.3, np.pi / 2, 0.2]))
    np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(R)), R, atol=1e-12)


def test_relative_and_compose_match_drake():
    rng = np.random.default_rng(3)
    a, b = random_poses(rng, 50), random_poses(rng, 50)
    x_ab = relative_pose(a, b)
    for i in range(50):
        X_WA, X_WB = to_rigid_transform(a[i]), to_rigid_transform(b[i])
        X_AB = X_WA.inverse() @ X_WB
        np.testing.assert_allclose(pose_to_matrix(x_ab[i]), X_AB.GetAsMatrix4(), atol=1e-10)
    np.testing.assert_allclose(pose_to_matrix(compose_pose(a, x_ab)), pose_to_matrix(b), atol=1e-10)


def test_task_parameters_are_the_papers_transform():
    f = np.array([0.1, -0.2, 0.3, 0.2, -0.1, 1.4])
    A, b = task_parameters(f)
    assert A.shape == (7, 7) and b.shape == (7,)
    np.testing.assert_allclose(A[1:4, 1:4], RotationMatrix(RollPitchYaw(f[3:])).matrix(), atol=1e-12)
    np.testing.assert_allclose(A[4:, 4:], np.eye(3))
    assert A[0, 0] == 1 and b[0] == 0
    np.testing.assert_allclose(b[1:], f)
    A6, b6 = task_parameters(f, with_time=False)
    np.testing.assert_allclose(A6, A[1:, 1:])


def test_to_frame_from_frame_round_trip_and_linear_form():
    rng = np.random.default_rng(4)
    f = np.array([0.3, -0.3, 0.6, 0.01, -0.02, 0.5])
    x = np.column_stack([rng.normal(size=(20, 3)), rng.uniform(-0.5, 0.5, (20, 3))])
    local = to_frame(x, f)
    np.testing.assert_allclose(from_frame(local, f), x, atol=1e-12)
    A, b = task_parameters(f, with_time=False)
    np.testing.assert_allclose(local @ A.T + b, x, atol=1e-12)
    # The frame itself is the origin of its own coordinates.
    np.testing.assert_allclose(to_frame(f, f), np.zeros(6), atol=1e-15)


def test_angle_policy_near_pi():
    assert wrap_angle(np.pi) == np.pi
    assert wrap_angle(-np.pi) == np.pi
    np.testing.assert_allclose(wrap_angle(3 * np.pi / 2), -np.pi / 2)
    # A robot at -pi + 0.01 and a target at pi - 0.01 differ by 0.02, the short way.
    d = pose_difference(np.r_[0, 0, 0, 0, 0, np.pi - 0.01], np.r_[0, 0, 0, 0, 0, -np.pi + 0.01])
    np.testing.assert_allclose(d[5], -0.02, atol=1e-12)
    # In a frame at yaw pi - 0.05, a pose at yaw -pi + 0.05 is 0.1 rad ahead.
    local = to_frame(np.r_[0, 0, 0, 0, 0, -np.pi + 0.05], np.r_[0, 0, 0, 0, 0, np.pi - 0.05])
    np.testing.assert_allclose(local[5], 0.1, atol=1e-12)
    # A sequence crossing pi is unwrapped to be continuous.
    yaw = wrap_angle(np.linspace(3.0, 3.4, 9))
    seq = np.zeros((9, 6))
    seq[:, 5] = yaw
    np.testing.assert_allclose(unwrap_pose_angles(seq)[:, 5], np.linspace(3.0, 3.4, 9), atol=1e-12)


def test_quaternions_match_drake_order_and_sign():
    rng = np.random.default_rng(5)
    for x in random_poses(rng, 50):
        R = RotationMatrix(RollPitchYaw(x[3:]))
        q = R.ToQuaternion().wxyz()
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(rotation_to_quaternion(R.matrix()), q, atol=1e-10)


@pytest.mark.parametrize("shape", [(6,), (4, 6), (2, 3, 6)])
def test_vectorised_shapes(shape):
    x = np.zeros(shape)
    assert pose_to_matrix(x).shape == shape[:-1] + (4, 4)
    assert relative_pose(x, x).shape == shape
