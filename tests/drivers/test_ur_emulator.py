"""The real ur_rtde 1.6.5 interfaces (control, receive, IO, dashboard) against the UR
controller emulator (a child process on its own loopback address per test, stopped by
the fixture), and each injected fault as the client sees it."""

import itertools
import time

import numpy as np
import pytest

from drake_duallqr.drivers.ur_emulator import UrControllerEmulator
from drake_duallqr.protocol import START_Q

rtde_control = pytest.importorskip("rtde_control", reason="the robot extra (ur-rtde)")
rtde_receive = pytest.importorskip("rtde_receive", reason="the robot extra (ur-rtde)")
rtde_io = pytest.importorskip("rtde_io", reason="the robot extra (ur-rtde)")
dashboard_client = pytest.importorskip("dashboard_client", reason="the robot extra (ur-rtde)")

# One loopback address per emulator (UR's ports are fixed); skip addresses another
# process holds (other worktrees' tests use 127.0.0.1..3).
_HOSTS = (f"127.0.0.{i}" for i in itertools.count(20))
TARGET = START_Q + np.array([0.2, -0.1, 0.0, 0.0, 0.0, 0.1])


@pytest.fixture
def emulator():
    """``emulator(**kwargs) -> UrControllerEmulator`` started on a fresh loopback address;
    every ur_rtde interface registered with ``.clients`` is disconnected, then every
    emulator stopped, when the test ends."""
    started, clients = [], []

    def make(**kwargs):
        last = None
        for _ in range(20):
            host = next(_HOSTS)
            try:
                emu = UrControllerEmulator(host, max_seconds=60.0, **kwargs)
            except OSError as exc:
                last = exc
                continue
            emu.clients = clients
            started.append(emu)
            return emu
        pytest.fail(f"no loopback address could host the emulator: {last}")

    yield make
    for client in reversed(clients):
        try:
            client.disconnect()
        except RuntimeError:
            pass
    for emu in started:
        emu.stop()


def _connect(emu, receive=True, io=False, **control_kwargs):
    control = rtde_control.RTDEControlInterface(emu.host, **control_kwargs)
    emu.clients.append(control)
    out = [control]
    if receive:
        out.append(rtde_receive.RTDEReceiveInterface(emu.host))
        emu.clients.append(out[-1])
    if io:
        out.append(rtde_io.RTDEIOInterface(emu.host))
        emu.clients.append(out[-1])
    return out


def _servo(control, q, seconds, lookahead=0.05, gain=500):
    """Stream servoJ(q) every 8 ms for ``seconds``; return the results."""
    results = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        results.append(control.servoJ(list(q), 0.5, 0.5, 0.008, lookahead, gain))
        time.sleep(0.008)
    return results


def _wait_for(condition, timeout=3.0):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def test_real_interfaces_construct_servo_and_stop_blocking(emulator):
    emu = emulator()
    assert not emu.state()["program_running"]  # nothing runs until ur_rtde uploads its script
    control, receive, io = _connect(emu, io=True)
    dashboard = dashboard_client.DashboardClient(emu.host)
    dashboard.connect()
    emu.clients.append(dashboard)
    assert control.isConnected() and receive.isConnected() and io.isConnected() and dashboard.isConnected()
    assert control.isProgramRunning() and emu.state()["uploads"] == 1
    assert dashboard.polyscopeVersion() == "5.11.1.108318" and dashboard.isInRemoteControl()
    assert (
        dashboard.running() and "PLAYING" in dashboard.programState() and dashboard.robotmode() == "Robotmode: RUNNING"
    )
    assert receive.getRobotMode() == 7 and receive.getSafetyMode() == 1 and receive.getRuntimeState() == 2
    # getStepTime is a "real-time" command: ur_rtde reads output double 0 without waiting
    # for the script, so its first answers are the register's old value (0).
    assert _wait_for(lambda: control.getStepTime() == pytest.approx(0.002), 1.0)
    np.testing.assert_allclose(receive.getActualQ(), START_Q, atol=1e-12)
    assert all(_servo(control, TARGET, 0.6))
    q = np.array(receive.getActualQ())
    assert np.all(np.abs(q - TARGET) < np.abs(START_Q - TARGET) * 0.5 + 1e-9)  # well on its way
    np.testing.assert_allclose(receive.getTargetQ(), TARGET, atol=1e-12)
    assert all(_servo(control, TARGET + np.array([1.0, 0, 0, 0, 0, 0]), 0.15))  # and on, further
    assert np.max(np.abs(receive.getActualQd())) > 0.05
    t0 = time.monotonic()
    control.stopJ(2.0)  # blocking: returns with the arm at rest
    stopped_in = time.monotonic() - t0
    state = emu.state()
    assert state["arm_mode"] == "idle" and not np.any(state["qd"]) and 0.01 < stopped_in < 2.0
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 0.1)  # the 500 Hz stream's delay
    assert control.isSteady()
    state = emu.state()
    assert state["executed"][34] == 1 and state["executed"][47] == 1 and state["commands"][11] >= 50


def test_speedj_speedstop_and_servostop(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    qd = [0.2, 0.0, 0.0, 0.0, 0.0, -0.1]
    t_end = time.monotonic() + 0.4
    while time.monotonic() < t_end:
        assert control.speedJ(qd, 1.0, 0.008)
        time.sleep(0.008)
    np.testing.assert_allclose(receive.getActualQd(), qd, atol=1e-6)
    assert not control.isSteady()
    assert control.speedStop(2.0)  # blocks until at rest (0.2 rad/s at 2 rad/s^2: 0.1 s)
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 0.5)
    assert control.isSteady()
    assert all(_servo(control, TARGET, 0.2))
    assert np.any(np.abs(receive.getActualQd()) > 0.01)
    assert control.servoStop(5.0)
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 0.5)
    executed = emu.state()["executed"]
    assert executed[15] == 1 and executed[16] == 1 and executed[9] >= 10


def test_stop_script_then_reupload(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    control.stopScript()
    assert _wait_for(lambda: not control.isProgramRunning() and receive.getRuntimeState() == 1)
    assert control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.05, 500) is False  # nothing runs it
    assert control.reuploadScript()
    assert _wait_for(control.isProgramRunning)
    assert all(_servo(control, TARGET, 0.2))
    assert emu.state()["uploads"] == 2
    # The pendant's buttons through the dashboard (ur_rtde raises unless the replies match).
    dashboard = dashboard_client.DashboardClient(emu.host)
    dashboard.connect()
    emu.clients.append(dashboard)
    dashboard.pause()
    assert _wait_for(lambda: receive.getRuntimeState() == 4)  # paused
    dashboard.play()
    assert _wait_for(control.isProgramRunning)
    dashboard.stop()
    assert _wait_for(lambda: not control.isProgramRunning() and receive.getRuntimeState() == 1)
    with pytest.raises(RuntimeError, match="Failed to execute: Play"):
        dashboard.play()  # a stopped script is gone: no program is loaded
    assert dashboard.getLoadedProgram() == "No program loaded"
    dashboard.quit()


def test_trigger_protective_stop_is_reported_and_unlocked(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    _servo(control, TARGET, 0.2)
    control.triggerProtectiveStop()  # the program pauses: ur_rtde never sees "done"
    assert _wait_for(receive.isProtectiveStopped)
    assert receive.getSafetyMode() == 3 and _wait_for(lambda: not control.isProgramRunning())
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 1.0)  # halted hard
    dashboard = dashboard_client.DashboardClient(emu.host)
    dashboard.connect()
    emu.clients.append(dashboard)
    dashboard.unlockProtectiveStop()  # void in the Python binding of 1.6.5
    assert _wait_for(lambda: receive.getSafetyMode() == 1)
    assert control.reuploadScript() and _wait_for(control.isProgramRunning)
    assert all(_servo(control, TARGET, 0.1))


def test_script_silent_servoj_fails_after_ur_rtdes_ready_timeout(emulator):
    emu = emulator()
    (control,) = _connect(emu, receive=False)
    _servo(control, TARGET, 0.1)
    emu.inject("script_silent")
    time.sleep(0.05)  # the control interface's 500 Hz state has seen "not ready"
    t0 = time.monotonic()
    ok = control.servoJ(list(START_Q), 0.5, 0.5, 0.008, 0.05, 500)  # busy-waits for "ready"
    waited = time.monotonic() - t0
    assert ok is False and 3.0 < waited < 6.0  # UR_GET_READY_TIMEOUT: 3 s, counted in whole seconds
    # The arm kept its last servo target and came to rest there (the new one never acted).
    state = emu.state()
    np.testing.assert_allclose(state["q"], TARGET, atol=1e-3)
    np.testing.assert_allclose(state["qd"], 0.0, atol=1e-6)
    assert state["program_running"] and state["arm_mode"] == "servo"
    # stopJ is void in 1.6.5's Python binding: it gives up as silently, 4 s later, and the
    # script never ran it, so a stop must be verified on the robot's state.
    t0 = time.monotonic()
    assert control.stopJ(2.0) is None
    assert 3.0 < time.monotonic() - t0 < 6.0 and 34 not in emu.state()["executed"]


def test_program_stop_from_the_pendant(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    _servo(control, TARGET, 0.2)
    emu.inject("program_stop")
    assert _wait_for(lambda: not control.isProgramRunning() and receive.getRuntimeState() == 1)
    assert receive.getRobotStatus() == 1  # powered, no program running
    t0 = time.monotonic()
    assert control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.05, 500) is False
    assert time.monotonic() - t0 < 0.5
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 1.0)


def test_rtde_drop_disconnects_the_clients(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    emu.inject("rtde_drop")  # every session closed; new RTDE connections refused
    assert _wait_for(lambda: not receive.isConnected(), 2.0)
    assert _wait_for(lambda: not control.isConnected(), 2.0)  # its reconnect was refused
    with pytest.raises(RuntimeError):
        rtde_receive.RTDEReceiveInterface(emu.host)
    # ur_rtde 1.6.5 does not raise here: servoJ reads its last (stale) state, "sends" on
    # the closed socket (a no-op) and returns True. Nothing reaches the controller, so a
    # driver must check isConnected() itself.
    sent = emu.state()["commands"].get(11, 0)
    assert control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.05, 500) is True
    assert emu.state()["commands"].get(11, 0) == sent
    # Disconnect the dead clients before the cable is back: a control interface that
    # reconnects from its own receive thread is racy in ur_rtde itself.
    for client in (control, receive):
        client.disconnect()
        emu.clients.remove(client)
    emu.inject("clear")  # the cable is back
    receive = rtde_receive.RTDEReceiveInterface(emu.host)
    emu.clients.append(receive)
    assert receive.isConnected() and receive.getRuntimeState() == 2  # the script kept running


def test_rtde_watchdog_stops_the_program(emulator):
    emu = emulator()
    (control,) = _connect(emu, receive=False)
    assert control.setWatchdog(20.0)  # the script's rtde_set_watchdog(..., 20 Hz, "stop")
    for _ in range(10):
        assert control.kickWatchdog()
        time.sleep(0.02)
    assert control.isProgramRunning()
    assert _wait_for(lambda: not control.isProgramRunning(), 1.0)  # no kick for > 50 ms
    assert any("watchdog" in text for _, text in emu.state()["events"])


def test_faults_at_a_chosen_time(emulator):
    emu = emulator()
    _, receive = _connect(emu)
    at = emu.state()["t"] + 0.5
    emu.inject("protective_stop", at=at)
    assert receive.getSafetyMode() == 1
    assert _wait_for(receive.isProtectiveStopped, 3.0)
    events = [(t, text) for t, text in emu.state()["events"] if text == "fault: protective_stop"]
    assert len(events) == 1 and at <= events[0][0] < at + 0.1


def test_emergency_stop_is_reported(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    _servo(control, TARGET, 0.2)
    emu.inject("emergency_stop")
    assert _wait_for(receive.isEmergencyStopped)
    assert receive.getSafetyMode() == 7 and receive.getRobotMode() == 3  # powered off
    assert _wait_for(lambda: not control.isProgramRunning())  # its own stream, ~2 ms apart
    assert control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.05, 500) is False
    assert _wait_for(lambda: not np.any(receive.getActualQd()), 1.0)
    # Released and recovered through the dashboard, the script runs again.
    emu.inject("clear")
    dashboard = dashboard_client.DashboardClient(emu.host)
    dashboard.connect()
    emu.clients.append(dashboard)
    dashboard.closeSafetyPopup()
    dashboard.powerOn()
    dashboard.brakeRelease()
    assert _wait_for(lambda: receive.getRobotMode() == 7 and receive.getSafetyMode() == 1)
    assert control.reuploadScript() and _wait_for(control.isProgramRunning)


def test_dashboard_refuse(emulator):
    emu = emulator()
    dashboard = dashboard_client.DashboardClient(emu.host)
    dashboard.connect()
    emu.clients.append(dashboard)
    emu.inject("dashboard_refuse")
    with pytest.raises(RuntimeError):
        dashboard.polyscopeVersion()
    with pytest.raises(RuntimeError):
        rtde_control.RTDEControlInterface(emu.host)  # its constructor asks the dashboard first


def test_servoj_delay_moves_the_arm_late(emulator):
    emu = emulator()
    control, receive = _connect(emu)
    emu.inject("servoj_delay:0.3")
    t0 = time.monotonic()
    moved = None
    end = t0 + 0.6
    while time.monotonic() < end:
        control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.05, 500)
        if moved is None and np.any(np.abs(np.array(receive.getActualQ()) - START_Q) > 1e-6):
            moved = time.monotonic() - t0
        time.sleep(0.008)
    assert moved is not None and 0.25 < moved < 0.45


def test_upper_range_registers(emulator):
    emu = emulator()
    flags = (
        rtde_control.RTDEControlInterface.FLAG_UPLOAD_SCRIPT
        | rtde_control.RTDEControlInterface.FLAG_UPPER_RANGE_REGISTERS
    )
    control, _ = _connect(emu, frequency=500.0, flags=flags)
    assert emu.state()["register_offset"] == 24
    assert all(_servo(control, TARGET, 0.2))
    control.stopJ(2.0)
    assert emu.state()["executed"][34] == 1 and emu.state()["output_int_register_0"] in (1, 2)


def test_vacuum_seals_with_the_cup_at_the_apple(emulator):
    from drake_duallqr.ur5e.kinematics import tool_pose

    # The apple hangs at rest (release angle 0) where the cup mouth is at TARGET; the arm
    # starts at START_Q, 0.1 m and more away. Suction on, servo there: the cup seals.
    emu = emulator(apple=(tool_pose(TARGET), 0.0, time.time()))
    control, receive, io = _connect(emu, io=True)
    assert io.setStandardDigitalOut(0, True)
    assert _wait_for(lambda: receive.getDigitalOutState(0), 0.5)
    time.sleep(0.2)
    assert receive.getStandardAnalogInput0() == pytest.approx(1.013) and not emu.state()["sealed"]
    t0 = time.monotonic()
    while receive.getStandardAnalogInput0() >= 1.0 and time.monotonic() - t0 < 3.0:
        control.servoJ(list(TARGET), 0.5, 0.5, 0.008, 0.03, 600)
        time.sleep(0.008)
    assert receive.getStandardAnalogInput0() < 1.0 and emu.state()["sealed"]
    assert io.setStandardDigitalOut(0, False)  # released
    assert _wait_for(lambda: receive.getStandardAnalogInput0() > 1.0, 1.0)


def test_the_apple_is_the_shared_pendulum_at_wall_time(emulator):
    """A second emulator (NatNet) given the same (x_WT_rest, release angle, epoch) agrees."""
    from drake_duallqr.drivers.apple_sources import PendulumApple
    from drake_duallqr.ur5e.kinematics import tool_pose

    x_rest, angle, epoch = tool_pose(START_Q) + np.array([0.0, -0.2, 0.0, 0.0, 0.0, 0.0]), 0.25, time.time() - 3.0
    emu = emulator(apple=(x_rest, angle, epoch))
    pendulum = PendulumApple(x_rest, angle)
    for _ in range(3):
        state, now = emu.state(), time.time()
        assert now - 0.5 < state["wall_time"] <= now
        np.testing.assert_allclose(state["apple_x_WT"], pendulum.pose_at(state["wall_time"] - epoch), atol=1e-9)
        time.sleep(0.1)
    assert not state["sealed"]


def test_refusals_without_a_child():
    with pytest.raises(ValueError, match="loopback"):
        UrControllerEmulator("192.0.2.1")
    with pytest.raises(ValueError, match="max_seconds"):
        UrControllerEmulator("127.0.0.1", max_seconds=0)
    emu = UrControllerEmulator("127.0.0.1", start=False)
    with pytest.raises(ValueError, match="unknown fault"):
        emu.inject("meteor_strike")


def test_urcap_mode_the_emulator_requests_the_program(emulator):
    """FLAG_USE_EXT_UR_CAP: ur_rtde serves its script on ur_cap_port (its ScriptSender binds
    every interface, ur_rtde's choice) and waits for the program; the emulator plays the
    External Control URCap, connects over loopback and sends ``request_program``."""
    emu = emulator()
    port = 50002 + 20 + int(emu.host.rsplit(".", 1)[1])  # not the default: other worktrees
    emu.inject(f"urcap_request:{port}")  # the emulator retries until the sender listens (10 s)
    flags = rtde_control.RTDEControlInterface.FLAG_USE_EXT_UR_CAP
    control = rtde_control.RTDEControlInterface(emu.host, 500.0, flags, port)
    emu.clients.append(control)
    assert control.isProgramRunning()
    assert all(_servo(control, TARGET, 0.1))
    assert any("URCap: program received" in text for _, text in emu.state()["events"])


def test_serve_forever_in_the_foreground_until_max_seconds():
    """The CLI's entry: listens, takes scheduled faults, ends by itself; a plain socket
    (no ur_rtde in this process) reads the dashboard."""
    import socket
    import threading

    from drake_duallqr.drivers.ur_emulator import serve_forever

    for host in (f"127.0.0.{i}" for i in range(200, 220)):
        lines, result = [], {}

        def serve(host=host, lines=lines, result=result):
            result["state"] = serve_forever(
                host, max_seconds=2.0, faults=[("servoj_delay:0.1", None)], log=lines.append
            )

        thread = threading.Thread(target=serve, daemon=True)
        thread.start()
        deadline = time.monotonic() + 30.0
        while not lines and thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if lines:
            break
        thread.join(timeout=10.0)
    else:
        pytest.fail("no loopback address could host the emulator")
    with socket.create_connection((host, 29999), timeout=2.0) as s:
        f = s.makefile("rw")
        assert f.readline().strip() == "Connected: Universal Robots Dashboard Server"
        f.write("robotmode\n")
        f.flush()
        assert f.readline().strip() == "Robotmode: RUNNING"
        f.write("programState\n")
        f.flush()
        assert f.readline().strip() == "STOPPED <unnamed>"
    thread.join(timeout=10.0)
    assert not thread.is_alive()
    state = result["state"]
    assert state["servoj_delay"] == 0.1 and not state["program_running"] and state["connections"] == {29999: 1}
    assert "stopped" in lines[-1]


def test_the_projects_open_robot_and_readiness_check_on_the_emulator(emulator):
    """drivers.connection.open_robot builds ur_rtde's three interfaces by host name (the
    hardware station's path); the safety check reads the robot's words through them."""
    from drake_duallqr.drivers.connection import open_robot
    from drake_duallqr.drivers.safety import SafetyFault, check_ready

    emu = emulator()
    robot = open_robot(emu.host, 120.0)
    emu.clients.extend([robot.io, robot.receive, robot.control])
    check_ready(robot.receive, robot.control)
    np.testing.assert_allclose(robot.receive.getActualQ(), START_Q, atol=1e-12)
    emu.inject("protective_stop")
    assert _wait_for(robot.receive.isProtectiveStopped)
    with pytest.raises(SafetyFault, match="safety mode 3"):
        check_ready(robot.receive, robot.control)
