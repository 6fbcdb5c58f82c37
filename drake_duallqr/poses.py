"""Pose vectors, rigid transforms and the task-parameter transform ``(A, b)``.

Everything here is plain numpy and vectorised over leading axes (``(..., 6)`` pose
vectors, ``(..., 3, 3)`` rotations); only :func:`to_rigid_transform` and
:func:`from_rigid_transform` touch pydrake, and they import it lazily so that
``learning/`` and ``control/`` stay free of Drake.

Angle policy (near +-pi)
------------------------
* A single orientation is reported with Drake's ranges: roll and yaw in (-pi, pi],
  pitch in [-pi/2, pi/2].
* A *sequence* of poses (a demonstration, a log) is unwrapped along time
  (:func:`unwrap_pose_angles`), so angles are continuous and may leave (-pi, pi].
* A pose expressed in a task frame through the paper's linear transform
  (:func:`to_frame`) has its angles offset by the frame's angles and wrapped to
  (-pi, pi], i.e. measured *relative to the frame* on the short way round.
* Differences of angles (tracking errors, ``mu - x``) are wrapped with
  :func:`wrap_angle`, so a target at yaw ``pi - 0.01`` and a robot at ``-pi + 0.01``
  differ by 0.02 rad, not by ``2 pi - 0.02``.
The offset/wrap treatment of angles is the paper's (eq. tp-transform) linearisation; it
is exact for rotations about one axis and a good approximation for the small relative
angles of this task. Metrics use the exact relative pose (:func:`relative_pose`).

Frame-transform convention (``transform``)
------------------------------------------
``"proper"`` is the paper's change of frame: a position in the world is
``R_frame^T (x - p_frame)`` in the frame (:func:`to_frame`). ``"mirrored"`` is the
authors' code (pbdlib fork ``transform_matrix_3D`` in training, ``inv_for_lintrans`` at
run time): the position is ``R_frame (x - p_frame)`` in the frame, and the frame's
Gaussians go back with ``A = blockdiag(R_frame^-1, I3)``, ``b = x_frame``. Angles are
offsets in both. The two agree whenever the run-time frame has the rotation a pose was
encoded with; otherwise the mirrored positions turn the wrong way
(:func:`encode_in_frame`).

One pose at a time
------------------
Systems convert one pose per evaluation, hundreds of times per run, where numpy's
per-call overhead on 3-element arrays dominates. :func:`wrap_angle`,
:func:`rpy_to_matrix`, :func:`matrix_to_rpy` and :func:`to_frame` therefore take a
scalar path (Python floats, ``math``) for a single pose, built on the public scalar
helpers :func:`wrap_angle_scalar`, :func:`rpy_to_rows` and :func:`rows_to_rpy`. Both
paths evaluate the same formulas in the same order; they agree to a few ulp (``math``
and numpy may round a sine differently), far below any tolerance in this package.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "wrap_angle",
    "unwrap_pose_angles",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "pose_to_matrix",
    "matrix_to_pose",
    "relative_pose",
    "compose_pose",
    "task_parameters",
    "to_frame",
    "from_frame",
    "pose_difference",
    "rotation_to_quaternion",
    "to_rigid_transform",
    "from_rigid_transform",
    "wrap_angle_scalar",
    "rpy_to_rows",
    "rows_to_rpy",
    "FRAME_TRANSFORMS",
    "frame_transform_parameters",
    "encode_in_frame",
    "decode_from_frame",
]

#: Values of the frame-transform convention: the paper's change of frame, the authors' code.
FRAME_TRANSFORMS = ("proper", "mirrored")

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle_scalar(a: float) -> float:
    """:func:`wrap_angle` of one Python float: (-pi, pi], the same operations."""
    # Python's float % and numpy's mod share the fmod-then-adjust rule.
    w = (a + _PI) % _TWO_PI - _PI
    return _PI if w == -_PI else w


def rpy_to_rows(roll: float, pitch: float, yaw: float) -> tuple:
    """Rows of the sxyz rotation matrix of one roll-pitch-yaw, as 3 tuples of 3 floats."""
    try:
        cr, cp, cy = math.cos(roll), math.cos(pitch), math.cos(yaw)
        sr, sp, sy = math.sin(roll), math.sin(pitch), math.sin(yaw)
    except ValueError:  # an infinite angle: math raises where numpy returns NaN
        with np.errstate(invalid="ignore"):
            a = np.array([roll, pitch, yaw])
            (cr, cp, cy), (sr, sp, sy) = np.cos(a).tolist(), np.sin(a).tolist()
    return (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )


def rows_to_rpy(R) -> tuple:
    """(roll, pitch, yaw) floats of one rotation given as 3 rows of 3 floats.

    Same ranges and gimbal-lock rule as :func:`matrix_to_rpy`."""
    (r00, r01, _), (r10, r11, _), (r20, r21, r22) = R
    h = math.hypot(r00, r10)
    pitch = math.atan2(-r20, h)
    if h < 1e-12:
        roll, yaw = 0.0, math.atan2(-r01, r11)
    else:
        roll, yaw = math.atan2(r21, r22), math.atan2(r10, r00)
    return wrap_angle_scalar(roll), wrap_angle_scalar(pitch), wrap_angle_scalar(yaw)


def wrap_angle(a):
    """Wrap angles to (-pi, pi]. Works on scalars and arrays."""
    a = np.asarray(a, dtype=float)
    if a.shape == (3,):  # one orientation: the scalar path
        return np.array([wrap_angle_scalar(v) for v in a.tolist()])
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    # mod maps +pi to -pi; keep the Drake convention of (-pi, pi].
    return np.where(w == -np.pi, np.pi, w)


def unwrap_pose_angles(x, axis=0):
    """Unwrap the angle columns (3:6) of a pose sequence ``(..., T, 6)`` along ``axis``."""
    x = np.array(x, dtype=float, copy=True)
    x[..., 3:6] = np.unwrap(x[..., 3:6], axis=axis)
    return x


def rpy_to_matrix(rpy):
    """Rotation matrices ``(..., 3, 3)`` from sxyz roll-pitch-yaw ``(..., 3)``."""
    rpy = np.asarray(rpy, dtype=float)
    if rpy.shape == (3,):  # one orientation: the scalar path
        return np.array(rpy_to_rows(*rpy.tolist()))
    cr, cp, cy = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sr, sp, sy = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def matrix_to_rpy(R):
    """sxyz roll-pitch-yaw ``(..., 3)`` of rotation matrices ``(..., 3, 3)``.

    Same ranges as Drake's RollPitchYaw; at gimbal lock (|pitch| = pi/2) roll is set to
    zero and the whole rotation about z goes to yaw.
    """
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):  # one rotation: the scalar path
        return np.array(rows_to_rpy(R.tolist()))
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    lock = np.hypot(R[..., 0, 0], R[..., 1, 0]) < 1e-12
    if np.any(lock):
        roll = np.where(lock, 0.0, roll)
        yaw = np.where(lock, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), yaw)
    return wrap_angle(np.stack([roll, pitch, yaw], axis=-1))


def pose_to_matrix(x):
    """Homogeneous transforms ``(..., 4, 4)`` from pose vectors ``(..., 6)``."""
    x = np.asarray(x, dtype=float)
    T = np.zeros(x.shape[:-1] + (4, 4))
    T[..., :3, :3] = rpy_to_matrix(x[..., 3:6])
    T[..., :3, 3] = x[..., :3]
    T[..., 3, 3] = 1.0
    return T


def matrix_to_pose(T):
    """Pose vectors ``(..., 6)`` from homogeneous transforms ``(..., 4, 4)``."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[..., :3, 3], matrix_to_rpy(T[..., :3, :3])], axis=-1)


def relative_pose(x_WA, x_WB):
    """Exact pose of B in A, ``x_AB``, from ``x_WA`` and ``x_WB`` (broadcasting)."""
    T_WA = pose_to_matrix(x_WA)
    T_WB = pose_to_matrix(x_WB)
    R_AW = np.swapaxes(T_WA[..., :3, :3], -1, -2)
    p = np.einsum("...ij,...j->...i", R_AW, T_WB[..., :3, 3] - T_WA[..., :3, 3])
    R_AB = R_AW @ T_WB[..., :3, :3]
    return np.concatenate([p, matrix_to_rpy(R_AB)], axis=-1)


def compose_pose(x_WA, x_AB):
    """Exact composition ``x_WB = x_WA * x_AB`` of pose vectors (broadcasting)."""
    return matrix_to_pose(pose_to_matrix(x_WA) @ pose_to_matrix(x_AB))


def task_parameters(x_frame, with_time=True):
    """The paper's task-parameter transform of a frame (eq. tp-transform).

    Parameters
    ----------
    x_frame : (..., 6) pose vector of the frame in the world.
    with_time : if True, return the 7-D ``(A, b)`` acting on ``[t, pose]``; otherwise the
        6-D block acting on a pose vector.

    Returns
    -------
    A : (..., 7, 7) or (..., 6, 6), ``blockdiag([1,] R_frame, I3)``.
    b : (..., 7) or (..., 6), ``[0,] p_frame, rpy_frame``.
    """
    x_frame = np.asarray(x_frame, dtype=float)
    o = 1 if with_time else 0
    n = 6 + o
    A = np.zeros(x_frame.shape[:-1] + (n, n))
    if with_time:
        A[..., 0, 0] = 1.0
    A[..., o : o + 3, o : o + 3] = rpy_to_matrix(x_frame[..., 3:6])
    A[..., o + 3 : o + 6, o + 3 : o + 6] = np.eye(3)
    b = np.zeros(x_frame.shape[:-1] + (n,))
    b[..., o:] = x_frame
    return A, b


def to_frame(x_W, x_frame):
    """Pose vectors ``(..., 6)`` in the world expressed in a task frame, linearly.

    ``x_j = A_j^-1 (x_W - b_j)`` with the 6-D ``(A_j, b_j)`` of :func:`task_parameters`;
    the angle offsets are wrapped to (-pi, pi] (the module's angle policy).
    """
    x_W = np.asarray(x_W, dtype=float)
    x_frame = np.asarray(x_frame, dtype=float)
    if x_W.shape == x_frame.shape == (6,):  # one pose: the scalar path
        (px, py, pz, a, b, c), (fx, fy, fz, fa, fb, fc) = x_W.tolist(), x_frame.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rpy_to_rows(fa, fb, fc)
        dx, dy, dz = px - fx, py - fy, pz - fz
        return np.array(
            [
                r00 * dx + r10 * dy + r20 * dz,
                r01 * dx + r11 * dy + r21 * dz,
                r02 * dx + r12 * dy + r22 * dz,
                wrap_angle_scalar(a - fa),
                wrap_angle_scalar(b - fb),
                wrap_angle_scalar(c - fc),
            ]
        )
    R = rpy_to_matrix(x_frame[..., 3:6])
    out = np.empty(np.broadcast_shapes(x_W.shape, x_frame.shape))
    out[..., :3] = np.einsum("...ji,...j->...i", R, x_W[..., :3] - x_frame[..., :3])
    out[..., 3:] = wrap_angle(x_W[..., 3:] - x_frame[..., 3:])
    return out


def from_frame(x_j, x_frame):
    """Inverse of :func:`to_frame`: ``x_W = A_j x_j + b_j`` (angles not wrapped)."""
    x_j = np.asarray(x_j, dtype=float)
    x_frame = np.asarray(x_frame, dtype=float)
    R = rpy_to_matrix(x_frame[..., 3:6])
    out = np.empty(np.broadcast_shapes(x_j.shape, x_frame.shape))
    out[..., :3] = np.einsum("...ij,...j->...i", R, x_j[..., :3]) + x_frame[..., :3]
    out[..., 3:] = x_j[..., 3:] + x_frame[..., 3:]
    return out


def pose_difference(x_a, x_b):
    """``x_a - x_b`` with the angle part wrapped to (-pi, pi]."""
    d = np.asarray(x_a, dtype=float) - np.asarray(x_b, dtype=float)
    d[..., 3:] = wrap_angle(d[..., 3:])
    return d


def rotation_to_quaternion(R):
    """Unit quaternions ``[w, x, y, z]`` ``(..., 4)`` of rotations ``(..., 3, 3)``, w >= 0."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(R.shape[:-2] + (4,))


def to_rigid_transform(x):
    """A pydrake ``RigidTransform`` from one pose vector ``(6,)``."""
    from pydrake.math import RigidTransform, RollPitchYaw

    x = np.asarray(x, dtype=float)
    return RigidTransform(RollPitchYaw(x[3:6]), x[:3])


def from_rigid_transform(X):
    """The pose vector ``(6,)`` of a pydrake ``RigidTransform``."""
    from pydrake.math import RollPitchYaw

    return np.concatenate([X.translation(), RollPitchYaw(X.rotation()).vector()])


def _check_transform(transform: str) -> str:
    if transform not in FRAME_TRANSFORMS:
        raise ValueError(f"frame transform must be one of {', '.join(FRAME_TRANSFORMS)}, got {transform!r}")
    return transform


def frame_transform_parameters(x_frame, transform: str = "proper", with_time: bool = True):
    """``(A, b)`` that move a frame's Gaussians back to the world, by convention.

    ``"proper"`` is :func:`task_parameters` (the paper's eq. tp-transform, the same
    arrays). ``"mirrored"`` is the authors' ``inv_for_lintrans``:
    ``A = blockdiag([1,] R_frame^-1, I3)``, ``b = [0,] x_frame``; ``R^-1`` is taken as
    ``R^T`` (a rotation's inverse, equal to their ``numpy.linalg.inv`` to round-off).

    Parameters
    ----------
    x_frame : (..., 6) pose vector of the frame in the world.
    transform : ``"proper"`` or ``"mirrored"``.
    with_time : 7-D ``(A, b)`` acting on ``[t, pose]`` if True, else the 6-D block.

    Returns
    -------
    A : (..., 7, 7) or (..., 6, 6).
    b : (..., 7) or (..., 6).
    """
    A, b = task_parameters(x_frame, with_time=with_time)
    if _check_transform(transform) == "mirrored":
        o = 1 if with_time else 0
        A[..., o : o + 3, o : o + 3] = np.swapaxes(A[..., o : o + 3, o : o + 3], -1, -2)
    return A, b


def encode_in_frame(x_W, x_frame, transform: str = "proper"):
    """Pose vectors ``(..., 6)`` in the world expressed in a task frame, by convention.

    ``"proper"`` is :func:`to_frame` (the same numbers). ``"mirrored"`` is the authors'
    ``transform_matrix_3D``: position ``R_frame (x - p_frame)`` instead of
    ``R_frame^T (x - p_frame)``; the angles are the same wrapped offsets as ``"proper"``
    (their code does not wrap, which changes nothing for offsets inside (-pi, pi], as in
    this task), so the switch changes positions only.

    Mirrored and proper agree after decoding whenever the frame at decoding has the
    rotation ``R0`` it had at encoding. Decoded with a frame of rotation ``R1``, a point
    at world offset ``y = x - p`` lands at ``R1^T R0 y`` (mirrored) instead of
    ``R1 R0^T y`` (proper): the two differ by ``2 sin(phi / 2) |y_perp|``, with
    ``phi`` the rotation angle of ``Q = R0 R1^T R1^T R0`` and ``y_perp`` the part of
    ``y`` normal to Q's axis. When ``R1`` is ``R0`` turned by ``theta`` about an axis
    that ``R0`` leaves fixed (e.g. both yaw-only), ``phi = 2 theta``: the error is
    ``2 sin(theta) |y_perp|``.
    """
    if _check_transform(transform) == "proper":
        return to_frame(x_W, x_frame)
    x_W = np.asarray(x_W, dtype=float)
    x_frame = np.asarray(x_frame, dtype=float)
    R = rpy_to_matrix(x_frame[..., 3:6])
    out = np.empty(np.broadcast_shapes(x_W.shape, x_frame.shape))
    out[..., :3] = np.einsum("...ij,...j->...i", R, x_W[..., :3] - x_frame[..., :3])
    out[..., 3:] = wrap_angle(x_W[..., 3:] - x_frame[..., 3:])
    return out


def decode_from_frame(x_j, x_frame, transform: str = "proper"):
    """Inverse of :func:`encode_in_frame`: ``x_W = A x_j + b`` with the ``(A, b)`` of
    :func:`frame_transform_parameters` (angles not wrapped). ``"proper"`` is
    :func:`from_frame`."""
    if _check_transform(transform) == "proper":
        return from_frame(x_j, x_frame)
    x_j = np.asarray(x_j, dtype=float)
    x_frame = np.asarray(x_frame, dtype=float)
    R = rpy_to_matrix(x_frame[..., 3:6])
    out = np.empty(np.broadcast_shapes(x_j.shape, x_frame.shape))
    out[..., :3] = np.einsum("...ji,...j->...i", R, x_j[..., :3]) + x_frame[..., :3]
    out[..., 3:] = x_j[..., 3:] + x_frame[..., 3:]
    return out
