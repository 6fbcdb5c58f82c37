import numpy as np
import pytest

from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm
from drake_duallqr.poses import from_frame, rpy_to_matrix
from drake_duallqr.systems.gmr_source import GmrTrajectorySource


@pytest.fixture(scope="module")
def model():
    return fit_tpgmm(demonstrations_from_table(generate_demonstrations(5, seed=4), n_samples=30), n_components=3)


def test_outputs_are_the_gmr_at_the_current_step(model):
    sys = GmrTrajectorySource(model, rate_hz=6.0, n_steps=30)
    ctx = sys.CreateDefaultContext()
    x_WS = np.array([0.3, -0.3, 0.6, 0.0, 0.0, 0.1])
    x_WT = np.array([0.5, 0.0, 0.4, 0.0, 0.0, 1.4])
    sys.get_x_WF_input_port(0).FixValue(ctx, x_WS)
    sys.get_x_WF_input_port(1).FixValue(ctx, x_WT)
    k = 17
    ctx.SetTime(k / 6.0)
    t = np.linspace(0, 100, 30)
    for j, x_F in enumerate([x_WS, x_WT]):
        mu, sigma = model.frame_trajectory(j, t[k : k + 1])
        np.testing.assert_allclose(sys.get_mu_F_output_port(j).Eval(ctx), mu[0])
        np.testing.assert_allclose(sys.get_sigma_F_output_port(j).Eval(ctx), sigma[0].ravel())
        np.testing.assert_allclose(sys.get_mu_W_F_output_port(j).Eval(ctx), from_frame(mu[0], x_F))
        A = np.eye(6)
        A[:3, :3] = rpy_to_matrix(x_F[3:])
        np.testing.assert_allclose(sys.get_sd_W_F_output_port(j).Eval(ctx), np.sqrt(np.diag(A @ sigma[0] @ A.T)))


def test_start_frame_reference_starts_at_its_origin(model):
    sys = GmrTrajectorySource(model, rate_hz=6.0, n_steps=30)
    ctx = sys.CreateDefaultContext()
    np.testing.assert_allclose(sys.get_mu_F_output_port(0).Eval(ctx)[:3], 0.0, atol=0.02)
    with pytest.raises(ValueError, match="frame names"):
        GmrTrajectorySource(model, 6.0, 30, frame_names=("S",))
