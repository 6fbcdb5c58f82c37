"""FrameLqrController: the finite-horizon LQR of one task frame (DualLQR, Single LQR)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.control.lqr import FiniteHorizonLqr
from drake_duallqr.poses import rpy_to_matrix, to_frame, wrap_angle
from drake_duallqr.systems._common import step_index

__all__ = ["FrameLqrController"]


class FrameLqrController(LeafSystem):
    """Finite-horizon LQR in task frame F, its command and precision in the world.

    All gains are computed before the run (``lqr``); a control step only indexes them:
    ``x_F = A_F^-1 (x_WE - b_F)``, ``u_F = -Kp_k x_F + ff_k``, ``u_W = A_F u_F`` and
    ``d_W = diag(A_F Q_k A_F^T)`` (the frame's diagonal precision in the world).

    Input ports:
        x_WE (6): end-effector pose in the world.
        x_WF (6): pose of frame F in the world (fixed for the start frame, moving for the target).
    Output ports:
        u_W (6): command of this frame, rotated into the world.
        d_W (6): diagonal of this frame's precision, in the world.
    """

    def __init__(self, lqr: FiniteHorizonLqr, rate_hz: float, frame_name: str = "F"):
        super().__init__()
        if lqr.dim != 6:
            raise ValueError(f"FrameLqrController needs a 6-D pose LQR, got D = {lqr.dim}")
        self._Kp = np.array(lqr.Kp)
        self._ff = np.array(lqr.ff)
        self._mu_angles = np.array(lqr.mu[:, 3:6])
        self._Q = np.array(lqr.Q)
        self._rate = float(rate_hz)
        self._n = lqr.n_points
        self.frame_name = frame_name
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._x_WF = self.DeclareVectorInputPort(f"x_W{frame_name}", 6)
        self.DeclareVectorOutputPort("u_W", 6, self._calc_u)
        self.DeclareVectorOutputPort("d_W", 6, self._calc_d)

    def step(self, context) -> int:
        return step_index(context.get_time(), self._rate, self._n)

    def _calc_u(self, context, output: BasicVector):
        k = self.step(context)
        x_WF = self._x_WF.Eval(context)
        x_F = to_frame(self._x_WE.Eval(context), x_WF)
        # Angles to the representative nearest the reference (the policy in poses.py).
        ref = self._mu_angles[k]
        x_F[3:] = ref + wrap_angle(x_F[3:] - ref)
        u_F = self._ff[k] - self._Kp[k] @ x_F
        R = rpy_to_matrix(x_WF[3:])
        out = output.get_mutable_value()
        out[:3] = R @ u_F[:3]
        out[3:] = u_F[3:]

    def _calc_d(self, context, output: BasicVector):
        k = self.step(context)
        R = rpy_to_matrix(self._x_WF.Eval(context)[3:])
        Q = self._Q[k]
        out = output.get_mutable_value()
        out[:3] = np.einsum("ij,jk,ik->i", R, Q[:3, :3], R)
        out[3:] = np.diagonal(Q)[3:]
