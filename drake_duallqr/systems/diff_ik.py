"""DifferentialIk: Drake's differential-IK integrator, on a grid that may be offset."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsStatus, DoDifferentialInverseKinematics
from pydrake.systems.framework import LeafSystem

__all__ = ["DifferentialIk"]


class DifferentialIk(LeafSystem):
    """Joint positions integrated by differential IK every ``period_s``, at
    ``offset_s + m period_s``.

    Each update is the one of Drake's ``DifferentialInverseKinematicsIntegrator``
    (``DoDifferentialInverseKinematics`` on the plant at the state's positions, then
    ``q + period * v``, or ``q`` when no solution is found; the same call, so the same
    numbers), but the grid may start at ``offset_s``: a command issued ``d`` after each
    control instant (a compute delay) is stepped at that moment, not a period later. The
    integrator's own events sit at multiples of its period.

    Keeps a scratch Context of ``plant`` (not part of the Diagram's state: overwritten
    from the state at every update).

    As the integrator's, the positions start at the ``robot_state`` input's at
    initialization when it is connected (an initialization event); otherwise they are the
    state's (:meth:`SetPositions`).

    Input ports:
        X_AE_desired (RigidTransform): desired pose of ``frame`` in the world.
        robot_state (optional, positions then velocities): the positions it starts at.
    Output ports:
        joint_positions (n): the integrated positions (state).
    """

    def __init__(self, plant, frame, period_s: float, parameters, offset_s: float = 0.0):
        super().__init__()
        if not (period_s > 0.0 and 0.0 <= offset_s < float("inf")):
            raise ValueError(f"need period_s > 0 and offset_s >= 0, got {period_s}, {offset_s}")
        self._plant, self._frame, self._h = plant, frame, float(period_s)
        parameters.set_time_step(self._h)
        self._params = parameters
        self._scratch = plant.CreateDefaultContext()
        self._X = self.DeclareAbstractInputPort("X_AE_desired", AbstractValue.Make(RigidTransform()))
        self._robot_state = self.DeclareVectorInputPort("robot_state", plant.num_multibody_states())
        self._q = self.DeclareDiscreteState(plant.num_positions())
        self.DeclareInitializationDiscreteUpdateEvent(update=self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=float(offset_s), update=self._integrate)
        self._joint_positions = self.DeclareStateOutputPort("joint_positions", self._q)

    # ------------------------------------------------------------------ ports

    def get_X_AE_desired_input_port(self):
        return self._X

    def get_robot_state_input_port(self):
        return self._robot_state

    def get_joint_positions_output_port(self):
        return self._joint_positions

    def get_parameters(self):
        """The DifferentialInverseKinematicsParameters (time step set to the period)."""
        return self._params

    def SetPositions(self, context, q) -> None:
        """Set the integrator's positions (n,) in its ``context``."""
        context.SetDiscreteState(self._q, q)

    def _initialize(self, context, discrete_state):
        if self._robot_state.HasValue(context):
            discrete_state.set_value(self._q, self._robot_state.Eval(context)[: self._plant.num_positions()])

    def _integrate(self, context, discrete_state):
        q = context.get_discrete_state(self._q).get_value()
        self._plant.SetPositions(self._scratch, q)
        result = DoDifferentialInverseKinematics(
            self._plant, self._scratch, self._X.Eval(context), self._plant.world_frame(), self._frame, self._params
        )
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            discrete_state.set_value(self._q, q)
        else:
            discrete_state.set_value(self._q, q + self._h * result.joint_velocities)
