"""One task frame's finite-horizon LQR step: world -> frame, command, frame -> world.

Frame ``F`` has pose ``x_WF`` in the world, and its 6-D task parameters
``A_F = blockdiag(R_WF, I3)``, ``b_F = x_WF`` (eq. tp-transform,
:func:`drake_duallqr.poses.task_parameters`). Its LQR (:class:`FiniteHorizonLqr`) was
fitted to the GMR reference expressed in ``F``. At step ``k``::

    x_F = A_F^-1 (x_WE - b_F)         (poses.to_frame; angles wrapped, then moved to the
                                       representative nearest mu_k's angles)
    u_F = -Kp_k x_F + ff_k            (FiniteHorizonLqr.control)
    u_W = A_F u_F                     (positions rotated, angle rates as they are)
    d_W = diag(A_F Q_k A_F')          (the frame's diagonal precision in the world)

``A_F`` is orthogonal, so ``A_F Q_k A_F'`` is the precision of the world covariance
``A_F Sigma_k A_F'``: positions rotate, angles (offset only) keep their precision.

Under the authors' mirrored frame transform (``transform="mirrored"``,
:func:`drake_duallqr.poses.frame_transform_parameters`) ``A_F = blockdiag(R_WF^T, I3)``:
the same step with ``R_WF`` replaced by its transpose.

* :func:`frame_control` and :func:`diagonal_precision_in_world` are the reference,
  written with the library functions;
* :class:`TaskFrameLqr` is the per-step fast path (``FrameLqrController``'s step): the
  same formulas on Python floats from gains stored at construction, writing into
  preallocated outputs. It agrees with the reference to round-off (tested to 1e-12; the
  frame transform and the angle policy are the very operations of ``to_frame``).
"""

from __future__ import annotations

import numpy as np

from drake_duallqr.control.lqr import FiniteHorizonLqr
from drake_duallqr.poses import (
    encode_in_frame,
    frame_transform_parameters,
    rpy_to_matrix,
    rpy_to_rows,
    wrap_angle_scalar,
)

__all__ = ["diagonal_precision_in_world", "frame_control", "TaskFrameLqr"]


def diagonal_precision_in_world(precision_local, R):
    """Diagonal of ``A P A'`` for ``A = blockdiag(R, I3)`` without forming ``A``.

    Parameters
    ----------
    precision_local : array_like, shape (..., 6, 6)
        Precision ``P`` in the frame.
    R : array_like, shape (..., 3, 3)
        Rotation of the frame in the world, ``R_WF``.

    Returns
    -------
    ndarray, shape (..., 6)
    """
    P = np.asarray(precision_local, dtype=float)
    R = np.asarray(R, dtype=float)
    if P.shape[-2:] != (6, 6) or R.shape[-2:] != (3, 3):
        raise ValueError(f"precision_local must be (..., 6, 6) and R (..., 3, 3), got {P.shape} and {R.shape}")
    pos = np.einsum("...ij,...jk,...ik->...i", R, P[..., :3, :3], R)
    ang = np.diagonal(P[..., 3:, 3:], axis1=-2, axis2=-1)
    lead = np.broadcast_shapes(pos.shape[:-1], ang.shape[:-1])
    out = np.empty(lead + (6,))
    out[..., :3] = pos
    out[..., 3:] = ang
    return out


def frame_control(lqr: FiniteHorizonLqr, k, x_WE, x_WF, transform: str = "proper"):
    """Reference step of frame ``F``: ``(u_W, d_W)``, each (6,), at step ``k``.

    Parameters
    ----------
    lqr : FiniteHorizonLqr
        The frame's 6-D LQR.
    k : int
        Control step, >= 0 (steps past the end hold the last row).
    x_WE, x_WF : array_like, shape (6,)
        End-effector and frame poses in the world.
    transform : ``"proper"`` (the paper's eq. tp-transform) or ``"mirrored"`` (the authors').
    """
    x_WF = np.asarray(x_WF, dtype=float)
    u_F = lqr.control(k, encode_in_frame(x_WE, x_WF, transform), wrap_angles=True)
    R = rpy_to_matrix(x_WF[3:])  # A_F's block: R_WF, or R_WF^T mirrored (poses.frame_transform_parameters)
    R = R.T if transform == "mirrored" else R
    return np.r_[R @ u_F[:3], u_F[3:]], diagonal_precision_in_world(lqr.Q[lqr.index(k)], R)


class TaskFrameLqr:
    """Per-step fast path of :func:`frame_control` for one 6-D :class:`FiniteHorizonLqr`.

    Everything a step needs is copied out of ``lqr`` at construction; :meth:`command` and
    :meth:`precision` only index, multiply and add, on Python floats where numpy's
    per-call overhead on 3-vectors would cost more than the arithmetic.

    Parameters
    ----------
    lqr : FiniteHorizonLqr
        Gains of the frame, ``D = 6``.
    transform : ``"proper"`` or ``"mirrored"`` (the module docstring).
    """

    def __init__(self, lqr: FiniteHorizonLqr, transform: str = "proper"):
        if lqr.dim != 6:
            raise ValueError(f"a task-frame LQR needs a 6-D pose LQR, got D = {lqr.dim}")
        frame_transform_parameters(np.zeros(6), transform)  # checks the name
        self.transform = transform
        self._rows = _transposed_rows if transform == "mirrored" else rpy_to_rows
        self.lqr = lqr
        self.n_points = lqr.n_points
        self._Kp = np.array(lqr.Kp)
        self._ff = np.array(lqr.ff)
        self._mu_angles = [tuple(a) for a in lqr.mu[:, 3:6].tolist()]
        self._Q_pos = [tuple(map(tuple, q)) for q in lqr.Q[:, :3, :3].tolist()]
        self._q_ang = [tuple(q) for q in np.diagonal(lqr.Q, axis1=1, axis2=2)[:, 3:].tolist()]

    def command(self, k: int, x_WE, x_WF, u_W) -> None:
        """Write the frame's command in the world at step ``k`` into ``u_W`` (6,).

        ``x_WE``, ``x_WF``: (6,) ndarrays, pose vectors in the world; ``0 <= k < n_points``.
        """
        (ex, ey, ez, ea, eb, ec), (fx, fy, fz, fa, fb, fc) = x_WE.tolist(), x_WF.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rows(fa, fb, fc)
        dx, dy, dz = ex - fx, ey - fy, ez - fz
        # Angles relative to the frame (wrapped), then the representative nearest the
        # step's reference (the angle policy in poses.py).
        ra, rb, rc = self._mu_angles[k]
        wrap = wrap_angle_scalar
        x_F = np.array(
            [
                r00 * dx + r10 * dy + r20 * dz,
                r01 * dx + r11 * dy + r21 * dz,
                r02 * dx + r12 * dy + r22 * dz,
                ra + wrap(wrap(ea - fa) - ra),
                rb + wrap(wrap(eb - fb) - rb),
                rc + wrap(wrap(ec - fc) - rc),
            ]
        )
        u0, u1, u2, u3, u4, u5 = (self._ff[k] - self._Kp[k] @ x_F).tolist()
        u_W[:] = (
            r00 * u0 + r01 * u1 + r02 * u2,
            r10 * u0 + r11 * u1 + r12 * u2,
            r20 * u0 + r21 * u1 + r22 * u2,
            u3,
            u4,
            u5,
        )

    def precision(self, k: int, x_WF, d_W) -> None:
        """Write the diagonal of the frame's precision in the world at step ``k`` into ``d_W`` (6,)."""
        _, _, _, fa, fb, fc = x_WF.tolist()
        (q00, q01, q02), (q10, q11, q12), (q20, q21, q22) = self._Q_pos[k]
        out = []
        for a, b, c in self._rows(fa, fb, fc):  # d_i = R_i. Q R_i.^T
            out.append(
                a * (q00 * a + q01 * b + q02 * c)
                + b * (q10 * a + q11 * b + q12 * c)
                + c * (q20 * a + q21 * b + q22 * c)
            )
        d_W[:] = (*out, *self._q_ang[k])


def _transposed_rows(roll: float, pitch: float, yaw: float) -> tuple:
    """Rows of ``R^T`` for the mirrored transform: the columns of :func:`rpy_to_rows`."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rpy_to_rows(roll, pitch, yaw)
    return ((r00, r10, r20), (r01, r11, r21), (r02, r12, r22))
