"""PoseCommand: the paper's integrator ``x_{k+1} = A x_k + B u_k`` -> desired tool pose."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["PoseCommand"]


class PoseCommand(LeafSystem):
    """Samples the command every control period and streams the desired tool pose.

    At each control instant t_k: ``x_from = x_WE`` (measured), ``x_to = x_WE + dt u_W``
    (A = I, B = dt I in world pose coordinates). ``hold`` says how the arm gets there:
    ``"zero_order"`` commands ``x_to`` at once (a position-controlled arm that applies
    each command immediately, like the paper's ROS mock hardware); ``"first_order"``
    moves the desired pose linearly from ``x_from`` to ``x_to`` over the period (a joint
    trajectory controller given one waypoint per period, the real robot's look-ahead). An optional ``compute_delay_s`` holds
    ``x_from`` for that long before the motion starts: the command reaches the arm that
    much later, as a controller that computes inside the real-time loop would.

    Input ports:
        x_WE (6): measured tool pose in the world.
        u_W (6): combined command in the world.
    Output ports:
        X_WE_desired (RigidTransform): desired tool pose, for differential IK.
        x_WE_desired (6): the same as a pose vector (for logging).
        u_W_sampled (6): the command sampled at the last control instant (for logging,
            so a logger does not re-evaluate the controllers between instants).
    State (discrete, 20): x_from (6), x_to (6), t_k (1), u (6), n_held (1).

    A control instant whose x_WE or u_W is not finite (e.g. a NaN target pose upstream)
    moves nothing: the last commanded pose is held, u is recorded as 0, n_held counts it.
    """

    def __init__(self, rate_hz: float, compute_delay_s: float = 0.0, hold: str = "first_order"):
        super().__init__()
        if hold not in ("zero_order", "first_order"):
            raise ValueError(f"hold must be zero_order or first_order, got {hold!r}")
        self._zoh = hold == "zero_order"
        self._dt = 1.0 / float(rate_hz)
        if not 0.0 <= compute_delay_s < self._dt:
            raise ValueError(f"compute_delay_s must be in [0, {self._dt:g}) s (one control period), got {compute_delay_s}")
        self._delay = float(compute_delay_s)
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._u_W = self.DeclareVectorInputPort("u_W", 6)
        self._state = self.DeclareDiscreteState(20)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._dt, offset_sec=0.0, update=self._update)
        # The zero-order hold issues a due command straight from its inputs (direct
        # feedthrough); the first-order hold reads its state only.
        deps = {self.all_sources_ticket()} if self._zoh else {self.time_ticket(), self.xd_ticket()}
        self.DeclareAbstractOutputPort("X_WE_desired", lambda: AbstractValue.Make(RigidTransform()), self._calc_X, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("x_WE_desired", 6, self._calc_x, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("u_W_sampled", 6, self._calc_u, prerequisites_of_calc={self.xd_ticket()})

    def set_initial_pose(self, context, x_WE0):
        """Hold ``x_WE0`` until the first control instant."""
        x = np.asarray(x_WE0, dtype=float)
        # t_k = -dt: the first control instant (t = 0) is due at once.
        context.get_mutable_discrete_state(self._state).set_value(np.r_[x, x, -self._dt, np.zeros(6), 0.0])

    def held_steps(self, context) -> int:
        """Control instants so far whose command was not finite (the last pose was held)."""
        return int(context.get_discrete_state(self._state).get_value()[19])

    def _update(self, context, discrete_state):
        x = self._x_WE.Eval(context)
        u = self._u_W.Eval(context)
        z = context.get_discrete_state(self._state).get_value()
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            held = z[6:12]  # hold the last commanded pose
            discrete_state.set_value(self._state, np.concatenate((held, held, (context.get_time(),), np.zeros(6), (z[19] + 1.0,))))
            return
        discrete_state.set_value(self._state, np.concatenate((x, x + self._dt * u, (context.get_time(),), u, (z[19],))))

    def desired(self, context) -> np.ndarray:
        # (The logger evaluates this at 30 Hz: one state read, the time as a float.)
        z = context.get_discrete_state_vector().get_value()
        since = context.get_time() - float(z[12])
        if self._zoh:
            if since >= self._dt - 1e-9 and self._delay == 0.0:
                # A control instant whose update has not been applied yet (systems updating
                # at this same instant see the old state): issue the command now, so a
                # zero-order hold reaches the arm without a period of lag.
                x_to = self._x_WE.Eval(context) + self._dt * self._u_W.Eval(context)
                return x_to if np.all(np.isfinite(x_to)) else z[6:12]
            return z[6:12] if since >= self._delay - 1e-12 else z[:6]
        s = (since - self._delay) / (self._dt - self._delay)
        return z[:6] + min(max(s, 0.0), 1.0) * (z[6:12] - z[:6])

    def _calc_u(self, context, output: BasicVector):
        output.set_value(context.get_discrete_state_vector().get_value()[13:19])

    def _calc_x(self, context, output: BasicVector):
        output.set_value(self.desired(context))

    def _calc_X(self, context, output):
        x = self.desired(context)
        r, p, y = x[3:].tolist()  # floats: no numpy -> Eigen conversion for the angles
        output.set_value(RigidTransform(RollPitchYaw(r, p, y), x[:3]))
