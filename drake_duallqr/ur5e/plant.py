"""The UR5e in Drake: the arm and its suction cup (``ur5e.urdf``) added to a
MultibodyPlant and welded at the base pose by Drake's model directives
(``models/scene.dmd.yaml``, through ``ProcessModelDirectives``), and the frames and poses
read from it.

Frames (see :mod:`drake_duallqr` for the notation)
--------------------------------------------------
* ``base``: the UR5e DH base frame (root link of ``ur5e.urdf``), welded to the world at
  :data:`~drake_duallqr.ur5e.constants.X_W_BASE` ``= Rz(pi)``: the world is ROS's
  ``base_link``. A cell of one's own places ``base_link`` at a pose vector ``base_pose``
  (``Scenario.base_pose``) in the world: the weld is then ``X_W_base_link * X_W_BASE``.
* ``tool0``: the flange, DH frame 6.
* ``tool`` (the end-effector frame ``E``): at the suction-cup mouth, 0.11 m along
  ``+z_tool0``, with ``R_tool0_tool = [-x_tool0, -z_tool0, -y_tool0]`` (columns); the cup
  points along ``-Y_tool``. The suction cup is part of ``ur5e.urdf`` (links ``suction_cup``
  and ``tool`` after ``tool0``), so the arm and cup are one model instance.

The arm-only plant
------------------
:func:`arm_plant` is the finalised plant of the arm alone (continuous, no SceneGraph),
built once per process for each base pose: the differential IK, the tool-pose system, the PD design, the
reachability check and the camera framing all read it. Sharing it is Drake's rule for a
plant that is not a Diagram's subsystem: DifferentialInverseKinematicsIntegrator, our
DifferentialIk and ToolPose and InverseKinematics keep a ``const`` reference to the
plant they are given (it must outlive them: a module-level cache does) and make their
own Contexts from it, so any number of Diagrams can use one such plant. What must not
be shared is a plant that is a Diagram's subsystem (a DiagramBuilder takes ownership of
it); never add :func:`arm_plant`'s to a builder and never change it. The simulated
worlds' own plants (with the apple, a SceneGraph, a time step) are built per scene.
"""

from __future__ import annotations

import functools

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import LoadModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import MultibodyPlant

from drake_duallqr.models import model_path, parser_for
from drake_duallqr.poses import compose_pose, from_rigid_transform, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import REFLECTED_INERTIA, UR5E_JOINT_NAMES, X_W_BASE

__all__ = [
    "DIRECTIVES",
    "ur5e_directives",
    "add_ur5e",
    "set_reflected_inertia",
    "arm_plant",
    "base_weld",
    "tool_frame",
    "vector_key",
    "start_tool_pose",
    "goal_world_pose",
]


#: The directives file of the robot: ``ur5e.urdf`` added as ``ur5e``, its ``base`` welded to the world.
DIRECTIVES = "scene.dmd.yaml"


def base_weld(base_pose=None) -> RigidTransform:
    """The DH base in the world: :data:`~drake_duallqr.ur5e.constants.X_W_BASE` with
    ``base_link`` at the world's origin (``base_pose`` None, exactly the directives file's
    weld), else ``X_W_base_link * X_W_BASE`` for ``base_link`` at the pose vector
    ``base_pose`` (6,)."""
    if base_pose is None:
        return RigidTransform(X_W_BASE)
    return to_rigid_transform(np.asarray(base_pose, dtype=float)) @ RigidTransform(X_W_BASE)


def ur5e_directives(base_pose=None):
    """The robot's ModelDirectives (:data:`DIRECTIVES`); with ``base_pose`` (``base_link``
    in the world, a pose vector), the base weld's ``X_PC`` is :func:`base_weld` of it (the
    file's is :data:`~drake_duallqr.ur5e.constants.X_W_BASE`, Rz(pi))."""
    directives = LoadModelDirectives(model_path(DIRECTIVES))
    if base_pose is not None:
        (weld,) = [
            d.add_weld for d in directives.directives if d.add_weld is not None and d.add_weld.child == "ur5e::base"
        ]
        weld.X_PC = Transform(base_weld(base_pose))
    return directives


def add_ur5e(plant, parser=None, base_pose=None):
    """Add the UR5e + suction cup (``ur5e.urdf``) to ``plant`` and weld ``base`` to the
    world, by :func:`ur5e_directives` (``base_pose``: ``base_link`` in the world, None for
    the origin).

    Returns the ModelInstanceIndex (model name ``ur5e``). The plant is not finalised.
    """
    ProcessModelDirectives(ur5e_directives(base_pose), plant, parser_for(plant, parser))
    return plant.GetModelInstanceByName("ur5e")


def set_reflected_inertia(plant, instance, inertia=REFLECTED_INERTIA) -> None:
    """Give the arm's actuators the reflected rotor inertia ``inertia`` (6,) (kg m^2,
    gear ratio 1). Call before ``plant.Finalize()``."""
    by_joint = dict(zip(UR5E_JOINT_NAMES, inertia))
    # (GetJointActuatorIndices(instance) is empty before Finalize in Drake 1.51.)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_mutable_joint_actuator(index)
        if actuator.model_instance() == instance:
            actuator.set_default_gear_ratio(1.0)
            actuator.set_default_rotor_inertia(by_joint[actuator.joint().name()])


def tool_frame(plant, model_instance=None):
    """The end-effector frame ``tool`` (cup mouth) of the UR5e in ``plant``."""
    if model_instance is None:
        return plant.GetFrameByName("tool")
    return plant.GetFrameByName("tool", model_instance)


def vector_key(values) -> tuple | None:
    """A cache key of a pose or joint vector (None stays None)."""
    return None if values is None else tuple(float(v) for v in values)


def arm_plant(reflected_inertia: bool = False, base_pose=None):
    """The finalised arm-only MultibodyPlant (time step 0, no SceneGraph): ``ur5e.urdf``
    welded at :func:`base_weld` by :func:`add_ur5e`'s directives (``base_pose`` None: the world is ``base_link``), with
    :data:`~drake_duallqr.ur5e.constants.REFLECTED_INERTIA` on the actuators if
    ``reflected_inertia`` (the grasp scene's servo design). Built once per process for
    each pair of values and shared (module docstring): give it to systems and solvers,
    never to a DiagramBuilder, and never change it."""
    return _arm_plant(bool(reflected_inertia), vector_key(base_pose))  # one cache key however it is called


@functools.lru_cache(maxsize=8)
def _arm_plant(reflected_inertia: bool, base_pose: tuple | None):
    plant = MultibodyPlant(0.0)
    instance = add_ur5e(plant, base_pose=base_pose)
    if reflected_inertia:
        set_reflected_inertia(plant, instance)
    plant.Finalize()
    return plant


@functools.lru_cache(maxsize=8)
def _start_tool_pose_cached(q: tuple | None, base_pose: tuple | None) -> tuple:
    plant = arm_plant(base_pose=base_pose)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, START_Q if q is None else np.array(q))
    X_WE = tool_frame(plant).CalcPoseInWorld(context)
    return tuple(from_rigid_transform(X_WE))


def start_tool_pose(q=None, base_pose=None) -> np.ndarray:
    """Pose vector ``x_WS`` (6,) of the tool frame at the joints ``q`` (default
    :data:`START_Q`) with ``base_link`` at ``base_pose`` (default the world's origin),
    cached: the start frame S of a run starting there."""
    return np.array(_start_tool_pose_cached(vector_key(q), vector_key(base_pose)))


def goal_world_pose(goal_in_start, q=None, base_pose=None) -> np.ndarray:
    """``x_WT = x_WS * x_ST``: a goal given in the start frame S (of :func:`start_tool_pose`
    ``(q, base_pose)``), in the world (exact)."""
    goal_in_start = np.asarray(goal_in_start, dtype=float)
    return compose_pose(start_tool_pose(q, base_pose), goal_in_start)
