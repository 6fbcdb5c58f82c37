"""DualLQR's end-frame state as the authors' code has it: the end LQR in a moving frame.

The paper (and :class:`~drake_duallqr.systems.frame_lqr.FrameLqrController`) runs each
frame's LQR in that frame, with the end-effector's angles as Euler-angle offsets from
the frame's, and combines the commands in the world with each frame's precision rotated
there. The authors' ``traj_executor_reactive.py`` instead does this:

* Frames: ``S`` the start frame (fixed), ``T`` the target (moving), ``E`` the tool, and
  the **moving frame** ``M``: ``S`` rigidly attached to ``T``, ``X_TM = X_TS(0)``, so
  ``M = S`` at ``t = 0`` and ``X_WM(t) = X_WT(t) X_TM``.
* Before the run: the start frame's marginal is moved by the tool pose in M at t = 0
  (``x_ME0``), the end frame's by the target pose in M at t = 0 (``x_MT0``), both with
  ``inv_for_lintrans`` (:func:`~drake_duallqr.poses.frame_transform_parameters`), then
  regressed on time (``TPGMM.moved_frame_trajectory``) and given finite-horizon gains.
* Each tick, step ``k``: the start LQR's state is the exact tool pose in S, the end
  LQR's the exact tool pose in M (relative transforms as sxyz angles)::

      x_SE = X_WS^-1 X_WE,   x_ME = X_WM^-1 X_WE
      u_S  = -Kp_S[k] x_SE + ff_S[k],   u_M = -Kp_M[k] x_ME + ff_M[k]
      u_S^M = [R_MS u_S[:3], R_MS u_S[3:]]        (the Euler-rate half too)
      u    = (D_S + D_M)^-1 (D_S u_S^M + D_M u_M),  D_j = diag(Q_j[k]) in j's own coordinates
      x_ME_goal = x_ME + dt u  (in M),   X_WE_goal = X_WM X(x_ME_goal)

  ``D_S`` is not rotated into M although ``u_S`` is: as in their code.

With frames that do not rotate (``S``, ``T`` with zero angles) and the tool starting at
``S``, this is the paper's DualLQR step to round-off (tests/control/test_authors_dual.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drake_duallqr.control import FiniteHorizonLqr, precision_weighted_combination
from drake_duallqr.poses import compose_pose, relative_pose, rpy_to_matrix

__all__ = ["MovingFrameStep", "MovingFrameDualLqr", "moving_frame_offset", "initial_poses_in_moving_frame"]


def moving_frame_offset(x_WS, x_WT0):
    """``x_TM`` (6,): the moving frame in the target, the start frame seen from the
    target at t = 0 (``X_TS(0)``)."""
    return relative_pose(np.asarray(x_WT0, dtype=float), np.asarray(x_WS, dtype=float))


def initial_poses_in_moving_frame(x_WS, x_WT0, x_WE0):
    """``(x_ME0, x_MT0)`` (6,) each: tool and target in M at t = 0, where M = S. The
    start frame's marginal is moved by the first, the end frame's by the second."""
    x_WS = np.asarray(x_WS, dtype=float)
    return relative_pose(x_WS, np.asarray(x_WE0, dtype=float)), relative_pose(x_WS, np.asarray(x_WT0, dtype=float))


class MovingFrameStep(NamedTuple):
    """One tick of :meth:`MovingFrameDualLqr.step`; every array (6,)."""

    x_WE_goal: np.ndarray  # the next commanded tool pose, in the world
    x_ME_goal: np.ndarray  # the same in M: x_ME + dt u
    u: np.ndarray  # combined command, in M
    u_S_in_M: np.ndarray  # the start LQR's command rotated into M (both halves)
    u_M: np.ndarray  # the end LQR's command, in M
    u_S: np.ndarray  # the start LQR's command, in S
    d_S: np.ndarray  # diag(Q_S[k]), S's own coordinates
    d_M: np.ndarray  # diag(Q_M[k]), M's own coordinates
    x_SE: np.ndarray  # tool in S (exact)
    x_ME: np.ndarray  # tool in M (exact)


@dataclass(frozen=True, eq=False)
class MovingFrameDualLqr:
    """The two finite-horizon LQRs of the authors' DualLQR and the moving frame.

    Attributes
    ----------
    lqr_S : FiniteHorizonLqr on the start frame's reference in S coordinates.
    lqr_M : FiniteHorizonLqr on the end frame's reference in M coordinates.
    x_TM : (6,) pose of M in the target (constant).
    """

    lqr_S: FiniteHorizonLqr
    lqr_M: FiniteHorizonLqr
    x_TM: np.ndarray

    def __post_init__(self):
        if self.lqr_S.dim != 6 or self.lqr_M.dim != 6:
            raise ValueError(
                f"the moving-frame DualLQR needs 6-D pose LQRs, got D = {self.lqr_S.dim} and {self.lqr_M.dim}"
            )
        if self.lqr_S.n_points != self.lqr_M.n_points or self.lqr_S.dt != self.lqr_M.dt:
            raise ValueError(
                f"start and end LQRs must share the horizon and dt, got N = {self.lqr_S.n_points}, {self.lqr_M.n_points} "
                f"and dt = {self.lqr_S.dt}, {self.lqr_M.dt}"
            )
        x_TM = np.asarray(self.x_TM, dtype=float)
        if x_TM.shape != (6,) or not np.all(np.isfinite(x_TM)):
            raise ValueError(f"x_TM must be a finite pose vector (6,), got {self.x_TM!r}")
        object.__setattr__(self, "x_TM", x_TM)

    @classmethod
    def fit(cls, reference_S, reference_M, x_TM, dt, rho):
        """Gains from the references ``(mu (N, 6), sigma (N, 6, 6))`` of the start frame
        in S and of the end frame in M (``TPGMM.moved_frame_trajectory`` with the poses
        of :func:`initial_poses_in_moving_frame`)."""
        return cls(FiniteHorizonLqr.fit(*reference_S, dt, rho), FiniteHorizonLqr.fit(*reference_M, dt, rho), x_TM)

    @property
    def dt(self) -> float:
        return self.lqr_S.dt

    def moving_frame(self, x_WT):
        """``x_WM`` (6,) for the target's pose ``x_WT`` (6,): ``X_WT X_TM``."""
        return compose_pose(np.asarray(x_WT, dtype=float), self.x_TM)

    def step(self, k: int, x_WE, x_WS, x_WT) -> MovingFrameStep:
        """One tick at step ``k`` for the tool, start-frame and target poses in the world (6,)."""
        x_WE, x_WS = np.asarray(x_WE, dtype=float), np.asarray(x_WS, dtype=float)
        x_WM = self.moving_frame(x_WT)
        x_SE, x_ME = relative_pose(x_WS, x_WE), relative_pose(x_WM, x_WE)
        u_S, u_M = self.lqr_S.control(k, x_SE), self.lqr_M.control(k, x_ME)
        R_MS = rpy_to_matrix(x_WM[3:]).T @ rpy_to_matrix(x_WS[3:])
        u_S_in_M = np.concatenate([R_MS @ u_S[:3], R_MS @ u_S[3:]])
        i = self.lqr_S.index(k)
        d_S = np.diagonal(self.lqr_S.Q[i]).copy()
        d_M = np.diagonal(self.lqr_M.Q[i]).copy()
        u = precision_weighted_combination(np.stack([u_S_in_M, u_M]), np.stack([d_S, d_M]))
        x_ME_goal = x_ME + self.dt * u
        return MovingFrameStep(compose_pose(x_WM, x_ME_goal), x_ME_goal, u, u_S_in_M, u_M, u_S, d_S, d_M, x_SE, x_ME)
