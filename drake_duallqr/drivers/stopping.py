"""Stopping the arm, and seeing that it stopped.

ur_rtde's ``stopJ`` returns nothing, and when the control script on the robot is not
answering it does nothing either: a stop that was *sent* is not a stop. So every stop
here is followed by readings of the arm's own state over RTDE (``getActualQd``: joint
speeds) until the arm is seen at rest, within a deadline, and escalated when it is not:

1. ``stopJ(deceleration, asynchronous=True)`` (sent, not waited for: ur_rtde's blocking
   form waits 4 s for a control script that does not answer, and returns nothing either way);
2. if the arm is not seen at rest: ``triggerProtectiveStop()`` (the controller halts the
   arm in its safety system; also over the control script);
3. if still not: the dashboard server's ``stop`` (port 29999, a separate TCP connection:
   it stops the running program, which on a UR halts the arm), when a dashboard client
   is connected.

"At rest" is a measurement: the largest joint speed below ``speed_threshold`` rad/s in
``reads`` successive readings. :class:`StopReport` is what the run reports: whether the
stop was confirmed, by which step, how long after the request, and the last reading.
Nothing here ever says the arm stopped unless a reading said so.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["StopSettings", "StopReport", "read_joint_speed", "wait_at_rest", "stop_and_confirm", "call_with_timeout"]

ESCALATION = ("stopJ", "protective_stop", "dashboard_stop")
NOT_SENT = "not sent: "


@dataclass(frozen=True)
class StopSettings:
    """``deceleration`` for stopJ (rad/s^2); ``speed_threshold`` (rad/s) and ``reads`` (in a
    row) for "at rest"; ``timeout`` (s) to see the arm at rest after stopJ is sent (the
    UR5e stops from its top joint speed, pi rad/s, in 1.6 s at 2 rad/s^2), ``escalation_timeout``
    (s) after each further step; ``poll`` (s) between readings (the RTDE stream's 500 Hz
    period is 0.002 s); ``call_timeout`` (s): how long a step's call may take before the
    readings go on without it (it is left running in its thread)."""

    deceleration: float = 2.0
    speed_threshold: float = 0.01
    reads: int = 3
    timeout: float = 2.0
    escalation_timeout: float = 1.0
    poll: float = 0.004
    call_timeout: float = 0.5

    def __post_init__(self):
        for name in ("deceleration", "speed_threshold", "timeout", "escalation_timeout", "poll", "call_timeout"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"stop setting {name} must be a positive number, got {v!r}")
        if not (isinstance(self.reads, int) and self.reads >= 1):
            raise ValueError(f"stop setting reads must be a positive integer, got {self.reads!r}")


@dataclass
class StopReport:
    """One stop: ``reason`` (why it was asked for), ``confirmed`` (a reading showed the arm
    at rest), ``by`` (the step after which it was seen at rest: stopJ, protective_stop,
    dashboard_stop; '' if never), ``seconds`` (request to the confirming reading; NaN if
    unconfirmed), ``max_joint_speed`` (rad/s: the largest of the confirming readings, or
    the last reading; NaN if none could be read), ``threshold`` (rad/s, "at rest"),
    ``steps`` (what was sent, in order; a step that could not be sent is only in
    ``errors``) and ``errors`` (what failed, one line each)."""

    reason: str
    confirmed: bool = False
    by: str = ""
    seconds: float = math.nan
    max_joint_speed: float = math.nan
    threshold: float = math.nan
    steps: tuple = ()
    errors: tuple = ()

    def line(self) -> str:
        """One line for a person: what was seen, never what was only sent."""
        if self.confirmed:
            after = f"after {self.by}" if self.by else "no stop command could be sent"
            return (
                f"the arm was seen at rest {self.seconds:.3f} s after the stop request ({after}: "
                f"every joint under {self.threshold:g} rad/s, the fastest {self.max_joint_speed:.4f} rad/s)"
            )
        seen = (
            "no joint speed could be read"
            if math.isnan(self.max_joint_speed)
            else f"last joint speed read {self.max_joint_speed:.4f} rad/s"
        )
        sent = ", ".join(self.steps) or "nothing"
        return f"STOP UNCONFIRMED: the arm was NOT seen at rest ({seen}; sent {sent}): check the robot now"

    def as_dict(self) -> dict:
        """The fields, and ``line``: :meth:`line`, so every printer says the same."""
        d = asdict(self)
        d["steps"], d["errors"], d["line"] = list(self.steps), list(self.errors), self.line()
        return d


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]


def read_joint_speed(receive) -> float:
    """The largest joint speed now (rad/s), from ``getActualQd``; NaN if it cannot be read
    (a dropped connection: ur_rtde's receive interface then keeps giving its last values,
    so a disconnected one is no reading; a malformed reading)."""
    try:
        if hasattr(receive, "isConnected") and not receive.isConnected():
            return math.nan
        qd = np.asarray(receive.getActualQd(), dtype=float)
    except (RuntimeError, OSError, ValueError, TypeError):
        return math.nan
    if qd.shape != (6,) or not np.all(np.isfinite(qd)):
        return math.nan
    return float(np.max(np.abs(qd)))


def _fresh(receive, last):
    """``(stamp, fresh)``: the receive interface's controller timestamp, and whether it
    moved on since ``last`` (a stream that stopped repeats its last packet). An interface
    without timestamps counts every reading as fresh."""
    try:
        stamp = float(receive.getTimestamp())
    except (AttributeError, RuntimeError, OSError, TypeError, ValueError):
        return last, True
    return stamp, last is None or stamp > last


def wait_at_rest(receive, clock, timeout: float, settings: StopSettings = StopSettings()):
    """Read joint speeds every ``settings.poll`` s on ``clock`` until ``settings.reads``
    readings in a row are under the threshold, or ``timeout`` s pass. Returns
    ``(at_rest, largest speed of the confirming readings or the last reading)``; a failed
    reading resets the count, and a repeated packet (the controller's timestamp not moving
    on) does not count."""
    deadline = clock.now() + timeout
    run, last, peak, stamp = 0, math.nan, 0.0, None
    while True:
        speed = read_joint_speed(receive)
        stamp, fresh = _fresh(receive, stamp)
        if math.isnan(speed):
            # No reconnect from here: ur_rtde 1.6.5's receive reconnect after the controller
            # dropped the link aborted the process (SIGABRT, measured against the emulator).
            run, peak = 0, 0.0
        elif fresh:  # (a repeated packet is no new measurement)
            last = speed
            if speed < settings.speed_threshold:
                run, peak = run + 1, max(peak, speed)
                if run >= settings.reads:
                    return True, peak
            else:
                run, peak = 0, 0.0
        if clock.now() >= deadline:
            return False, last
        clock.sleep_until(clock.now() + settings.poll)


def _connected(interface) -> bool:
    try:
        return bool(interface.isConnected())
    except (RuntimeError, OSError):
        return False


def call_with_timeout(fn, timeout: float) -> str:
    """Call ``fn`` in a thread of its own and wait at most ``timeout`` s: '' when it
    returned, else its error's first line, or that it did not answer. ur_rtde's calls
    release the GIL while they wait, and some never return (an asynchronous stopJ to a
    control script that does not answer waits for ever): the stop must not wait with them."""
    import threading

    outcome = []

    def run():
        try:
            fn()
            outcome.append("")
        except (RuntimeError, OSError) as exc:
            outcome.append(_first_line(exc))

    worker = threading.Thread(target=run, name="stop-step", daemon=True)
    worker.start()
    worker.join(timeout)
    return outcome[0] if outcome else f"no answer within {timeout:g} s"


def _send(step: str, robot, settings: StopSettings) -> str:
    """Send one escalation step; '' or why it failed. A control interface that reports
    itself disconnected is not called (ur_rtde 1.6.5 crashed the process when called
    while its own thread reconnected after the controller dropped the link)."""
    if step != "dashboard_stop" and hasattr(robot.control, "isConnected") and not _connected(robot.control):
        return NOT_SENT + "the control interface is disconnected"
    if step == "stopJ":
        # Asynchronous: ur_rtde's blocking stopJ waits 4 s for a script that does not
        # answer, and what it returns says nothing anyway; the readings decide.
        return call_with_timeout(lambda: robot.control.stopJ(settings.deceleration, True), settings.call_timeout)
    if step == "protective_stop":
        return call_with_timeout(robot.control.triggerProtectiveStop, settings.call_timeout)
    dashboard = getattr(robot, "dashboard", None)
    if dashboard is None:
        return NOT_SENT + "no dashboard connection"
    return call_with_timeout(dashboard.stop, settings.call_timeout)


def stop_and_confirm(robot, clock, reason: str, settings: StopSettings = StopSettings()) -> StopReport:
    """Stop the arm of ``robot`` (``RobotInterfaces``: control, receive, io, dashboard) and
    confirm it from RTDE readings, escalating as in the module docstring. Never raises for
    a robot that does not answer: the report says so."""
    t0 = clock.now()
    steps, errors, speed = [], [], math.nan
    for i, step in enumerate(ESCALATION):
        error = _send(step, robot, settings)
        if not error.startswith(NOT_SENT):
            steps.append(step)
        if error:
            errors.append(f"{step}: {error}")
        at_rest, speed = wait_at_rest(
            robot.receive, clock, settings.timeout if i == 0 else settings.escalation_timeout, settings
        )
        if at_rest:
            by = steps[-1] if steps else ""
            return StopReport(
                reason, True, by, clock.now() - t0, speed, settings.speed_threshold, tuple(steps), tuple(errors)
            )
    return StopReport(reason, False, "", math.nan, speed, settings.speed_threshold, tuple(steps), tuple(errors))
