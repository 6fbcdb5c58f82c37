"""PositionIk: the authors' IK, a position-level solve to convergence applied at once."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.ur5e.ik import solve_ik

__all__ = ["PositionIk"]


class PositionIk(LeafSystem):
    """UR5e joint positions solved for the desired tool pose every ``period_s`` (at
    ``offset_s + m period_s``) and applied at once, as the authors' mock hardware applied
    roboticstoolbox's ``ik_LM`` solution: :func:`drake_duallqr.ur5e.ik.solve_ik` seeded
    with the current joints, 30 iterations, 100 searches, tolerance 1e-6 on
    ``E = e'e / 2``, no joint limits, no velocity limit. Like their code, the last
    iterate is applied even when the solve fails (the count is kept in the state).
    ``base_pose``: the pose vector of the UR5e's ``base_link`` in the world (None: the
    world is ``base_link``, the frame :func:`~drake_duallqr.ur5e.ik.solve_ik` solves in);
    the desired pose is taken into ``base_link`` first.

    The joints start at the ``robot_state`` input's positions at initialization when it
    is connected (an initialization event, as Drake's differential-IK integrator does);
    otherwise they are the state's (:meth:`SetPositions`).

    Input ports:
        X_AE_desired (RigidTransform): desired tool pose in the world.
        robot_state (12, optional): positions then velocities; the joints it starts at.
    Output ports:
        joint_positions (6): the applied joints.
    State (discrete): ``q``, the joints (6); ``failures``, solves so far that did not converge (1).
    """

    def __init__(self, period_s: float, offset_s: float = 0.0, base_pose=None, **solver_options):
        super().__init__()
        if not (period_s > 0.0 and 0.0 <= offset_s < float("inf")):
            raise ValueError(f"need period_s > 0 and offset_s >= 0, got {period_s}, {offset_s}")
        self._options = solver_options
        self._X_B_W = None if base_pose is None else np.linalg.inv(pose_to_matrix(np.asarray(base_pose, dtype=float)))
        self._X = self.DeclareAbstractInputPort("X_AE_desired", AbstractValue.Make(RigidTransform()))
        self._robot_state = self.DeclareVectorInputPort("robot_state", 12)
        self._q = self.DeclareDiscreteState(6)
        self._failures = self.DeclareDiscreteState(1)
        self.DeclareInitializationDiscreteUpdateEvent(update=self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=float(period_s), offset_sec=float(offset_s), update=self._solve
        )
        self._joint_positions = self.DeclareVectorOutputPort(
            "joint_positions",
            6,
            lambda c, o: o.set_value(c.get_discrete_state(self._q).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    # ------------------------------------------------------------------ ports

    def get_X_AE_desired_input_port(self):
        return self._X

    def get_robot_state_input_port(self):
        return self._robot_state

    def get_joint_positions_output_port(self):
        return self._joint_positions

    def SetPositions(self, context, q) -> None:
        """Set the joints (6,) in ``context`` and clear the failure count."""
        context.SetDiscreteState(self._q, np.asarray(q, dtype=float))
        context.SetDiscreteState(self._failures, np.zeros(1))

    def _initialize(self, context, discrete_state):
        if self._robot_state.HasValue(context):
            discrete_state.set_value(self._q, self._robot_state.Eval(context)[:6])
            discrete_state.set_value(self._failures, np.zeros(1))

    def failures(self, context) -> int:
        """Solves so far that did not converge."""
        return int(context.get_discrete_state(self._failures).get_value()[0])

    def _solve(self, context, discrete_state):
        q = context.get_discrete_state(self._q).get_value()
        X_WE = self._X.Eval(context).GetAsMatrix4()
        result = solve_ik(X_WE if self._X_B_W is None else self._X_B_W @ X_WE, q, **self._options)
        discrete_state.set_value(self._q, result.q)
        failed = context.get_discrete_state(self._failures).get_value()[0] + (not result.success)
        discrete_state.set_value(self._failures, np.array([failed]))
