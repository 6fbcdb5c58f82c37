import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant

from drake_duallqr import models as M
from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.frame_pose import FramePose
from drake_duallqr.ur5e.plant import add_ur5e, tool_frame


def _plant():
    plant = MultibodyPlant(1.0 / 1200.0)
    add_ur5e(plant)
    M.add_apple_pendulum(plant, np.array([0.3, 0.4, 0.2, 0.1, -0.2, 1.4]))
    plant.Finalize()
    return plant


@pytest.mark.parametrize("frame_name", ["tool", "target"])
def test_frame_pose_matches_the_plant_frame(frame_name):
    plant = _plant()
    frame = plant.GetFrameByName(frame_name)
    sys = FramePose(plant, frame, output_name="x_WX")
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, np.r_[START_Q + 0.2, 0.3])
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, plant.get_body_poses_output_port().Eval(pc))
    expected = from_rigid_transform(frame.CalcPoseInWorld(pc))
    np.testing.assert_allclose(sys.get_x_WF_output_port().Eval(ctx), expected, atol=1e-12)


def test_frame_pose_composes_the_fixed_offset():
    plant = _plant()
    frame = M.target_frame(plant)
    sys = FramePose(plant, frame)
    poses = [RigidTransform() for _ in range(plant.num_bodies())]
    X_WA = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), [1.0, 2.0, 3.0])
    poses[int(frame.body().index())] = X_WA
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, poses)
    # target is 0.04 m along the apple body's +Y, which Rz(pi/2) turns to -X_W.
    np.testing.assert_allclose(
        sys.get_output_port().Eval(ctx), [1.0 - M.APPLE_RADIUS, 2.0, 3.0, 0.0, 0.0, np.pi / 2], atol=1e-12
    )


def test_frame_pose_needs_a_finalised_plant():
    plant = MultibodyPlant(0.0)
    add_ur5e(plant)
    with pytest.raises(ValueError, match="finalised"):
        FramePose(plant, tool_frame(plant))
