"""The UR5e in Drake (drake_duallqr/ur5e/plant.py): ur5e.urdf welded at the base pose, its
masses, limits and tool frame, the start pose and the goals it reaches."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from drake_duallqr import models as M
from drake_duallqr.poses import relative_pose, to_rigid_transform
from drake_duallqr.protocol import CENTRAL_GOAL, GOALS, START_Q
from drake_duallqr.ur5e.constants import (
    CUP_LENGTH,
    R_TOOL0_TOOL,
    REFLECTED_INERTIA,
    UR5E_EFFORT_LIMITS,
    UR5E_JOINT_NAMES,
    UR5E_LINK_MASSES,
    UR5E_LINK_NAMES,
    X_W_BASE,
)
from drake_duallqr.ur5e.kinematics import forward_kinematics
from drake_duallqr.ur5e.plant import (
    DIRECTIVES,
    add_ur5e,
    arm_plant,
    base_weld,
    goal_world_pose,
    start_tool_pose,
    tool_frame,
    ur5e_directives,
)


def _rotation_angle(R_a, R_b):
    return AngleAxis((R_a.inverse() @ R_b).matrix()).angle()


# ------------------------------------------------------------------- the base


def test_base_welded_at_rz_pi(arm):
    """The weld is X_W_BASE, which is Drake's own Rz(pi) to the bit."""
    plant, instance, context = arm
    X_WB = plant.GetFrameByName("base", instance).CalcPoseInWorld(context)
    np.testing.assert_array_equal(X_WB.GetAsMatrix4(), X_W_BASE)
    np.testing.assert_array_equal(RigidTransform(RotationMatrix.MakeZRotation(np.pi)).GetAsMatrix4(), X_W_BASE)


# ------------------------------------------------------------------- dynamics


def test_masses_limits_actuators(arm):
    plant, instance, context = arm
    for name, mass in zip(UR5E_LINK_NAMES, UR5E_LINK_MASSES):
        assert plant.GetBodyByName(name, instance).default_mass() == pytest.approx(mass)
    assert plant.GetBodyByName("suction_cup", instance).default_mass() == pytest.approx(0.1)
    assert plant.num_positions(instance) == 6
    for name in UR5E_JOINT_NAMES:
        j = plant.GetJointByName(name, instance)
        np.testing.assert_allclose(j.position_lower_limits(), [-2 * np.pi])
        np.testing.assert_allclose(j.position_upper_limits(), [2 * np.pi])
        np.testing.assert_allclose(j.velocity_lower_limits(), [-np.pi])
        np.testing.assert_allclose(j.velocity_upper_limits(), [np.pi])
    assert plant.num_actuators(instance) == 6
    actuated = {}
    for idx in plant.GetJointActuatorIndices(instance):
        act = plant.get_joint_actuator(idx)
        actuated[act.joint().name()] = act.effort_limit()
    assert actuated == dict(zip(UR5E_JOINT_NAMES, UR5E_EFFORT_LIMITS))


def test_inertias_physically_valid(arm):
    plant, instance, context = arm
    for idx in plant.GetBodyIndices(instance):
        body = plant.get_body(idx)
        M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
        assert M_BBo_B.IsPhysicallyValid(), body.name()
        if body.default_mass() > 0:
            # com within 0.5 m of the link frame origin (plausibility)
            assert np.linalg.norm(M_BBo_B.get_com()) < 0.5, body.name()


# --------------------------------------------------------------- end effector


def test_tool_frame_at_cup_mouth(arm):
    plant, instance, context = arm
    tool0 = plant.GetFrameByName("tool0", instance)
    tool = tool_frame(plant, instance)
    assert tool.name() == "tool"
    X_tool0_tool = plant.CalcRelativeTransform(context, tool0, tool)
    np.testing.assert_allclose(X_tool0_tool.translation(), [0, 0, CUP_LENGTH], atol=1e-12)
    np.testing.assert_allclose(X_tool0_tool.rotation().matrix(), R_TOOL0_TOOL, atol=1e-12)
    # the cup (tool0's +z) points along -Y_tool
    z_tool0_in_tool = X_tool0_tool.rotation().inverse() @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(z_tool0_in_tool, [0, -1, 0], atol=1e-12)


def test_start_tool_pose_conventions():
    x_WS = start_tool_pose()
    assert x_WS.shape == (6,)
    assert np.all(np.abs(x_WS[3:]) < 0.05), x_WS
    # agrees with the numpy DH chain: X_W_tool = Rz(pi) X_base_tool0 X_tool0_tool
    X = forward_kinematics(START_Q)
    np.testing.assert_allclose(x_WS[:3], X[:3, 3], atol=1e-9)
    np.testing.assert_allclose(RollPitchYaw(RotationMatrix(X[:3, :3])).vector(), x_WS[3:], atol=1e-9)
    # the cached value cannot be mutated through the returned array
    x_WS[0] += 1.0
    assert start_tool_pose()[0] == pytest.approx(x_WS[0] - 1.0)


def test_goal_world_pose_is_exact_composition():
    x_WT = goal_world_pose(CENTRAL_GOAL)
    np.testing.assert_allclose(relative_pose(start_tool_pose(), x_WT), CENTRAL_GOAL, atol=1e-12)


def test_the_arm_comes_from_the_model_directives_file():
    """models/scene.dmd.yaml adds ur5e.urdf from the project's own package (offline) and
    welds its base at X_W_BASE; a plant made from the file alone is the arm plant, to the bit."""
    add, weld = (d.add_model or d.add_weld for d in LoadModelDirectives(M.model_path(DIRECTIVES)).directives)
    assert (add.name, add.file) == ("ur5e", f"package://{M.MODELS_PACKAGE}/ur5e.urdf")
    assert (weld.parent, weld.child) == ("world", "ur5e::base")
    np.testing.assert_array_equal(weld.X_PC.GetDeterministicValue().GetAsMatrix4(), X_W_BASE)
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    M.register_models_package(parser)
    ProcessModelDirectives(LoadModelDirectives(M.model_path(DIRECTIVES)), plant, parser)
    plant.Finalize()
    rng = np.random.default_rng(0)
    for q in [START_Q, *rng.uniform(-3.0, 3.0, (5, 6))]:
        poses = []
        for p in (plant, arm_plant()):
            context = p.CreateDefaultContext()
            p.SetPositions(context, q)
            poses.append(tool_frame(p).CalcPoseInWorld(context).GetAsMatrix4())
        np.testing.assert_array_equal(*poses)


def test_a_caller_sets_the_base_weld_of_the_directives():
    base_pose = [0.1, -0.2, 0.3, 0.0, 0.0, 0.5]
    X_W_base = base_weld(base_pose)
    plant = MultibodyPlant(0.0)
    instance = add_ur5e(plant, base_pose=base_pose)
    plant.Finalize()
    X = plant.GetFrameByName("base", instance).CalcPoseInWorld(plant.CreateDefaultContext())
    np.testing.assert_allclose(X.GetAsMatrix4(), X_W_base.GetAsMatrix4(), atol=1e-15)
    # the file is unchanged: the next arm is at X_W_BASE again
    weld = ur5e_directives().directives[1].add_weld
    np.testing.assert_array_equal(weld.X_PC.GetDeterministicValue().GetAsMatrix4(), X_W_BASE)


# -------------------------------------------------------------- reachability


def _solve_ik(plant, instance, x_WT):
    E = tool_frame(plant, instance)
    X = to_rigid_transform(x_WT)
    ik = InverseKinematics(plant)
    ik.AddPositionConstraint(E, np.zeros(3), plant.world_frame(), X.translation(), X.translation())
    ik.AddOrientationConstraint(plant.world_frame(), X.rotation(), E, RotationMatrix(), 0.0)
    prog = ik.get_mutable_prog()
    q = ik.q()
    prog.AddQuadraticErrorCost(np.eye(6), START_Q, q)  # stay near the start posture
    prog.SetInitialGuess(q, START_Q)
    result = Solve(prog)
    return result, result.GetSolution(q)


@pytest.mark.parametrize("name", list(GOALS))
def test_goals_reachable(arm, name):
    plant, instance, context = arm
    x_WT = goal_world_pose(GOALS[name])
    result, q = _solve_ik(plant, instance, x_WT)
    assert result.is_success(), (name, result.get_solution_result())
    plant.SetPositions(context, instance, q)
    X_WE = tool_frame(plant, instance).CalcPoseInWorld(context)
    X_WT = to_rigid_transform(x_WT)
    assert np.linalg.norm(X_WE.translation() - X_WT.translation()) < 1e-3
    assert _rotation_angle(X_WE.rotation(), X_WT.rotation()) < 0.01
    assert np.all(np.abs(q) <= 2 * np.pi)


# ------------------------------------------------------------- the shared plant


def test_the_arm_plant_is_built_once_finalised_and_arm_only():
    plant = arm_plant()
    assert arm_plant() is plant and plant.is_finalized() and plant.time_step() == 0.0
    assert plant.num_model_instances() == 3 and plant.num_positions() == 6  # world, default, ur5e
    assert not plant.geometry_source_is_registered()


def test_the_reflected_inertia_plant_differs_only_in_its_rotor_inertia():
    plain, reflected = arm_plant(), arm_plant(reflected_inertia=True)
    assert reflected is not plain and arm_plant(True) is reflected
    cp, cr = plain.CreateDefaultContext(), reflected.CreateDefaultContext()
    by_joint = dict(zip(UR5E_JOINT_NAMES, REFLECTED_INERTIA))
    for index in reflected.GetJointActuatorIndices():
        actuator = reflected.get_joint_actuator(index)
        assert actuator.rotor_inertia(cr) == by_joint[actuator.joint().name()]
        assert plain.get_joint_actuator(index).rotor_inertia(cp) == 0.0
    for plant, context in ((plain, cp), (reflected, cr)):
        plant.SetPositions(context, START_Q)
    np.testing.assert_array_equal(
        tool_frame(plain).CalcPoseInWorld(cp).GetAsMatrix4(), tool_frame(reflected).CalcPoseInWorld(cr).GetAsMatrix4()
    )
    M_plain, M_reflected = plain.CalcMassMatrix(cp), reflected.CalcMassMatrix(cr)
    np.testing.assert_allclose(np.diag(M_reflected - M_plain), REFLECTED_INERTIA, atol=1e-12)


def test_two_diagrams_step_the_differential_ik_of_one_shared_plant():
    """Drake's integrator keeps a reference to the plant and its own Context per Diagram
    Context: two Diagrams on the one arm_plant() step as one Diagram does alone."""
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.inverse_kinematics import (
        DifferentialInverseKinematicsIntegrator,
        DifferentialInverseKinematicsParameters,
    )
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource

    plant = arm_plant()
    goal = to_rigid_transform(goal_world_pose(GOALS[next(iter(GOALS))]))

    def run():
        builder = DiagramBuilder()
        params = DifferentialInverseKinematicsParameters(6, 6)
        params.set_nominal_joint_position(START_Q)
        ik = builder.AddSystem(DifferentialInverseKinematicsIntegrator(plant, tool_frame(plant), 0.1, params))
        source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(goal)))
        builder.Connect(source.get_output_port(), ik.GetInputPort("X_AE_desired"))
        diagram = builder.Build()
        simulator = Simulator(diagram)
        ik.SetPositions(ik.GetMyMutableContextFromRoot(simulator.get_mutable_context()), START_Q)
        return simulator, ik

    (s1, ik1), (s2, ik2) = run(), run()
    s1.AdvanceTo(0.5)
    s2.AdvanceTo(0.25)
    s1.AdvanceTo(1.0)
    s2.AdvanceTo(1.0)
    q1 = ik1.get_output_port().Eval(ik1.GetMyContextFromRoot(s1.get_context()))
    q2 = ik2.get_output_port().Eval(ik2.GetMyContextFromRoot(s2.get_context()))
    np.testing.assert_array_equal(q1, q2)
    assert np.max(np.abs(q1 - START_Q)) > 1e-3
