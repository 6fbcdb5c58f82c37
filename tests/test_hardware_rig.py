"""The hardware station against the simulated UR5e behind ur_rtde's API, on a simulated
clock (deterministic, no sleeping): the loop end to end, pacing and missed periods, the
safety faults, Ctrl-C, the dry run, and the same controller systems as the simulation."""

import signal

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
from drake_duallqr.drivers.safety import SafetyFault
from drake_duallqr.hardware_rig import (
    HardwareRig,
    PacedLoop,
    attach_simulated_apple,
    hardware_scenario,
    make_apple_source,
)
from drake_duallqr.protocol import START_Q
from drake_duallqr.rig import Rig
from drake_duallqr.systems.combiner import PrecisionWeightedCombiner
from drake_duallqr.systems.frame_lqr import FrameLqrController
from drake_duallqr.systems.pose_command import PoseCommand
from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings
from drake_duallqr.ur5e.kinematics import tool_pose


def rig(settings=DriverSettings(), clock=None, apple="sim", rho=-1.2, scenario=None, **robot):
    clock = clock or SimulatedClock()
    robot = SimulatedUr5e(clock=clock, **robot)
    interfaces = simulated_interfaces(robot)
    source = make_apple_source(apple, clock, tool_pose(START_Q))
    attach_simulated_apple(robot, source)
    return robot, HardwareRig(scenario or hardware_scenario(rho=rho), interfaces, source, settings, clock)


@pytest.fixture(scope="module")
def grasp_run():
    robot, station = rig()
    return robot, station, station.run()


def test_the_arm_reaches_the_swinging_apple_and_the_seal_stops_the_servo(grasp_run):
    robot, station, result = grasp_run
    m = result.metrics
    assert result.status == "ok" and result.fault == ""
    assert m["success"] and 12.0 < m["time_to_grasp_s"] < station.duration  # the paper: 14.9 s at rho -1.2
    assert m["accuracy"] >= 0.88 and m["min_pressure_bar"] < 0.9
    # Simulated clock: every tick on time. The run ends GRASP_HOLD_S after the seal.
    assert m["missed_periods"] == 0 and m["schedule_slip_s"] == 0.0
    assert m["ticks"] == pytest.approx((m["time_to_grasp_s"] + 0.25) * 120.0, abs=6)
    # Every servoJ the robot accepted is a tick the driver commanded; servoStop at the
    # seal, stopJ at the end.
    assert robot.servo_commands == m["ticks_commanded"] + m["ticks_held"] > 1500
    assert robot.stops == 2 and robot.model.mode == "idle"
    assert m["ticks_held"] == 0 and m["targets_refused"] == 0
    assert 0.011 <= m["apple_age_mean_s"] <= m["apple_age_max_s"] < 0.011 + 2.0 / 120.0


def test_the_log_has_simulates_columns_plus_joints_and_apple_age(grasp_run, tmp_path):
    from drake_duallqr.rig import RunResult

    _, station, result = grasp_run
    df = result.samples()
    simulated = RunResult.samples(result)  # simulate's format
    assert list(df.columns[: simulated.shape[1]]) == list(simulated.columns)
    assert {f"q{i}" for i in range(6)} | {f"q_cmd{i}" for i in range(6)} | {
        "apple_age_s",
        "pressure_bar",
        "grasped",
    } <= set(df.columns)
    np.testing.assert_allclose(np.diff(df["t"]), 1.0 / 30.0, atol=1e-9)
    # The tool pose is the project's kinematics of the logged joints.
    q = df[[f"q{i}" for i in range(6)]].to_numpy()
    np.testing.assert_allclose(
        np.vstack([tool_pose(qi) for qi in q[::40]])[:, :3], df[["ee_x", "ee_y", "ee_z"]].to_numpy()[::40], atol=1e-12
    )
    commands = result.command_table()
    # One command per tick (the last tick may end, at the monitor, before its send).
    assert (
        set(commands["action"]) == {"send", "seal_stop", "idle"} and 0 <= result.metrics["ticks"] - len(commands) <= 1
    )


def test_the_controllers_are_the_simulations_systems(grasp_run):
    _, station, _ = grasp_run
    kinds = {type(s) for s in station.systems()}
    assert {FrameLqrController, PrecisionWeightedCombiner, PoseCommand} <= kinds
    assert isinstance(station, Rig)


def test_a_dry_run_sends_nothing():
    # (a scenario's simulator realtime rate is not the robot's: the loop paces the run)
    paced = hardware_scenario(rho=-1.2).with_yaml("{simulator_config: {target_realtime_rate: 5.0}}")
    robot, station = rig(DriverSettings(dry_run=True), scenario=paced)
    result = station.run()
    assert station.simulator.get_target_realtime_rate() == 0.0
    assert robot.servo_commands == 0 and robot.io_commands == 0 and robot.stops == 0
    np.testing.assert_array_equal(robot.model.q, START_Q)
    # ... yet every command was computed, checked and logged: the logged arm moves.
    assert result.metrics["ticks_commanded"] == result.metrics["ticks"] == station.n_control
    assert np.linalg.norm(result.x_WE[-1, :3] - result.x_WE[0, :3]) > 0.2
    assert result.info["dry_run"] and not result.metrics["success"]


def test_paced_loop_counts_missed_periods_and_slips():
    clock = SimulatedClock()
    h = 0.01
    starts = []

    def step(k):
        starts.append(clock.now())
        clock.sleep_until(clock.now() + (0.025 if k == 3 else 0.002))  # tick 3 takes 2.5 periods
        return k == 9

    loop = PacedLoop(clock, h)
    loop.run(100, step)
    assert loop.ticks == 10 and loop.missed == 1 and loop.missed_at == [0.03]
    assert loop.slip_s == pytest.approx(0.015)
    np.testing.assert_allclose(np.diff(starts), [h] * 3 + [0.025] + [h] * 5)  # the schedule slipped once
    assert loop.work_max_s == pytest.approx(0.025)


def test_a_slow_tick_in_the_station_is_a_missed_period():
    clock = SimulatedClock()
    robot, station = rig(clock=clock)
    source = station.apple_source
    latest = source.latest

    def slow_latest():  # one sample of the apple takes 30 ms of (simulated) time
        if 2.0 <= source.clock.now() - source.started_at < 2.0 + 1.0 / 120.0:
            clock.sleep_until(clock.now() + 0.03)
        return latest()

    source.latest = slow_latest
    result = station.run()
    assert result.metrics["missed_periods"] == 1 and result.metrics["schedule_slip_s"] == pytest.approx(
        0.03 - 1.0 / 120.0, abs=2e-3
    )
    assert result.status == "ok"


class WatchedClock(SimulatedClock):
    """Reads the station's progress at every wait, as a display on another thread would."""

    def __init__(self, at=None):
        super().__init__()
        self.station, self.seen, self.at = None, [], at

    def sleep_until(self, t):
        super().sleep_until(t)
        if self.station is not None:
            self.seen.append(self.station.progress())
        if self.at is not None and self.now() >= self.at:
            self.at = None
            raise KeyboardInterrupt


def _states(seen):
    return [s for i, s in enumerate(p["state"] for p in seen) if i == 0 or s != seen[i - 1]["state"]]


def test_the_progress_follows_the_run_from_the_counters_the_loop_keeps():
    clock = WatchedClock()
    robot, station = rig(clock=clock)
    clock.station = station
    before = station.progress()
    assert (before["state"], before["ticks"], before["elapsed_s"]) == ("starting", 0, 0.0)
    result = station.run()
    seen, m = clock.seen, result.metrics
    assert _states(seen) == ["starting", "approaching", "grasped", "stopping"]
    assert station.progress()["state"] == "ended"
    ticks = [p["ticks"] for p in seen]
    assert ticks == sorted(ticks) and ticks[-1] == m["ticks"] and all(p["missed_periods"] == 0 for p in seen)
    assert {p["planned_s"] for p in seen} == {station.duration}
    grasped = next(p for p in seen if p["state"] == "grasped")
    assert grasped["elapsed_s"] == pytest.approx(m["time_to_grasp_s"], abs=0.05)  # no slip: the clock's time


@pytest.mark.parametrize("end", ["interrupted", "fault"])
def test_the_progress_says_stopping_while_a_fault_or_an_interruption_stops_the_arm(end):
    class ProtectiveStopAt3s(WatchedClock):  # the fault's stop runs inside the tick
        def sleep_until(self, t):
            super().sleep_until(t)
            if self.now() >= 3.0 and robot.safety_mode == 1:
                robot.protective_stop()

    clock = WatchedClock(at=3.0) if end == "interrupted" else ProtectiveStopAt3s()
    robot, station = rig(clock=clock)
    clock.station = station
    result = station.run()
    assert result.status == end and result.stop.confirmed
    assert _states(clock.seen) == ["starting", "approaching", "stopping"]
    assert station.progress()["state"] == "ended"


class InterruptingClock(SimulatedClock):
    """Ctrl-C at a given time: a real SIGINT, or KeyboardInterrupt raised directly."""

    def __init__(self, at, real_signal):
        super().__init__()
        self.at, self.real_signal, self.fired = at, real_signal, False

    def sleep_until(self, t):
        super().sleep_until(t)
        if not self.fired and self.now() >= self.at:
            self.fired = True
            if self.real_signal:
                signal.raise_signal(signal.SIGINT)  # Python's handler raises KeyboardInterrupt
            else:
                raise KeyboardInterrupt


@pytest.mark.parametrize("real_signal", [True, False])
def test_ctrl_c_stops_the_arm_with_stopj_confirms_it_and_keeps_the_log(real_signal):
    clock = InterruptingClock(6.0, real_signal)
    robot, station = rig(clock=clock)
    result = station.run()
    assert clock.fired and robot.stops == 1 and station.scene.driver.stopped
    assert result.status == "interrupted" and result.interrupted == "SIGINT"
    robot.update()
    assert robot.model.mode == "idle" and np.all(robot.model.qd == 0.0)  # stopJ blocks until at rest
    # The stop is a reading, not a command: at rest after stopJ, read within the deadline.
    assert result.stop.confirmed and result.stop.by == "stopJ" and result.stop.steps == ("stopJ",)
    assert 0.0 < result.stop.seconds < DriverSettings().stop_timeout and result.stop.max_joint_speed < 0.01
    sent = robot.servo_commands
    assert 600 < sent < 800  # ~6 s of ticks, then nothing more
    assert len(result.t) == pytest.approx(
        6.0 * 30, abs=2
    )  # what was done is kept: the 30 Hz log up to the interruption


def test_a_control_script_that_stops_answering_is_a_fault_whose_stop_is_read_not_assumed():
    class SilentAt3s(SimulatedClock):  # the uploaded program hangs: servoJ False, stopJ no effect
        def sleep_until(self, t):
            super().sleep_until(t)
            if self.now() >= 3.0:
                robot.script_answering = False

    robot, station = rig(clock=SilentAt3s())
    result = station.run()
    assert result.status == "fault" and "servoJ failed" in result.fault
    assert robot.stops == 0  # stopJ reached nothing
    # The arm came to rest on its last target by itself; the report says when that was seen.
    assert result.stop.confirmed and result.stop.steps == ("stopJ",) and robot.model.mode != "stopping"
    assert result.summary()["stop_confirmed"] is True


def test_an_arm_never_seen_at_rest_escalates_and_ends_stop_unconfirmed():
    robot, station = rig(clock=InterruptingClock(2.0, False))
    receive = station.scene.driver.receive
    receive.getActualQd = lambda: [0.0, 0.2, 0.0, 0.0, 0.0, 0.0]  # whatever is sent, the readings never show rest
    result = station.run()
    assert result.status == "stop_unconfirmed" and result.interrupted == "SIGINT"
    assert result.stop.steps == ("stopJ", "protective_stop", "dashboard_stop") and not result.stop.confirmed
    assert result.stop.max_joint_speed == pytest.approx(0.2) and "STOP UNCONFIRMED" in result.stop.line()
    s = result.summary()
    assert s["stop_confirmed"] is False and s["fault_to_stop_s"] is None and s["time_to_grasp_s"] is None


def test_a_stale_apple_pose_stops_the_run_as_a_fault(tmp_path):
    # A 1.5 s log of a still apple: after it the pose ages, the arm holds, then stops.
    x_WT = make_apple_source("sim", SimulatedClock(), tool_pose(START_Q)).x_WT_rest
    t = np.linspace(0.0, 1.5, 31)
    pd.DataFrame(
        np.column_stack([t, np.tile(x_WT, (len(t), 1))]), columns=["t", "x", "y", "z", "roll", "pitch", "yaw"]
    ).to_parquet(tmp_path / "log.parquet")
    robot, station = rig(DriverSettings(max_pose_age=0.1, max_stale=0.5), apple=f"replay:{tmp_path / 'log.parquet'}")
    result = station.run()
    assert result.status == "fault" and "apple pose stale for 0.5 s" in result.fault
    m = result.metrics
    assert m["ticks_held"] == pytest.approx(0.5 * 120.0, abs=3)  # 0.1 s fresh limit, then 0.5 s held
    assert m["ticks"] == pytest.approx((1.5 + 0.1 + 0.5) * 120, abs=3)
    assert robot.stops == 1 and robot.model.mode == "idle"
    assert list(result.command_table()["action"].iloc[-2:]) == ["hold", "stop"]


def test_a_protective_stop_mid_run_is_a_fault():
    class ProtectiveStopAt3s(SimulatedClock):  # the robot stops itself between two ticks
        def sleep_until(self, t):
            super().sleep_until(t)
            if self.now() >= 3.0 and robot.safety_mode == 1:
                robot.protective_stop()

    clock = ProtectiveStopAt3s()
    robot, station = rig(clock=clock)
    result = station.run()
    assert (
        result.status == "fault"
        and "robot left normal operation" in result.fault
        and "safety mode 3 (protective stop)" in result.fault
    )
    assert result.metrics["ticks"] == pytest.approx(3.0 * 120, abs=2)
    assert robot.stops == 1  # stopJ anyway


@pytest.mark.parametrize(
    "state, message", [({"safety_mode": 3}, "protective stop"), ({"program_running": False}, "not running")]
)
def test_refuses_to_start_unless_ready(state, message):
    robot, station = rig(**state)
    with pytest.raises(SafetyFault, match=message):
        station.run()
    assert robot.servo_commands == 0 and robot.io_commands == 0


def test_no_apple_pose_is_a_connection_error():
    class Silent:
        clock = SimulatedClock()

        def prepare(self, duration):
            pass

        def start(self):
            pass

        def latest(self):
            return None

    robot = SimulatedUr5e(clock=Silent.clock)
    station = HardwareRig(
        hardware_scenario(), simulated_interfaces(robot), Silent(), clock=Silent.clock, first_pose_timeout=0.5
    )
    with pytest.raises(ConnectionError, match="no apple pose from Silent within 0.5 s"):
        station.run()
    assert robot.servo_commands == 0


def test_the_scenario_must_not_simulate_a_latency():
    robot = SimulatedUr5e()
    with pytest.raises(ValueError, match="latency is real"):
        HardwareRig(hardware_scenario().with_yaml("{latency: {delay_s: 0.045}}"), simulated_interfaces(robot), None)


@pytest.mark.parametrize("controller, system", [("inf", "InfLqrController"), ("single", "FrameLqrController")])
def test_the_baselines_run_on_the_robot_too(controller, system):
    clock = SimulatedClock()
    robot = SimulatedUr5e(clock=clock)
    source = make_apple_source("sim", clock, tool_pose(START_Q))
    attach_simulated_apple(robot, source)
    station = HardwareRig(
        hardware_scenario(controller=controller, rho=-1.2), simulated_interfaces(robot), source, clock=clock
    )
    assert system in {type(s).__name__ for s in station.systems()}
    result = station.run()
    # Both grasp; their commands outrun the arm (status ik_stuck: more than 2 cm between
    # the commanded and the measured tool), and the joint-step cap binds more often.
    assert result.metrics["success"] and result.fault == "" and result.metrics["steps_capped"] > 10
    assert robot.servo_commands > 1500


def test_a_dropped_rtde_connection_is_a_fault_even_though_servoj_still_returns_true():
    """ur_rtde 1.6.5 on a closed RTDE socket: servoJ returns True, isConnected() False."""

    class DropAt2s(SimulatedClock):
        def sleep_until(self, t):
            super().sleep_until(t)
            if self.now() >= 2.0:
                station.scene.driver.control.disconnect()

    clock = DropAt2s()
    robot, station = rig(clock=clock)
    result = station.run()
    assert (
        result.status == "fault"
        and "RTDE connection lost" in result.fault
        and "control interface disconnected" in result.fault
    )
    assert result.metrics["ticks"] == pytest.approx(2.0 * 120, abs=2)
    # Nothing is sent into a disconnected control interface; the readings (receive still up)
    # show the arm at rest, and the report does not say a stopJ did it.
    # The simulated arm came to rest on its last target by itself, within the first wait.
    assert result.stop.confirmed and result.stop.steps == () and result.stop.by == ""
    assert result.stop.errors == ("stopJ: not sent: the control interface is disconnected",)
    assert "no stop command could be sent" in result.stop.line()


def test_an_arm_that_does_not_follow_servoj_that_returned_true_is_a_fault():
    """ur_rtde's servoJ returned True for 16 s to a control script that never acted on its
    registers (measured against the emulator): only the joints show it."""

    class FrozenAt2s(SimulatedClock):
        def sleep_until(self, t):
            super().sleep_until(t)
            if self.now() >= 2.0:
                robot.model.servo = lambda *a, **k: None  # accepted, never acted on

    robot, station = rig(clock=FrozenAt2s())
    result = station.run()
    assert result.status == "fault" and "the arm does not follow its commands" in result.fault
    assert "> 0.107 rad" in result.fault and result.stop.confirmed
    # Caught when the targets have run 0.107 rad ahead: 2.0 s after freezing here, the approach being slow then.
    assert 2.0 < result.metrics["ticks"] / 120.0 < 5.0
    assert DriverSettings(lookahead_time=0.2).tracking_limit() == pytest.approx(
        2 * 0.5 * np.pi * 0.2042, rel=1e-3
    )  # scales with the filter's lag
