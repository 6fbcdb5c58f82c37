"""FrameLqrController: the finite-horizon LQR of one task frame (DualLQR, Single LQR)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.control.lqr import FiniteHorizonLqr
from drake_duallqr.poses import rpy_to_rows, wrap_angle_scalar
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
        # Per-step constants as Python floats: the step works on one pose, where numpy's
        # per-call overhead would cost more than the arithmetic.
        self._mu_angles = [tuple(a) for a in lqr.mu[:, 3:6].tolist()]
        self._Q_pos = [tuple(map(tuple, q)) for q in lqr.Q[:, :3, :3].tolist()]
        self._q_ang = [tuple(q) for q in np.diagonal(lqr.Q, axis1=1, axis2=2)[:, 3:].tolist()]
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

    # ------------------------------------------------------------------ the maths
    def command(self, k: int, x_WE, x_WF, u_W) -> None:
        """Write this frame's command in the world at step ``k`` into ``u_W`` (6,).

        ``x_WE``, ``x_WF``: (6,) pose vectors in the world; ``0 <= k < n_points``.
        """
        (ex, ey, ez, ea, eb, ec), (fx, fy, fz, fa, fb, fc) = x_WE.tolist(), x_WF.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rpy_to_rows(fa, fb, fc)
        dx, dy, dz = ex - fx, ey - fy, ez - fz
        # Angles relative to the frame (wrapped), then the representative nearest the
        # step's reference (the angle policy in poses.py).
        ra, rb, rc = self._mu_angles[k]
        wrap = wrap_angle_scalar
        x_F = np.array([
            r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz,
            ra + wrap(wrap(ea - fa) - ra), rb + wrap(wrap(eb - fb) - rb), rc + wrap(wrap(ec - fc) - rc),
        ])
        u0, u1, u2, u3, u4, u5 = (self._ff[k] - self._Kp[k] @ x_F).tolist()
        u_W[:] = (r00 * u0 + r01 * u1 + r02 * u2, r10 * u0 + r11 * u1 + r12 * u2, r20 * u0 + r21 * u1 + r22 * u2, u3, u4, u5)

    def precision(self, k: int, x_WF, d_W) -> None:
        """Write the diagonal of this frame's precision in the world at step ``k`` into ``d_W`` (6,)."""
        _, _, _, fa, fb, fc = x_WF.tolist()
        (q00, q01, q02), (q10, q11, q12), (q20, q21, q22) = self._Q_pos[k]
        out = []
        for a, b, c in rpy_to_rows(fa, fb, fc):  # d_i = R_i. Q R_i.^T
            out.append(a * (q00 * a + q01 * b + q02 * c) + b * (q10 * a + q11 * b + q12 * c) + c * (q20 * a + q21 * b + q22 * c))
        d_W[:] = (*out, *self._q_ang[k])

    def control(self, k: int, x_WE, x_WF, u_W, d_W) -> None:
        """One control step without Drake: :meth:`command` and :meth:`precision`."""
        self.command(k, x_WE, x_WF, u_W)
        self.precision(k, x_WF, d_W)

    # ------------------------------------------------------------------ ports
    def _calc_u(self, context, output: BasicVector):
        self.command(self.step(context), self._x_WE.Eval(context), self._x_WF.Eval(context), output.get_mutable_value())

    def _calc_d(self, context, output: BasicVector):
        self.precision(self.step(context), self._x_WF.Eval(context), output.get_mutable_value())
