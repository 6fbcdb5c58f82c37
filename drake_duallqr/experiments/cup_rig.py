"""A test rig for the bellows cup: the cup on a stiff linear carrier driven straight at
the pendulum apple, at a given speed and lateral misalignment.

The carrier (10 kg, on a prismatic joint along the cup axis, an implicit PD with
``wn = 100 rad/s`` tracking a scripted ramp) stands in for the arm; the apple hangs at
rest from the grasp preset's pendulum. :func:`approach` drives the lip from 2 cm in
front of the apple to ``press_m`` past its surface point at ``speed_mps`` and holds it
there, and reports what the cup saw. The tests of
:mod:`drake_duallqr.cup.bellows_cup` use it for the three behaviours (an aligned
slow approach seals; 2 cm of misalignment does not; a fast approach rebounds) and
docs/reproduction.md for the tolerance and its sensitivity to the cup's assumed figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains, PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_duallqr import models as M
from drake_duallqr.cup.bellows import add_bellows, filter_bellows_collisions
from drake_duallqr.cup.bellows_cup import BellowsCup
from drake_duallqr.cup.params import BellowsCupParams

__all__ = ["CupRig", "approach", "misalignment_tolerance"]

_START_GAP = 0.02  # m between the lip ring and the apple at t = 0
_CARRIER_MASS = 10.0
_WN = 100.0


@dataclass
class CupRig:
    """The rig's Diagram and the handles :func:`approach` needs (built by :meth:`build`)."""

    diagram: object
    simulator: Simulator
    plant: object
    cup: BellowsCup
    bellows: object
    carrier: object
    pivot: object
    source: TrajectorySource
    apple: object
    touch_offset: float  # m, lip-centre travel from its start to touching the aligned apple
    rest: object  # the FixedOffsetFrame the pendulum hangs from

    @classmethod
    def build(
        cls, params: BellowsCupParams | None = None, pivot: str = "universal", time_step: float = 1.0 / 1200.0
    ) -> CupRig:
        params = params or BellowsCupParams()
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=time_step, contact_model="point", discrete_contact_approximation="lagged"),
            builder,
        )
        parser = Parser(plant)
        M.register_models_package(parser)
        (apple,) = parser.AddModels(
            url=f"package://{M.MODELS_PACKAGE}/apple_pendulum{'_universal' if pivot == 'universal' else ''}.sdf"
        )
        # The apple's target frame T at (lateral, 0, 0), Y_T (its outward normal) along +y:
        # hung from a frame whose pose is a Context parameter (set per approach).
        rest = plant.AddFrame(
            FixedOffsetFrame("apple_rest", plant.world_frame(), RigidTransform(-M.P_BASE_TARGET), apple)
        )
        plant.WeldFrames(rest, plant.GetFrameByName("apple_pivot_base", apple), RigidTransform())
        # The carrier moves along -y (q > 0 towards the apple); the cup axis points along -y.
        instance = plant.AddModelInstance("carrier")
        carrier = plant.AddRigidBody(
            "carrier", instance, SpatialInertia(_CARRIER_MASS, np.zeros(3), UnitInertia.SolidSphere(0.05))
        )
        # Where the lip's ring touches the aligned apple: its spheres' centres at
        # seal_radius reach the apple's radius plus the spheres'.
        touch = (
            np.sqrt((params.apple_radius + params.lip_sphere_radius) ** 2 - params.seal_radius**2) - params.apple_radius
        )
        y_lip0 = touch + _START_GAP
        rail = plant.AddFrame(
            FixedOffsetFrame("rail", plant.world_frame(), RigidTransform([0.0, y_lip0 + params.bellows_length, 0.0]))
        )
        joint = plant.AddJoint(PrismaticJoint("carrier_slide", rail, carrier.body_frame(), [0.0, -1.0, 0.0]))
        actuator = plant.AddJointActuator("carrier_motor", joint)
        actuator.set_controller_gains(PdControllerGains(p=_CARRIER_MASS * _WN**2, d=2.0 * _CARRIER_MASS * _WN))
        bellows = add_bellows(plant, carrier, RigidTransform(RotationMatrix.MakeXRotation(np.pi / 2)), params)
        plant.mutable_gravity_field().set_enabled(instance, False)
        plant.Finalize()
        filter_bellows_collisions(plant, scene_graph, bellows, instance)
        robot = list(plant.GetBodyIndices(instance)) + list(plant.GetBodyIndices(bellows.instance))
        cup = builder.AddSystem(
            BellowsCup(plant, bellows, M.target_frame(plant, apple), robot, time_step, gate_every=1)
        )
        builder.Connect(plant.get_body_poses_output_port(), cup.get_body_poses_input_port())
        builder.Connect(plant.get_contact_results_output_port(), cup.get_contact_results_input_port())
        builder.Connect(plant.get_state_output_port(bellows.instance), cup.get_bellows_state_input_port())
        builder.Connect(cup.get_applied_spatial_force_output_port(), plant.get_applied_spatial_force_input_port())
        source = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros((2, 1)))))
        builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
        diagram = builder.Build()
        simulator = Simulator(diagram)
        return cls(
            diagram,
            simulator,
            plant,
            cup,
            bellows,
            carrier,
            plant.GetJointByName("apple_pivot", apple),
            source,
            apple,
            _START_GAP,
            rest,
        )


def approach(
    rig: CupRig,
    lateral_m: float = 0.0,
    speed_mps: float = 0.02,
    press_m: float = 0.004,
    duration_s: float | None = None,
    retract: bool = False,
) -> dict:
    """Drive the lip from 2 cm in front of the apple (its centre ``lateral_m`` off the cup
    axis) to ``press_m`` past touching at ``speed_mps``, then hold (or, with ``retract``,
    go straight back at the same speed: a touch and go), and simulate until the grasp +
    0.1 s or ``duration_s`` (default: the ramp + 0.5 s). Returns ``grasped``,
    ``t_grasp_s`` (or None), the contact book's ``contacts``, ``bounces``,
    ``longest_contact_s``, the apple's largest speed before the grasp (m/s) and the lip's compression:
    largest and at the end (m)."""
    speed_mps, lateral_m, press_m = float(speed_mps), float(lateral_m), float(press_m)
    if not (np.isfinite(speed_mps) and speed_mps > 0.0):
        raise ValueError(f"speed_mps must be a positive speed, got {speed_mps}")
    travel = rig.touch_offset + press_m
    t_ramp = travel / speed_mps
    duration = t_ramp + 0.5 if duration_s is None else float(duration_s)
    if retract:
        t_back = 2.0 * t_ramp
        knots = PiecewisePolynomial.FirstOrderHold(
            [0.0, t_ramp, t_back, t_back + 1e-3, max(duration, t_back + 1e-3) + 1.0],
            np.array([[0.0, travel, 0.0, 0.0, 0.0], [speed_mps, -speed_mps, -speed_mps, 0.0, 0.0]]),
        )
    else:
        knots = PiecewisePolynomial.FirstOrderHold(
            [0.0, t_ramp, t_ramp + 1e-3, max(duration, t_ramp + 1e-3) + 1.0],
            np.array([[0.0, travel, travel, travel], [speed_mps, speed_mps, 0.0, 0.0]]),
        )
    rig.source.UpdateTrajectory(knots)
    context = rig.simulator.get_mutable_context()
    context.SetTime(0.0)
    rig.diagram.SetDefaultContext(context)
    pc = rig.plant.GetMyMutableContextFromRoot(context)
    rig.rest.SetPoseInParentFrame(pc, RigidTransform([lateral_m, 0.0, 0.0]) @ RigidTransform(-M.P_BASE_TARGET))
    rig.plant.SetVelocities(pc, rig.plant.GetModelInstanceByName("carrier"), [speed_mps])
    rig.cup.set_state(rig.cup.GetMyMutableContextFromRoot(context), pressure=rig.cup.params.ambient_bar, grasped=False)
    rig.simulator.Initialize()
    cc = rig.cup.GetMyContextFromRoot(context)
    h = rig.plant.time_step()
    t_grasp, apple_speed, compression, t = None, 0.0, 0.0, 0.0
    end = duration
    while t < end - 1e-12:
        t = min(t + 5 * h, end)
        rig.simulator.AdvanceTo(t)
        if t_grasp is None:  # (after the grasp the suction pulls the apple in)
            v = rig.plant.GetVelocities(pc, rig.apple)
            apple_speed = max(apple_speed, float(np.abs(v).max()) * M.APPLE_ROD_LENGTH)
        compression = max(compression, -float(rig.bellows.axial.get_translation(pc)))
        if t_grasp is None and rig.cup.get_grasped_output_port().Eval(cc)[0] > 0.5:
            t_grasp = t
            end = min(end, t + 0.1)
    book = rig.cup.book(cc)
    return {
        "grasped": t_grasp is not None,
        "t_grasp_s": t_grasp,
        "contacts": int(book["contacts"]),
        "bounces": int(book["bounces"]),
        "longest_contact_s": book["longest_contact_s"],
        "apple_speed_mps": apple_speed,
        "compression_max_m": compression,
        "compression_end_m": -float(rig.bellows.axial.get_translation(pc)),
        "ramp_s": t_ramp,
    }


def misalignment_tolerance(rig: CupRig, speed_mps: float = 0.02, step_m: float = 0.001, limit_m: float = 0.03) -> float:
    """The largest lateral misalignment (m, on a ``step_m`` grid from 0) up to which every
    approach at ``speed_mps`` grasps: the cup's tolerance as the rig measures it."""
    tolerance = -step_m
    for k in range(int(round(limit_m / step_m)) + 1):
        if not approach(rig, lateral_m=k * step_m, speed_mps=speed_mps)["grasped"]:
            break
        tolerance = k * step_m
    return tolerance
