"""The run-time conventions in the controllers and the GMR source (FixValue inputs,
outputs against independent maths): each switch changes what it should, and nothing
when it cannot matter."""

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from drake_duallqr.control.authors_dual import MovingFrameDualLqr
from drake_duallqr.control.lqr import FiniteHorizonLqr, finite_horizon_lqr
from drake_duallqr.control.timing import authors_step_index
from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.gaussians import gmr
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm
from drake_duallqr.poses import compose_pose, pose_difference, relative_pose
from drake_duallqr.systems.frame_lqr import FrameLqrController
from drake_duallqr.systems.gmr_source import GmrTrajectorySource
from drake_duallqr.systems.inf_lqr import InfLqrController
from drake_duallqr.systems.moving_frame_dual import MovingFrameDualLqrController

X_WS = np.array([0.32, -0.28, 0.64, 0.0, 0.01, 0.0])
X_WT = np.array([0.53, -0.01, 0.38, 0.1, -0.05, 1.46])
X_WE = np.array([0.4, -0.2, 0.5, 0.05, 0.0, 0.5])


@pytest.fixture(scope="module")
def model():
    return fit_tpgmm(demonstrations_from_table(generate_demonstrations(6, seed=2), n_samples=30), n_components=3)


def _lqr(n=30, seed=0):
    rng = np.random.default_rng(seed)
    mu = np.cumsum(rng.normal(0, 0.02, (n, 6)), axis=0)
    L = rng.normal(0, 0.05, (n, 6, 6))
    return finite_horizon_lqr(mu, L @ np.swapaxes(L, 1, 2) + 1e-3 * np.eye(6), dt=1 / 6, rho=0.0)


def _eval(sys, t, *inputs):
    """A Context of ``sys`` at ``t`` with ``inputs``, ``(port, value)`` pairs, fixed."""
    ctx = sys.CreateDefaultContext()
    ctx.SetTime(t)
    for port, value in inputs:
        port.FixValue(ctx, value)
    return ctx


def _frame_lqr_inputs(sys, x_WE, x_WF):
    return (sys.get_x_WE_input_port(), x_WE), (sys.get_x_WF_input_port(), x_WF)


def _inf_lqr_inputs(sys, x_WE, x_WS, x_WT):
    return (sys.get_x_WE_input_port(), x_WE), (sys.get_x_WF_input_port(0), x_WS), (sys.get_x_WF_input_port(1), x_WT)


def _R(x):
    return Rotation.from_euler("xyz", x[3:]).as_matrix()  # extrinsic x-y-z = sxyz


# ------------------------------------------------------------------ frame transform
def test_frame_lqr_mirrored_turns_positions_by_the_transposed_rotation():
    lqr = _lqr()
    sys = FrameLqrController(lqr, 6.0, transform="mirrored")
    for k in (0, 7, 29):
        ctx = _eval(sys, k / 6.0, *_frame_lqr_inputs(sys, X_WE, X_WT))
        R = _R(X_WT)
        x_F = np.r_[R @ (X_WE[:3] - X_WT[:3]), X_WE[3:] - X_WT[3:]]  # the authors' transform_matrix_3D
        u_F = lqr.control(k, x_F, wrap_angles=True)
        np.testing.assert_allclose(sys.get_u_W_output_port().Eval(ctx), np.r_[R.T @ u_F[:3], u_F[3:]], atol=1e-12)
        A = scipy.linalg.block_diag(R.T, np.eye(3))  # inv_for_lintrans: blockdiag(R^-1, I3)
        np.testing.assert_allclose(sys.get_d_W_output_port().Eval(ctx), np.diag(A @ lqr.Q[k] @ A.T), rtol=1e-12)


def test_frame_lqr_mirrored_is_proper_for_a_frame_without_rotation():
    lqr, x_WF = _lqr(), np.r_[X_WT[:3], 0.0, 0.0, 0.0]
    outs = []
    for transform in ("proper", "mirrored"):
        sys = FrameLqrController(lqr, 6.0, transform=transform)
        ctx = _eval(sys, 5 / 6.0, *_frame_lqr_inputs(sys, X_WE, x_WF))
        outs.append((sys.get_u_W_output_port().Eval(ctx).copy(), sys.get_d_W_output_port().Eval(ctx).copy()))
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])


def _product_gmr_by_hand(model, x_frames, t, transform, covariance):
    """Explicit inverses, scipy rotations and the mixture's moments, no package kernel."""
    K = model.n_components
    lam, eta = np.zeros((K, 7, 7)), np.zeros((K, 7))
    for j, x in enumerate(x_frames):
        R = _R(x)
        A = scipy.linalg.block_diag(1.0, R if transform == "proper" else R.T, np.eye(3))
        b = np.r_[0.0, x]
        m, c = model.marginal(j)
        for i in range(K):
            P = np.linalg.inv(A @ c[i] @ A.T)
            lam[i] += P
            eta[i] += P @ (A @ m[i] + b)
    covs = np.linalg.inv(lam)
    means = np.einsum("kab,kb->ka", covs, eta)
    w = model.priors * np.exp(-0.5 * (t - means[:, 0]) ** 2 / covs[:, 0, 0]) / np.sqrt(covs[:, 0, 0])
    h = w / w.sum()
    cm = means[:, 1:] + (t - means[:, 0])[:, None] * covs[:, 1:, 0] / covs[:, 0, 0][:, None]
    cc = covs[:, 1:, 1:] - np.einsum("ko,kp->kop", covs[:, 1:, 0], covs[:, 1:, 0]) / covs[:, 0, 0][:, None, None]
    mu = h @ cm
    if covariance == "paper":
        return mu, np.einsum("k,kop->op", h, cc)
    return mu, np.einsum("k,kop->op", h, cc + np.einsum("ko,kp->kop", cm, cm)) - np.outer(mu, mu)  # E[xx'] - mu mu'


@pytest.mark.parametrize(
    "transform, covariance", [("mirrored", "paper"), ("proper", "moment_matched"), ("mirrored", "moment_matched")]
)
def test_inf_lqr_reference_and_command_under_the_conventions(model, transform, covariance):
    rate, n, rho, k = 6.0, 30, -0.5, 12
    sys = InfLqrController(model, rate, n, rho, transform=transform, covariance=covariance)
    ctx = _eval(sys, k / rate, *_inf_lqr_inputs(sys, X_WE, X_WS, X_WT))
    mu, sigma = _product_gmr_by_hand(model, (X_WS, X_WT), np.linspace(0, 100, n)[k], transform, covariance)
    got_mu, got_sigma = sys.reference(ctx)
    np.testing.assert_allclose(got_mu, mu, atol=1e-9)
    np.testing.assert_allclose(got_sigma, sigma, rtol=1e-7, atol=1e-12)
    dt, R = 1 / rate, 10**rho * np.eye(6)
    P = scipy.linalg.solve_discrete_are(np.eye(6), dt * np.eye(6), np.linalg.inv(sigma), R)
    K = np.linalg.solve(R + dt**2 * P, dt * P)
    np.testing.assert_allclose(sys.get_u_W_output_port().Eval(ctx), K @ pose_difference(mu, X_WE), rtol=1e-6, atol=1e-8)
    paper = InfLqrController(model, rate, n, rho)
    assert (
        np.max(
            np.abs(
                paper.get_u_W_output_port().Eval(_eval(paper, k / rate, *_inf_lqr_inputs(paper, X_WE, X_WS, X_WT)))
                - sys.get_u_W_output_port().Eval(ctx)
            )
        )
        > 1e-4
    )


def test_gmr_source_under_the_conventions(model):
    n, k = 30, 17
    sys = GmrTrajectorySource(model, 6.0, n, transform="mirrored", covariance="moment_matched")
    ctx = _eval(sys, k / 6.0, (sys.get_x_WF_input_port(0), X_WS), (sys.get_x_WF_input_port(1), X_WT))
    for j, x_F in enumerate((X_WS, X_WT)):
        mu, sigma = gmr(model.priors, *model.marginal(j), np.linspace(0, 100, n)[k], covariance="moment_matched")
        np.testing.assert_allclose(sys.get_sigma_F_output_port(j).Eval(ctx), sigma[0].ravel())
        R = _R(x_F)
        np.testing.assert_allclose(
            sys.get_mu_W_F_output_port(j).Eval(ctx),
            np.r_[R.T @ mu[0, :3] + x_F[:3], mu[0, 3:] + x_F[3:]],
            atol=1e-12,
        )
        A = scipy.linalg.block_diag(R.T, np.eye(3))
        np.testing.assert_allclose(
            sys.get_sd_W_F_output_port(j).Eval(ctx), np.sqrt(np.diag(A @ sigma[0] @ A.T)), rtol=1e-10
        )


# ------------------------------------------------------------------ time index
def test_the_authors_time_index_differs_exactly_where_its_rule_does():
    n = 30
    lqr = _lqr(n)
    paper, authors = FrameLqrController(lqr, 6.0), FrameLqrController(lqr, 6.0, time_index="authors")
    for j in range(n + 3):
        ctx_p, ctx_a = (_eval(s, j / 6.0, *_frame_lqr_inputs(s, X_WE, X_WT)) for s in (paper, authors))
        k = authors_step_index(j / 6.0, 6.0, n)
        assert authors.step(ctx_a) == k == min(j * (n - 2) // n, n - 2) and paper.step(ctx_p) == min(j, n - 1)
        u_p, u_a = paper.get_u_W_output_port().Eval(ctx_p), authors.get_u_W_output_port().Eval(ctx_a)
        ref = _eval(
            paper, k / 6.0, *_frame_lqr_inputs(paper, X_WE, X_WT)
        )  # the paper's controller at the authors' step
        np.testing.assert_array_equal(u_a, paper.get_u_W_output_port().Eval(ref))
        if j < n - 1:  # (the last two rows hold the same final mean)
            assert np.array_equal(u_p, u_a) == (k == j)


# ------------------------------------------------------------------ moving frame
def test_moving_frame_dual_is_the_kernel_step(model):
    n, rate, rho = 30, 6.0, 0.0
    sys = MovingFrameDualLqrController(
        model, rate, n, rho, transform="mirrored", covariance="moment_matched", time_index="authors"
    )
    ctx = _eval(
        sys,
        11 / rate,
        (sys.get_x_WE_input_port(), X_WE),
        (sys.get_x_WS_input_port(), X_WS),
        (sys.get_x_WT_input_port(), X_WT),
    )
    with pytest.raises(RuntimeError, match="not initialised"):
        sys.get_u_W_output_port().Eval(ctx)
    x_WT0 = compose_pose(X_WT, np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0]))  # the target at t = 0, rolled
    # The initialization event keeps the target it sees then; the run's gains follow from it.
    sys.get_x_WT_input_port().FixValue(ctx, x_WT0)
    sys.ExecuteInitializationEvents(ctx)
    np.testing.assert_array_equal(ctx.get_discrete_state(0).get_value(), x_WT0)
    np.testing.assert_array_equal(ctx.get_discrete_state(1).get_value(), X_WS)
    sys.get_x_WT_input_port().FixValue(ctx, X_WT)
    kernel = sys.kernel(ctx)
    # The kernel is the run's: computed once from the poses kept at initialization, not
    # again when an input changes (the start frame's source ticks at every step).
    sys.get_x_WS_input_port().FixValue(ctx, compose_pose(X_WS, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])))
    assert sys.kernel(ctx) is kernel
    sys.get_x_WS_input_port().FixValue(ctx, X_WS)
    # The end LQR's reference: the end frame moved by the target's pose in M = S at t = 0.
    ref_M = model.moved_frame_trajectory(
        1, relative_pose(X_WS, x_WT0), "mirrored", "moment_matched", np.linspace(0, 100, n)
    )
    np.testing.assert_array_equal(kernel.lqr_M.Kp, FiniteHorizonLqr.fit(*ref_M, 1 / rate, rho).Kp)
    step = MovingFrameDualLqr(kernel.lqr_S, kernel.lqr_M, kernel.x_TM).step(
        authors_step_index(11 / rate, rate, n), X_WE, X_WS, X_WT
    )
    u_W = sys.get_u_W_output_port().Eval(ctx)
    np.testing.assert_allclose(X_WE + u_W / rate, step.x_WE_goal, atol=1e-14)
    np.testing.assert_array_equal(sys.get_u_M_output_port().Eval(ctx), step.u)
    # M is S riding on the target: at t = 0 it is S.
    np.testing.assert_allclose(kernel.moving_frame(x_WT0), X_WS, atol=1e-12)
    with pytest.raises(ValueError, match="6 finite numbers"):
        sys.kernel_for(np.full(6, np.nan), X_WS)
    sys.get_x_WT_input_port().FixValue(ctx, np.full(6, np.nan))  # a target unknown at t = 0 is refused then
    with pytest.raises(ValueError, match="target pose at t = 0 must be 6 finite numbers"):
        sys.ExecuteInitializationEvents(ctx)
