"""A simulated UR5e behind ur_rtde's Python API (``--robot sim`` and the driver's tests).

:class:`SimulatedUr5e` is one robot: joints under the servoJ model
(:class:`drake_duallqr.control.servoj.ServoJModel`, UR5e speed limits), the tool pose from
the project's UR5e kinematics, digital outputs, and a vacuum sensor on analog input 0
whose reading drops while the suction output is on and the cup mouth is at the apple.
Three thin classes mirror the ur_rtde interfaces a driver uses, with the same method
names, argument order, defaults and return types (ur_rtde 1.6):

* :class:`SimRTDEControlInterface`: ``servoJ(q, speed, acceleration, time,
  lookahead_time, gain) -> bool``, ``servoStop(a=10.0) -> bool``, ``stopJ(a=2.0,
  asynchronous=False)``, ``initPeriod() -> timedelta``, ``waitPeriod(t_cycle_start)``,
  ``isProgramRunning()``, ``getRobotStatus()``, ``isSteady()``,
  ``triggerProtectiveStop()``, ``isConnected()``, ``disconnect()``, ``reconnect()``;
* :class:`SimRTDEReceiveInterface`: ``getActualQ``, ``getActualQd``, ``getTargetQ``,
  ``getActualTCPPose``, ``getRobotMode``, ``getSafetyMode``, ``getRuntimeState``,
  ``getRobotStatus``, ``getSafetyStatusBits``, ``isProtectiveStopped``,
  ``isEmergencyStopped``, ``getStandardAnalogInput0/1``, ``getDigitalOutState``,
  ``getActualDigitalOutputBits``, ``getTimestamp``, ``initPeriod``, ``waitPeriod``, ...;
* :class:`SimRTDEIOInterface`: ``setStandardDigitalOut(output_id, signal_level) -> bool``,
  ``setToolDigitalOut``, ``setAnalogOutputVoltage``, ``setSpeedSlider``, ...

Time: a :class:`SimulatedClock` (``waitPeriod`` jumps to the period's end at once: tests
are deterministic and never sleep) or a :class:`WallClock` (real time). The robot
integrates lazily up to the clock's time whenever any interface is called.
"""

from __future__ import annotations

import datetime
import math
import time as _time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drake_duallqr.control.servoj import (
    UR5E_JOINT_VELOCITY_LIMITS,
    UR_CONTROL_PERIOD,
    ServoJModel,
    check_servoj_arguments,
)
from drake_duallqr.drivers.kinematics import tool_transform, ur_tcp_pose
from drake_duallqr.drivers.safety import ROBOT_MODE_RUNNING, SAFETY_MODE_NORMAL
from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.protocol import START_Q

__all__ = [
    "SimulatedClock",
    "WallClock",
    "VacuumParameters",
    "SimulatedUr5e",
    "SimRTDEControlInterface",
    "SimRTDEReceiveInterface",
    "SimRTDEIOInterface",
    "SimDashboardClient",
    "RobotInterfaces",
    "simulated_interfaces",
]

SAFETY_MODE_PROTECTIVE_STOP = 3
RUNTIME_STOPPED, RUNTIME_PLAYING = 1, 2


class SimulatedClock:
    """Simulated seconds: ``sleep_until`` jumps there at once."""

    def __init__(self, start: float = 0.0):
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def sleep_until(self, t: float) -> None:
        self._t = max(self._t, float(t))


class WallClock:
    """``time.monotonic`` seconds; ``sleep_until`` sleeps."""

    def now(self) -> float:
        return _time.monotonic()

    def sleep_until(self, t: float) -> None:
        remaining = t - _time.monotonic()
        if remaining > 0.0:
            _time.sleep(remaining)


@dataclass(frozen=True)
class VacuumParameters:
    """The suction cup's vacuum sensor on ``standard_analog_input0``.

    The reading is the chamber's absolute pressure times ``volts_per_bar``. With the
    suction output on and the cup sealed on the apple (mouth within ``seal_distance`` m
    of the apple's target point, cup axis within ``seal_angle`` rad of the apple's), it
    falls towards ``sealed_bar`` with time constant ``time_constant``; otherwise it rises
    back to ``ambient_bar``. The authors stop servoing below 1.0 on this input; the paper
    calls a grasp below 0.9 bar.
    """

    suction_output: int = 0
    volts_per_bar: float = 1.0
    ambient_bar: float = 1.013
    sealed_bar: float = 0.35
    time_constant: float = 0.05
    seal_distance: float = 0.01
    seal_angle: float = 0.35

    def __post_init__(self):
        if not 0 <= self.suction_output <= 7:
            raise ValueError(f"suction_output must be a standard digital output 0..7, got {self.suction_output}")
        for name in ("volts_per_bar", "ambient_bar", "sealed_bar", "time_constant", "seal_distance", "seal_angle"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"vacuum {name} must be positive and finite, got {v}")
        if self.sealed_bar >= self.ambient_bar:
            raise ValueError(f"sealed pressure {self.sealed_bar} bar must be below ambient {self.ambient_bar} bar")


class SimulatedUr5e:
    """One simulated UR5e shared by the three interfaces.

    Parameters
    ----------
    q0 : (6,) start joints (default the paper's START_Q).
    clock : SimulatedClock (default) or WallClock.
    apple : callable ``t -> x_WT`` (6,), the true apple target pose at robot time ``t``
        (seconds since the robot was made), or None (no apple: the vacuum never seals).
    vacuum : VacuumParameters.
    robot_mode, safety_mode, program_running : the state reported at start.
    """

    def __init__(
        self,
        q0=START_Q,
        clock=None,
        apple=None,
        vacuum: VacuumParameters = VacuumParameters(),
        robot_mode: int = ROBOT_MODE_RUNNING,
        safety_mode: int = SAFETY_MODE_NORMAL,
        program_running: bool = True,
        velocity_limits=UR5E_JOINT_VELOCITY_LIMITS,
    ):
        self.clock = clock if clock is not None else SimulatedClock()
        self.model = ServoJModel(q0, velocity_limits=velocity_limits)
        self.apple = apple
        self.vacuum = vacuum
        self.robot_mode = int(robot_mode)
        self.safety_mode = int(safety_mode)
        self.program_running = bool(program_running)
        self.digital_out = 0
        self.tool_digital_out = 0
        self.pressure_bar = vacuum.ambient_bar
        # False: the uploaded control script has stopped answering (the program shows as
        # running, but servoJ, stopJ, servoStop and the protective-stop command do nothing,
        # as ur_rtde's are then: servoJ returns False, the others return without effect).
        self.script_answering = True
        self.servo_commands = 0  # servoJ calls accepted (a dry run must leave this at 0)
        self.io_commands = 0
        self.stops = 0
        self._t0 = self.clock.now()
        self._t = 0.0

    # ------------------------------------------------------------------ time
    @property
    def time(self) -> float:
        """Robot time (s since construction), integrated up to the clock."""
        self.update()
        return self._t

    def clock_time(self, t: float) -> float:
        """The clock's time at robot time ``t``."""
        return self._t0 + t

    def update(self) -> None:
        """Integrate joints and vacuum up to the clock's time."""
        target = self.clock.now() - self._t0
        while self._t < target - 1e-12:
            h = min(UR_CONTROL_PERIOD, target - self._t)
            self.model.advance(h)
            self._t += h
            self._update_vacuum(h)

    def _update_vacuum(self, h: float) -> None:
        goal = self.vacuum.sealed_bar if self.sealed() else self.vacuum.ambient_bar
        self.pressure_bar = goal + (self.pressure_bar - goal) * math.exp(-h / self.vacuum.time_constant)

    def suction_on(self) -> bool:
        return bool(self.digital_out >> self.vacuum.suction_output & 1)

    def sealed(self) -> bool:
        """Suction on and the cup mouth on the apple (distance and axis within limits)."""
        if self.apple is None or not self.suction_on():
            return False
        X_WE = tool_transform(self.model.q)
        X_WT = pose_to_matrix(np.asarray(self.apple(self._t), dtype=float))
        if np.linalg.norm(X_WE[:3, 3] - X_WT[:3, 3]) > self.vacuum.seal_distance:
            return False
        # The cup points along -Y_E and the apple is approached along -Y_T: compare axes.
        cos = float(np.clip(X_WE[:3, 1] @ X_WT[:3, 1], -1.0, 1.0))
        return math.acos(cos) <= self.vacuum.seal_angle

    # ---------------------------------------------------------------- faults
    def protective_stop(self) -> None:
        """What the controller does on a protective stop: halt hard, pause the program."""
        self.update()
        self.model.stop(40.0)
        self.safety_mode = SAFETY_MODE_PROTECTIVE_STOP
        self.program_running = False

    def ready(self) -> bool:
        return self.robot_mode == ROBOT_MODE_RUNNING and self.safety_mode == SAFETY_MODE_NORMAL and self.program_running


class _Connection:
    def __init__(self, robot: SimulatedUr5e):
        self._robot = robot
        self._connected = True

    def isConnected(self) -> bool:
        return self._connected

    def disconnect(self) -> None:
        self._connected = False

    def reconnect(self) -> bool:
        self._connected = True
        return True

    def _live(self) -> SimulatedUr5e:
        if not self._connected:
            raise RuntimeError("RTDE interface is disconnected")
        self._robot.update()
        return self._robot


class _Periodic(_Connection):
    def __init__(self, robot, frequency):
        super().__init__(robot)
        frequency = 500.0 if frequency is None or frequency <= 0 else float(frequency)
        if not math.isfinite(frequency):
            raise ValueError(f"RTDE frequency must be positive, got {frequency}")
        self._period = 1.0 / frequency

    def initPeriod(self) -> datetime.timedelta:
        now = self._robot.clock.now()
        stamp = datetime.timedelta(seconds=now)
        # timedelta keeps microseconds (as ur_rtde's steady_clock stamp does); remember the
        # exact time so that simulated periods do not drift by the rounding.
        self._cycle_start = (stamp, now)
        return stamp

    def waitPeriod(self, t_cycle_start: datetime.timedelta) -> None:
        stamp, exact = getattr(self, "_cycle_start", (None, None))
        start = exact if t_cycle_start == stamp else t_cycle_start.total_seconds()
        self._robot.clock.sleep_until(start + self._period)


class SimRTDEControlInterface(_Periodic):
    """ur_rtde's ``RTDEControlInterface`` for a :class:`SimulatedUr5e` (``frequency``:
    the period of ``waitPeriod``; ur_rtde's default -1 means the e-Series' 500 Hz)."""

    def __init__(self, robot: SimulatedUr5e, frequency: float = -1.0):
        super().__init__(robot, frequency)

    def servoJ(self, q, speed, acceleration, time, lookahead_time, gain) -> bool:
        robot = self._live()
        check_servoj_arguments(lookahead_time, gain, time)  # ur_rtde range-checks these (ValueError)
        if not robot.ready():
            raise RuntimeError("RTDEControlInterface: RTDE control script is not running!")
        if not robot.script_answering:
            return False
        robot.model.servo(np.asarray(q, dtype=float), lookahead_time, gain)
        robot.servo_commands += 1
        return True

    def servoStop(self, a: float = 10.0) -> bool:
        robot = self._live()
        if not robot.script_answering:
            return False
        robot.model.stop(a)
        robot.stops += 1
        return True

    def stopJ(self, a: float = 2.0, asynchronous: bool = False) -> None:
        robot = self._live()
        if not robot.script_answering:
            return  # as ur_rtde's: no return value, no effect
        robot.model.stop(a)
        robot.stops += 1
        if not asynchronous:
            # Blocks until the joints are at rest (bounded: the slowest stop from full speed).
            deadline = robot.clock.now() + float(np.max(robot.model.velocity_limits)) / a + 0.1
            while robot.model.mode != "idle" and robot.clock.now() < deadline:
                robot.clock.sleep_until(robot.clock.now() + UR_CONTROL_PERIOD)
                robot.update()

    def isProgramRunning(self) -> bool:
        return self._live().program_running

    def getRobotStatus(self) -> int:
        robot = self._live()
        return int(robot.robot_mode >= 4) | int(robot.program_running) << 1

    def isSteady(self) -> bool:
        return bool(np.all(np.abs(self._live().model.qd) < 1e-4))

    def triggerProtectiveStop(self) -> bool:
        robot = self._live()
        if not robot.script_answering:
            return False
        robot.protective_stop()
        return True


class SimRTDEReceiveInterface(_Periodic):
    """ur_rtde's ``RTDEReceiveInterface`` for a :class:`SimulatedUr5e`."""

    def __init__(self, robot: SimulatedUr5e, frequency: float = -1.0, tcp_offset=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)):
        super().__init__(robot, frequency)
        self._tcp_offset = tuple(float(v) for v in tcp_offset)

    def getTimestamp(self) -> float:
        return self._live()._t

    def getActualQ(self) -> list:
        return self._live().model.q.tolist()

    def getActualQd(self) -> list:
        return self._live().model.qd.tolist()

    def getTargetQ(self) -> list:
        return self._live().model.target.tolist()

    def getActualTCPPose(self) -> list:
        return ur_tcp_pose(self._live().model.q, self._tcp_offset).tolist()

    def getRobotMode(self) -> int:
        return self._live().robot_mode

    def getSafetyMode(self) -> int:
        return self._live().safety_mode

    def getRuntimeState(self) -> int:
        return RUNTIME_PLAYING if self._live().program_running else RUNTIME_STOPPED

    def getRobotStatus(self) -> int:
        robot = self._live()
        return int(robot.robot_mode >= 4) | int(robot.program_running) << 1

    def getSafetyStatusBits(self) -> int:
        mode = self._live().safety_mode
        return {1: 1 << 0, 2: 1 << 1, 3: 1 << 2, 4: 1 << 3, 5: 1 << 4, 6: 1 << 5, 7: 1 << 6, 8: 1 << 8, 9: 1 << 9}.get(
            mode, 0
        )

    def isProtectiveStopped(self) -> bool:
        return self._live().safety_mode == SAFETY_MODE_PROTECTIVE_STOP

    def isEmergencyStopped(self) -> bool:
        return self._live().safety_mode in (6, 7)

    def getStandardAnalogInput0(self) -> float:
        robot = self._live()
        return robot.pressure_bar * robot.vacuum.volts_per_bar

    def getStandardAnalogInput1(self) -> float:
        self._live()
        return 0.0

    def getActualDigitalOutputBits(self) -> int:
        return self._live().digital_out

    def getDigitalOutState(self, output_id: int) -> bool:
        return bool(self._live().digital_out >> int(output_id) & 1)


class SimRTDEIOInterface(_Connection):
    """ur_rtde's ``RTDEIOInterface`` for a :class:`SimulatedUr5e`."""

    def setStandardDigitalOut(self, output_id: int, signal_level: bool) -> bool:
        robot = self._live()
        output_id = int(output_id)
        if not 0 <= output_id <= 7:
            raise ValueError(f"standard digital output must be 0..7, got {output_id}")
        if signal_level:
            robot.digital_out |= 1 << output_id
        else:
            robot.digital_out &= ~(1 << output_id)
        robot.io_commands += 1
        return True

    def setToolDigitalOut(self, output_id: int, signal_level: bool) -> bool:
        robot = self._live()
        output_id = int(output_id)
        if not 0 <= output_id <= 1:
            raise ValueError(f"tool digital output must be 0 or 1, got {output_id}")
        robot.tool_digital_out = robot.tool_digital_out & ~(1 << output_id) | int(bool(signal_level)) << output_id
        robot.io_commands += 1
        return True

    def setAnalogOutputVoltage(self, output_id: int, voltage_ratio: float) -> bool:
        self._live()
        if not 0.0 <= float(voltage_ratio) <= 1.0:
            raise ValueError(f"analog output voltage ratio must be in [0, 1], got {voltage_ratio}")
        return True

    def setSpeedSlider(self, speed: float) -> bool:
        self._live()
        if not 0.0 <= float(speed) <= 1.0:
            raise ValueError(f"speed slider must be in [0, 1], got {speed}")
        return True


class SimDashboardClient(_Connection):
    """ur_rtde's ``DashboardClient`` for a :class:`SimulatedUr5e`: ``stop()`` stops the
    program (the arm halts), as the dashboard server's ``stop`` does on a UR."""

    def connect(self, timeout_ms: int = 2000) -> None:
        self._connected = True

    def stop(self) -> None:
        robot = self._live()
        robot.model.stop(40.0)
        robot.program_running = False
        robot.stops += 1

    def programState(self) -> str:
        return "PLAYING" if self._live().program_running else "STOPPED"


class RobotInterfaces(NamedTuple):
    """The ur_rtde interfaces of one robot (real or simulated); ``dashboard`` (a
    ``DashboardClient``, port 29999) is the last resort of a stop, None when absent."""

    control: object
    receive: object
    io: object
    dashboard: object = None


def simulated_interfaces(robot: SimulatedUr5e | None = None, frequency: float = 120.0) -> RobotInterfaces:
    """Control, receive and IO interfaces of ``robot`` (default a new SimulatedUr5e)."""
    robot = robot if robot is not None else SimulatedUr5e()
    return RobotInterfaces(
        SimRTDEControlInterface(robot, frequency),
        SimRTDEReceiveInterface(robot, frequency),
        SimRTDEIOInterface(robot),
        SimDashboardClient(robot),
    )
