import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_duallqr.models import START_Q, add_ur5e, start_tool_pose, tool_frame
from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.systems.tool_pose import ToolPose


def test_tool_pose_is_forward_kinematics_of_the_input():
    plant = MultibodyPlant(0.0)
    add_ur5e(plant)
    plant.Finalize()
    sys = ToolPose(plant, tool_frame(plant))
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, START_Q)
    np.testing.assert_allclose(sys.get_output_port().Eval(ctx), start_tool_pose(), atol=1e-12)
    q = START_Q + 0.3
    sys.get_input_port().FixValue(ctx, q)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    np.testing.assert_allclose(sys.get_output_port().Eval(ctx), from_rigid_transform(tool_frame(plant).CalcPoseInWorld(pc)), atol=1e-12)
