"""DifferentialIk: Drake's differential-IK integrator step, on a grid that may be offset."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.diff_ik import DifferentialIk
from drake_duallqr.ur5e.plant import arm_plant, tool_frame


@pytest.fixture(scope="module")
def arm():
    return arm_plant()


def _params(plant, limits=True):
    p = DifferentialInverseKinematicsParameters(plant.num_positions(), plant.num_velocities())
    p.set_nominal_joint_position(START_Q)
    if limits:
        vmax = plant.GetVelocityUpperLimits()
        p.set_joint_velocity_limits((-0.2 * vmax, 0.2 * vmax))  # tight: the limits bind
    return p


def _goal(plant, dx):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, START_Q)
    X = tool_frame(plant).CalcPoseInWorld(ctx)
    return RigidTransform(RollPitchYaw(0.1, -0.05, 0.2).ToRotationMatrix() @ X.rotation(), X.translation() + dx)


def _trajectory(plant, ik, X_goal, times):
    b = DiagramBuilder()
    b.AddSystem(ik)
    src = b.AddSystem(ConstantValueSource(AbstractValue.Make(X_goal)))
    b.Connect(src.get_output_port(), ik.GetInputPort("X_AE_desired"))
    sim = Simulator(b.Build())
    ctx = sim.get_mutable_context()
    ik.SetPositions(ik.GetMyMutableContextFromRoot(ctx), START_Q)
    out = []
    for t in times:
        sim.AdvanceTo(t)
        out.append(ik.get_output_port().Eval(ik.GetMyContextFromRoot(ctx)).copy())
    return np.array(out)


@pytest.mark.parametrize("limits", [True, False])
def test_each_step_is_drakes_integrator_bit_for_bit(arm, limits):
    X_goal = _goal(arm, np.array([0.05, -0.08, 0.03]))
    times = np.arange(1, 25) / 6.0 + 1e-6
    drake = _trajectory(
        arm,
        DifferentialInverseKinematicsIntegrator(arm, tool_frame(arm), 1.0 / 6.0, _params(arm, limits)),
        X_goal,
        times,
    )
    ours = _trajectory(arm, DifferentialIk(arm, tool_frame(arm), 1.0 / 6.0, _params(arm, limits)), X_goal, times)
    assert np.max(np.abs(np.diff(drake, axis=0))) > 1e-3  # it moves
    np.testing.assert_array_equal(ours, drake)


def test_an_offset_grid_takes_the_same_steps_offset_later(arm):
    X_goal, d = _goal(arm, np.array([0.04, 0.02, -0.03])), 0.0123
    times = np.arange(0, 12) / 6.0 + 0.5e-3
    plain = _trajectory(arm, DifferentialIk(arm, tool_frame(arm), 1.0 / 6.0, _params(arm)), X_goal, times)
    offset = _trajectory(
        arm, DifferentialIk(arm, tool_frame(arm), 1.0 / 6.0, _params(arm), offset_s=d), X_goal, times + d
    )
    np.testing.assert_array_equal(offset, plain)
    early = _trajectory(
        arm, DifferentialIk(arm, tool_frame(arm), 1.0 / 6.0, _params(arm), offset_s=d), X_goal, [d - 1e-4]
    )
    np.testing.assert_array_equal(early[0], START_Q)  # nothing before the first arrival
    with pytest.raises(ValueError, match="offset_s >= 0"):
        DifferentialIk(arm, tool_frame(arm), 1.0 / 6.0, _params(arm), offset_s=-1.0)


@pytest.mark.parametrize("offset_s", [0.0, 0.01])
def test_the_positions_start_at_the_robot_state_input_as_drakes_integrator(arm, offset_s):
    # (The IK of the scenes, by the grid's offset: Drake's integrator, or this system.)
    from drake_duallqr.scenes.ur5e import add_ur5e_diff_ik

    ik = add_ur5e_diff_ik(DiagramBuilder(), arm, tool_frame(arm), 6.0, offset_s=offset_s)
    assert isinstance(ik, DifferentialIk) == (offset_s > 0.0)
    context = ik.CreateDefaultContext()
    ik.SetPositions(context, np.zeros(6))
    ik.GetInputPort("X_AE_desired").FixValue(context, AbstractValue.Make(_goal(arm, np.zeros(3))))
    ik.ExecuteInitializationEvents(context)  # not connected: the state stays
    np.testing.assert_array_equal(ik.get_output_port().Eval(context), np.zeros(6))
    ik.GetInputPort("robot_state").FixValue(context, np.r_[START_Q, np.ones(6)])
    ik.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(ik.get_output_port().Eval(context), START_Q)
