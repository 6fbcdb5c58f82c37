"""Tests of the hand-written models and their loader (drake_duallqr.models)."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_duallqr import models as M
from drake_duallqr.poses import (
    from_rigid_transform,
    relative_pose,
    to_rigid_transform,
)
from drake_duallqr.protocol import CENTRAL_GOAL, GOALS


def _rotation_angle(R_a, R_b):
    return AngleAxis((R_a.inverse() @ R_b).matrix()).angle()


@pytest.fixture(scope="module")
def arm():
    plant = MultibodyPlant(0.0)
    instance = M.add_ur5e(plant)
    plant.Finalize()
    return plant, instance, plant.CreateDefaultContext()


def _apple_plant(X_WT_rest):
    plant = MultibodyPlant(0.0)
    instance = M.add_apple_pendulum(plant, X_WT_rest)
    plant.Finalize()
    return plant, instance, plant.CreateDefaultContext()


# ------------------------------------------------------------------------ files


def test_model_path_resolves_files():
    for name in ("ur5e.urdf", "apple_pendulum.sdf", "package.xml", "scene.dmd.yaml"):
        assert M.model_path(name).endswith(name)


def test_model_path_missing_raises():
    with pytest.raises(FileNotFoundError, match="no_such_model.urdf"):
        M.model_path("no_such_model.urdf")


# ------------------------------------------------------------------- kinematics


def test_fk_matches_dh(arm):
    plant, instance, context = arm
    base = plant.GetFrameByName("base", instance)
    tool0 = plant.GetFrameByName("tool0", instance)
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 6)
        plant.SetPositions(context, instance, q)
        X = plant.CalcRelativeTransform(context, base, tool0).GetAsMatrix4()
        T = M.dh_forward_kinematics(q)
        np.testing.assert_allclose(X[:3, 3], T[:3, 3], atol=1e-6)
        np.testing.assert_allclose(X[:3, :3], T[:3, :3], atol=1e-6)


def test_base_welded_at_rz_pi(arm):
    plant, instance, context = arm
    X_WB = plant.GetFrameByName("base", instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(
        X_WB.GetAsMatrix4(),
        RigidTransform(RotationMatrix.MakeZRotation(np.pi)).GetAsMatrix4(),
        atol=1e-12,
    )


# ------------------------------------------------------------------- dynamics


def test_masses_limits_actuators(arm):
    plant, instance, context = arm
    for name, mass in zip(M.UR5E_LINK_NAMES, M.UR5E_LINK_MASSES):
        assert plant.GetBodyByName(name, instance).default_mass() == pytest.approx(mass)
    assert plant.GetBodyByName("suction_cup", instance).default_mass() == pytest.approx(0.1)
    assert plant.num_positions(instance) == 6
    for name in M.UR5E_JOINT_NAMES:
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
    assert actuated == dict(zip(M.UR5E_JOINT_NAMES, M.UR5E_EFFORT_LIMITS))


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
    tool = M.tool_frame(plant, instance)
    assert tool.name() == "tool"
    X_tool0_tool = plant.CalcRelativeTransform(context, tool0, tool)
    np.testing.assert_allclose(X_tool0_tool.translation(), [0, 0, M.CUP_LENGTH], atol=1e-12)
    np.testing.assert_allclose(X_tool0_tool.rotation().matrix(), M.R_TOOL0_TOOL, atol=1e-12)
    # the cup (tool0's +z) points along -Y_tool
    z_tool0_in_tool = X_tool0_tool.rotation().inverse() @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(z_tool0_in_tool, [0, -1, 0], atol=1e-12)


def test_start_tool_pose_conventions():
    x_WS = M.start_tool_pose()
    assert x_WS.shape == (6,)
    assert np.all(np.abs(x_WS[3:]) < 0.05), x_WS
    # agrees with the numpy DH chain: X_W_tool = Rz(pi) X_base_tool0 X_tool0_tool
    X_tool0_tool = np.eye(4)
    X_tool0_tool[:3, :3] = M.R_TOOL0_TOOL
    X_tool0_tool[2, 3] = M.CUP_LENGTH
    X_W_base = RigidTransform(RotationMatrix.MakeZRotation(np.pi)).GetAsMatrix4()
    X = X_W_base @ M.dh_forward_kinematics(M.START_Q) @ X_tool0_tool
    np.testing.assert_allclose(x_WS[:3], X[:3, 3], atol=1e-9)
    np.testing.assert_allclose(RollPitchYaw(RotationMatrix(X[:3, :3])).vector(), x_WS[3:], atol=1e-9)
    # the cached value cannot be mutated through the returned array
    x_WS[0] += 1.0
    assert M.start_tool_pose()[0] == pytest.approx(x_WS[0] - 1.0)


def test_goal_world_pose_is_exact_composition():
    x_WT = M.goal_world_pose(CENTRAL_GOAL)
    np.testing.assert_allclose(relative_pose(M.start_tool_pose(), x_WT), CENTRAL_GOAL, atol=1e-12)


def test_scene_directives_match_loader():
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    M.register_models_package(parser)
    ProcessModelDirectives(LoadModelDirectives(M.model_path("scene.dmd.yaml")), plant, parser)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, M.START_Q)
    x = from_rigid_transform(M.tool_frame(plant).CalcPoseInWorld(context))
    np.testing.assert_allclose(x, M.start_tool_pose(), atol=1e-12)


# ------------------------------------------------------------------------ apple


X_WT_REST = RigidTransform(RollPitchYaw(0.0, 0.0, 1.3), [0.55, -0.02, 0.38])


def test_apple_target_at_rest_pose():
    plant, instance, context = _apple_plant(X_WT_REST)
    assert plant.num_positions() == 1
    assert plant.num_actuators() == 0
    assert plant.GetBodyByName("apple", instance).default_mass() == pytest.approx(M.APPLE_MASS)
    X = M.target_frame(plant, instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(X.GetAsMatrix4(), X_WT_REST.GetAsMatrix4(), atol=1e-12)
    # the apple centre is 0.04 m behind the target along -Y_T
    X_WA = plant.GetBodyByName("apple", instance).EvalPoseInWorld(context)
    p_T_A = X_WT_REST.inverse() @ X_WA.translation()
    np.testing.assert_allclose(p_T_A, [0, -M.APPLE_RADIUS, 0], atol=1e-12)


def test_apple_swing_03_rad():
    plant, instance, context = _apple_plant(X_WT_REST)
    joint = plant.GetJointByName("apple_pivot", instance)
    joint.set_angle(context, 0.3)
    X_WT = M.target_frame(plant, instance).CalcPoseInWorld(context)
    X_TrestT = X_WT_REST.inverse() @ X_WT
    p = X_TrestT.translation()
    # swing in the X-Z plane of T: +0.3 rad about +Y_T moves the target along -X_T
    assert abs(p[0]) == pytest.approx(0.10, abs=0.01)
    assert p[0] == pytest.approx(-M.APPLE_ROD_LENGTH * np.sin(0.3), abs=1e-12)
    assert p[1] == pytest.approx(0.0, abs=1e-12)
    assert p[2] == pytest.approx(M.APPLE_ROD_LENGTH * (1 - np.cos(0.3)), abs=1e-12)
    aa = AngleAxis(X_TrestT.rotation().matrix())
    assert aa.angle() == pytest.approx(0.3, abs=1e-12)
    np.testing.assert_allclose(aa.axis(), [0, 1, 0], atol=1e-12)


def test_apple_damping_time_constant():
    plant, instance, context = _apple_plant(X_WT_REST)
    joint = plant.GetJointByName("apple_pivot", instance)
    b = joint.default_damping()
    apple = plant.GetBodyByName("apple", instance)
    M_AAo_A = apple.CalcSpatialInertiaInBodyFrame(context)
    L = M.APPLE_ROD_LENGTH
    I_pivot = M_AAo_A.Shift([0.0, 0.0, L]).CopyToFullMatrix6()[1, 1]  # about Y at the pivot
    tau = 2 * I_pivot / b
    assert 10.0 <= tau <= 15.0, tau
    # simulate: the amplitude envelope decays as exp(-t / tau)
    joint.set_angle(context, 0.3)
    simulator = Simulator(plant, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    t_end = 8.0
    ts = np.linspace(t_end - 1.3, t_end, 131)
    amp = 0.0
    simulator.AdvanceTo(ts[0])
    for t in ts:
        simulator.AdvanceTo(t)
        amp = max(amp, abs(joint.get_angle(context)))
    assert amp == pytest.approx(0.3 * np.exp(-(t_end - 0.65) / tau), rel=0.05)


def test_cup_collides_with_apple_but_not_with_arm():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    arm = M.add_ur5e(plant)
    # apple target 1 cm into the cup's mouth: X_WT = X_W_tool * Y-shift of +0.01
    X_WE = to_rigid_transform(M.start_tool_pose())
    M.add_apple_pendulum(plant, X_WE @ RigidTransform([0.0, 0.01, 0.0]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, arm, M.START_Q)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    pairs = query.ComputePointPairPenetration()
    bodies = {
        frozenset(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in (p.id_A, p.id_B)) for p in pairs
    }
    assert bodies == {frozenset({"suction_cup", "apple"})}
    depth = max(p.depth for p in pairs)
    assert depth == pytest.approx(0.01, abs=2e-3)


# -------------------------------------------------------------- reachability


def _solve_ik(plant, instance, x_WT):
    E = M.tool_frame(plant, instance)
    X = to_rigid_transform(x_WT)
    ik = InverseKinematics(plant)
    ik.AddPositionConstraint(E, np.zeros(3), plant.world_frame(), X.translation(), X.translation())
    ik.AddOrientationConstraint(plant.world_frame(), X.rotation(), E, RotationMatrix(), 0.0)
    prog = ik.get_mutable_prog()
    q = ik.q()
    prog.AddQuadraticErrorCost(np.eye(6), M.START_Q, q)  # stay near the start posture
    prog.SetInitialGuess(q, M.START_Q)
    result = Solve(prog)
    return result, result.GetSolution(q)


@pytest.mark.parametrize("name", list(GOALS))
def test_goals_reachable(arm, name):
    plant, instance, context = arm
    x_WT = M.goal_world_pose(GOALS[name])
    result, q = _solve_ik(plant, instance, x_WT)
    assert result.is_success(), (name, result.get_solution_result())
    plant.SetPositions(context, instance, q)
    X_WE = M.tool_frame(plant, instance).CalcPoseInWorld(context)
    X_WT = to_rigid_transform(x_WT)
    assert np.linalg.norm(X_WE.translation() - X_WT.translation()) < 1e-3
    assert _rotation_angle(X_WE.rotation(), X_WT.rotation()) < 0.01
    assert np.all(np.abs(q) <= 2 * np.pi)


# ---------------------------------------------------------------- free apple


def test_free_apple_parses_with_target_on_surface():
    plant = MultibodyPlant(0.0)
    instance = M.add_free_apple(plant)
    plant.Finalize()
    assert plant.GetModelInstanceName(instance) == "apple"
    body = plant.GetBodyByName("apple", instance)
    assert body.is_floating_base_body()
    assert plant.num_positions() == 7
    assert body.default_mass() == pytest.approx(M.APPLE_MASS)
    target = M.target_frame(plant, instance)
    assert target.body().index() == body.index()
    X_AT = target.GetFixedPoseInBodyFrame()
    np.testing.assert_allclose(X_AT.translation(), [0.0, M.APPLE_RADIUS, 0.0], atol=1e-15)
    np.testing.assert_allclose(X_AT.rotation().matrix(), np.eye(3), atol=1e-15)
    # placing the body at X_WT * X_TA puts the target at X_WT
    context = plant.CreateDefaultContext()
    X_WT = RigidTransform(RollPitchYaw(0.1, -0.2, 1.3), [0.5, -0.1, 0.4])
    plant.SetFreeBodyPose(context, body, X_WT @ X_AT.inverse())
    np.testing.assert_allclose(target.CalcPoseInWorld(context).GetAsMatrix4(), X_WT.GetAsMatrix4(), atol=1e-12)
    assert "add_free_apple" in M.__all__
