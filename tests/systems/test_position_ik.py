"""PositionIk: the authors' position-level IK, solved to convergence and applied at once."""

import numpy as np
import pytest

from drake_duallqr.poses import compose_pose, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.position_ik import PositionIk
from drake_duallqr.ur5e.ik import pose_error, solve_ik
from drake_duallqr.ur5e.plant import arm_plant, start_tool_pose, tool_frame


@pytest.fixture(scope="module")
def plant():
    return arm_plant()


def drake_tool_pose(plant, q):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    return tool_frame(plant).CalcPoseInWorld(ctx).GetAsMatrix4()


def step(ik, q, x_goal):
    ctx = ik.CreateDefaultContext()
    ik.SetPositions(ctx, q)
    ik.get_X_AE_desired_input_port().FixValue(ctx, to_rigid_transform(x_goal))
    ctx.get_mutable_discrete_state().SetFrom(ik.EvalUniquePeriodicDiscreteUpdate(ctx))
    return ctx, ik.get_output_port().Eval(ctx).copy()


def test_one_step_puts_the_tool_on_the_goal_within_the_solvers_tolerance(plant):
    """E = e'e / 2 < 1e-6 (the authors' ik_LM tolerance) on Drake's own forward
    kinematics, in one step, however far the goal: no velocity limit."""
    ik = PositionIk(1.0 / 6.0)
    x_goal = compose_pose(start_tool_pose(), np.array([0.15, 0.2, -0.2, 0.1, -0.1, 0.8]))
    ctx, q = step(ik, START_Q, x_goal)
    e = pose_error(drake_tool_pose(plant, q), to_rigid_transform(x_goal).GetAsMatrix4())
    assert 0.5 * float(e @ e) < 1e-6 and np.max(np.abs(q - START_Q)) > 0.3
    np.testing.assert_array_equal(
        q, solve_ik(to_rigid_transform(x_goal).GetAsMatrix4(), START_Q).q
    )  # the kernel's answer, seeded with the joints
    assert ik.failures(ctx) == 0
    event = ik.GetUniquePeriodicDiscreteUpdateAttribute()
    assert event.period_sec() == pytest.approx(1.0 / 6.0) and event.offset_sec() == 0.0


def test_a_failed_solve_is_applied_and_counted_as_the_authors_code_did():
    ik = PositionIk(0.1, offset_s=0.02, max_searches=2)
    far = np.array([3.0, 0.0, 0.5, 0.0, 0.0, 0.0])  # out of reach
    ctx, q = step(ik, START_Q, far)
    np.testing.assert_array_equal(q, solve_ik(to_rigid_transform(far).GetAsMatrix4(), START_Q, max_searches=2).q)
    assert ik.failures(ctx) == 1 and ik.GetUniquePeriodicDiscreteUpdateAttribute().offset_sec() == 0.02
    with pytest.raises(ValueError, match="period_s > 0"):
        PositionIk(0.0)


def test_the_joints_start_at_the_robot_state_input():
    ik = PositionIk(1.0 / 6.0)
    context = ik.CreateDefaultContext()
    context.SetDiscreteState(1, np.ones(1))  # a failure counted
    ik.ExecuteInitializationEvents(context)  # not connected: the state stays
    assert ik.failures(context) == 1
    ik.get_robot_state_input_port().FixValue(context, np.r_[START_Q, np.ones(6)])
    ik.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(ik.get_output_port().Eval(context), START_Q)
    assert ik.failures(context) == 0
