"""DualLQR's end-frame state in the authors' moving frame M (control/authors_dual.py)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_duallqr.control import diagonal_precision_in_world, finite_horizon_lqr, precision_weighted_combination
from drake_duallqr.control.authors_dual import MovingFrameDualLqr, initial_poses_in_moving_frame, moving_frame_offset
from drake_duallqr.learning.tpgmm import load_model
from drake_duallqr.poses import decode_from_frame, rpy_to_matrix, to_frame

DT, RHO = 1.0 / 6.0, 0.0


@pytest.fixture(scope="module")
def model():
    return load_model()


def _X(x):
    return RigidTransform(RollPitchYaw(x[3:]), x[:3])


def _x(X):
    return np.r_[X.translation(), RollPitchYaw(X.rotation()).vector()]


def _authors(model, x_WS, x_WT0, x_WE0, transform="proper", covariance="paper"):
    x_ME0, x_MT0 = initial_poses_in_moving_frame(x_WS, x_WT0, x_WE0)
    ref_S = model.moved_frame_trajectory(0, x_ME0, transform, covariance)
    ref_M = model.moved_frame_trajectory(1, x_MT0, transform, covariance)
    return MovingFrameDualLqr.fit(ref_S, ref_M, moving_frame_offset(x_WS, x_WT0), DT, RHO)


def _paper_step(lqr_S, lqr_T, k, x_WE, x_WS, x_WT):
    """The paper's DualLQR step from the library: each LQR in its own frame with Euler
    offsets, commands and precisions rotated to the world, next pose x + dt u."""
    us, ds = [], []
    for lqr, x_WF in ((lqr_S, x_WS), (lqr_T, x_WT)):
        u_F = lqr.control(k, to_frame(x_WE, x_WF), wrap_angles=True)
        R = rpy_to_matrix(x_WF[3:])
        us.append(np.r_[R @ u_F[:3], u_F[3:]])
        ds.append(diagonal_precision_in_world(lqr.Q[lqr.index(k)], R))
    return x_WE + DT * precision_weighted_combination(np.stack(us), np.stack(ds))


def test_without_frame_rotation_it_is_the_papers_step(model):
    """Start and target frames without rotation, the tool starting at S and a target
    moving along x: the moving-frame state, the combination in M and the goal through M
    give the paper's step (A = I dynamics shift with the reference, so to round-off)."""
    x_WS = np.array([0.32, -0.28, 0.64, 0.0, 0.0, 0.0])
    x_WT0 = np.array([0.55, -0.05, 0.38, 0.0, 0.0, 0.0])
    dual = _authors(model, x_WS, x_WT0, x_WS)
    lqr_S = finite_horizon_lqr(*model.frame_trajectory(0), DT, RHO)
    lqr_T = finite_horizon_lqr(*model.frame_trajectory(1), DT, RHO)
    rng = np.random.default_rng(0)
    for k in (0, 10, 47, 80, 95):
        x_WT = x_WT0 + np.r_[0.15 * np.sin(k * DT), 0, 0, 0, 0, 0]
        x_WE = x_WS + np.r_[rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3)]
        got = dual.step(k, x_WE, x_WS, x_WT)
        np.testing.assert_allclose(got.x_WE_goal, _paper_step(lqr_S, lqr_T, k, x_WE, x_WS, x_WT), rtol=0, atol=1e-10)


def test_with_rotated_frames_it_is_not_the_papers_step(model):
    """The switch does change the step once the frames turn (goal yaw, roll oscillation)."""
    x_WS = np.array([0.32, -0.28, 0.64, 0.0, 0.0, 0.0])
    x_WT0 = np.array([0.55, -0.05, 0.38, 0.0, 0.0, 1.46])
    dual = _authors(model, x_WS, x_WT0, x_WS)
    lqr_S = finite_horizon_lqr(*model.frame_trajectory(0), DT, RHO)
    lqr_T = finite_horizon_lqr(*model.frame_trajectory(1), DT, RHO)
    x_WT = x_WT0 + np.r_[0, 0, 0, 0.45, 0, 0]
    x_WE = np.array([0.45, -0.12, 0.45, 0.2, -0.1, 0.9])
    diff = dual.step(70, x_WE, x_WS, x_WT).x_WE_goal - _paper_step(lqr_S, lqr_T, 70, x_WE, x_WS, x_WT)
    assert np.max(np.abs(diff)) > 1e-3


def test_each_piece_against_drake_transforms(model):
    x_WS = np.array([0.32, -0.28, 0.64, 0.01, -0.02, 0.03])
    x_WT0 = np.array([0.55, -0.05, 0.38, 0.02, 0.01, 1.46])
    dual = _authors(model, x_WS, x_WT0, x_WS, "mirrored", "moment_matched")
    X_TM = _X(x_WT0).inverse() @ _X(x_WS)
    np.testing.assert_allclose(dual.x_TM, _x(X_TM), atol=1e-12)
    k = 60
    x_WT = x_WT0 + np.r_[0.0, 0.0, 0.0, 0.3, -0.2, 0.4]
    x_WE = np.array([0.45, -0.12, 0.45, 0.2, -0.1, 0.9])
    s = dual.step(k, x_WE, x_WS, x_WT)
    X_WM = _X(x_WT) @ X_TM
    np.testing.assert_allclose(s.x_SE, _x(_X(x_WS).inverse() @ _X(x_WE)), atol=1e-12)
    np.testing.assert_allclose(s.x_ME, _x(X_WM.inverse() @ _X(x_WE)), atol=1e-12)
    np.testing.assert_allclose(s.u_S, dual.lqr_S.ff[k] - dual.lqr_S.Kp[k] @ s.x_SE, atol=1e-12)
    np.testing.assert_allclose(s.u_M, dual.lqr_M.ff[k] - dual.lqr_M.Kp[k] @ s.x_ME, atol=1e-12)
    R_MS = (X_WM.inverse() @ _X(x_WS)).rotation().matrix()
    np.testing.assert_allclose(s.u_S_in_M, np.r_[R_MS @ s.u_S[:3], R_MS @ s.u_S[3:]], atol=1e-12)
    # Weights: each precision's diagonal in its own coordinates, not rotated.
    _, sigma_S = model.moved_frame_trajectory(
        0, initial_poses_in_moving_frame(x_WS, x_WT0, x_WS)[0], "mirrored", "moment_matched"
    )
    np.testing.assert_allclose(s.d_S, np.diag(np.linalg.inv(sigma_S[k])), rtol=1e-9)
    np.testing.assert_array_equal(s.d_M, np.diag(dual.lqr_M.Q[k]))
    np.testing.assert_allclose(s.u, (s.d_S * s.u_S_in_M + s.d_M * s.u_M) / (s.d_S + s.d_M), rtol=1e-13)
    np.testing.assert_allclose(s.x_ME_goal, s.x_ME + DT * s.u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.x_WE_goal, _x(X_WM @ _X(s.x_ME_goal)), atol=1e-12)


def test_at_the_start_m_is_s(model):
    x_WS = np.array([0.32, -0.28, 0.64, 0.01, -0.02, 0.03])
    x_WT0 = np.array([0.55, -0.05, 0.38, 0.1, 0.05, 1.46])
    dual = _authors(model, x_WS, x_WT0, x_WS)
    np.testing.assert_allclose(dual.moving_frame(x_WT0), x_WS, atol=1e-12)
    x_WE = np.array([0.4, -0.2, 0.5, 0.1, 0.0, 0.5])
    s = dual.step(3, x_WE, x_WS, x_WT0)
    np.testing.assert_allclose(s.x_ME, s.x_SE, atol=1e-12)
    np.testing.assert_allclose(s.u_S_in_M, s.u_S, atol=1e-12)


def test_references_are_the_frames_trajectories_moved_once(model):
    """The end LQR's reference is the end frame's GMR moved by the target pose in M at
    t = 0 (the authors' inv_for_lintrans with the mirrored convention)."""
    x_WS = np.array([0.32, -0.28, 0.64, 0.01, -0.02, 0.03])
    x_WT0 = np.array([0.55, -0.05, 0.38, 0.1, 0.05, 1.46])
    x_ME0, x_MT0 = initial_poses_in_moving_frame(x_WS, x_WT0, x_WS)
    np.testing.assert_allclose(x_ME0, 0.0, atol=1e-15)
    for transform in ("proper", "mirrored"):
        dual = _authors(model, x_WS, x_WT0, x_WS, transform)
        mu_T, _ = model.frame_trajectory(1)
        np.testing.assert_allclose(dual.lqr_M.mu, decode_from_frame(mu_T, x_MT0, transform), atol=1e-12)
        np.testing.assert_allclose(dual.lqr_S.mu, model.frame_trajectory(0)[0], atol=1e-12)


def test_moved_frame_trajectory_is_gmr_then_the_transform(model):
    x = np.array([0.2, 0.27, -0.26, 0.1, -0.05, 1.46])
    mu, sigma = model.frame_trajectory(1, covariance="moment_matched")
    for transform in ("proper", "mirrored"):
        m2, s2 = model.moved_frame_trajectory(1, x, transform, "moment_matched")
        R = rpy_to_matrix(x[3:]) if transform == "proper" else rpy_to_matrix(x[3:]).T
        A = np.eye(6)
        A[:3, :3] = R
        np.testing.assert_allclose(m2, decode_from_frame(mu, x, transform), atol=1e-12)
        np.testing.assert_allclose(s2, A @ sigma @ A.T, rtol=1e-10, atol=1e-15)


def test_bad_configurations_are_one_clear_error(model):
    a = finite_horizon_lqr(*model.frame_trajectory(0), DT, RHO)
    b = finite_horizon_lqr(*model.frame_trajectory(1, t=np.linspace(0, 100, 50)), DT, RHO)
    with pytest.raises(ValueError, match="must share the horizon and dt, got N = 96, 50"):
        MovingFrameDualLqr(a, b, np.zeros(6))
    with pytest.raises(ValueError, match="x_TM must be a finite pose vector"):
        MovingFrameDualLqr(a, a, np.zeros(3))


def test_the_convention_kernels_do_not_import_pydrake():
    import subprocess
    import sys

    code = "import sys, drake_duallqr.control.authors_dual, drake_duallqr.control.timing, drake_duallqr.ur5e.ik; print('pydrake' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
