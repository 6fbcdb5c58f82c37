"""TargetPredictor: latency compensation for the measured target pose.

The paper's Discussion names the ~45 ms of motion-capture + arm latency as a cause of
lost accuracy in the grasping experiment and proposes a predictor of the fruit's future
pose. This system sits AFTER the measurement delay and predicts the target pose
``horizon_s`` ahead (the configured latency, optionally plus a control period).

Model and frequency (:mod:`drake_duallqr.estimation.kalman`)
-----------------------------------------------------------
Every pose coordinate is an offset plus a damped sinusoid, all at one angular frequency
``w``; a bank of linear Kalman filters on a log-spaced grid of ``w`` estimates it by the
likelihood of their innovations, and one more filter at the estimate ``w_hat`` makes the
prediction. The maths is the kernel ``estimation.kalman.OscillatorBank`` (tested against
its one-filter-at-a-time reference); this system holds its state in the Context, feeds
it the measurement every ``period_s`` and reads the prediction.

Prediction
----------
With the refined filter's estimate made at ``t_k`` and the current measurement
``y(t)``::

    x_pred(t) = y(t) + [s(t - t_k + h) - s(t - t_k)]   (model flow from t_k)

only the oscillation's *change* over the horizon comes from the model; the current
measurement supplies the rest. Hence ``horizon_s = 0`` is an exact pass-through, a target
whose estimated oscillation is zero (static, ``a = 0``) is predicted exactly at its
measurement, and an error in the offset ``c`` never reaches the output. The output
reads the input (direct feedthrough) and the state's own time stamp ``t_k``, so it is
right whether or not this system's update at the current instant has been applied yet
(systems updating at the same instant read the pre-update state).

Robustness: a non-finite measured coordinate is skipped by every filter (no update, no
likelihood) and its output is the model's own prediction ``c + s`` (a dropout keeps the
swing going); a non-finite update leaves the state as it was. Angles: before each
update the measured angles are moved by multiples of 2 pi onto the branch of the
refined filter's estimate (as ``np.unwrap`` would), so the filters see a continuous
signal through +-pi; the output, the measurement plus a small change, stays in the
measurement's range. Without oscillation the likelihoods carry no information about
``w`` and the ``frequency`` output is meaningless; the prediction is still the
measurement.

Ports and state
---------------
Input ports:
    x_WT_measured (6): measured (delayed) target pose vector.
Output ports:
    x_WT_predicted (6): the target pose predicted ``horizon_s`` ahead.
    frequency (1): the estimate ``w_hat`` (rad/s), for logging.
State: one discrete group of :attr:`TargetPredictor.state_size`, the bank's state vector
(its layout: :mod:`drake_duallqr.estimation.kalman`), updated every ``period_s`` from
t = 0. The initialization event (a discrete update) starts it at the measurement then
(:meth:`TargetPredictor.initialize`); a measurement that is not finite then leaves it
uninitialised, and the first finite one initialises it. Behind a
:class:`~drake_duallqr.systems.latency.PoseDelay`, whose register is filled in the
batch before, the measurement at initialization is the target's pose at t = 0. The
output does not depend on which: before and after, ``s = s_dot = 0``, so the prediction
is the measurement itself.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.estimation.kalman import OscillatorBank

__all__ = ["TargetPredictor"]


class TargetPredictor(LeafSystem):
    """Predicts the target pose ``horizon_s`` ahead of its delayed measurement.

    See the module docstring for the model, the frequency bank, the prediction and the
    state layout.

    Input ports:
        x_WT_measured (6): measured target pose vector (after the latency).
    Output ports:
        x_WT_predicted (6): predicted target pose vector ``horizon_s`` ahead.
        frequency (1): estimated angular frequency of the oscillation (rad/s).

    Parameters
    ----------
    horizon_s : prediction horizon (s), >= 0; 0 is an exact pass-through.
    period_s : filter update period (s), > 0 (e.g. the control period).
    frequency_bounds, n_frequencies, frequency_guess, memory_s, decay_rate,
    measurement_std, amplitude_std, offset_noise, acceleration_noise : the bank's model
        and grid, see :class:`~drake_duallqr.estimation.kalman.OscillatorBank`.
    """

    def __init__(
        self,
        horizon_s: float,
        period_s: float,
        *,
        frequency_bounds=(0.3, 30.0),
        n_frequencies: int = 48,
        frequency_guess: float | None = None,
        memory_s: float = 5.0,
        decay_rate: float = 0.0,
        measurement_std=1e-3,
        amplitude_std=(0.15, 0.15, 0.15, 0.45, 0.45, 0.45),
        offset_noise=1e-3,
        acceleration_noise=1e-2,
    ):
        super().__init__()
        h = float(horizon_s)
        if not (math.isfinite(h) and h >= 0.0):
            raise ValueError(f"horizon_s must be finite and >= 0, got {h}")
        self._h = h
        # The kernel, public so that a step can be run without Drake (benchmarks); it
        # checks its own parameters.
        self.bank = OscillatorBank(
            period_s,
            frequency_bounds=frequency_bounds,
            n_frequencies=n_frequencies,
            frequency_guess=frequency_guess,
            memory_s=memory_s,
            decay_rate=decay_rate,
            measurement_std=measurement_std,
            amplitude_std=amplitude_std,
            offset_noise=offset_noise,
            acceleration_noise=acceleration_noise,
        )
        self._dt = self.bank.period_s
        self.state_size = self.bank.state_size
        # Not initialised: the first finite measurement initialises it.
        self._state_index = self.DeclareDiscreteState(self.bank.initial_state(np.zeros(6), 0.0, initialized=False))
        self._x_port = self.DeclareVectorInputPort("x_WT_measured", 6)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._dt, offset_sec=0.0, update=self._update)
        self.DeclareInitializationDiscreteUpdateEvent(update=self._initialize)
        deps = (
            {self._x_port.ticket()} if self._h == 0.0 else {self._x_port.ticket(), self.xd_ticket(), self.time_ticket()}
        )
        self._pred_port = self.DeclareVectorOutputPort(
            "x_WT_predicted", 6, self._calc_predicted, prerequisites_of_calc=deps
        )
        self._w_port = self.DeclareVectorOutputPort(
            "frequency", 1, self._calc_frequency, prerequisites_of_calc={self.xd_ticket()}
        )

    # ------------------------------------------------------------------ ports

    def get_x_WT_measured_input_port(self):
        return self._x_port

    def get_x_WT_predicted_output_port(self):
        return self._pred_port

    def get_frequency_output_port(self):
        return self._w_port

    @property
    def horizon_s(self) -> float:
        return self._h

    @property
    def period_s(self) -> float:
        return self._dt

    # ------------------------------------------------------------------ state

    def initialize(self, context, x0) -> None:
        """Start every filter at the measurement ``x0`` (6,) at ``context``'s time.

        ``c = x0``, no oscillation (``s = s_dot = 0``) with the prior amplitude variance,
        likelihoods zero, ``w_hat = frequency_guess``. ``context`` is this system's own.
        (What the initialization event does from the input, for a Context stepped by hand.)
        """
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be a finite pose vector of shape (6,), got {x0}")
        context.get_mutable_discrete_state(self._state_index).set_value(self.bank.initial_state(x0, context.get_time()))

    def _initialize(self, context, discrete_state):
        x0 = self._x_port.Eval(context)
        if np.all(np.isfinite(x0)):
            discrete_state.set_value(self._state_index, self.bank.initial_state(x0, context.get_time()))

    def estimate(self, context) -> dict:
        """The refined filter's estimate in ``context``: ``c, s, s_dot, amplitude`` (6,)
        (amplitude ``hypot(s, s_dot / w)``), ``w``, the grid's ``log_likelihood``
        (n_frequencies,), ``t_k`` and ``initialized``."""
        return self.bank.estimate(context.get_discrete_state(self._state_index).get_value())

    # ------------------------------------------------------------------ events and outputs

    def _update(self, context, discrete_state):
        z = context.get_discrete_state(self._state_index).get_value()
        out = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        self.bank.update(z, self._x_port.Eval(context), context.get_time(), out)

    def _calc_predicted(self, context, output: BasicVector):
        y = self._x_port.Eval(context)
        if self._h == 0.0:  # an exact pass-through that does not read the state
            output.SetFromVector(y)
            return
        z = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(self.bank.predict(z, y, context.get_time(), self._h))

    def _calc_frequency(self, context, output: BasicVector):
        output.SetAtIndex(0, self.bank.frequency(context.get_discrete_state(self._state_index).get_value()))
