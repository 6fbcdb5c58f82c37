"""Safety checks: readiness, joint-step cap, workspace box, stale-pose watchdog, the guard."""

import numpy as np
import pytest

from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
from drake_duallqr.drivers.safety import (
    JointStepLimiter,
    SafetyFault,
    SafetyGuard,
    StalePoseWatchdog,
    WorkspaceBox,
    check_ready,
)
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS
from drake_duallqr.ur5e.kinematics import tool_pose

DT = 1.0 / 120.0


def test_ready_robot_passes():
    control, receive, _, _ = simulated_interfaces()
    check_ready(receive, control)


@pytest.mark.parametrize(
    "state, message",
    [
        ({"robot_mode": 5}, r"robot mode 5 \(idle\), expected 7"),
        ({"robot_mode": 3}, r"robot mode 3 \(power off\)"),
        ({"safety_mode": 3}, r"safety mode 3 \(protective stop\)"),
        ({"safety_mode": 7}, r"safety mode 7 \(robot emergency stop\)"),
        ({"program_running": False}, "control program is not running"),
    ],
)
def test_refuses_to_start_unless_running_normal_and_program_running(state, message):
    control, receive, _, _ = simulated_interfaces(SimulatedUr5e(**state))
    with pytest.raises(SafetyFault, match=message):
        check_ready(receive, control)


def test_joint_step_is_scaled_to_the_speed_limit_keeping_direction():
    limiter = JointStepLimiter(DT, fraction=1.0)
    np.testing.assert_allclose(limiter.max_step, UR5E_JOINT_VELOCITY_LIMITS * DT)
    q_prev = np.zeros(6)
    small = np.full(6, 0.01)
    q, scale = limiter.limit(small, q_prev)
    assert scale == 1.0 and np.array_equal(q, small)
    big = np.array([0.2, -0.1, 0.0, 0.05, 0.0, 0.0])
    q, scale = limiter.limit(big, q_prev)
    assert scale == pytest.approx(np.pi * DT / 0.2)
    np.testing.assert_allclose(np.abs(q).max(), np.pi * DT)
    np.testing.assert_allclose(q / np.linalg.norm(q), big / np.linalg.norm(big))


def test_limiter_rejects_bad_settings():
    with pytest.raises(ValueError, match="fraction"):
        JointStepLimiter(DT, fraction=1.5)
    with pytest.raises(ValueError, match="dt"):
        JointStepLimiter(0.0)


def test_workspace_box_around_start_and_target():
    box = WorkspaceBox.around([0, 0, 0], [0.3, -0.2, 0.1, 1, 2, 3], margin=0.1)
    np.testing.assert_allclose(box.lower, [-0.1, -0.3, -0.1])
    np.testing.assert_allclose(box.upper, [0.4, 0.1, 0.2])
    assert box.contains([0.2, 0.0, 0.0]) and not box.contains([0.45, 0.0, 0.0])
    with pytest.raises(ValueError, match="upper corner"):
        WorkspaceBox((0, 0, 0), (1, 0, 1))
    with pytest.raises(ValueError, match="margin"):
        WorkspaceBox.around([0, 0, 0], margin=0.0)


def test_watchdog_holds_when_stale_and_stops_when_stale_too_long():
    dog = StalePoseWatchdog(max_age=0.1, max_stale=0.5)
    assert dog.check(0.05, now=0.0) == "ok"
    assert dog.check(0.2, now=0.1) == "hold"
    assert dog.check(None, now=0.4) == "hold"
    assert dog.check(0.01, now=0.5) == "ok"  # fresh again: the stale clock restarts
    assert dog.check(float("nan"), now=0.6) == "hold"
    assert dog.check(0.3, now=1.1) == "stop"
    with pytest.raises(ValueError, match="max stale"):
        StalePoseWatchdog(max_age=0.2, max_stale=0.1)


def _guard(**kw):
    x = tool_pose(START_Q)
    box = WorkspaceBox.around(x, x + np.array([0.2, 0.2, -0.2, 0, 0, 0]), margin=0.1)
    guard = SafetyGuard(JointStepLimiter(DT), box, StalePoseWatchdog(0.1, 0.5), tool_pose, **kw)
    guard.start(START_Q)
    return guard


def test_guard_sends_caps_holds_refuses_and_stops():
    guard = _guard()
    d = guard.decide(START_Q + 0.001, pose_age=0.01, now=0.0)
    assert d.action == "send" and d.reason == ""
    d = guard.decide(START_Q + 0.5, pose_age=0.01, now=DT)
    assert d.action == "send" and "scaled" in d.reason and guard.capped == 1
    last = d.q
    d = guard.decide(START_Q, pose_age=0.5, now=2 * DT)
    assert d.action == "hold" and np.array_equal(d.q, last)
    far = START_Q.copy()
    far[1] += 0.01  # small steps...
    for i in range(200):  # ...walking the shoulder until the tool leaves the box
        d = guard.decide(START_Q + np.array([0, -0.5 * i * 0.005, 0, 0, 0, 0]), pose_age=0.0, now=(3 + i) * DT)
        if d.action == "hold":
            break
    assert d.action == "hold" and "outside the workspace" in d.reason and guard.refused == 1
    d = guard.decide(np.full(6, np.nan), pose_age=0.0, now=1.0)
    assert d.action == "hold" and "not finite" in d.reason
    assert guard.decide(START_Q, pose_age=None, now=2.0).action == "hold"
    assert guard.decide(START_Q, pose_age=None, now=2.6).action == "stop"


def test_guard_refuses_to_start_outside_the_box():
    box = WorkspaceBox((5, 5, 5), (6, 6, 6))
    guard = SafetyGuard(JointStepLimiter(DT), box, StalePoseWatchdog(), tool_pose)
    with pytest.raises(SafetyFault, match="outside the workspace box"):
        guard.start(START_Q)
