"""PoseCommand: the paper's integrator ``x_{k+1} = A x_k + B u_k`` -> desired tool pose."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["PoseCommand"]

# The state, one vector (one read per evaluation on the hot path), by name:
X_FROM, X_TO, T_K, U, N_HELD = slice(0, 6), slice(6, 12), 12, slice(13, 19), 19
PREV_FROM, PREV_TO = slice(20, 26), slice(26, 32)  # the previous command's (a delayed output streams it)
CURRENT = slice(0, 12)  # x_from and x_to: what becomes the previous command's
STATE_SIZE = 32


class PoseCommand(LeafSystem):
    """Samples the command every control period and streams the desired tool pose.

    At each control instant t_k: ``x_from = x_WE`` (measured), ``x_to = x_WE + dt u_W``
    (A = I, B = dt I in world pose coordinates). ``hold`` says how the arm gets there:
    ``"zero_order"`` commands ``x_to`` at once (a position-controlled arm that applies
    each command immediately, like the paper's ROS mock hardware); ``"first_order"``
    moves the desired pose linearly from ``x_from`` to ``x_to`` over the period (a joint
    trajectory controller given one waypoint per period, the real robot's look-ahead).

    An optional ``compute_delay_s`` ``d`` (shorter than the period) delays the whole
    output by ``d``, as a controller that computes inside the real-time loop would: the
    desired pose at ``t`` is the one this system streams at ``t - d`` without delay. The
    command sampled at ``t_k`` is issued at ``t_k + d`` (zero-order: ``x_to`` from then
    on; first-order: the ramp from ``x_from`` to ``x_to`` runs over
    ``[t_k + d, t_{k+1} + d]``); until then the previous command holds. The arm's IK must
    step at ``t_k + d`` to see it (the scenes step it on a grid offset by ``d``): an IK
    stepping only at the control instants would get every command a whole period late.

    Parameter: ``initial_pose`` (6), held until the first control instant; the
    initialization event writes it into the state.

    Input ports:
        x_WE (6): measured tool pose in the world.
        u_W (6): combined command in the world.
    Output ports:
        X_WE_desired (RigidTransform): desired tool pose, for differential IK.
        x_WE_desired (6): the same as a pose vector (for logging).
        u_W_sampled (6): the command sampled at the last control instant (for logging,
            so a logger does not re-evaluate the controllers between instants).
    State (discrete, 32): x_from (6), x_to (6), t_k (1), u (6), n_held (1), and the
        previous command's x_from (6), x_to (6) (what a delayed output still streams).

    A control instant whose x_WE or u_W is not finite (e.g. a NaN target pose upstream)
    moves nothing: the last commanded pose is held, u is recorded as 0, n_held counts it.
    """

    def __init__(
        self, rate_hz: float, compute_delay_s: float = 0.0, hold: str = "first_order", initial_pose=(0.0,) * 6
    ):
        super().__init__()
        if hold not in ("zero_order", "first_order"):
            raise ValueError(f"hold must be zero_order or first_order, got {hold!r}")
        self._zoh = hold == "zero_order"
        self._dt = 1.0 / float(rate_hz)
        if not 0.0 <= compute_delay_s < self._dt:
            raise ValueError(
                f"compute_delay_s must be in [0, {self._dt:g}) s (one control period), got {compute_delay_s}"
            )
        self._delay = float(compute_delay_s)
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._u_W = self.DeclareVectorInputPort("u_W", 6)
        self._state = self.DeclareDiscreteState(STATE_SIZE)
        # The pose held until the first control instant: a parameter, set into the state
        # by the system's own initialization event (a run's reset writes only the parameter).
        x0 = np.asarray(initial_pose, dtype=float)
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_pose must be 6 finite numbers, got {initial_pose!r}")
        self._initial_pose = self.DeclareNumericParameter(BasicVector(x0))
        self.DeclareInitializationDiscreteUpdateEvent(update=self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._dt, offset_sec=0.0, update=self._update)
        # The zero-order hold issues a due command straight from its inputs (direct
        # feedthrough); the first-order hold reads its state only.
        deps = {self.all_sources_ticket()} if self._zoh else {self.time_ticket(), self.xd_ticket()}
        self._X_WE_desired = self.DeclareAbstractOutputPort(
            "X_WE_desired", lambda: AbstractValue.Make(RigidTransform()), self._calc_X, prerequisites_of_calc=deps
        )
        self._x_WE_desired = self.DeclareVectorOutputPort("x_WE_desired", 6, self._calc_x, prerequisites_of_calc=deps)
        self._u_W_sampled = self.DeclareVectorOutputPort(
            "u_W_sampled", 6, self._calc_u, prerequisites_of_calc={self.xd_ticket()}
        )

    # ------------------------------------------------------------------ ports

    def get_x_WE_input_port(self):
        return self._x_WE

    def get_u_W_input_port(self):
        return self._u_W

    def get_X_WE_desired_output_port(self):
        return self._X_WE_desired

    def get_x_WE_desired_output_port(self):
        return self._x_WE_desired

    def get_u_W_sampled_output_port(self):
        return self._u_W_sampled

    def set_initial_pose(self, context, x_WE0):
        """Hold ``x_WE0`` until the first control instant: the parameter, and the state as
        the initialization event sets it (so it holds with or without ``Initialize()``)."""
        x = np.asarray(x_WE0, dtype=float)
        context.get_mutable_numeric_parameter(self._initial_pose).set_value(x)
        context.get_mutable_discrete_state(self._state).set_value(self._start_state(x))

    def _start_state(self, x) -> np.ndarray:
        # t_k = -dt: the first control instant (t = 0) is due at once.
        return np.r_[x, x, -self._dt, np.zeros(6), 0.0, x, x]

    def _initialize(self, context, discrete_state):
        discrete_state.set_value(
            self._state, self._start_state(context.get_numeric_parameter(self._initial_pose).get_value())
        )

    def held_steps(self, context) -> int:
        """Control instants so far whose command was not finite (the last pose was held)."""
        return int(context.get_discrete_state(self._state).get_value()[N_HELD])

    def _update(self, context, discrete_state):
        x = self._x_WE.Eval(context)
        u = self._u_W.Eval(context)
        z = context.get_discrete_state(self._state).get_value()
        previous = z[CURRENT]  # this command's x_from, x_to become the previous command's
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            held = z[X_TO]  # hold the last commanded pose
            discrete_state.set_value(
                self._state,
                np.concatenate((held, held, (context.get_time(),), np.zeros(6), (z[N_HELD] + 1.0,), previous)),
            )
            return
        discrete_state.set_value(
            self._state, np.concatenate((x, x + self._dt * u, (context.get_time(),), u, (z[N_HELD],), previous))
        )

    def desired(self, context) -> np.ndarray:
        # (The logger evaluates this at 30 Hz: one state read, the time as a float.)
        z = context.get_discrete_state_vector().get_value()
        since = context.get_time() - float(z[T_K])
        if self._zoh:
            if since >= self._dt - 1e-9 and self._delay == 0.0:
                # A control instant whose update has not been applied yet (systems updating
                # at this same instant see the old state): issue the command now, so a
                # zero-order hold reaches the arm without a period of lag.
                x_to = self._x_WE.Eval(context) + self._dt * self._u_W.Eval(context)
                return x_to if np.all(np.isfinite(x_to)) else z[X_TO]
            return z[X_TO] if since >= self._delay - 1e-9 else z[PREV_TO]
        d = self._delay
        if d > 0.0 and since <= d + 1e-9:
            # Still the previous command's ramp, whose end is the value at t_k + d itself
            # (as the value at t_k is without delay, to systems updating at t_k).
            s = (since - d + self._dt) / self._dt
            return z[PREV_FROM] + min(max(s, 0.0), 1.0) * (z[PREV_TO] - z[PREV_FROM])
        s = (since - d) / self._dt
        return z[X_FROM] + min(max(s, 0.0), 1.0) * (z[X_TO] - z[X_FROM])

    def _calc_u(self, context, output: BasicVector):
        output.set_value(context.get_discrete_state_vector().get_value()[U])

    def _calc_x(self, context, output: BasicVector):
        output.set_value(self.desired(context))

    def _calc_X(self, context, output):
        x = self.desired(context)
        r, p, y = x[3:].tolist()  # floats: no numpy -> Eigen conversion for the angles
        output.set_value(RigidTransform(RollPitchYaw(r, p, y), x[:3]))
