"""A model of the UR controller's ``servoJ`` on joint targets (pure numpy).

``servoj(q, a, v, t, lookahead_time, gain)`` (UR Script manual; ur_rtde's
``RTDEControlInterface.servoJ(q, speed, acceleration, dt, lookahead_time, gain)``) makes
the arm follow joint targets streamed at the client's rate (120 Hz in the authors'
real-robot executor). UR documents only this much: ``a`` and ``v`` are *not used*,
``lookahead_time`` (0.03 .. 0.2 s) "smoothens the trajectory with this look-ahead time",
``gain`` (100 .. 2000) is a "proportional gain for following the target position". The
filter itself is not published. What is known about it:

* Universal_Robots_Client_Library issue 86: ``servoj(q, 0, 0, 0.002, 0.03, 1200)`` on a
  UR10e lags the streamed targets by ~34 ms (cross-correlation of sent and measured
  joints); with ``sync()`` in place of ``servoj`` the loop-back lag is 4-6 ms, so the
  filter itself adds about the look-ahead time, ~30 ms.
* Universal_Robots_ROS_Driver issue 116 (UR's maintainer): ``servoj`` knows no future
  set-points beyond the look-ahead; a longer look-ahead gives a smoother motion and a
  longer delay. URSim applies the output directly (no dynamics).
* ur_modern_driver issues 47 and 110: position tracking with ``servoj`` overshoots little
  and smooths corners (read there as a pursuit-like controller).

The model chosen here
---------------------
Per joint, two first-order stages, the simplest linear filter that has both of UR's
parameters and reproduces the measured delay:

1. *look-ahead*: the target ``r`` is smoothed, ``ds/dt = (r - s) / lookahead_time``;
2. *gain*: the joint servos to the smoothed target, ``dq/dt = k (s - q)`` with
   ``k = SERVO_RATE_PER_GAIN * gain``, the velocity clipped to the UR5e joint limits.

Its low-frequency delay (the centroid of the step response, ``int (1 - y) dt``, which is
also the steady lag behind a ramp and what a cross-correlation of slow motion measures)
is ``lookahead_time + 1 / k``. ``SERVO_RATE_PER_GAIN`` is calibrated once so that the
authors' setting (look-ahead 0.03 s, gain 600) gives 34 ms, the delay docs/protocol.md cites:
``k = 250 /s`` at gain 600 (a 4 ms servo lag). The delay grows with the look-ahead and
shrinks with the gain (:func:`servoj_delay`). A second-order look-ahead with the same
centroid would be smoother but has no more support in what is published, and a pure
dead time would not smooth at all, which UR says the look-ahead does.

Between streamed targets the target is held (the robot keeps servoing to the last one),
as ur_rtde's control script does. The state is integrated exactly in sub-steps of at most
:data:`UR_CONTROL_PERIOD` (the e-Series' 500 Hz), so the response does not depend on the
step except through the velocity clip, which acts once per sub-step.
:func:`servoj_state_space` gives the same update without the clip as a linear system, for
the simulated arm of the ``grasp`` preset (:mod:`drake_duallqr.scenes.grasp`), where
differential IK already keeps the targets within the joint speed limits.
Notation: ``q`` joint positions (6,), rad; ``qd`` velocities, rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS

__all__ = [
    "UR_CONTROL_PERIOD",
    "LOOKAHEAD_RANGE",
    "GAIN_RANGE",
    "SERVO_RATE_PER_GAIN",
    "servoj_delay",
    "servoj_coefficients",
    "servoj_state_space",
    "check_servoj_arguments",
    "ServoJModel",
    "step_response_delay",
]

#: The e-Series controller's control period (500 Hz), s.
UR_CONTROL_PERIOD = 0.002
#: Ranges UR's script manual gives (and ur_rtde enforces) for servoJ's arguments.
LOOKAHEAD_RANGE = (0.03, 0.2)
GAIN_RANGE = (100.0, 2000.0)
#: Servo rate k per unit of gain (1/s): k = 250 /s at gain 600, so that the delay at
#: (look-ahead 0.03 s, gain 600) is 0.030 + 0.004 = 0.034 s.
SERVO_RATE_PER_GAIN = 1.0 / (600.0 * 0.004)


def check_servoj_arguments(lookahead_time, gain, dt=None) -> tuple:
    """Validate servoJ's look-ahead, gain (and ``dt``) as ur_rtde does; return floats."""
    lookahead_time, gain = float(lookahead_time), float(gain)
    lo, hi = LOOKAHEAD_RANGE
    if not lo <= lookahead_time <= hi:
        raise ValueError(f"servoJ lookahead_time must be in [{lo}, {hi}] s, got {lookahead_time}")
    lo, hi = GAIN_RANGE
    if not lo <= gain <= hi:
        raise ValueError(f"servoJ gain must be in [{lo:g}, {hi:g}], got {gain}")
    if dt is not None:
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"servoJ dt must be a positive time in s, got {dt}")
    return lookahead_time, gain


def servoj_delay(lookahead_time=0.03, gain=600.0) -> float:
    """Low-frequency delay of the model (s): ``lookahead_time + 1 / (SERVO_RATE_PER_GAIN gain)``."""
    lookahead_time, gain = check_servoj_arguments(lookahead_time, gain)
    return lookahead_time + 1.0 / (SERVO_RATE_PER_GAIN * gain)


def servoj_coefficients(h: float, lookahead_time: float, gain: float) -> tuple:
    """``(p, m, c)`` of the exact two-lag update over a step ``h`` (s) with the target held.

    With the errors to the target ``e_s = s - r``, ``e_q = q - r``:
    ``e_s <- p e_s`` and ``e_q <- m e_q + c e_s``, where ``p = exp(-h / lookahead_time)``,
    ``m = exp(-k h)``, ``c = k (p - m) / (k - a)`` (``k h m`` when ``k = a``), ``a = 1 /
    lookahead_time``, ``k = SERVO_RATE_PER_GAIN gain``.
    """
    a = 1.0 / lookahead_time
    k = SERVO_RATE_PER_GAIN * gain
    p, m = math.exp(-a * h), math.exp(-k * h)
    c = k * h * m if abs(k - a) < 1e-9 * k else k / (k - a) * (p - m)
    return p, m, c


def servoj_state_space(h: float, lookahead_time: float = 0.03, gain: float = 600.0, n: int = 6):
    """The model without its velocity clip as a discrete linear system of period ``h``.

    State ``x = [s (n), q (n)]`` (the smoothed target and the joints), input the held
    target ``r`` (n), output ``y = [q, qd]`` (2n) with ``qd = k (s - q)`` (the velocity
    :class:`ServoJModel` reports). ``x <- A x + B r``, ``y = C x`` (``D = 0``): the update
    of :meth:`ServoJModel.advance` over ``h`` while no joint is velocity-limited.
    Returns ``(A (2n, 2n), B (2n, n), C (2n, 2n), D (2n, n))``.
    """
    lookahead_time, gain = check_servoj_arguments(lookahead_time, gain, h)
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"n must be a positive number of joints, got {n!r}")
    p, m, c = servoj_coefficients(h, lookahead_time, gain)
    k = SERVO_RATE_PER_GAIN * gain
    eye, zero = np.eye(n), np.zeros((n, n))
    A = np.block([[p * eye, zero], [c * eye, m * eye]])
    B = np.vstack([(1.0 - p) * eye, (1.0 - m - c) * eye])
    C = np.block([[zero, eye], [k * eye, -k * eye]])
    return A, B, C, np.zeros((2 * n, n))


class ServoJModel:
    """The arm's joints under servoJ, stopJ / servoStop and idle (pure numpy).

    Parameters
    ----------
    q0 : (6,) initial joint positions, rad.
    velocity_limits : (6,) joint speed limits, rad/s (default the UR5e's).
    period : longest integration sub-step, s (default the controller's 2 ms).

    The mode is ``"idle"`` (joints still), ``"servo"`` (following the last target) or
    ``"stopping"`` (decelerating to rest, then idle). Time only passes in :meth:`advance`.
    """

    def __init__(self, q0, velocity_limits=UR5E_JOINT_VELOCITY_LIMITS, period: float = UR_CONTROL_PERIOD):
        vmax = np.asarray(velocity_limits, dtype=float)
        if vmax.shape != (6,) or not np.all(np.isfinite(vmax)) or np.any(vmax <= 0.0):
            raise ValueError(f"velocity_limits must be 6 positive finite values (rad/s), got {velocity_limits!r}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period must be a positive time in s, got {period}")
        self._vmax = vmax
        self._period = float(period)
        self._coefficients_key = None
        self.reset(q0)

    # ------------------------------------------------------------------ state
    def reset(self, q0) -> None:
        """Put the joints at rest at ``q0`` (6,), idle."""
        q0 = np.array(q0, dtype=float)
        if q0.shape != (6,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q must be 6 finite joint positions (rad), got {q0!r}")
        self.q = q0
        self.qd = np.zeros(6)
        self.target = q0.copy()
        self._s = q0.copy()
        self.mode = "idle"
        self._lookahead, self._gain = 0.03, 600.0
        self._deceleration = 0.0

    @property
    def velocity_limits(self) -> np.ndarray:
        return self._vmax.copy()

    # --------------------------------------------------------------- commands
    def servo(self, q_target, lookahead_time=0.03, gain=600.0) -> None:
        """Stream a new joint target (6,); the joints follow it from now on."""
        lookahead_time, gain = check_servoj_arguments(lookahead_time, gain)
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (6,) or not np.all(np.isfinite(q_target)):
            raise ValueError(f"servoJ target must be 6 finite joint positions (rad), got {q_target!r}")
        if self.mode != "servo":
            # A new servoj starts its look-ahead from where the arm is.
            self._s = self.q.copy()
            self.mode = "servo"
        self.target = q_target.copy()
        self._lookahead, self._gain = lookahead_time, gain

    def stop(self, deceleration: float) -> None:
        """Decelerate every joint at ``deceleration`` rad/s^2 to rest (stopJ, servoStop)."""
        deceleration = float(deceleration)
        if not (math.isfinite(deceleration) and deceleration > 0.0):
            raise ValueError(f"deceleration must be positive (rad/s^2), got {deceleration}")
        if self.mode != "idle":
            self.mode = "stopping"
            self._deceleration = deceleration

    def step(self, q_target, dt, lookahead_time=0.03, gain=600.0) -> np.ndarray:
        """One blocking ``servoJ(q_target, _, _, dt, lookahead_time, gain)``: servo, advance ``dt``; return q."""
        check_servoj_arguments(lookahead_time, gain, dt)
        self.servo(q_target, lookahead_time, gain)
        self.advance(dt)
        return self.q.copy()

    # ----------------------------------------------------------- integration
    def advance(self, duration: float) -> None:
        """Let ``duration`` seconds pass (exact sub-steps of at most ``period``)."""
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f"duration must be a non-negative time in s, got {duration}")
        if duration == 0.0:
            return
        n = max(1, math.ceil(duration / self._period - 1e-9))
        h = duration / n
        for _ in range(n):
            if self.mode == "servo":
                self._servo_substep(h)
            elif self.mode == "stopping":
                self._stop_substep(h)
            else:
                self.qd[:] = 0.0

    def _coefficients(self, h):
        """``(p, m, c)`` of the exact two-lag update over ``h`` (cached per setting)."""
        key = (h, self._lookahead, self._gain)
        if key != self._coefficients_key:
            self._coefficients_key, self._coefficients_value = key, servoj_coefficients(h, self._lookahead, self._gain)
        return self._coefficients_value

    def _servo_substep(self, h) -> None:
        # Errors to the held target: e_s' = p e_s, e_q' = m e_q + c e_s (exact for constant r).
        p, m, c = self._coefficients(h)
        r = self.target
        e_s = self._s - r
        e_q = self.q - r
        step = np.clip(m * e_q + c * e_s - e_q, -self._vmax * h, self._vmax * h)
        self._s = r + p * e_s
        self.q = self.q + step
        # Instantaneous velocity at the end of the sub-step (so it does not depend on h).
        k = SERVO_RATE_PER_GAIN * self._gain
        self.qd = np.clip(k * (self._s - self.q), -self._vmax, self._vmax)

    def _stop_substep(self, h) -> None:
        speed = np.abs(self.qd)
        new_speed = np.maximum(speed - self._deceleration * h, 0.0)
        # Exact for constant deceleration, also when a joint comes to rest mid-step.
        distance = np.where(new_speed > 0.0, 0.5 * (speed + new_speed) * h, speed**2 / (2.0 * self._deceleration))
        self.q = self.q + np.sign(self.qd) * distance
        qd_new = np.sign(self.qd) * new_speed
        self.qd = qd_new
        if not np.any(new_speed):
            self.mode = "idle"
            self.target = self.q.copy()
            self._s = self.q.copy()


def step_response_delay(lookahead_time=0.03, gain=600.0, dt=1.0 / 120.0, step=0.01, duration=0.5, joint=0) -> float:
    """Delay (s) of a measured step response: ``int_0^T (1 - y(t)) dt`` over a ``step`` (rad)
    on one joint, commanded every ``dt`` and sampled every controller period (trapezoid rule).

    For a response without velocity clipping this is the model's :func:`servoj_delay`
    (up to the quadrature error); larger steps are slower (the velocity limit).
    """
    model = ServoJModel(np.zeros(6))
    target = np.zeros(6)
    target[joint] = step
    n_cmd = int(round(duration / dt))
    samples = [0.0]
    n_sub = max(1, math.ceil(dt / UR_CONTROL_PERIOD - 1e-9))
    for _ in range(n_cmd):
        model.servo(target, lookahead_time, gain)
        for _ in range(n_sub):
            model.advance(dt / n_sub)
            samples.append(model.q[joint] / step)
    y = np.asarray(samples)
    h = dt / n_sub
    return float(h * (np.sum(1.0 - y) - 0.5 * ((1.0 - y[0]) + (1.0 - y[-1]))))
