"""BellowsCup with FixValue'd inputs: the chamber (evacuation, leak, pumping), the seal
from the lip ring's pose, the suction force and its reaction, the far-field shortcut,
the contact book's start; and the bellows elements add_bellows puts in the plant."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator

from drake_duallqr import models as M
from drake_duallqr.cup.bellows import LIP_SPHERES, add_bellows
from drake_duallqr.cup.bellows_cup import BOOK, BellowsCup
from drake_duallqr.cup.params import PASCAL_PER_BAR, BellowsCupParams

H = 1.0 / 1200.0
P = BellowsCupParams()
SEATED_H = math.sqrt((P.apple_radius + P.lip_sphere_radius) ** 2 - P.seal_radius**2)


@pytest.fixture(scope="module")
def world():
    plant = MultibodyPlant(H)
    scene_graph = SceneGraph()  # kept alive by the fixture's tuple below
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    mount = plant.AddRigidBody("mount", SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.05)))
    plant.WeldFrames(plant.world_frame(), mount.body_frame())
    bellows = add_bellows(plant, mount, RigidTransform([0.0, 0.0, 0.085]), P)
    parser = Parser(plant)
    M.register_models_package(parser)
    (apple,) = parser.AddModels(url=f"package://{M.MODELS_PACKAGE}/apple_pendulum_universal.sdf")
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName("apple_pivot_base", apple), RigidTransform([1.0, 1.0, 1.0])
    )
    plant.Finalize()
    context = plant.CreateDefaultContext()
    poses = list(plant.get_body_poses_output_port().Eval(context))
    robot = [mount.index()] + list(plant.GetBodyIndices(bellows.instance))
    return plant, bellows, apple, poses, robot, scene_graph


def _cup(world, gate_every=1):
    plant, bellows, apple, _, robot, _ = world
    cup = BellowsCup(plant, bellows, M.target_frame(plant, apple), robot, H, gate_every=gate_every)
    return cup, cup.CreateDefaultContext()


def _poses(world, X_WL, p_WC):
    """Body poses with the lip at X_WL, the apple's centre at p_WC, the mount behind the lip."""
    plant, bellows, apple, poses, _, _ = world
    poses = list(poses)
    poses[int(bellows.lip.index())] = X_WL
    poses[int(plant.GetBodyByName("apple", apple).index())] = RigidTransform(p_WC)
    poses[int(bellows.root.body().index())] = X_WL @ RigidTransform([0.0, 0.0, -0.11])
    return poses


def _fix(cup, context, poses, bellows_state=(0.0,) * 6):
    cup.get_body_poses_input_port().FixValue(context, AbstractValue.Make(poses))
    cup.get_contact_results_input_port().FixValue(context, AbstractValue.Make(ContactResults()))
    cup.get_bellows_state_input_port().FixValue(context, bellows_state)


def _seated(world, lateral=0.0):
    return _poses(world, RigidTransform(), [lateral, 0.0, SEATED_H])


def _pressures(cup, context, t_end):
    simulator = Simulator(cup, context)
    simulator.Initialize()
    out = []
    for k in range(1, int(round(t_end / H)) + 1):
        simulator.AdvanceTo((k - 0.5) * H)  # mid-step: after the update at (k - 1) h
        out.append((cup.get_pressure_output_port().Eval(context)[0], cup.get_grasped_output_port().Eval(context)[0]))
    return np.array(out)


def test_the_bellows_elements_in_the_plant(world):
    plant, bellows, _, _, _, _ = world
    assert plant.num_positions(bellows.instance) == 3 and plant.num_velocities(bellows.instance) == 3
    assert (
        bellows.axial.position_lower_limits()[0] == -P.stroke
        and bellows.axial.position_upper_limits()[0] == P.extension
    )
    assert (
        bellows.bend_x.position_upper_limits()[0] == P.max_bend and bellows.axial.default_damping() == P.axial_damping
    )
    elements = [plant.get_force_element(ForceElementIndex(i)) for i in range(plant.num_force_elements())]
    springs = {type(e).__name__: e for e in elements}
    assert (
        springs["PrismaticSpring"].stiffness() == P.axial_stiffness
        and springs["RevoluteSpring"].default_stiffness() == P.bend_stiffness
    )
    assert bellows.lip.default_mass() == P.lip_mass
    assert len([g for g in plant.GetCollisionGeometriesForBody(bellows.lip)]) == LIP_SPHERES + 2  # ring, floor, fold
    context = plant.CreateDefaultContext()  # at rest the lip is bellows_length ahead of the root
    X_WL = plant.EvalBodyPoseInWorld(context, bellows.lip)
    np.testing.assert_allclose(X_WL.translation(), [0.0, 0.0, 0.085 + P.bellows_length], atol=1e-15)


def test_a_seated_lip_evacuates_the_chamber_and_grasps_after_18_ms(world):
    cup, context = _cup(world)
    _fix(cup, context, _seated(world))
    assert cup.get_sealed_output_port().Eval(context)[0] == 1.0
    p = _pressures(cup, context, 0.05)
    expected = P.vacuum_bar + (P.ambient_bar - P.vacuum_bar) * np.exp(
        -np.arange(1, len(p) + 1) * H / P.seal_time_constant
    )
    np.testing.assert_allclose(p[:, 0], expected, rtol=1e-12)
    k = int(np.argmax(p[:, 1] > 0.5))  # first sample with the grasp
    t_grasp = k * H  # the update at k h latched it
    assert t_grasp == pytest.approx(P.seal_time_constant * math.log(0.6 / 0.5), abs=H)
    assert p[k, 0] < P.grasp_threshold_bar <= p[k - 1, 0]


def test_a_seal_shorter_than_the_evacuation_does_not_grasp(world):
    cup, context = _cup(world)
    _fix(cup, context, _seated(world))
    simulator = Simulator(cup, context)
    simulator.AdvanceTo(0.010)  # 10 ms of seal: 0.4 + 0.6 exp(-0.1) = 0.94 bar
    p_open = cup.get_pressure_output_port().Eval(context)[0]
    assert 0.9 < p_open < 0.95
    _fix(cup, context, _poses(world, RigidTransform(), [0.0, 0.0, SEATED_H + 0.01]))  # the apple left
    assert cup.get_sealed_output_port().Eval(context)[0] == 0.0
    simulator.AdvanceTo(0.2)
    assert cup.get_grasped_output_port().Eval(context)[0] == 0.0
    assert cup.get_pressure_output_port().Eval(context)[0] == pytest.approx(P.ambient_bar, abs=1e-3)


def test_a_2cm_misalignment_does_not_seal_but_a_tilted_lip_does(world):
    cup, context = _cup(world)
    e = 0.02
    h = math.sqrt((P.apple_radius + P.lip_sphere_radius) ** 2 - (P.seal_radius - e) ** 2)  # touching on one side
    _fix(cup, context, _poses(world, RigidTransform(), [e, 0.0, h]))
    assert cup.get_sealed_output_port().Eval(context)[0] == 0.0
    assert _pressures(cup, context, 0.1)[-1, 0] == P.ambient_bar
    # The same apple with the lip tilted until its axis points at the centre: sealed.
    cup, context = _cup(world)
    tilt = math.atan2(e, h)
    X_WL = RigidTransform(RotationMatrix.MakeYRotation(tilt), [0.0, 0.0, 0.0])
    p_WC = X_WL @ np.array([0.0, 0.0, SEATED_H])
    _fix(cup, context, _poses(world, X_WL, p_WC))
    assert cup.get_sealed_output_port().Eval(context)[0] == 1.0


def test_a_bellows_pressed_fast_pushes_the_air_out_and_one_springing_back_draws_it(world):
    cup, context = _cup(world)
    _fix(cup, context, _seated(world), np.array([0, 0, 0, 0, 0, -0.5]))  # compressing at 0.5 m/s
    p = _pressures(cup, context, 0.05)
    assert p[:, 0].min() == P.ambient_bar and not p[:, 1].any()  # capped at ambient: no vacuum builds
    cup, context = _cup(world)
    _fix(cup, context, _seated(world), np.array([0, 0, 0, 0, 0, 0.3]))  # extending at 0.3 m/s
    fast = _pressures(cup, context, 0.005)
    cup, context = _cup(world)
    _fix(cup, context, _seated(world))
    still = _pressures(cup, context, 0.005)
    assert np.all(fast[:, 0] < still[:, 0])
    # One step from ambient: the evacuation, then the pumping factor 1 - A v h / V.
    first = (P.vacuum_bar + (P.ambient_bar - P.vacuum_bar) * math.exp(-H / P.seal_time_constant)) * (
        1.0 - P.suction_area * 0.3 * H / P.chamber_volume
    )
    assert fast[0, 0] == pytest.approx(first, rel=1e-12)


def test_the_suction_force_pulls_the_apple_to_the_lip_and_reacts_on_the_mount(world):
    plant, bellows, apple, _, _, _ = world
    cup, context = _cup(world)
    poses = _seated(world)
    _fix(cup, context, poses)
    cup.set_state(context, pressure=0.7)
    on_apple, on_mount = cup.get_applied_spatial_force_output_port().Eval(context)
    magnitude = 0.3 * PASCAL_PER_BAR * P.suction_area
    np.testing.assert_allclose(on_apple.F_Bq_W.translational(), [0.0, 0.0, -magnitude], atol=1e-12)
    np.testing.assert_allclose(on_mount.F_Bq_W.translational(), [0.0, 0.0, magnitude], atol=1e-12)
    assert (
        on_apple.body_index == plant.GetBodyByName("apple", apple).index()
        and on_mount.body_index == bellows.root.body().index()
    )
    # Applied at the lip's centre (in the mount's frame), on the same line: no net moment.
    X_WB = poses[int(bellows.root.body().index())]
    np.testing.assert_allclose(X_WB @ on_mount.p_BoBq_B, [0.0, 0.0, 0.0], atol=1e-12)
    # Open (misaligned) or at ambient: no force.
    cup.set_state(context, pressure=P.ambient_bar)
    assert not np.any(cup.get_applied_spatial_force_output_port().Eval(context)[0].F_Bq_W.translational())


def test_far_from_the_apple_nothing_is_computed_and_the_book_starts_empty(world):
    cup, context = _cup(world, gate_every=10)
    _fix(cup, context, _poses(world, RigidTransform(), [0.0, 0.0, 0.5]))
    p = _pressures(cup, context, 0.05)
    assert np.all(p[:, 0] == P.ambient_bar) and not p[:, 1].any()
    book = cup.book(context)
    assert list(book) == list(BOOK) and all(v == 0.0 for v in book.values())
    assert cup.get_contact_book_output_port().Eval(context).tolist() == [0.0] * len(BOOK)


def test_bad_settings_are_refused(world):
    plant, bellows, apple, _, robot, _ = world
    with pytest.raises(ValueError, match="period_s"):
        BellowsCup(plant, bellows, M.target_frame(plant, apple), robot, 0.0)
    with pytest.raises(ValueError, match="gate_every"):
        BellowsCup(plant, bellows, M.target_frame(plant, apple), robot, H, gate_every=0)
    with pytest.raises(ValueError, match="not finalised"):
        add_bellows(plant, bellows.root.body(), RigidTransform())
