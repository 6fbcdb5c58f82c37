import numpy as np
import pytest
import scipy.linalg

from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.gaussians import gmr
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm
from drake_duallqr.poses import pose_difference, task_parameters
from drake_duallqr.systems.inf_lqr import InfLqrController


@pytest.fixture(scope="module")
def model():
    return fit_tpgmm(demonstrations_from_table(generate_demonstrations(6, seed=2), n_samples=30), n_components=3)


def evaluate(sys, t, x_WE, x_WS, x_WT):
    ctx = sys.CreateDefaultContext()
    ctx.SetTime(t)
    sys.get_x_WE_input_port().FixValue(ctx, x_WE)
    sys.get_x_WF_input_port(0).FixValue(ctx, x_WS)
    sys.get_x_WF_input_port(1).FixValue(ctx, x_WT)
    return sys.get_u_W_output_port().Eval(ctx), sys.get_mu_W_output_port().Eval(ctx)


def test_output_is_pog_gmr_and_the_dare_gain(model):
    rate, n, rho = 6.0, 30, -0.5
    sys = InfLqrController(model, rate, n, rho)
    x_WS = np.array([0.32, -0.28, 0.64, 0.0, 0.0, 0.0])
    x_WT = np.array([0.53, -0.01, 0.38, 0.0, 0.0, 1.46])
    x_WE = np.array([0.4, -0.2, 0.5, 0.05, 0.0, 0.5])
    k = 12
    u, mu_W = evaluate(sys, k / rate, x_WE, x_WS, x_WT)
    # Independent path: explicit inverses and scipy's DARE.
    A, b = task_parameters(np.stack([x_WS, x_WT]))
    lam = np.zeros((model.n_components, 7, 7))
    eta = np.zeros((model.n_components, 7))
    for j in range(2):
        m, c = model.marginal(j)
        for i in range(model.n_components):
            Pi = np.linalg.inv(A[j] @ c[i] @ A[j].T)
            lam[i] += Pi
            eta[i] += Pi @ (A[j] @ m[i] + b[j])
    covs = np.linalg.inv(lam)
    means = np.einsum("kab,kb->ka", covs, eta)
    mu, sigma = gmr(model.priors, means, covs, np.linspace(0, 100, n)[k])
    np.testing.assert_allclose(mu_W, mu[0], atol=1e-9)
    dt = 1 / rate
    Q = np.linalg.inv(sigma[0])
    R = 10**rho * np.eye(6)
    P = scipy.linalg.solve_discrete_are(np.eye(6), dt * np.eye(6), Q, R)
    K = np.linalg.solve(R + dt**2 * P, dt * P)
    np.testing.assert_allclose(u, K @ pose_difference(mu[0], x_WE), rtol=1e-6, atol=1e-8)


def test_reference_starts_at_the_start_frame(model):
    sys = InfLqrController(model, 6.0, 30, 0.0)
    x_WS = np.array([0.32, -0.28, 0.64, 0.0, 0.0, 0.0])
    x_WT = np.array([0.53, -0.01, 0.38, 0.0, 0.0, 1.46])
    _, mu0 = evaluate(sys, 0.0, x_WS, x_WS, x_WT)
    np.testing.assert_allclose(mu0[:3], x_WS[:3], atol=0.02)
    _, mu_end = evaluate(sys, 100.0, x_WS, x_WS, x_WT)
    np.testing.assert_allclose(mu_end[:3], x_WT[:3], atol=0.03)


def test_frame_names_must_match_the_model(model):
    with pytest.raises(ValueError, match="frame names"):
        InfLqrController(model, 6.0, 30, 0.0, frame_names=("S",))
