"""Tests of the hand-written models and their loader (drake_duallqr.models): the files,
the apple pendulum, the free apple, and the cup against the apple (the arm itself:
tests/ur5e/test_plant.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_duallqr import models as M
from drake_duallqr.poses import (
    to_rigid_transform,
)
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.plant import add_ur5e, start_tool_pose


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
    arm = add_ur5e(plant)
    # apple target 1 cm into the cup's mouth: X_WT = X_W_tool * Y-shift of +0.01
    X_WE = to_rigid_transform(start_tool_pose())
    M.add_apple_pendulum(plant, X_WE @ RigidTransform([0.0, 0.01, 0.0]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, arm, START_Q)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    pairs = query.ComputePointPairPenetration()
    bodies = {
        frozenset(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in (p.id_A, p.id_B)) for p in pairs
    }
    assert bodies == {frozenset({"suction_cup", "apple"})}
    depth = max(p.depth for p in pairs)
    assert depth == pytest.approx(0.01, abs=2e-3)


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
