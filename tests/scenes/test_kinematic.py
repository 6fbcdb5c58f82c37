"""Tests of drake_duallqr.scenes.kinematic (the paper's world) and scenes.ur5e's builder helper."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsIntegrator
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_duallqr.poses import compose_pose, relative_pose, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.scenario import KinematicArm, Run, ServoArm, Sinusoid, goal_pose, preset
from drake_duallqr.scenes.kinematic import KinematicScene
from drake_duallqr.scenes.ur5e import add_ur5e_diff_ik
from drake_duallqr.systems.diff_ik import DifferentialIk
from drake_duallqr.ur5e.plant import arm_plant, start_tool_pose, tool_frame

X_WS = start_tool_pose()


def _world(ik_rate_hz=6.0):
    scene = KinematicScene(preset("paper", arm=KinematicArm(ik_rate_hz=ik_rate_hz)))
    diagram = scene.diagram  # the scene is a Diagram with exported ports: simulated alone here
    simulator = Simulator(diagram)
    return scene, diagram, simulator, simulator.get_mutable_context()


def _eval(port, root):
    return port.Eval(port.get_system().GetMyContextFromRoot(root)).copy()


def test_reset_puts_the_arm_at_the_start_and_the_target_at_the_goal():
    scene, diagram, simulator, ctx = _world()
    x_rest = compose_pose(X_WS, goal_pose("x+"))
    osc = dict(x_WT_default=x_rest, axis="y", amplitude=0.1, frequency=1.0)
    scene.reset(ctx, Run(goal="x+"), osc)
    simulator.Initialize()  # the IK starts at the start state: its initialization event
    np.testing.assert_array_equal(_eval(scene.q, ctx), START_Q)
    np.testing.assert_allclose(_eval(scene.x_WE, ctx), X_WS, atol=1e-12)
    np.testing.assert_allclose(_eval(scene.x_WT, ctx), x_rest, atol=1e-12)
    ctx.SetTime(np.pi / 2)  # a quarter period: +0.1 m along the target's own y
    np.testing.assert_allclose(relative_pose(x_rest, _eval(scene.x_WT, ctx)), [0, 0.1, 0, 0, 0, 0], atol=1e-12)
    assert scene.monitor is None and scene.pressure is None and scene.grasped is None
    # The exported ports, by name: what every scene gives the station.
    names = [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())]
    assert names == ["q", "x_WE", "x_WT"] and diagram.get_input_port().get_name() == "X_WE_desired"
    np.testing.assert_array_equal(diagram.GetOutputPort("q").Eval(ctx), START_Q)


@pytest.mark.parametrize("ik", ["differential", "position"])
def test_the_start_configuration_is_a_parameter_the_ik_starts_from(ik):
    scene = KinematicScene(preset("paper", conventions={"ik": ik}))
    ctx = scene.diagram.CreateDefaultContext()
    q1 = START_Q + 0.1
    source = scene.start_state
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(ctx)).set_value(np.r_[q1, np.zeros(6)])
    scene.diagram.ExecuteInitializationEvents(ctx)
    np.testing.assert_array_equal(_eval(scene.q, ctx), q1)
    np.testing.assert_array_equal(_eval(scene.q, scene.diagram.CreateDefaultContext()), np.zeros(6))


def test_the_arm_follows_a_commanded_pose():
    scene, diagram, simulator, ctx = _world(ik_rate_hz=60.0)
    scene.reset(ctx, Run(), dict(x_WT_default=X_WS, axis="none", amplitude=0.0))
    goal = X_WS.copy()
    goal[:3] += [0.01, -0.01, 0.005]
    diagram.get_input_port().FixValue(ctx, AbstractValue.Make(to_rigid_transform(goal)))
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    np.testing.assert_allclose(_eval(scene.x_WE, ctx), goal, atol=1e-4)


def test_the_scene_refuses_a_servo_arm():
    with pytest.raises(ValueError, match="KinematicArm"):
        KinematicScene(preset("grasp", target=Sinusoid()))
    assert isinstance(preset("grasp").arm, ServoArm)


def test_add_ur5e_diff_ik_returns_the_system_it_added():
    plant = arm_plant()
    builder = DiagramBuilder()
    ik = add_ur5e_diff_ik(builder, plant, tool_frame(plant), 30.0, name="my_ik", offset_s=0.01)
    assert isinstance(ik, DifferentialIk)
    assert builder.GetSubsystemByName("my_ik") is ik
    event = ik.GetUniquePeriodicDiscreteUpdateAttribute()
    assert event.period_sec() == pytest.approx(1.0 / 30.0) and event.offset_sec() == 0.01
    np.testing.assert_array_equal(ik.get_parameters().get_nominal_joint_position(), START_Q)
    # On the control instants themselves: Drake's own integrator (the same steps, in C++).
    plain = add_ur5e_diff_ik(builder, plant, tool_frame(plant), 30.0, name="plain_ik")
    assert (
        isinstance(plain, DifferentialInverseKinematicsIntegrator)
        and plain.GetUniquePeriodicDiscreteUpdateAttribute().offset_sec() == 0.0
    )
