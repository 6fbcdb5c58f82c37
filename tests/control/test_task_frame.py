"""Tests for drake_duallqr.control.task_frame: one task frame's step against explicit
task-parameter matrices, closed forms, and the fast path against the reference."""

import numpy as np
import pytest
import scipy.linalg

from drake_duallqr.control import TaskFrameLqr, diagonal_precision_in_world, finite_horizon_lqr, frame_control
from drake_duallqr.poses import rpy_to_matrix, task_parameters, wrap_angle


def make_lqr(random_spd, n=12, seed=0):
    rng = np.random.default_rng(seed)
    mu = np.cumsum(rng.normal(0, 0.02, (n, 6)), axis=0)
    mu[:, 5] += 3.0  # yaw references near the +-pi wrap
    sigma = np.stack([np.linalg.inv(random_spd(rng, 6, 1.0, 1e4)) for _ in range(n)])
    return finite_horizon_lqr(mu, 0.5 * (sigma + np.swapaxes(sigma, 1, 2)), dt=1 / 6, rho=0.0)


def random_pose(rng):
    return np.r_[rng.normal(0, 0.5, 3), rng.uniform(-np.pi, np.pi, 3)]


def test_diagonal_precision_in_world_equals_explicit(random_spd):
    rng = np.random.default_rng(11)
    P = random_spd(rng, 6, 1.0, 1e4)
    R = rpy_to_matrix(np.array([0.3, -0.7, 2.1]))
    A = scipy.linalg.block_diag(R, np.eye(3))
    np.testing.assert_allclose(diagonal_precision_in_world(P, R), np.diag(A @ P @ A.T), rtol=1e-12)
    # Batched rotations with one local precision (a moving frame).
    Rs = rpy_to_matrix(rng.uniform(-np.pi, np.pi, (4, 3)))
    out = diagonal_precision_in_world(P, Rs)
    assert out.shape == (4, 6)
    for i in range(4):
        Ai = scipy.linalg.block_diag(Rs[i], np.eye(3))
        np.testing.assert_allclose(out[i], np.diag(Ai @ P @ Ai.T), rtol=1e-12)
    with pytest.raises(ValueError, match=r"\(\.\.\., 6, 6\)"):
        diagonal_precision_in_world(np.eye(5), R)


def test_frame_control_equals_explicit_task_parameters(random_spd):
    lqr = make_lqr(random_spd)
    rng = np.random.default_rng(20)
    for k in (0, 5, 11, 30):
        x_WE, x_WF = random_pose(rng), random_pose(rng)
        A, b = task_parameters(x_WF, with_time=False)
        x_F = np.linalg.solve(A, x_WE - b)
        i = min(k, lqr.n_points - 1)
        ref = lqr.mu[i, 3:]
        x_F[3:] = ref + wrap_angle(x_F[3:] - ref)  # the representative nearest mu_k's angles
        u_F = lqr.ff[i] - lqr.Kp[i] @ x_F
        u_W, d_W = frame_control(lqr, k, x_WE, x_WF)
        np.testing.assert_allclose(u_W, A @ u_F, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d_W, np.diag(A @ lqr.Q[i] @ A.T), rtol=1e-12)


def test_frame_at_the_world_origin_changes_nothing(random_spd):
    lqr = make_lqr(random_spd)
    x_WE = np.array([0.3, -0.2, 0.6, 0.1, 0.01, 3.1])
    kernel, u_W, d_W = TaskFrameLqr(lqr), np.empty(6), np.empty(6)
    kernel.command(4, x_WE, np.zeros(6), u_W)
    kernel.precision(4, np.zeros(6), d_W)
    # Equal up to the wrap's rounding of the angles (an ulp).
    np.testing.assert_allclose(u_W, lqr.control(4, x_WE, wrap_angles=True), rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(d_W, np.diag(lqr.Q[4]))


def test_frame_turned_a_quarter_about_z():
    # One point, D = 6, Kp = dt S / (r + dt^2 S) = I for S = Q = 4 I, dt = 1/2, r = 1, and
    # ff = 0: u_F = -x_F. The frame at p = (1, 0, 0), yaw pi/2: a tool at (1, 1, 0),
    # yaw pi/2 + 0.3 is at (1, 0, 0), yaw 0.3 in the frame; u_F = (-1, 0, 0, 0, 0, -0.3)
    # and in the world u_W = R u_F = (0, -1, 0, 0, 0, -0.3). d_W: Q is isotropic.
    lqr = finite_horizon_lqr(np.zeros((1, 6)), np.full((1, 6, 6), 0.0) + 0.25 * np.eye(6), dt=0.5, rho=0.0)
    np.testing.assert_allclose(lqr.Kp[0], np.eye(6), atol=1e-15)
    x_WF = np.array([1.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2])
    x_WE = np.array([1.0, 1.0, 0.0, 0.0, 0.0, np.pi / 2 + 0.3])
    u_W, d_W = np.empty(6), np.empty(6)
    TaskFrameLqr(lqr).command(0, x_WE, x_WF, u_W)
    TaskFrameLqr(lqr).precision(0, x_WF, d_W)
    np.testing.assert_allclose(u_W, [0.0, -1.0, 0.0, 0.0, 0.0, -0.3], atol=1e-15)
    np.testing.assert_allclose(d_W, 4.0, rtol=1e-15)


def test_fast_path_matches_the_reference(random_spd):
    lqr = make_lqr(random_spd, seed=3)
    kernel = TaskFrameLqr(lqr)
    rng = np.random.default_rng(21)
    u_W, d_W = np.empty(6), np.empty(6)
    for _ in range(200):
        k = int(rng.integers(0, lqr.n_points))
        x_WE, x_WF = random_pose(rng), random_pose(rng)
        kernel.command(k, x_WE, x_WF, u_W)
        kernel.precision(k, x_WF, d_W)
        u_ref, d_ref = frame_control(lqr, k, x_WE, x_WF)
        np.testing.assert_allclose(u_W, u_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(u_ref)))
        np.testing.assert_allclose(d_W, d_ref, rtol=1e-12)


def test_fast_path_matches_the_reference_under_the_mirrored_transform(random_spd):
    lqr = make_lqr(random_spd, seed=4)
    kernel, proper = TaskFrameLqr(lqr, "mirrored"), TaskFrameLqr(lqr)
    rng = np.random.default_rng(22)
    u_W, d_W, u_P = np.empty(6), np.empty(6), np.empty(6)
    for _ in range(100):
        k = int(rng.integers(0, lqr.n_points))
        x_WE, x_WF = random_pose(rng), random_pose(rng)
        kernel.command(k, x_WE, x_WF, u_W)
        kernel.precision(k, x_WF, d_W)
        u_ref, d_ref = frame_control(lqr, k, x_WE, x_WF, "mirrored")
        np.testing.assert_allclose(u_W, u_ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(u_ref)))
        np.testing.assert_allclose(d_W, d_ref, rtol=1e-12)
        x_WF[3:] = 0.0  # a frame without rotation: mirrored is proper, exactly
        kernel.command(k, x_WE, x_WF, u_W)
        proper.command(k, x_WE, x_WF, u_P)
        np.testing.assert_array_equal(u_W, u_P)


def test_rejects_a_non_pose_lqr():
    lqr = finite_horizon_lqr(np.zeros((4, 2)), np.broadcast_to(np.eye(2), (4, 2, 2)), 0.1, 0.0)
    with pytest.raises(ValueError, match="6-D pose LQR, got D = 2"):
        TaskFrameLqr(lqr)
