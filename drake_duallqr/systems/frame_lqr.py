"""FrameLqrController: the finite-horizon LQR of one task frame (DualLQR, Single LQR)."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.control.lqr import FiniteHorizonLqr
from drake_duallqr.control.task_frame import TaskFrameLqr
from drake_duallqr.control.timing import index_function

__all__ = ["FrameLqrController"]


class FrameLqrController(LeafSystem):
    """Finite-horizon LQR in task frame F, its command and precision in the world.

    All gains are computed before the run (``lqr``); a control step only indexes them:
    ``x_F = A_F^-1 (x_WE - b_F)``, ``u_F = -Kp_k x_F + ff_k``, ``u_W = A_F u_F`` and
    ``d_W = diag(A_F Q_k A_F^T)`` (the frame's diagonal precision in the world). The step
    is the kernel ``control.task_frame.TaskFrameLqr`` (tested against ``frame_control``);
    this system indexes it by the Context's time.

    Conventions: ``transform`` (``"proper"``, or the authors' ``"mirrored"``: ``A_F``
    rotates by ``R_WF^T``) and ``time_index`` (the step rule of
    :func:`drake_duallqr.control.timing.time_index`, ``"step"`` or ``"authors"``).

    Input ports:
        x_WE (6): end-effector pose in the world.
        x_WF (6): pose of frame F in the world (fixed for the start frame, moving for the target).
    Output ports:
        u_W (6): command of this frame, rotated into the world.
        d_W (6): diagonal of this frame's precision, in the world.
    """

    def __init__(
        self,
        lqr: FiniteHorizonLqr,
        rate_hz: float,
        frame_name: str = "F",
        transform: str = "proper",
        time_index: str = "step",
    ):
        super().__init__()
        # The kernel (it rejects a non-pose LQR), public so that a step can be run without Drake (benchmarks).
        self.kernel = TaskFrameLqr(lqr, transform)
        self._index = index_function(time_index)
        self._rate = float(rate_hz)
        self._n = lqr.n_points
        self.frame_name = frame_name
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._x_WF = self.DeclareVectorInputPort(f"x_W{frame_name}", 6)
        self._u_W = self.DeclareVectorOutputPort("u_W", 6, self._calc_u)
        self._d_W = self.DeclareVectorOutputPort("d_W", 6, self._calc_d)

    # ------------------------------------------------------------------ ports

    def get_x_WE_input_port(self):
        return self._x_WE

    def get_x_WF_input_port(self):
        """The input ``x_W<frame_name>``: frame F's pose (``x_WF`` for the default name)."""
        return self._x_WF

    def get_u_W_output_port(self):
        return self._u_W

    def get_d_W_output_port(self):
        return self._d_W

    def step(self, context) -> int:
        return self._index(context.get_time(), self._rate, self._n)

    def _calc_u(self, context, output: BasicVector):
        self.kernel.command(
            self.step(context), self._x_WE.Eval(context), self._x_WF.Eval(context), output.get_mutable_value()
        )

    def _calc_d(self, context, output: BasicVector):
        self.kernel.precision(self.step(context), self._x_WF.Eval(context), output.get_mutable_value())
