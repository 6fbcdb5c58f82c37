"""Tests of drake_duallqr.cup.suction_cup."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_duallqr import models as M
from drake_duallqr.cup.geometry import seal_geometry
from drake_duallqr.cup.params import CUP_MOUTH_RADIUS, SuctionCupParams
from drake_duallqr.cup.suction_cup import SuctionCup, add_suction_cup
from drake_duallqr.poses import to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import UR5E_JOINT_NAMES
from drake_duallqr.ur5e.plant import add_ur5e, start_tool_pose, tool_frame

TIME_STEP = 1.0 / 1200.0
X_WE_START = to_rigid_transform(start_tool_pose())


def _make_plant():
    plant = MultibodyPlant(TIME_STEP)
    arm = add_ur5e(plant)
    apple = M.add_apple_pendulum(plant, X_WE_START)  # the mouth touches the apple
    plant.Finalize()
    return plant, arm, apple


@pytest.fixture(scope="module")
def world():
    plant, arm, apple = _make_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, arm, START_Q)
    poses = list(plant.get_body_poses_output_port().Eval(context))
    velocities = list(plant.get_body_spatial_velocities_output_port().Eval(context))
    return plant, poses, velocities


def _cup(world, params=None):
    plant = world[0]
    cup = SuctionCup(plant, tool_frame(plant), M.target_frame(plant), TIME_STEP, params)
    return cup, cup.CreateDefaultContext()


def _apple_at(world, X_WT):
    """Body poses with the apple moved so that its target frame is at ``X_WT``."""
    plant, poses, _ = world
    poses = list(poses)
    apple = plant.GetBodyByName("apple")
    X_AT = M.target_frame(plant).GetFixedPoseInBodyFrame()
    poses[int(apple.index())] = X_WT @ X_AT.inverse()
    return poses


def _fix(cup, context, poses, velocities):
    v = cup.get_body_poses_input_port().Allocate()
    v.set_value(poses)
    cup.get_body_poses_input_port().FixValue(context, v)
    v = cup.get_body_spatial_velocities_input_port().Allocate()
    v.set_value(velocities)
    cup.get_body_spatial_velocities_input_port().FixValue(context, v)


def _run(cup, context, t_end):
    """Simulate the cup alone; return (times, pressures, grasped) sampled every step."""
    simulator = Simulator(cup, context)
    simulator.Initialize()
    ts = np.arange(0.5, round(t_end / TIME_STEP)) * TIME_STEP  # mid-period samples
    p, g = [], []
    for t in ts:
        simulator.AdvanceTo(t)
        p.append(cup.get_pressure_output_port().Eval(context)[0])
        g.append(cup.get_grasped_output_port().Eval(context)[0])
    return ts, np.array(p), np.array(g)


def _forces(cup, context):
    apple_f, tool_f = cup.get_applied_spatial_force_output_port().Eval(context)
    return apple_f, tool_f


# ------------------------------------------------------------------- basics


def test_ports(world):
    cup, context = _cup(world)
    assert [cup.get_input_port(i).get_name() for i in range(cup.num_input_ports())] == [
        "body_poses",
        "body_spatial_velocities",
    ]
    names = [cup.get_output_port(i).get_name() for i in range(cup.num_output_ports())]
    assert names == ["pressure", "grasped", "sealed", "applied_spatial_force"]
    assert cup.get_pressure_output_port().size() == 1
    assert cup.get_grasped_output_port().size() == 1
    assert context.get_discrete_state(0).value()[0] == 1.0  # ambient
    assert context.get_discrete_state(1).value()[0] == 0.0


def test_seal_geometry_closed_form():
    a = np.array([0.0, 0.0, 1.0])
    along, lateral, gap, tilt = seal_geometry([0, 0, 0], a, [0.03, 0.0, 0.04], 0.04)
    assert along == pytest.approx(0.04)
    assert lateral == pytest.approx(0.03)
    assert gap == pytest.approx(0.01)
    assert tilt == pytest.approx(np.arctan2(0.03, 0.04))


@pytest.mark.parametrize(
    "field, value",
    [
        ("max_lateral", -0.01),
        ("seal_time_constant", 0.0),
        ("vacuum_bar", 0.95),
        ("hold_stiffness", np.nan),
        ("grasp_threshold_bar", 1.0),
    ],
)
def test_bad_params_raise(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        SuctionCupParams(**{field: value})


# -------------------------------------------------------------- seal/pressure


def test_aligned_seals_and_grasps(world):
    cup, context = _cup(world)
    _fix(cup, context, world[1], world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == 1.0
    ts, p, g = _run(cup, context, 0.3)
    assert np.all(np.diff(p) <= 1e-15)  # monotonic evacuation
    crossing = ts[np.argmax(p < 0.9)]
    # exact first-order step: 0.9 after 0.1 ln(0.7/0.6) = 15.4 ms (+ one period)
    assert 0.014 < crossing < 0.018
    assert crossing < 0.3
    assert g[-1] == 1.0
    np.testing.assert_array_equal(g, (p < 0.9).astype(float))
    assert p[-1] == pytest.approx(0.3 + 0.7 * np.exp(-ts[-1] / 0.1), abs=5e-3)


def test_lateral_offset_2cm_no_seal(world):
    cup, context = _cup(world)
    X_WT = X_WE_START @ RigidTransform([0.02, 0.0, 0.0])  # sideways along X_E
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == 0.0
    _, p, g = _run(cup, context, 0.3)
    np.testing.assert_allclose(p, 1.0)
    assert not g.any()
    apple_f, tool_f = _forces(cup, context)
    np.testing.assert_array_equal(apple_f.F_Bq_W.get_coeffs(), np.zeros(6))
    np.testing.assert_array_equal(tool_f.F_Bq_W.get_coeffs(), np.zeros(6))


def test_lateral_offset_within_1cm_seals(world):
    cup, context = _cup(world)
    X_WT = X_WE_START @ RigidTransform([0.0, 0.0, 0.009])
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == 1.0


def test_gap_no_seal(world):
    cup, context = _cup(world)
    X_WT = X_WE_START @ RigidTransform([0.0, -0.01, 0.0])  # 1 cm in front of the mouth
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == 0.0


@pytest.mark.parametrize("deg, sealed", [(45.0, False), (10.0, True)])
def test_tilt(world, deg, sealed):
    # A wide lateral limit isolates the tilt criterion; rotating the apple about the
    # mouth keeps the mouth on the apple surface.
    cup, context = _cup(world, SuctionCupParams(max_lateral=0.05))
    X_WT = X_WE_START @ RigidTransform(RotationMatrix.MakeXRotation(np.radians(deg)))
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == float(sealed)
    _, p, g = _run(cup, context, 0.1)
    assert (p[-1] < 0.9) == sealed
    # with the default 1 cm lateral limit a 45 deg tilt fails anyway (2.8 cm off axis)
    cup, context = _cup(world)
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == float(deg < 14.0)


def test_grasp_latches_when_apple_leaves(world):
    cup, context = _cup(world)
    _fix(cup, context, world[1], world[2])
    _run(cup, context, 0.05)
    assert cup.get_grasped_output_port().Eval(context)[0] == 1.0
    X_EH = cup.get_X_EH(context)
    np.testing.assert_allclose(X_EH.GetAsMatrix4(), np.eye(4), atol=1e-9)
    far = X_WE_START @ RigidTransform([0.0, -0.2, 0.0])
    _fix(cup, context, _apple_at(world, far), world[2])
    simulator = Simulator(cup, context)
    simulator.AdvanceTo(context.get_time() + 0.1)
    assert cup.get_grasped_output_port().Eval(context)[0] == 1.0


def test_leak_back_to_ambient(world):
    cup, context = _cup(world)
    cup.set_state(context, pressure=0.95)
    X_WT = X_WE_START @ RigidTransform([0.05, 0.0, 0.0])
    _fix(cup, context, _apple_at(world, X_WT), world[2])
    _, p, g = _run(cup, context, 0.2)
    assert p[-1] == pytest.approx(1.0, abs=1e-4)
    assert not g.any()


# ---------------------------------------------------------------- wrenches


def test_suction_pulls_apple_to_mouth_when_sealed(world):
    plant = world[0]
    cup, context = _cup(world)
    X_WT = X_WE_START @ RigidTransform([0.005, -0.003, 0.0])  # sealed, slightly off
    poses = _apple_at(world, X_WT)
    _fix(cup, context, poses, world[2])
    assert cup.get_sealed_output_port().Eval(context)[0] == 1.0
    cup.set_state(context, pressure=0.5)
    apple_f, tool_f = _forces(cup, context)
    apple = plant.GetBodyByName("apple")
    assert apple_f.body_index == apple.index()
    assert tool_f.body_index == tool_frame(plant).body().index()
    p_WC = poses[int(apple.index())] @ apple_f.p_BoBq_B
    p_WE = X_WE_START.translation()
    f = apple_f.F_Bq_W.translational()
    expected = 0.1 * 0.5 * 1e5 * np.pi * CUP_MOUTH_RADIUS**2  # 2.4 N
    assert np.linalg.norm(f) == pytest.approx(expected)
    np.testing.assert_allclose(f / np.linalg.norm(f), (p_WE - p_WC) / np.linalg.norm(p_WE - p_WC), atol=1e-12)
    np.testing.assert_allclose(apple_f.F_Bq_W.rotational(), np.zeros(3), atol=1e-15)
    # the application point is the apple centre: 0.04 m behind the target along -Y_T
    np.testing.assert_allclose(p_WC, X_WT @ np.array([0.0, -M.APPLE_RADIUS, 0.0]), atol=1e-12)
    # reaction on the cup: equal and opposite, along the same line
    np.testing.assert_allclose(tool_f.F_Bq_W.translational(), -f, atol=1e-12)
    X_WB = poses[int(tool_f.body_index)]
    p_WQ = X_WB @ tool_f.p_BoBq_B
    np.testing.assert_allclose(p_WQ, p_WE, atol=1e-12)
    tau_about_E = apple_f.F_Bq_W.rotational() + np.cross(p_WC - p_WE, f)
    np.testing.assert_allclose(tool_f.F_Bq_W.rotational(), -tau_about_E, atol=1e-12)
    # no suction once unsealed, even with a low pressure
    _fix(cup, context, _apple_at(world, X_WE_START @ RigidTransform([0.02, 0, 0])), world[2])
    apple_f, tool_f = _forces(cup, context)
    np.testing.assert_array_equal(apple_f.F_Bq_W.get_coeffs(), np.zeros(6))


def test_holding_spring_restores_pose_and_balances(world):
    plant = world[0]
    params = SuctionCupParams(suction_efficiency=0.0)  # isolate the spring
    cup, context = _cup(world, params)
    cup.set_state(context, pressure=0.5, grasped=True, X_EH=RigidTransform())
    delta = np.array([0.002, -0.001, 0.003])  # in E
    angle = 0.05
    X_WT = X_WE_START @ RigidTransform(RotationMatrix.MakeZRotation(angle), delta)
    poses = _apple_at(world, X_WT)
    _fix(cup, context, poses, world[2])
    apple_f, tool_f = _forces(cup, context)
    apple = plant.GetBodyByName("apple")
    p_WC = poses[int(apple.index())] @ apple_f.p_BoBq_B
    p_WT = X_WT.translation()
    f = apple_f.F_Bq_W.translational()
    R_WE = X_WE_START.rotation().matrix()
    np.testing.assert_allclose(f, -params.hold_stiffness * (R_WE @ delta), atol=1e-9)
    tau_T = apple_f.F_Bq_W.rotational() - np.cross(p_WT - p_WC, f)  # back to T
    np.testing.assert_allclose(tau_T, -params.hold_rotational_stiffness * angle * R_WE[:, 2], atol=1e-9)
    # equal and opposite: the total wrench about any point vanishes
    p_WE = X_WE_START.translation()
    total_tau = apple_f.F_Bq_W.rotational() + np.cross(p_WC - p_WE, f) + tool_f.F_Bq_W.rotational()
    np.testing.assert_allclose(total_tau, np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(f + tool_f.F_Bq_W.translational(), np.zeros(3), atol=1e-12)
    # damping opposes the apple's velocity relative to the cup
    velocities = list(world[2])
    v = np.array([0.0, 0.0, 0.1])
    velocities[int(apple.index())] = SpatialVelocity(np.zeros(3), v)
    _fix(cup, context, poses, velocities)
    f_moving = _forces(cup, context)[0].F_Bq_W.translational()
    np.testing.assert_allclose(f_moving - f, -params.hold_damping * v, atol=1e-9)


def test_only_apple_when_no_reaction(world):
    cup, context = _cup(world, SuctionCupParams(react_on_tool=False))
    _fix(cup, context, world[1], world[2])
    cup.set_state(context, pressure=0.5)
    apple_f, tool_f = _forces(cup, context)
    assert np.linalg.norm(apple_f.F_Bq_W.translational()) > 1.0
    np.testing.assert_array_equal(tool_f.F_Bq_W.get_coeffs(), np.zeros(6))


# -------------------------------------------------------------- with the plant


def test_in_diagram_grasps_and_holds_apple():
    builder = DiagramBuilder()
    plant, arm, _ = _make_plant()
    builder.AddSystem(plant)
    cup = add_suction_cup(builder, plant, tool_frame(plant), M.target_frame(plant), TIME_STEP)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, arm, START_Q)
    for name in UR5E_JOINT_NAMES:  # hold the arm still
        plant.GetJointByName(name, arm).Lock(plant_context)
    # the apple swings a little across the mouth (0.02 rad ~ 7 mm)
    pivot = plant.GetJointByName("apple_pivot")
    pivot.set_angle(plant_context, 0.02)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.4)
    cup_context = cup.GetMyContextFromRoot(context)
    assert cup.get_grasped_output_port().Eval(cup_context)[0] == 1.0
    assert cup.get_pressure_output_port().Eval(cup_context)[0] < 0.5
    X_WT = M.target_frame(plant).CalcPoseInWorld(plant_context)
    X_WE = tool_frame(plant).CalcPoseInWorld(plant_context)
    assert np.linalg.norm(X_WT.translation() - X_WE.translation()) < 0.01
    assert abs(pivot.get_angular_rate(plant_context)) < 0.05
