"""stop_and_confirm on stand-in interfaces: a stop is what the joint-speed readings show,
the escalation runs step by step until they show rest, and a robot that never shows rest
(or cannot be read) gives an unconfirmed report, never a claim."""

import math

import pytest

from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.drivers.rtde_sim_interfaces import RobotInterfaces
from drake_duallqr.drivers.stopping import StopSettings, read_joint_speed, stop_and_confirm, wait_at_rest


class Arm:
    """Joint speed ``speed`` until one of ``effective`` steps is sent; then it decays to 0
    over ``settle`` s. Records every call."""

    def __init__(self, clock, effective=("stopJ",), speed=0.5, settle=0.1):
        self.clock, self.effective, self.speed, self.settle = clock, set(effective), speed, settle
        self.calls, self.stopped_at = [], None

    def _send(self, step):
        self.calls.append(step)
        if step in self.effective and self.stopped_at is None:
            self.stopped_at = self.clock.now()

    def stopJ(self, a=2.0, asynchronous=False):
        self._send("stopJ")

    def triggerProtectiveStop(self):
        self._send("protective_stop")
        return True

    def stop(self):
        self._send("dashboard_stop")

    def getActualQd(self):
        if self.stopped_at is None:
            return [self.speed, 0, 0, 0, 0, 0]
        left = max(0.0, 1.0 - (self.clock.now() - self.stopped_at) / self.settle)
        return [self.speed * left, 0, 0, 0, 0, 0]


def robot_of(arm, dashboard=True):
    return RobotInterfaces(arm, arm, None, arm if dashboard else None)


def test_stopj_that_works_is_confirmed_by_readings_after_the_arm_settles():
    clock = SimulatedClock()
    arm = Arm(clock, settle=0.1)
    report = stop_and_confirm(robot_of(arm), clock, "end")
    assert report.confirmed and report.by == "stopJ" and arm.calls == ["stopJ"]
    # The speed falls under 0.01 rad/s at 0.098 s; three readings 4 ms apart confirm it.
    assert 0.098 <= report.seconds <= 0.098 + 3 * 0.004 + 1e-9
    assert report.max_joint_speed < report.threshold == 0.01
    assert "seen at rest" in report.line()


@pytest.mark.parametrize(
    "effective, by, steps",
    [
        (("protective_stop",), "protective_stop", ["stopJ", "protective_stop"]),
        (("dashboard_stop",), "dashboard_stop", ["stopJ", "protective_stop", "dashboard_stop"]),
    ],
)
def test_a_stop_that_does_not_take_escalates_until_one_does(effective, by, steps):
    clock = SimulatedClock()
    arm = Arm(clock, effective)
    s = StopSettings(timeout=2.0, escalation_timeout=1.0)
    report = stop_and_confirm(robot_of(arm), clock, "fault", s)
    assert report.confirmed and report.by == by and arm.calls == steps
    # Each step that did nothing cost its whole wait: 2 s after stopJ, 1 s after the protective stop.
    waited = 2.0 if by == "protective_stop" else 3.0
    assert waited < report.seconds < waited + 0.2


def test_an_arm_that_never_shows_rest_is_reported_unconfirmed():
    clock = SimulatedClock()
    arm = Arm(clock, effective=())
    report = stop_and_confirm(robot_of(arm, dashboard=False), clock, "fault")
    assert not report.confirmed and report.by == "" and math.isnan(report.seconds)
    assert report.steps == ("stopJ", "protective_stop")  # the dashboard step could not be sent
    assert report.errors == ("dashboard_stop: not sent: no dashboard connection",)
    assert report.max_joint_speed == 0.5 and "STOP UNCONFIRMED" in report.line() and "0.5000 rad/s" in report.line()


def test_readings_that_fail_are_never_taken_for_rest():
    class Dead:
        reconnects = 0

        def getActualQd(self):
            raise RuntimeError("RTDE receive interface is disconnected")

        def reconnect(self):
            Dead.reconnects += 1
            return False

        def stopJ(self, a=2.0, asynchronous=False):
            raise RuntimeError("RTDEControlInterface: RTDE control script is not running!")

        def triggerProtectiveStop(self):
            raise RuntimeError("RTDEControlInterface: RTDE control script is not running!")

    clock = SimulatedClock()
    dead = Dead()
    report = stop_and_confirm(RobotInterfaces(dead, dead, None, None), clock, "rtde dropped")
    assert not report.confirmed and math.isnan(report.max_joint_speed)
    assert "no joint speed could be read" in report.line()
    assert report.errors[0] == "stopJ: RTDEControlInterface: RTDE control script is not running!"
    assert Dead.reconnects == 0  # never from the stop: ur_rtde's reconnect after a drop aborted the process
    assert clock.now() == pytest.approx(2.0 + 1.0 + 1.0, abs=0.01)  # bounded: the three deadlines


@pytest.mark.parametrize("qd", [[0.0] * 5, [0.0, math.nan, 0, 0, 0, 0], "x"])
def test_a_malformed_reading_is_no_reading(qd):
    class R:
        def getActualQd(self):
            return qd

    assert math.isnan(read_joint_speed(R()))


def test_rest_needs_the_readings_in_a_row():
    clock = SimulatedClock()
    speeds = iter([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])

    class R:
        def getActualQd(self):
            return [next(speeds)] + [0.0] * 5

    at_rest, _ = wait_at_rest(R(), clock, 1.0, StopSettings(reads=3, poll=0.01))
    assert at_rest and clock.now() == pytest.approx(0.05)


@pytest.mark.parametrize(
    "field, value", [("speed_threshold", 0.0), ("timeout", math.inf), ("reads", 0), ("poll", -1.0)]
)
def test_bad_stop_settings_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        StopSettings(**{field: value})


def test_a_stream_that_stopped_or_a_dropped_link_is_never_taken_for_rest():
    """ur_rtde's receive interface keeps its last values when the link drops: an arm still
    at the drop would read at rest for ever. Readings count only while connected and
    while the controller's timestamp moves on."""

    class Frozen:
        connected = True

        def isConnected(self):
            return self.connected

        def getTimestamp(self):
            return 12.5  # the last packet, repeated

        def getActualQd(self):
            return [0.0] * 6

    clock = SimulatedClock()
    frozen = Frozen()
    assert wait_at_rest(frozen, clock, 0.5)[0] is False  # one packet is one reading, not three
    frozen.connected = False
    assert math.isnan(read_joint_speed(frozen))
    report = stop_and_confirm(RobotInterfaces(Arm(clock), frozen, None, None), clock, "link dropped")
    assert not report.confirmed
