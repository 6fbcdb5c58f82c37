"""The UR5e's forward kinematics and Jacobian in numpy, the one implementation the
project has: the tool frame in the world, the flange in the DH base (what UR's own
controller reports as its TCP pose) and the world-frame geometric Jacobian.

The arm is the one :func:`drake_duallqr.ur5e.plant.add_ur5e` builds (its constants, no
Drake types): Universal Robots' DH parameters, the DH base welded at ``X_W_BASE = Rz(pi)``
(the world is ROS's ``base_link``), and the tool frame ``E`` at the suction-cup mouth,
``X_TOOL0_TOOL = (R_TOOL0_TOOL, [0, 0, CUP_LENGTH])``. tests/ur5e/test_kinematics.py
checks it against the Drake plant.

The ``*_batch`` functions evaluate, for a stack of n joint vectors, exactly the
floating-point operations of their one-vector counterparts (math's cos and sin element by
element; numpy's matmul, which calls the same BLAS routine per matrix as for one matrix;
elementwise arithmetic in the same order), so that each row is the one-vector result bit
for bit: the inverse kinematics' restarts run side by side on them
(:mod:`drake_duallqr.ur5e.ik`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import matrix_to_pose
from drake_duallqr.ur5e.constants import UR5E_DH, X_TOOL0_TOOL, X_W_BASE

__all__ = [
    "as_joints",
    "joint_frames",
    "joint_frames_batch",
    "forward_kinematics",
    "tool_pose",
    "flange_pose",
    "ur_tcp_pose",
    "frames_jacobian",
    "frames_jacobian_batch",
    "jacobian",
]

_CA = [math.cos(a) for a in UR5E_DH.alpha]
_SA = [math.sin(a) for a in UR5E_DH.alpha]
_DH = list(zip(UR5E_DH.a, UR5E_DH.d, _CA, _SA))
_EYE4 = np.eye(4)
_EYE4.setflags(write=False)


def as_joints(q) -> np.ndarray:
    """``q`` as 6 finite joint angles (float array), or ValueError."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be 6 finite joint angles, got {q!r}")
    return q


def _chain(q, X_0) -> np.ndarray:
    """``X_0`` (4, 4) and the DH frames after it, one joint at a time: (7, 4, 4)."""
    out = np.empty((7, 4, 4))
    out[0] = X_0
    A = np.zeros((4, 4))
    A[3, 3] = 1.0
    for i, v in enumerate(q.tolist()):
        ct, st = math.cos(v), math.sin(v)
        a, d, ca, sa = _DH[i]
        A[0] = (ct, -st * ca, st * sa, a * ct)
        A[1] = (st, ct * ca, -ct * sa, a * st)
        A[2, 1:] = (sa, ca, d)
        np.matmul(out[i], A, out=out[i + 1])
    return out


def joint_frames(q) -> np.ndarray:
    """``X_W_i`` (7, 4, 4): the DH base (i = 0) and the frame after each joint (i = 1..6,
    frame 6 is tool0). Joint i turns about the z axis of frame i - 1."""
    return _chain(as_joints(q), X_W_BASE)


def joint_frames_batch(q) -> np.ndarray:
    """:func:`joint_frames` of ``q`` (n, 6): ``X_W_i`` (n, 7, 4, 4)."""
    n = q.shape[0]
    out = np.empty((n, 7, 4, 4))
    out[:, 0] = X_W_BASE
    flat = q.T.ravel().tolist()  # joint by joint
    cos = np.fromiter(map(math.cos, flat), float, 6 * n).reshape(6, n)
    sin = np.fromiter(map(math.sin, flat), float, 6 * n).reshape(6, n)
    A = np.zeros((n, 4, 4))
    A[:, 3, 3] = 1.0
    for i in range(6):
        ct, st = cos[i], sin[i]
        a, d, ca, sa = _DH[i]
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        np.matmul(out[:, i], A, out=out[:, i + 1])
    return out


def forward_kinematics(q) -> np.ndarray:
    """``X_WE`` (4, 4): the tool frame in the world at joints ``q`` (6,)."""
    return joint_frames(q)[6] @ X_TOOL0_TOOL


def tool_pose(q) -> np.ndarray:
    """``x_WE`` (6,): the tool pose vector at joints ``q`` (6,)."""
    return matrix_to_pose(forward_kinematics(q))


def flange_pose(q) -> np.ndarray:
    """``X_base_tool0`` (4, 4): the flange in the DH base at joints ``q`` (6,) (the chain
    of :func:`joint_frames` from the identity; entries need not be finite)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q must have shape (6,), got {q.shape}")
    return _chain(q, _EYE4)[6]


def ur_tcp_pose(q, tcp_offset=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """What UR's controller reports as the TCP pose (``getActualTCPPose``):
    ``[x, y, z, rx, ry, rz]`` (6,) in the DH base frame, a rotation vector, for a TCP
    ``tcp_offset`` ``[x, y, z, rx, ry, rz]`` in tool0 (the one set on the teach pendant)."""
    offset = np.asarray(tcp_offset, dtype=float)
    X_tool0_tcp = np.eye(4)
    X_tool0_tcp[:3, :3] = Rotation.from_rotvec(offset[3:]).as_matrix()
    X_tool0_tcp[:3, 3] = offset[:3]
    X = flange_pose(q) @ X_tool0_tcp
    return np.concatenate([X[:3, 3], Rotation.from_matrix(X[:3, :3]).as_rotvec()])


def frames_jacobian(frames, p_E) -> np.ndarray:
    """The geometric Jacobian (6, 6) at the point ``p_E`` (3,) from :func:`joint_frames`'
    ``frames``: rows ``[v; w]``, column i ``[z_i x (p_E - p_i); z_i]``."""
    z = frames[:6, :3, 2].T  # (3, 6) joint axes
    r = p_E[:, None] - frames[:6, :3, 3].T  # (3, 6) from a point on each axis to the tool
    J = np.empty((6, 6))
    J[0] = z[1] * r[2] - z[2] * r[1]  # z x r, one row per component
    J[1] = z[2] * r[0] - z[0] * r[2]
    J[2] = z[0] * r[1] - z[1] * r[0]
    J[3:] = z
    return J


def frames_jacobian_batch(frames, p_E) -> np.ndarray:
    """:func:`frames_jacobian` of frames (n, 7, 4, 4) and points (n, 3): (n, 6, 6)."""
    z = np.swapaxes(frames[:, :6, :3, 2], 1, 2)  # (n, 3, 6)
    r = p_E[:, :, None] - np.swapaxes(frames[:, :6, :3, 3], 1, 2)
    J = np.empty((frames.shape[0], 6, 6))
    J[:, 0] = z[:, 1] * r[:, 2] - z[:, 2] * r[:, 1]
    J[:, 1] = z[:, 2] * r[:, 0] - z[:, 0] * r[:, 2]
    J[:, 2] = z[:, 0] * r[:, 1] - z[:, 1] * r[:, 0]
    J[:, 3:] = z
    return J


def jacobian(q) -> np.ndarray:
    """World-frame geometric Jacobian (6, 6) of the tool: ``[v_WE; w_WE] = J qdot``."""
    frames = joint_frames(q)
    return frames_jacobian(frames, (frames[6] @ X_TOOL0_TOOL)[:3, 3])
