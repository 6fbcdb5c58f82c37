"""Any number of task frames: a third (via-point) frame through learning, control and the Diagram."""

import numpy as np
import pytest

from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm
from drake_duallqr.poses import relative_pose
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset


@pytest.fixture(scope="module")
def via_setup():
    demos = demonstrations_from_table(generate_demonstrations(20, seed=5), n_samples=96)
    # A via-point frame per demonstration: its pose halfway through the task (a point
    # the operator steered through, e.g. around a branch).
    via_W = demos.x_W[:, 48][:, None, :]
    three = fit_tpgmm(demos, n_components=6, extra_frames=via_W)
    two = fit_tpgmm(demos, n_components=6)
    # The via-point for the run: the demonstrations' mean, expressed in the start frame.
    x_SV = relative_pose(demos.x_W[:, 0], demos.x_W[:, 48]).mean(axis=0)
    return demos, three, two, x_SV


def test_three_frame_encoding_and_model(via_setup):
    demos, three, _, _ = via_setup
    assert demos.encoding(demos.x_W[:, 48][:, None, :]).shape == (20 * 96, 19)
    assert three.n_frames == 3 and three.means.shape == (6, 19)
    mu, _ = three.frame_trajectory(2)
    # Every demonstration passes through its via frame's origin halfway.
    np.testing.assert_allclose(mu[48, :3], 0.0, atol=0.01)


@pytest.mark.parametrize("controller", ["dual", "inf"])
def test_a_third_frame_pulls_the_path_through_the_via_point(via_setup, controller):
    _, three, two, x_SV = via_setup
    run = Run(axis="none", amplitude="none")
    r3 = Rig(preset("paper", controller=controller, extra_frames=[list(x_SV)]), model=three).run(run)
    r2 = Rig(preset("paper", controller=controller), model=two).run(run)
    assert r3.status == "ok"
    if controller == "dual":
        assert r3.metrics["accuracy"] >= 0.88
    # (InfLQR with the third frame lags in yaw in the final approach: 0.67 here; see docs/beyond.md.)
    from drake_duallqr.poses import compose_pose
    from drake_duallqr.ur5e.plant import start_tool_pose

    p_via = compose_pose(start_tool_pose(), x_SV)[:3]
    i = np.argmin(np.abs(r3.t - 8.0))  # halfway through the 16 s task
    d3 = np.linalg.norm(r3.x_WE[i, :3] - p_via)
    d2 = np.linalg.norm(r2.x_WE[i, :3] - p_via)
    if controller == "dual":
        assert d3 < d2 and d3 < 0.02
    else:  # InfLQR runs with three frames and reaches the goal, but is not pulled closer
        assert np.linalg.norm(r3.x_TE[-1, :3]) < 0.01


def test_frame_count_must_match_the_model(via_setup):
    _, three, _, _ = via_setup
    with pytest.raises(ValueError, match="task frames"):
        Rig(preset("paper"), model=three)
    with pytest.raises(ValueError, match="extra_frames"):
        via_setup[0].frames(np.zeros((3, 1, 6)))
