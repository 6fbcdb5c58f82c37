"""The real ur_rtde RTDEReceiveInterface against the loopback RTDE server (127.0.0.1,
bounded in time), serving the simulated UR5e; and the server's refusals."""

import time

import numpy as np
import pytest

from drake_duallqr.drivers.connection import RECEIVE_VARIABLES
from drake_duallqr.drivers.rtde_server import RTDE_PORT, loopback_rtde_server, serve
from drake_duallqr.protocol import START_Q

HOSTS = ("127.0.0.1", "127.0.0.2", "127.0.0.3")
Q_TARGET = START_Q + np.array([0.5, 0, 0, 0, 0, 0])


@pytest.fixture
def server_host():
    # ur_rtde always dials port 30004; if another process holds it on 127.0.0.1, use
    # another loopback address (still 127.0.0.0/8: this machine only).
    last = None
    for host in HOSTS:
        server = loopback_rtde_server(host, max_seconds=30.0, q_target=Q_TARGET)
        try:
            bound = server.__enter__()
        except OSError as exc:
            last = exc
            continue
        try:
            yield bound
        finally:
            server.__exit__(None, None, None)
        return
    pytest.fail(f"no loopback address could serve RTDE on port {RTDE_PORT}: {last}")


def _wait_for(condition, timeout=5.0):
    """Poll until ``condition()`` (the server streams in real time); bounded."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail("the RTDE stream did not deliver in time")
        time.sleep(0.002)


def test_real_rtde_receive_interface_reads_the_simulated_robot(server_host):
    rtde_receive = pytest.importorskip("rtde_receive", reason="the robot extra (ur-rtde)")  # installed by .ci/run
    receive = rtde_receive.RTDEReceiveInterface(server_host, 125.0, list(RECEIVE_VARIABLES))
    try:
        assert receive.isConnected()
        q1, t1 = np.array(receive.getActualQ()), receive.getTimestamp()
        _wait_for(lambda: receive.getTimestamp() > t1 + 0.05)
        q2 = np.array(receive.getActualQ())
        # The arm servos joint 0 from START_Q towards +0.5 rad; the others stay.
        assert START_Q[0] <= q1[0] < q2[0] <= Q_TARGET[0]
        np.testing.assert_allclose(q2[1:], START_Q[1:], atol=1e-12)
        assert 0.0 <= receive.getActualQd()[0] <= np.pi
        np.testing.assert_allclose(receive.getTargetQ(), Q_TARGET)
        assert receive.getRobotMode() == 7 and receive.getSafetyMode() == 1 and receive.getSafetyStatusBits() == 1
        assert receive.getRuntimeState() == 2 and receive.getRobotStatus() == 3
        assert receive.getStandardAnalogInput0() == pytest.approx(1.013)
    finally:
        receive.disconnect()


def test_real_io_interface_switches_the_suction_output(server_host):
    rtde_receive = pytest.importorskip("rtde_receive", reason="the robot extra (ur-rtde)")
    rtde_io = pytest.importorskip("rtde_io", reason="the robot extra (ur-rtde)")
    receive = rtde_receive.RTDEReceiveInterface(server_host)  # ur_rtde's default recipe, 500 Hz
    io = rtde_io.RTDEIOInterface(server_host)
    try:
        assert receive.getActualDigitalOutputBits() == 0
        assert io.setStandardDigitalOut(0, True)
        _wait_for(lambda: receive.getActualDigitalOutputBits() == 1)
        assert receive.getDigitalOutState(0)
        assert io.setStandardDigitalOut(0, False)
        _wait_for(lambda: receive.getActualDigitalOutputBits() == 0)
    finally:
        io.disconnect()
        receive.disconnect()


def test_server_refuses_non_loopback_addresses():
    with pytest.raises(ValueError, match="loopback addresses only"):
        with loopback_rtde_server("192.0.2.1"):
            pass


def test_server_stops_by_itself_when_nobody_connects():
    t0 = time.monotonic()
    assert serve("127.0.0.1", port=0, max_seconds=0.2) == 0
    assert time.monotonic() - t0 < 5.0


def test_a_dry_run_of_the_hardware_station_reads_the_real_receive_interface(server_host):
    """The station's driver on ur_rtde's own RTDEReceiveInterface and RTDEIOInterface (the
    loopback server's robot); the control interface, which needs a robot's script, is the
    simulated one, and a dry run sends nothing through any of them."""
    rtde_receive = pytest.importorskip("rtde_receive", reason="the robot extra (ur-rtde)")
    rtde_io = pytest.importorskip("rtde_io", reason="the robot extra (ur-rtde)")
    from drake_duallqr.drivers.clocks import SimulatedClock
    from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
    from drake_duallqr.drivers.rtde_sim_interfaces import RobotInterfaces, simulated_interfaces
    from drake_duallqr.hardware_rig import HardwareRig, hardware_scenario, make_apple_source
    from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings
    from drake_duallqr.ur5e.kinematics import tool_pose

    receive = rtde_receive.RTDEReceiveInterface(server_host, 125.0, list(RECEIVE_VARIABLES))
    io = rtde_io.RTDEIOInterface(server_host)
    local = SimulatedUr5e()
    try:
        q_start = np.array(receive.getActualQ())
        clock = SimulatedClock()  # the loop does not wait: the server streams on its own
        apple = make_apple_source("sim", clock, tool_pose(q_start))
        station = HardwareRig(
            hardware_scenario(),
            RobotInterfaces(simulated_interfaces(local).control, receive, io),
            apple,
            DriverSettings(dry_run=True),
            clock,
        )
        result = station.run()
        assert result.status == "ok" and result.metrics["ticks"] == station.n_control
        # It started where the real interface said: the server's arm, on its way from
        # START_Q to Q_TARGET on joint 0 (it moves on the wall clock meanwhile).
        q0 = result.q[0]
        assert q_start[0] <= q0[0] <= Q_TARGET[0]
        np.testing.assert_allclose(q0[1:], START_Q[1:], atol=1e-12)
        np.testing.assert_allclose(result.x_WE[0], tool_pose(q0), atol=1e-12)
        assert local.servo_commands == 0 and local.stops == 0
        assert receive.getActualDigitalOutputBits() == 0  # the suction was not switched
    finally:
        io.disconnect()
        receive.disconnect()
