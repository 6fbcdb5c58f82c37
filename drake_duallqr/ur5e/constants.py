"""The UR5e's numbers (pure numpy): Universal Robots' DH parameters, the joints and links
of ``ur5e.urdf``, their limits, the base's pose in the world and the tool frame in the
flange. Every other module of the package, and the URDF, agree with these.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "UR5eDH",
    "UR5E_DH",
    "UR5E_JOINT_NAMES",
    "UR5E_LINK_NAMES",
    "UR5E_LINK_MASSES",
    "UR5E_EFFORT_LIMITS",
    "UR5E_POSITION_LIMIT",
    "UR5E_VELOCITY_LIMIT",
    "UR5E_JOINT_VELOCITY_LIMITS",
    "REFLECTED_INERTIA",
    "CUP_LENGTH",
    "R_TOOL0_TOOL",
    "X_W_BASE",
    "X_TOOL0_TOOL",
]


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
#: The joint speed limits (datasheet: 180 deg/s on every joint), rad/s.
UR5E_JOINT_VELOCITY_LIMITS = np.full(6, UR5E_VELOCITY_LIMIT)
UR5E_JOINT_VELOCITY_LIMITS.setflags(write=False)
#: Reflected rotor inertia of the joints of the simulated dynamic arm (kg m^2, gear ratio
#: 1), see the grasp scene's module doc.
REFLECTED_INERTIA = (0.4, 0.4, 0.4, 0.1, 0.1, 0.1)

CUP_LENGTH = 0.11  # m, tool0 -> cup mouth along +z_tool0
#: Rotation of the tool frame in tool0; columns: x = -x_tool0, y = -z_tool0, z = -y_tool0.
R_TOOL0_TOOL = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])
R_TOOL0_TOOL.setflags(write=False)

#: The DH base in the world, Rz(pi) (the world is ROS's ``base_link``), with Drake's cos
#: and sin of pi: the weld of :func:`drake_duallqr.ur5e.plant.add_ur5e` is this matrix.
X_W_BASE = np.array(
    [
        [math.cos(math.pi), -math.sin(math.pi), 0.0, 0.0],
        [math.sin(math.pi), math.cos(math.pi), 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
#: The tool frame E (cup mouth) in tool0.
X_TOOL0_TOOL = np.eye(4)
X_TOOL0_TOOL[:3, :3] = R_TOOL0_TOOL
X_TOOL0_TOOL[2, 3] = CUP_LENGTH
for _a in (X_W_BASE, X_TOOL0_TOOL):
    _a.setflags(write=False)
