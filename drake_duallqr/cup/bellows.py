"""The compliant bellows suction cup as multibody elements: a lip body on a bending and
compressing bellows between the arm's rigid cup mount and the apple.

Why a compliant joint and not hydroelastic contact
--------------------------------------------------
The bellows is a mechanism, not a soft skin: the SPB1 30 compresses 13 mm (its stroke)
and bends ~20 deg at ~1.6 N/mm, while a hydroelastic layer on a rigid lip would have to
let the apple sink 13 mm into it and could not bend. Two hinges and a slider with
springs give the datasheet's stroke and its EJMA bending rate directly, the lip's
pose is a state the seal test can read (the lip tilts until its axis points at the
apple, which is what absorbs a lateral misalignment), and point contact between the
apple sphere and eight lip spheres stays cheap: 3 more velocities on top of the arm's and
the pendulum's 8, explicit springs (stable for ``sqrt(k / m) h < 2``: 0.53 for the axial spring on
the 4 g lip at 1/1200 s) and implicit joint damping (SAP), so no extra constraints while
the cup is not touching. Hydroelastic contact would need a compliant mesh of the lip
and a contact surface per step near the apple; it is the right tool for a soft lip
pressed on a flat part, not for a bellows.

Elements (model instance ``bellows_cup``, gravity off like the arm's)
--------------------------------------------------------------------
* frame ``bellows_root`` on the mount body at the bellows' root, Z along the cup axis
  (out of the mouth); two revolute joints there, ``bellows_bend_x`` and
  ``bellows_bend_y`` (massless links between), each with a RevoluteSpring of
  ``bend_stiffness`` and joint damping ``bend_damping``, limits +-``max_bend``;
* ``bellows_axial``, a prismatic joint along Z putting the lip ``bellows_length`` ahead
  of the root at rest, with a PrismaticSpring of ``axial_stiffness``, damping
  ``axial_damping``, limits ``[-stroke, extension]`` (the folds bottom out);
* the lip body ``bellows_lip`` (``lip_mass``, a ring), frame at the lip's centre: eight
  contact spheres of ``lip_sphere_radius`` on the ring of ``seal_radius``, an inner
  disc 5 mm behind the lip (the cup's floor: the apple cannot pass the mouth) and the
  outer fold (a cylinder of ``lip_outer_radius``) behind it, all with ``lip_friction``.
The mount's own collision geometry is replaced by a stem from its origin (the flange) up
to the bellows' root.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, Cylinder, GeometrySet, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import (
    BodyIndex,
    FixedOffsetFrame,
    PrismaticJoint,
    PrismaticSpring,
    RevoluteJoint,
    RevoluteSpring,
    SpatialInertia,
    UnitInertia,
)

from drake_duallqr.cup.params import BellowsCupParams

__all__ = ["LIP_SPHERES", "Bellows", "add_bellows", "filter_bellows_collisions"]

#: Contact spheres on the lip ring.
LIP_SPHERES = 8
_STEM_RADIUS = 0.015
_FLOOR_DEPTH = 0.005  # m behind the lip plane
_FOLD_LENGTH = 0.012


class Bellows(NamedTuple):
    """What :func:`add_bellows` added."""

    instance: object
    lip: object  # RigidBody
    root: object  # FixedOffsetFrame on the mount
    bend_x: object
    bend_y: object
    axial: object
    params: BellowsCupParams
    stem_geometry: object  # GeometryId of the new stem on the mount, or None


def _ring_inertia(mass: float, radius: float) -> SpatialInertia:
    # A thin ring about its centre: I_zz = m r^2, I_xx = I_yy = m r^2 / 2.
    return SpatialInertia(mass, np.zeros(3), UnitInertia(0.5 * radius**2, 0.5 * radius**2, radius**2))


def add_bellows(plant, mount_body, X_BR: RigidTransform, params: BellowsCupParams | None = None) -> Bellows:
    """Add the bellows to ``plant`` (not finalised) on ``mount_body`` with its root at
    ``X_BR`` (in the mount body's frame, Z out of the mouth). Returns :class:`Bellows`."""
    p = params or BellowsCupParams()
    if not isinstance(p, BellowsCupParams):
        raise ValueError(f"params must be a BellowsCupParams, got {type(p)!r}")
    if plant.is_finalized():
        raise ValueError("add_bellows needs a MultibodyPlant that is not finalised yet")
    instance = plant.AddModelInstance("bellows_cup")
    link_x = plant.AddRigidBody("bellows_link_x", instance, SpatialInertia.Zero())
    link_y = plant.AddRigidBody("bellows_link_y", instance, SpatialInertia.Zero())
    lip = plant.AddRigidBody("bellows_lip", instance, _ring_inertia(p.lip_mass, p.seal_radius))
    root = plant.AddFrame(FixedOffsetFrame("bellows_root", mount_body.body_frame(), X_BR))
    bend_x = plant.AddJoint(RevoluteJoint("bellows_bend_x", root, link_x.body_frame(), [1.0, 0.0, 0.0], p.bend_damping))
    bend_y = plant.AddJoint(
        RevoluteJoint("bellows_bend_y", link_x.body_frame(), link_y.body_frame(), [0.0, 1.0, 0.0], p.bend_damping)
    )
    tip = plant.AddFrame(
        FixedOffsetFrame("bellows_tip", link_y.body_frame(), RigidTransform([0.0, 0.0, p.bellows_length]))
    )
    axial = plant.AddJoint(
        PrismaticJoint("bellows_axial", tip, lip.body_frame(), [0.0, 0.0, 1.0], -p.stroke, p.extension, p.axial_damping)
    )
    for joint in (bend_x, bend_y):
        joint.set_position_limits([-p.max_bend], [p.max_bend])
        plant.AddForceElement(RevoluteSpring(joint, 0.0, p.bend_stiffness))
    plant.AddForceElement(PrismaticSpring(axial, 0.0, p.axial_stiffness))
    plant.mutable_gravity_field().set_enabled(instance, False)

    friction = CoulombFriction(p.lip_friction, p.lip_friction)
    for i in range(LIP_SPHERES):
        angle = 2.0 * np.pi * i / LIP_SPHERES
        X = RigidTransform([p.seal_radius * np.cos(angle), p.seal_radius * np.sin(angle), 0.0])
        plant.RegisterCollisionGeometry(lip, X, Sphere(p.lip_sphere_radius), f"lip_sphere_{i}", friction)
    floor = RigidTransform([0.0, 0.0, -_FLOOR_DEPTH - 0.001])
    plant.RegisterCollisionGeometry(
        lip, floor, Cylinder(p.seal_radius - p.lip_sphere_radius, 0.002), "lip_floor", friction
    )
    fold = RigidTransform([0.0, 0.0, -_FLOOR_DEPTH - 0.5 * _FOLD_LENGTH])
    plant.RegisterCollisionGeometry(lip, fold, Cylinder(p.lip_outer_radius, _FOLD_LENGTH), "bellows_fold", friction)
    plant.RegisterVisualGeometry(
        lip, RigidTransform([0.0, 0.0, -0.002]), Cylinder(p.lip_outer_radius, 0.004), "lip_visual", [0.1, 0.1, 0.1, 1.0]
    )
    plant.RegisterVisualGeometry(
        lip, fold, Cylinder(0.9 * p.lip_outer_radius, _FOLD_LENGTH), "fold_visual", [0.2, 0.35, 0.75, 1.0]
    )
    stem_length = float(X_BR.translation()[2])  # the mount's part of the cup, flange to root (an arm's)
    stem = None
    if stem_length > 0.0:
        stem = plant.RegisterCollisionGeometry(
            mount_body,
            RigidTransform([0.0, 0.0, 0.5 * stem_length]),
            Cylinder(_STEM_RADIUS, stem_length),
            "bellows_stem",
            friction,
        )
    return Bellows(instance, lip, root, bend_x, bend_y, axial, p, stem)


def filter_bellows_collisions(plant, scene_graph, bellows: Bellows, arm_instance) -> None:
    """After ``Finalize``: no contact between the bellows and the arm, and the mount's
    original cup geometry (all but the stem) out of every contact."""
    arm_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(arm_instance)]
    bellows_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(bellows.instance)]
    manager = scene_graph.collision_filter_manager()
    manager.Apply(
        CollisionFilterDeclaration().ExcludeWithin(plant.CollectRegisteredGeometries(arm_bodies + bellows_bodies))
    )
    mount = bellows.root.body()
    old = [g for g in plant.GetCollisionGeometriesForBody(mount) if g != bellows.stem_geometry]
    everything = plant.CollectRegisteredGeometries([plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())])
    manager.Apply(CollisionFilterDeclaration().ExcludeBetween(GeometrySet(old), everything))
