"""MovingFrameDualLqrController: DualLQR as the authors' code runs it, in the moving frame M."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from drake_duallqr.control.authors_dual import MovingFrameDualLqr, initial_poses_in_moving_frame, moving_frame_offset
from drake_duallqr.control.lqr import FiniteHorizonLqr
from drake_duallqr.control.timing import index_function
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import pose_difference

__all__ = ["MovingFrameDualLqrController"]


class MovingFrameDualLqrController(LeafSystem):
    """The start frame's LQR in S and the end frame's in M (S riding on the target), their
    commands combined in M: a thin adapter over
    :class:`~drake_duallqr.control.authors_dual.MovingFrameDualLqr` (the maths, its
    docstring, and tests/control/test_authors_dual.py).

    The end LQR's reference depends on where the target is in S at t = 0 (the model's end
    frame is moved by the target's pose in M = S at that instant): the initialization
    event (a discrete update) keeps the ``x_WT`` input then in the state, and the run's
    gains are fitted from it and the ``x_WS`` input when first needed and cached until
    the state changes (the next run's initialization); the start LQR's once, here (the tool
    starts at S: ``x_ME(0) = 0``). Each step indexes them by the Context's time
    (``time_index``: ``"step"`` or ``"authors"``). ``transform`` and ``covariance``
    are the conventions the references are built with (``TPGMM.moved_frame_trajectory``).

    Input ports:
        x_WE (6): end-effector pose in the world.
        x_WS (6): the start frame S in the world.
        x_WT (6): the target (end frame) in the world.
    Output ports:
        u_W (6): the world pose rate that takes x_WE to the kernel's next goal in one
            control period, ``(x_WE_goal - x_WE) / dt`` (angles wrapped), so that
            PoseCommand's ``x_WE + dt u_W`` is the authors' goal ``X_WM (x_ME + dt u)``.
        u_M (6): the combined command in M (for logging).
    State (discrete, two groups of 6): ``x_WT0`` and ``x_WS0``, the target and the start
    frame at initialization (NaN before it); the run's kernel is computed from them once.
    """

    def __init__(
        self,
        model: TPGMM,
        rate_hz: float,
        n_steps: int,
        rho: float,
        transform: str = "proper",
        covariance: str = "paper",
        time_index: str = "step",
    ):
        super().__init__()
        if model.n_frames != 2:
            raise ValueError(f"the moving-frame DualLQR takes a model of 2 task frames, got {model.n_frames}")
        self._model, self._transform, self._covariance = model, transform, covariance
        self._dt, self._rho, self._rate, self._n = 1.0 / float(rate_hz), float(rho), float(rate_hz), int(n_steps)
        self._t = np.linspace(0.0, 100.0, self._n)
        # The tool starts at S, so x_ME(0) = x_SE(0) = 0 for every run: the start LQR is fixed.
        self.lqr_S = FiniteHorizonLqr.fit(
            *model.moved_frame_trajectory(0, np.zeros(6), transform, covariance, self._t), self._dt, self._rho
        )
        self._index = index_function(time_index)
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._x_WS_in = self.DeclareVectorInputPort("x_WS", 6)
        self._x_WT = self.DeclareVectorInputPort("x_WT", 6)
        self._x_WT0 = self.DeclareDiscreteState(np.full(6, np.nan))
        self._x_WS0 = self.DeclareDiscreteState(np.full(6, np.nan))
        self.DeclareInitializationDiscreteUpdateEvent(update=self._initialize)
        # The run's kernel depends on the two poses captured at initialization only: not on
        # the x_WS input's ticket, which its source invalidates at every step (the fit would
        # then be redone at every control tick, 96 times a run, the same answer each time).
        self._kernel = self.DeclareCacheEntry(
            "kernel",
            ValueProducer(allocate=AbstractValue.Make(None).Clone, calc=self._calc_kernel),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self._u_W = self.DeclareVectorOutputPort("u_W", 6, self._calc_u_W)
        self._u_M = self.DeclareVectorOutputPort("u_M", 6, self._calc_u_M)

    # ------------------------------------------------------------------ ports

    def get_x_WE_input_port(self):
        return self._x_WE

    def get_x_WS_input_port(self):
        return self._x_WS_in

    def get_x_WT_input_port(self):
        return self._x_WT

    def get_u_W_output_port(self):
        return self._u_W

    def get_u_M_output_port(self):
        return self._u_M

    def kernel_for(self, x_WT0, x_WS) -> MovingFrameDualLqr:
        """The run's kernel for the target at ``x_WT0`` (6,) at t = 0 and the start frame at
        ``x_WS`` (6,): M = S then, and the end frame's marginal moved by the target's pose in M."""
        x_WT0, x_WS = _initial_poses(x_WT0, x_WS)
        _, x_MT0 = initial_poses_in_moving_frame(x_WS, x_WT0, x_WS)
        lqr_M = FiniteHorizonLqr.fit(
            *self._model.moved_frame_trajectory(1, x_MT0, self._transform, self._covariance, self._t),
            self._dt,
            self._rho,
        )
        return MovingFrameDualLqr(self.lqr_S, lqr_M, moving_frame_offset(x_WS, x_WT0))

    def kernel(self, context) -> MovingFrameDualLqr:
        """The run's kernel in ``context`` (after its initialization event)."""
        return self._kernel.Eval(context)

    def _initialize(self, context, discrete_state):
        x_WT0, x_WS = self._x_WT.Eval(context), self._x_WS_in.Eval(context)
        _initial_poses(x_WT0, x_WS)  # refuses a pose that is not finite, here
        discrete_state.set_value(self._x_WT0, x_WT0)
        discrete_state.set_value(self._x_WS0, x_WS)

    def _calc_kernel(self, context, value):
        x_WT0 = context.get_discrete_state(self._x_WT0).get_value()
        if np.isnan(x_WT0).all():
            raise RuntimeError("MovingFrameDualLqrController: not initialised (Simulator.Initialize) in this Context")
        value.set_value(self.kernel_for(x_WT0, context.get_discrete_state(self._x_WS0).get_value()))

    def _step(self, context):
        kernel = self.kernel(context)
        x_WE, x_WS, x_WT = self._x_WE.Eval(context), self._x_WS_in.Eval(context), self._x_WT.Eval(context)
        if not all(np.all(np.isfinite(x)) for x in (x_WE, x_WS, x_WT)):
            return None, x_WE  # PoseCommand holds the last pose
        return kernel.step(self._index(context.get_time(), self._rate, self._n), x_WE, x_WS, x_WT), x_WE

    def _calc_u_W(self, context, output: BasicVector):
        step, x_WE = self._step(context)
        output.set_value(np.full(6, np.nan) if step is None else pose_difference(step.x_WE_goal, x_WE) / self._dt)

    def _calc_u_M(self, context, output: BasicVector):
        step, _ = self._step(context)
        output.set_value(np.full(6, np.nan) if step is None else step.u)


def _initial_poses(x_WT0, x_WS):
    """``x_WT0`` and ``x_WS`` as float arrays; ValueError unless 6 finite numbers each."""
    x_WT0, x_WS = np.asarray(x_WT0, dtype=float), np.asarray(x_WS, dtype=float)
    for name, x in (("target", x_WT0), ("start frame", x_WS)):
        if x.shape != (6,) or not np.all(np.isfinite(x)):
            raise ValueError(f"the {name} pose at t = 0 must be 6 finite numbers, got {x!r}")
    return x_WT0, x_WS
