"""UR5e kinematics for the drivers: the tool pose (drake_duallqr.kinematics, the one numpy
UR5e) and what UR's own controller reports as the TCP pose.

UR's ``getActualTCPPose`` is reported in the DH base frame as ``[x, y, z, rx, ry, rz]``
(a rotation vector) for the TCP configured on the teach pendant.
"""

from __future__ import annotations

import numpy as np

from drake_duallqr.kinematics import X_TOOL0_TOOL, X_W_BASE, tool_pose
from drake_duallqr.kinematics import forward_kinematics as tool_transform
from drake_duallqr.models import dh_forward_kinematics

__all__ = ["X_W_BASE", "X_TOOL0_TOOL", "tool_transform", "tool_pose", "ur_tcp_pose"]


def ur_tcp_pose(q, tcp_offset=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """What UR's controller reports as the TCP pose: ``[x, y, z, rx, ry, rz]`` (6,) in the
    DH base frame, rotation vector, for a TCP ``tcp_offset`` ``[x, y, z, rx, ry, rz]`` in tool0."""
    from scipy.spatial.transform import Rotation

    offset = np.asarray(tcp_offset, dtype=float)
    X_tool0_tcp = np.eye(4)
    X_tool0_tcp[:3, :3] = Rotation.from_rotvec(offset[3:]).as_matrix()
    X_tool0_tcp[:3, 3] = offset[:3]
    X = dh_forward_kinematics(q) @ X_tool0_tcp
    return np.concatenate([X[:3, 3], Rotation.from_matrix(X[:3, :3]).as_rotvec()])
