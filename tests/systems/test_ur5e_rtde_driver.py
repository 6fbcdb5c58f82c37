"""Ur5eRtdeDriver against the simulated UR5e behind ur_rtde's API (simulated clock): inputs
fixed, outputs and what reached the robot checked; the safety checks, the vacuum stop."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
from drake_duallqr.drivers.safety import SafetyFault
from drake_duallqr.protocol import START_Q
from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings, Ur5eRtdeDriver
from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS
from drake_duallqr.ur5e.kinematics import tool_pose
from drake_duallqr.ur5e.plant import start_tool_pose

H = 1.0 / 120.0


class Rig:
    """A driver on its own, the simulated robot's clock advanced with the Simulator."""

    def __init__(self, settings=DriverSettings(), n_ticks=200, x_WT0=None, **robot):
        self.clock = SimulatedClock()
        self.robot = SimulatedUr5e(clock=self.clock, **robot)
        self.driver = Ur5eRtdeDriver(simulated_interfaces(self.robot), H, settings, clock=self.clock)
        self.context = self.driver.CreateDefaultContext()
        self.q_desired = START_Q.copy()
        self.driver.get_q_desired_input_port().FixValue(self.context, self.q_desired)
        self.driver.get_apple_age_input_port().FixValue(self.context, [0.01])
        self.x_WT0 = tool_pose(START_Q) + np.r_[0.2, 0.2, -0.2, 0, 0, 0] if x_WT0 is None else x_WT0
        self.n_ticks = n_ticks
        self.simulator = Simulator(self.driver, self.context)

    def start(self):
        return self.driver.start(self.context, self.x_WT0, self.n_ticks)

    def fix(self, q=None, age=None):
        if q is not None:
            self.driver.get_q_desired_input_port().FixValue(self.context, np.asarray(q, dtype=float))
        if age is not None:
            self.driver.get_apple_age_input_port().FixValue(self.context, [age])

    def tick(self, k):
        """Advance through tick k (its send) with the robot's clock at the same time."""
        t = k * H + 2.0 * self.driver.lead
        self.clock.sleep_until(t)
        self.simulator.AdvanceTo(t)

    def out(self, name):
        return getattr(self.driver, f"get_{name}_output_port")().Eval(self.context)


def test_outputs_are_the_measured_joints_and_the_tool_pose_from_the_project_kinematics():
    rig = Rig()
    q0 = rig.start()
    np.testing.assert_array_equal(q0, START_Q)
    np.testing.assert_array_equal(rig.out("q"), START_Q)
    # The project's numpy UR5e kinematics agree with the Drake plant of ur5e.urdf.
    np.testing.assert_allclose(rig.out("x_WE"), start_tool_pose(), atol=1e-9)
    assert rig.out("pressure")[0] == pytest.approx(rig.robot.vacuum.ambient_bar)
    assert rig.out("grasped")[0] == 0.0
    assert rig.robot.suction_on() and rig.robot.io_commands == 1


def test_each_tick_sends_one_servoj_with_the_authors_arguments_and_reads_the_joints():
    rig = Rig()
    rig.start()
    calls = []
    servo = rig.driver.control.servoJ
    rig.driver.control.servoJ = lambda *a: calls.append(a) or servo(*a)
    target = START_Q + np.r_[0.005, -0.004, 0.003, 0.0, 0.0, 0.002]
    rig.fix(q=target)
    for k in range(12):
        rig.tick(k)
    assert rig.robot.servo_commands == 12 and len(calls) == 12
    q, speed, acc, dt, lookahead, gain = calls[0]
    np.testing.assert_allclose(q, target)
    assert (speed, acc, dt, lookahead, gain) == (3.0, 1.5, H, 0.03, 600.0)
    # The read lags the send by under a period: the output is the robot's joints then.
    measured = rig.out("q")
    np.testing.assert_allclose(measured, rig.robot.model.q, atol=np.pi * 2 * H)
    assert 0 < abs(measured[0] - START_Q[0]) <= 0.005
    np.testing.assert_allclose(rig.out("x_WE"), tool_pose(measured), atol=1e-12)
    np.testing.assert_allclose(rig.out("q_commanded"), target)
    assert rig.driver.counts() == {"ticks_commanded": 12, "ticks_held": 0, "steps_capped": 0, "targets_refused": 0}


def test_a_large_step_is_capped_to_the_speed_limit():
    rig = Rig(DriverSettings(step_fraction=0.5))
    rig.start()
    rig.fix(q=START_Q + np.r_[0.1, 0, 0, 0, 0, 0])
    rig.tick(0)
    sent = rig.robot.model.target
    assert sent[0] - START_Q[0] == pytest.approx(0.5 * UR5E_JOINT_VELOCITY_LIMITS[0] * H)
    np.testing.assert_allclose(sent[1:], START_Q[1:])
    assert rig.driver.counts()["steps_capped"] == 1


def test_a_target_outside_the_workspace_box_is_refused_and_the_arm_holds():
    # The box: the start pose and the apple (here at the start pose too), +- 5 mm.
    rig = Rig(DriverSettings(workspace_margin=0.005, step_fraction=1.0), x_WT0=tool_pose(START_Q))
    rig.start()
    inside = START_Q + np.r_[0.002, 0, 0, 0, 0, 0]  # the tool moves ~1 mm
    rig.fix(q=inside)
    rig.tick(0)
    np.testing.assert_allclose(rig.robot.model.target, inside)
    rig.fix(q=START_Q + np.r_[0.02, 0, 0, 0, 0, 0])  # ~1 cm: out of the box
    rig.tick(1)
    np.testing.assert_allclose(rig.robot.model.target, inside)  # held: the last safe target re-sent
    assert rig.robot.servo_commands == 2
    assert rig.driver.counts()["targets_refused"] == 1 and rig.driver.counts()["ticks_held"] == 1


def test_a_stale_apple_pose_holds_then_stops_with_stopj():
    rig = Rig(DriverSettings(max_pose_age=0.1, max_stale=0.5))
    rig.start()
    rig.fix(q=START_Q + np.r_[0.004, 0, 0, 0, 0, 0])
    rig.tick(0)
    held = rig.robot.model.target.copy()
    rig.fix(q=START_Q + np.r_[0.008, 0, 0, 0, 0, 0], age=0.2)
    k = 1
    with pytest.raises(SafetyFault, match=r"safety stop at t = .*apple pose stale for 0.5 s"):
        while k < 200:
            rig.tick(k)
            np.testing.assert_array_equal(rig.robot.model.target, held)
            k += 1
    assert k * H == pytest.approx(1 * H + 0.5, abs=2 * H)
    assert rig.robot.stops == 1 and rig.driver.stopped
    t, actions, _ = rig.driver.commands()
    assert list(actions[:2]) == ["send", "hold"] and actions[-1] == "stop"


def test_the_seal_stops_the_servo():
    clock_holder = {}

    def apple(t):  # the apple's target frame right at the cup mouth: a seal
        return tool_pose(clock_holder["robot"].model.q)

    rig = Rig(DriverSettings(seal_ticks=2))
    clock_holder["robot"] = rig.robot
    rig.robot.apple = apple
    rig.start()
    k, grasped_at = 0, None
    while grasped_at is None and k < 60:
        rig.tick(k)
        if rig.out("grasped")[0] == 1.0:
            grasped_at = k
        k += 1
    assert grasped_at is not None and rig.out("pressure")[0] < 1.0
    sent = rig.robot.servo_commands
    for j in range(k, k + 10):
        rig.tick(j)
    assert rig.robot.servo_commands == sent  # no servoJ after the seal
    assert rig.robot.stops == 1 and rig.driver.sealed and not rig.driver.stopped  # servoStop, once
    _, actions, _ = rig.driver.commands()
    assert "seal_stop" in actions and actions[-1] == "idle"
    assert math.isfinite(rig.driver.grasp_time(rig.context))


def test_a_protective_stop_during_the_run_is_a_fault():
    rig = Rig()
    rig.start()
    rig.tick(0)
    rig.robot.protective_stop()
    with pytest.raises(SafetyFault, match=r"safety mode 3 \(protective stop\)"):
        rig.tick(1)


def test_servoj_failing_is_a_fault():
    rig = Rig()
    rig.start()
    rig.robot.program_running = False  # e.g. the script was stopped on the pendant
    with pytest.raises(SafetyFault, match="servoJ failed .*control script is not running"):
        rig.tick(0)


@pytest.mark.parametrize(
    "state, message",
    [
        ({"robot_mode": 5}, "robot mode 5"),
        ({"safety_mode": 3}, "safety mode 3"),
        ({"program_running": False}, "program is not running"),
    ],
)
def test_refuses_to_start_unless_ready(state, message):
    rig = Rig(**state)
    with pytest.raises(SafetyFault, match=message):
        rig.start()
    assert rig.robot.io_commands == 0 and rig.robot.servo_commands == 0


def test_a_dry_run_sends_nothing_and_reports_the_arm_as_following():
    rig = Rig(DriverSettings(dry_run=True))
    rig.start()
    target = START_Q + np.r_[0.003, 0, 0, 0, 0, 0]
    rig.fix(q=target)
    for k in range(5):
        rig.tick(k)
    rig.driver.stop()
    assert rig.robot.servo_commands == 0 and rig.robot.io_commands == 0 and rig.robot.stops == 0
    np.testing.assert_array_equal(rig.robot.model.q, START_Q)
    np.testing.assert_allclose(rig.out("q"), target)  # as if the arm followed
    _, actions, qs = rig.driver.commands()
    assert list(actions) == ["send"] * 5 and np.allclose(qs, target)


def test_bad_settings_are_one_line_errors():
    for kwargs, message in [
        ({"gain": 5000}, "gain"),
        ({"lookahead_time": 0.5}, "lookahead"),
        ({"step_fraction": 2.0}, "fraction"),
        ({"max_pose_age": 2.0, "max_stale": 1.0}, "stale"),
        ({"suction_output": 9}, "suction_output"),
        ({"seal_ticks": 0}, "seal_ticks"),
    ]:
        with pytest.raises(ValueError, match=message) as info:
            DriverSettings(**kwargs)
        assert "\n" not in str(info.value)
