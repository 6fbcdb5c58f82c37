"""The simulated UR5e behind ur_rtde's API: servo loop and pacing, stops, faults, IO and
the vacuum sensor. Simulated clock throughout: nothing sleeps."""

import datetime

import numpy as np
import pytest

from drake_duallqr.drivers.clocks import SimulatedClock, WallClock
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e, VacuumParameters
from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
from drake_duallqr.poses import compose_pose
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.kinematics import tool_pose, ur_tcp_pose
from drake_duallqr.ur5e.servoj import ServoJModel

DT = 1.0 / 120.0


def _run(control, targets, lookahead=0.03, gain=600):
    for q in targets:
        t0 = control.initPeriod()
        assert control.servoJ(list(q), 3.0, 1.5, DT, lookahead, gain) is True
        control.waitPeriod(t0)


def test_servo_loop_follows_the_servoj_model_exactly_at_120_hz():
    robot = SimulatedUr5e()
    control, receive, _, _ = simulated_interfaces(robot, 120.0)
    targets = START_Q + np.linspace(0.0, 0.3, 240)[:, None] * np.array([1, -1, 0.5, 0, 0.2, 1])
    _run(control, targets)
    model = ServoJModel(START_Q)
    for q in targets:
        model.step(q, DT)
    np.testing.assert_allclose(receive.getActualQ(), model.q, atol=1e-12)
    np.testing.assert_allclose(receive.getActualQd(), model.qd, atol=1e-9)
    np.testing.assert_allclose(receive.getTargetQ(), targets[-1])
    assert receive.getTimestamp() == pytest.approx(240 * DT, abs=1e-9)  # no drift from timedelta rounding
    assert robot.servo_commands == 240


def test_init_and_wait_period_have_ur_rtde_types():
    control, receive, _, _ = simulated_interfaces()
    t0 = control.initPeriod()
    assert isinstance(t0, datetime.timedelta)
    control.waitPeriod(t0)
    assert receive.getTimestamp() == pytest.approx(DT)


def test_stopj_blocks_until_rest_and_servostop_decelerates():
    robot = SimulatedUr5e()
    control, receive, _, _ = simulated_interfaces(robot)
    _run(control, [START_Q + 1.0] * 20)  # moving at the speed limit
    assert np.max(np.abs(receive.getActualQd())) == pytest.approx(np.pi)
    control.stopJ(4.0)
    assert receive.getActualQd() == [0.0] * 6 and control.isSteady()
    assert receive.getTimestamp() == pytest.approx(20 * DT + np.pi / 4.0, abs=3e-3)
    _run(control, [START_Q] * 30)
    assert control.servoStop() is True
    robot.clock.sleep_until(robot.clock.now() + 1.0)
    assert control.isSteady() and robot.stops == 2


def test_not_ready_or_protective_stop_refuses_servoj():
    control, receive, _, _ = simulated_interfaces(SimulatedUr5e(program_running=False))
    with pytest.raises(RuntimeError, match="control script is not running"):
        control.servoJ(list(START_Q), 3.0, 1.5, DT, 0.03, 600)
    robot = SimulatedUr5e()
    control, receive, _, _ = simulated_interfaces(robot)
    _run(control, [START_Q + 0.5] * 10)
    control.triggerProtectiveStop()
    assert receive.isProtectiveStopped() and receive.getSafetyMode() == 3 and receive.getSafetyStatusBits() == 4
    assert not control.isProgramRunning() and receive.getRuntimeState() == 1
    with pytest.raises(RuntimeError):
        control.servoJ(list(START_Q), 3.0, 1.5, DT, 0.03, 600)
    robot.clock.sleep_until(robot.clock.now() + 1.0)
    assert control.isSteady()


def test_servoj_range_checks_like_ur_rtde():
    control, _, _, _ = simulated_interfaces()
    with pytest.raises(ValueError, match="lookahead_time"):
        control.servoJ(list(START_Q), 3.0, 1.5, DT, 0.01, 600)
    with pytest.raises(ValueError, match="gain"):
        control.servoJ(list(START_Q), 3.0, 1.5, DT, 0.03, 5000)


def test_status_words_digital_outputs_and_tcp_pose():
    control, receive, io, _ = simulated_interfaces()
    assert receive.getRobotMode() == 7 and receive.getSafetyMode() == 1 and receive.getSafetyStatusBits() == 1
    assert control.getRobotStatus() == 3 == receive.getRobotStatus()
    assert io.setStandardDigitalOut(3, True) and receive.getDigitalOutState(3)
    assert receive.getActualDigitalOutputBits() == 8
    io.setStandardDigitalOut(3, False)
    assert receive.getActualDigitalOutputBits() == 0
    with pytest.raises(ValueError, match="0..7"):
        io.setStandardDigitalOut(9, True)
    np.testing.assert_allclose(receive.getActualTCPPose(), ur_tcp_pose(START_Q))
    receive.disconnect()
    with pytest.raises(RuntimeError, match="disconnected"):
        receive.getActualQ()
    assert receive.reconnect() and receive.getActualQ() == list(START_Q)


def _vacuum_run(apple_offset, suction=True, seconds=0.3):
    x_apple = compose_pose(tool_pose(START_Q), apple_offset)
    robot = SimulatedUr5e(apple=lambda t: x_apple)
    control, receive, io, _ = simulated_interfaces(robot)
    io.setStandardDigitalOut(0, suction)
    readings = []
    for _ in range(int(seconds / DT)):
        t0 = control.initPeriod()
        control.waitPeriod(t0)
        readings.append(receive.getStandardAnalogInput0())
    return np.array(readings), robot


def test_vacuum_drops_when_suction_is_on_at_the_apple():
    v = VacuumParameters()
    readings, robot = _vacuum_run(np.zeros(6))
    assert readings[0] < v.ambient_bar and readings[-1] == pytest.approx(v.sealed_bar, abs=0.01)
    # The authors' stop rule (below 1.0) fires within a few periods; the paper's 0.9 bar soon after.
    assert np.argmax(readings < 1.0) * DT < 0.01 and np.argmax(readings < 0.9) * DT < 0.05
    # Exponential approach with the time constant.
    expected = v.sealed_bar + (v.ambient_bar - v.sealed_bar) * np.exp(
        -np.arange(1, len(readings) + 1) * DT / v.time_constant
    )
    np.testing.assert_allclose(readings, expected, rtol=1e-9)
    robot.digital_out = 0  # suction off: the chamber vents
    robot.clock.sleep_until(robot.clock.now() + 1.0)
    robot.update()
    assert robot.pressure_bar == pytest.approx(v.ambient_bar, abs=1e-3)


@pytest.mark.parametrize(
    "offset, suction",
    [
        (np.zeros(6), False),  # at the apple, suction off
        (np.array([0.02, 0, 0, 0, 0, 0]), True),  # 2 cm beside it (tolerance 1 cm)
        (np.array([0, 0, 0, 0.6, 0, 0]), True),  # cup axis tilted 0.6 rad
    ],
)
def test_vacuum_holds_ambient_without_a_seal(offset, suction):
    readings, _ = _vacuum_run(offset, suction)
    assert np.all(readings == pytest.approx(VacuumParameters().ambient_bar))


def test_vacuum_parameters_are_validated():
    with pytest.raises(ValueError, match="below ambient"):
        VacuumParameters(sealed_bar=1.2)
    with pytest.raises(ValueError, match="suction_output"):
        VacuumParameters(suction_output=8)


def test_clocks():
    clock = SimulatedClock(2.0)
    clock.sleep_until(1.0)  # never backwards
    assert clock.now() == 2.0
    wall = WallClock()
    t = wall.now()
    wall.sleep_until(t - 1.0)  # in the past: returns at once
    assert wall.now() >= t
