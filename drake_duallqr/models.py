"""Model files and loaders: the UR5e with its suction cup, and the apple pendulum.

The model files live in the project's ``models/`` directory, installed as the data package
``drake_duallqr_models`` (see ``pyproject.toml``). Files refer to each other with
``package://drake_duallqr_models/...`` URIs; :func:`register_models_package` puts the
package into a parser's package map so those resolve locally (no network, no
``drake_models``).

Frames (see :mod:`drake_duallqr` for the notation)
--------------------------------------------------
* ``base``: the UR5e DH base frame (root link of ``ur5e.urdf``), welded to the world at
  ``X_W_base = Rz(pi)``: the world is ROS's ``base_link``.
* ``tool0``: the flange, DH frame 6.
* ``tool`` (the end-effector frame ``E``): at the suction-cup mouth, 0.11 m along
  ``+z_tool0``, with ``R_tool0_tool = [-x_tool0, -z_tool0, -y_tool0]`` (columns); the cup
  points along ``-Y_tool``. The suction cup is part of ``ur5e.urdf`` (links ``suction_cup``
  and ``tool`` after ``tool0``), so the arm and cup are one model instance.
* ``target`` (frame ``T``, on the apple body of ``apple_pendulum.sdf``): the apple's
  surface point facing the robot; at zero pendulum angle it has Z up and Y pointing
  towards the robot; the pendulum joint ``apple_pivot`` turns about ``+Y_T``.
"""

from __future__ import annotations

import functools
import importlib.resources
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from drake_duallqr.poses import compose_pose
from drake_duallqr.protocol import START_Q

__all__ = [
    "MODELS_PACKAGE",
    "UR5eDH",
    "UR5E_DH",
    "UR5E_JOINT_NAMES",
    "UR5E_LINK_NAMES",
    "UR5E_LINK_MASSES",
    "UR5E_EFFORT_LIMITS",
    "UR5E_POSITION_LIMIT",
    "UR5E_VELOCITY_LIMIT",
    "START_Q",
    "CUP_LENGTH",
    "CUP_MOUTH_RADIUS",
    "R_TOOL0_TOOL",
    "APPLE_RADIUS",
    "APPLE_MASS",
    "APPLE_ROD_LENGTH",
    "APPLE_PIVOT_DAMPING",
    "P_BASE_TARGET",
    "model_path",
    "register_models_package",
    "dh_forward_kinematics",
    "add_ur5e",
    "add_apple_pendulum",
    "tool_frame",
    "target_frame",
    "start_tool_pose",
    "goal_world_pose",
]

MODELS_PACKAGE = "drake_duallqr_models"


class UR5eDH(NamedTuple):
    """Standard DH parameters, ``T = prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``."""

    a: tuple
    d: tuple
    alpha: tuple


#: Universal Robots' published UR5e DH parameters (metres, radians).
UR5E_DH = UR5eDH(
    a=(0.0, -0.425, -0.3922, 0.0, 0.0, 0.0),
    d=(0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
    alpha=(np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0),
)

UR5E_JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
UR5E_LINK_NAMES = (
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
)
UR5E_LINK_MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # kg
UR5E_EFFORT_LIMITS = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # N m
UR5E_POSITION_LIMIT = 2.0 * np.pi  # rad, symmetric
UR5E_VELOCITY_LIMIT = np.pi  # rad/s

#: The paper's start joint configuration (rad).

CUP_LENGTH = 0.11  # m, tool0 -> cup mouth along +z_tool0
CUP_MOUTH_RADIUS = 0.0175  # m
#: Rotation of the tool frame in tool0; columns: x = -x_tool0, y = -z_tool0, z = -y_tool0.
R_TOOL0_TOOL = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])
R_TOOL0_TOOL.setflags(write=False)

APPLE_RADIUS = 0.04  # m
APPLE_MASS = 0.2  # kg
APPLE_ROD_LENGTH = 0.1 / np.sin(0.3)  # m, pivot -> apple centre (0.3384)
APPLE_PIVOT_DAMPING = 0.003838  # N m s/rad (amplitude time constant ~12 s)
#: Position of the target frame in the pendulum's root body at zero angle (same rotation).
P_BASE_TARGET = np.array([0.0, APPLE_RADIUS, -APPLE_ROD_LENGTH])
P_BASE_TARGET.setflags(write=False)


# --------------------------------------------------------------------------- files


def _models_dir() -> Path:
    """The directory of the ``drake_duallqr_models`` data package.

    A source checkout (or an editable install) has it as ``models/`` next to this
    package: that copy is used first, so the code and its models always come from the
    same tree, also when another checkout is the one installed in editable mode (its
    ``drake_duallqr_models`` would otherwise shadow this tree's models). Installed from
    a wheel, there is no sibling ``models/`` and the package is found through
    importlib.resources.
    """
    sibling = Path(__file__).resolve().parent.parent / "models"
    if (sibling / "package.xml").is_file() and f"<name>{MODELS_PACKAGE}</name>" in (
        sibling / "package.xml"
    ).read_text():
        return sibling
    try:
        root = importlib.resources.files(MODELS_PACKAGE)
    except ModuleNotFoundError:
        root = None
    if root is not None:
        # Regular (non-zipped) wheel and editable installs give a real directory; Drake
        # needs real files (URDF/SDF include each other), so zipped installs are not
        # supported.
        if isinstance(root, Path) or hasattr(root, "__fspath__"):
            return Path(os.fspath(root))
        raise FileNotFoundError(
            f"the {MODELS_PACKAGE} package is not on the file system ({root!r}); install drake_duallqr unzipped"
        )
    raise FileNotFoundError(
        f"cannot locate the {MODELS_PACKAGE!r} data package: it is not importable and "
        f"{sibling} has no package.xml (install drake_duallqr, e.g. `pip install -e .`)"
    )


def model_path(name: str) -> str:
    """Absolute path of the model file ``name`` (e.g. ``"ur5e.urdf"``).

    Raises FileNotFoundError with the searched directory if the file does not exist.
    """
    directory = _models_dir()
    path = directory / name
    if not path.is_file():
        available = sorted(p.name for p in directory.iterdir() if p.is_file())
        raise FileNotFoundError(
            f"model file {name!r} not found in the {MODELS_PACKAGE} package ({directory}); available: {available}"
        )
    return str(path)


def register_models_package(parser) -> None:
    """Add ``drake_duallqr_models`` to ``parser``'s package map (idempotent)."""
    package_map = parser.package_map()
    if not package_map.Contains(MODELS_PACKAGE):
        package_map.AddPackageXml(model_path("package.xml"))


# --------------------------------------------------------------------- kinematics


def dh_forward_kinematics(q) -> np.ndarray:
    """``X_base_tool0`` (4x4) of the UR5e at joint angles ``q`` (6,), pure numpy."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q must have shape (6,), got {q.shape}")
    T = np.eye(4)
    for qi, a, d, alpha in zip(q, UR5E_DH.a, UR5E_DH.d, UR5E_DH.alpha):
        ct, st = np.cos(qi), np.sin(qi)
        ca, sa = np.cos(alpha), np.sin(alpha)
        # Rz(q) Tz(d) Tx(a) Rx(alpha)
        A = np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
    return T


# ------------------------------------------------------------------------ loaders


def _parser_for(plant, parser):
    from pydrake.multibody.parsing import Parser

    if parser is None:
        parser = Parser(plant)
    register_models_package(parser)
    return parser


def add_ur5e(plant, parser=None):
    """Add the UR5e + suction cup (``ur5e.urdf``) to ``plant``; weld ``base`` at Rz(pi).

    Returns the ModelInstanceIndex (model name ``ur5e``). The plant is not finalised.
    """
    from pydrake.math import RigidTransform, RotationMatrix

    parser = _parser_for(plant, parser)
    (instance,) = parser.AddModels(url=f"package://{MODELS_PACKAGE}/ur5e.urdf")
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("base", instance),
        RigidTransform(RotationMatrix.MakeZRotation(np.pi)),
    )
    return instance


def add_apple_pendulum(plant, X_WT_rest, parser=None):
    """Add the apple pendulum, welded so that ``target`` is at ``X_WT_rest`` at zero angle.

    ``X_WT_rest`` is a RigidTransform (or a pose vector (6,)). Returns the
    ModelInstanceIndex (model name ``apple_pendulum``). The plant is not finalised.
    """
    from pydrake.math import RigidTransform

    from drake_duallqr.poses import to_rigid_transform

    if not isinstance(X_WT_rest, RigidTransform):
        X_WT_rest = to_rigid_transform(X_WT_rest)
    parser = _parser_for(plant, parser)
    (instance,) = parser.AddModels(url=f"package://{MODELS_PACKAGE}/apple_pendulum.sdf")
    X_target_base = RigidTransform(-P_BASE_TARGET)
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("apple_pivot_base", instance),
        X_WT_rest @ X_target_base,
    )
    return instance


def tool_frame(plant, model_instance=None):
    """The end-effector frame ``tool`` (cup mouth) of the UR5e in ``plant``."""
    if model_instance is None:
        return plant.GetFrameByName("tool")
    return plant.GetFrameByName("tool", model_instance)


def target_frame(plant, model_instance=None):
    """The apple's ``target`` frame in ``plant``."""
    if model_instance is None:
        return plant.GetFrameByName("target")
    return plant.GetFrameByName("target", model_instance)


@functools.lru_cache(maxsize=1)
def _start_tool_pose_cached() -> tuple:
    from pydrake.multibody.plant import MultibodyPlant

    from drake_duallqr.poses import from_rigid_transform

    plant = MultibodyPlant(0.0)
    instance = add_ur5e(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, START_Q)
    X_WE = tool_frame(plant, instance).CalcPoseInWorld(context)
    return tuple(from_rigid_transform(X_WE))


def start_tool_pose() -> np.ndarray:
    """Pose vector ``x_WS`` (6,) of the tool frame at :data:`START_Q` (cached)."""
    return np.array(_start_tool_pose_cached())


def goal_world_pose(goal_in_start) -> np.ndarray:
    """``x_WT = x_WS * x_ST``: a goal given in the start frame S, in the world (exact)."""
    goal_in_start = np.asarray(goal_in_start, dtype=float)
    return compose_pose(start_tool_pose(), goal_in_start)


def add_free_apple(plant, parser=None):
    """Add the free (floating) apple of ``apple.sdf`` to ``plant``; nothing is welded.

    The body ``apple`` has its origin at the apple centre; its frame ``target`` is the
    surface point 0.04 m along the body's +Y, with the body's orientation (as on the
    pendulum). For the kinematic ``paper`` preset, set the body pose to
    ``X_WT * X_TA``, ``p_TA = (0, -APPLE_RADIUS, 0)``. Returns the ModelInstanceIndex
    (model name ``apple``). The plant is not finalised.
    """
    parser = _parser_for(plant, parser)
    (instance,) = parser.AddModels(url=f"package://{MODELS_PACKAGE}/apple.sdf")
    return instance


__all__.append("add_free_apple")
