import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_duallqr import models as M
from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.scene_positions import ScenePositions
from drake_duallqr.ur5e.plant import add_ur5e, start_tool_pose, tool_frame


def test_positions_put_the_arm_and_the_apples_target_where_the_inputs_say():
    plant = MultibodyPlant(0.0)
    add_ur5e(plant)
    apple = M.add_free_apple(plant)
    plant.Finalize()
    target = M.target_frame(plant, apple)
    sys = ScenePositions(target.GetFixedPoseInBodyFrame().inverse())
    ctx = sys.CreateDefaultContext()
    x_WT = np.array([0.5, -0.05, 0.4, 0.1, -0.05, 1.4])
    sys.get_q_input_port().FixValue(ctx, START_Q)
    sys.get_x_WT_input_port().FixValue(ctx, x_WT)
    q = sys.get_positions_output_port().Eval(ctx)
    assert q.shape == (plant.num_positions(),) == (13,)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    np.testing.assert_allclose(from_rigid_transform(target.CalcPoseInWorld(pc)), x_WT, atol=1e-12)
    np.testing.assert_allclose(
        from_rigid_transform(tool_frame(plant).CalcPoseInWorld(pc)), start_tool_pose(), atol=1e-12
    )
