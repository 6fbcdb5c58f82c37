"""ToolPose against the numpy forward kinematics (drake_duallqr/ur5e/kinematics.py: UR's
DH table, the world's Rz(pi) base, the cup's fixed tool0 -> mouth offset) and scipy's
sxyz Euler angles."""

import numpy as np
from scipy.spatial.transform import Rotation

from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.tool_pose import ToolPose
from drake_duallqr.ur5e.kinematics import forward_kinematics
from drake_duallqr.ur5e.plant import arm_plant, tool_frame


def dh_tool_pose(q) -> np.ndarray:
    """x_WE (6,) from the DH chain, no Drake involved."""
    X = forward_kinematics(q)
    return np.concatenate([X[:3, 3], Rotation.from_matrix(X[:3, :3]).as_euler("xyz")])  # extrinsic x-y-z = sxyz


def _angles_close(a, b, atol):
    np.testing.assert_allclose(a[:3], b[:3], atol=atol)
    np.testing.assert_allclose(np.angle(np.exp(1j * (a[3:] - b[3:]))), 0.0, atol=atol)  # modulo 2 pi


def test_tool_pose_is_the_dh_forward_kinematics_of_the_input():
    plant = arm_plant()
    sys = ToolPose(plant, tool_frame(plant))
    ctx = sys.CreateDefaultContext()
    rng = np.random.default_rng(0)
    # The start configuration, and random ones away from the Euler singularity (|pitch| = pi/2).
    configs = [START_Q, START_Q + 0.3] + [
        q for q in rng.uniform(-np.pi, np.pi, (40, 6)) if abs(dh_tool_pose(q)[4]) < 1.4
    ][:20]
    assert len(configs) == 22
    for q in configs:
        sys.get_input_port().FixValue(ctx, q)
        # Same kinematics by two routes (measured agreement ~1e-15; 1e-9 leaves room).
        _angles_close(sys.get_output_port().Eval(ctx), dh_tool_pose(q), atol=1e-9)


def test_the_output_follows_the_input_not_a_stale_scratch_context():
    plant = arm_plant()
    sys = ToolPose(plant, tool_frame(plant))
    ctx, other = sys.CreateDefaultContext(), sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, START_Q)
    sys.get_input_port().FixValue(other, START_Q + 0.5)
    a = sys.get_output_port().Eval(ctx).copy()
    sys.get_output_port().Eval(other)
    sys.get_input_port().FixValue(ctx, START_Q)  # invalidates the cache: recomputed
    np.testing.assert_array_equal(sys.get_output_port().Eval(ctx), a)
    _angles_close(a, dh_tool_pose(START_Q), atol=1e-9)
