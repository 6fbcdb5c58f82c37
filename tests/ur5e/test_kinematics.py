"""The numpy UR5e kinematics (drake_duallqr/ur5e/kinematics.py) against the Drake plant of
ur5e.urdf, finite differences and UR's TCP convention."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import CUP_LENGTH, X_W_BASE
from drake_duallqr.ur5e.kinematics import (
    flange_pose,
    forward_kinematics,
    jacobian,
    joint_frames,
    joint_frames_batch,
    tool_pose,
    ur_tcp_pose,
)
from drake_duallqr.ur5e.plant import tool_frame


def random_q(rng, n):
    return rng.uniform(-np.pi, np.pi, (n, 6))


def test_forward_kinematics_matches_the_drake_plant(arm):
    plant, instance, context = arm
    for q in np.vstack([START_Q, random_q(np.random.default_rng(0), 50)]):
        plant.SetPositions(context, instance, q)
        X = tool_frame(plant, instance).CalcPoseInWorld(context)
        np.testing.assert_allclose(forward_kinematics(q), X.GetAsMatrix4(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(tool_pose(q)[:3], from_rigid_transform(X)[:3], atol=1e-12)
    plant.SetPositions(context, instance, START_Q)
    X = tool_frame(plant, instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(tool_pose(START_Q), from_rigid_transform(X), atol=1e-9)


def test_the_flange_pose_is_tool0_in_the_drake_base(arm):
    plant, instance, context = arm
    base, tool0 = plant.GetFrameByName("base", instance), plant.GetFrameByName("tool0", instance)
    for q in random_q(np.random.default_rng(4), 50):
        plant.SetPositions(context, instance, q)
        X = plant.CalcRelativeTransform(context, base, tool0).GetAsMatrix4()
        np.testing.assert_allclose(flange_pose(q), X, atol=1e-6)


def test_the_joint_frames_end_at_the_flange_turned_by_the_base():
    for q in random_q(np.random.default_rng(1), 20):
        np.testing.assert_allclose(joint_frames(q)[6], X_W_BASE @ flange_pose(q), atol=1e-12)


def test_the_batched_frames_are_the_frames_one_by_one_bit_for_bit():
    q = random_q(np.random.default_rng(5), 7)
    batch = joint_frames_batch(q)
    for k in range(len(q)):
        np.testing.assert_array_equal(batch[k], joint_frames(q[k]))


def test_jacobian_matches_drake_and_finite_differences(arm):
    plant, instance, context = arm
    E = tool_frame(plant, instance)
    for q in random_q(np.random.default_rng(2), 10):
        plant.SetPositions(context, instance, q)
        Jd = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kQDot, E, np.zeros(3), plant.world_frame(), plant.world_frame()
        )
        J = jacobian(q)
        np.testing.assert_allclose(J[:3], Jd[3:], atol=1e-9)  # Drake: [w; v]
        np.testing.assert_allclose(J[3:], Jd[:3], atol=1e-9)
        h = 1e-6
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            Xp, Xm = forward_kinematics(q + dq), forward_kinematics(q - dq)
            np.testing.assert_allclose((Xp[:3, 3] - Xm[:3, 3]) / (2 * h), J[:3, i], atol=1e-7)
            w = Rotation.from_matrix(Xp[:3, :3] @ Xm[:3, :3].T).as_rotvec() / (2 * h)
            np.testing.assert_allclose(w, J[3:, i], atol=1e-7)


def test_ur_tcp_pose_is_tool0_in_the_dh_base_with_a_rotation_vector():
    q = START_Q
    T = flange_pose(q)
    tcp = ur_tcp_pose(q)
    np.testing.assert_allclose(tcp[:3], T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(Rotation.from_rotvec(tcp[3:]).as_matrix(), T[:3, :3], atol=1e-12)
    # A TCP offset of the cup length along z_tool0 lands on the cup mouth (in the DH base).
    mouth = ur_tcp_pose(q, [0, 0, CUP_LENGTH, 0, 0, 0])[:3]
    np.testing.assert_allclose(np.diag([-1, -1, 1]) @ mouth, tool_pose(q)[:3], atol=1e-12)


def test_bad_joints_are_one_clear_error():
    with pytest.raises(ValueError, match="q must be 6 finite joint angles"):
        forward_kinematics(np.r_[START_Q[:5], np.nan])
    with pytest.raises(ValueError, match=r"q must have shape \(6,\)"):
        flange_pose(np.zeros(5))
