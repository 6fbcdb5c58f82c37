import numpy as np
import pytest

from drake_duallqr.control.lqr import finite_horizon_lqr
from drake_duallqr.poses import rpy_to_matrix, to_frame
from drake_duallqr.systems.frame_lqr import FrameLqrController


def make_lqr(n=12, seed=0):
    rng = np.random.default_rng(seed)
    mu = np.cumsum(rng.normal(0, 0.02, (n, 6)), axis=0)
    L = rng.normal(0, 0.05, (n, 6, 6))
    sigma = L @ np.swapaxes(L, 1, 2) + 1e-3 * np.eye(6)
    return finite_horizon_lqr(mu, sigma, dt=1 / 6, rho=0.0)


def eval_outputs(sys, t, x_WE, x_WF):
    ctx = sys.CreateDefaultContext()
    ctx.SetTime(t)
    sys.get_x_WE_input_port().FixValue(ctx, x_WE)
    sys.get_x_WF_input_port().FixValue(ctx, x_WF)
    return sys.get_u_W_output_port().Eval(ctx), sys.get_d_W_output_port().Eval(ctx)


def test_output_equals_the_control_maths_rotated_to_the_world():
    lqr = make_lqr()
    sys = FrameLqrController(lqr, rate_hz=6.0)
    x_WF = np.array([0.5, -0.1, 0.4, 0.05, -0.02, 1.4])
    x_WE = np.array([0.3, -0.2, 0.6, 0.0, 0.01, 0.2])
    for k in [0, 3, 11]:
        u_W, d_W = eval_outputs(sys, k / 6.0, x_WE, x_WF)
        x_F = to_frame(x_WE, x_WF)
        u_F = lqr.control(k, x_F, wrap_angles=True)
        R = rpy_to_matrix(x_WF[3:])
        np.testing.assert_allclose(u_W[:3], R @ u_F[:3], atol=1e-12)
        np.testing.assert_allclose(u_W[3:], u_F[3:], atol=1e-12)
        A = np.eye(6)
        A[:3, :3] = R
        np.testing.assert_allclose(d_W, np.diag(A @ lqr.Q[k] @ A.T), rtol=1e-12)


def test_step_index_follows_time_and_holds_after_the_end():
    lqr = make_lqr(n=5)
    sys = FrameLqrController(lqr, rate_hz=6.0)
    x = np.zeros(6)
    # Just below a control instant (floating point) counts as that instant.
    u_a, _ = eval_outputs(sys, 2 / 6.0 - 1e-12, x, x)
    np.testing.assert_allclose(u_a, lqr.control(2, x, wrap_angles=True), atol=1e-12)
    u_end, _ = eval_outputs(sys, 100.0, x, x)
    np.testing.assert_allclose(u_end, lqr.control(4, x, wrap_angles=True), atol=1e-12)


def test_command_does_not_depend_on_the_frame_pose_representation():
    """A frame turned by 2 pi about z gives the same command."""
    lqr = make_lqr()
    sys = FrameLqrController(lqr, rate_hz=6.0)
    x_WF = np.array([0.5, -0.1, 0.4, 0.0, 0.0, 3.0])
    x_WE = np.array([0.3, -0.2, 0.6, 0.0, 0.0, -3.0])
    u1, _ = eval_outputs(sys, 0.5, x_WE, x_WF)
    u2, _ = eval_outputs(sys, 0.5, x_WE, x_WF - np.r_[0, 0, 0, 0, 0, 2 * np.pi])
    np.testing.assert_allclose(u1, u2, atol=1e-10)


def test_rejects_a_non_pose_lqr():
    lqr = finite_horizon_lqr(np.zeros((4, 2)), np.broadcast_to(np.eye(2), (4, 2, 2)), 0.1, 0.0)
    with pytest.raises(ValueError, match="6-D"):
        FrameLqrController(lqr, 6.0)
