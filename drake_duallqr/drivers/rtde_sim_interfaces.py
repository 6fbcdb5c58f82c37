"""ur_rtde's interfaces for a :class:`~drake_duallqr.drivers.rtde_sim.SimulatedUr5e`,
with the same method names, argument order, defaults and return types (ur_rtde 1.6):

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
  ``setToolDigitalOut``, ``setAnalogOutputVoltage``, ``setSpeedSlider``, ...;
* :class:`SimDashboardClient`: ``connect``, ``stop``, ``programState``.

:class:`RobotInterfaces` holds one robot's interfaces, real or simulated;
:func:`simulated_interfaces` makes them for a simulated robot. A call that reads or
commands the robot first integrates it up to its clock's time.
"""

from __future__ import annotations

import datetime
import math
from typing import NamedTuple

import numpy as np

from drake_duallqr.drivers.rtde_sim import SAFETY_MODE_PROTECTIVE_STOP, SimulatedUr5e
from drake_duallqr.ur5e.kinematics import ur_tcp_pose
from drake_duallqr.ur5e.servoj import UR_CONTROL_PERIOD, check_servoj_arguments

__all__ = [
    "SimRTDEControlInterface",
    "SimRTDEReceiveInterface",
    "SimRTDEIOInterface",
    "SimDashboardClient",
    "RobotInterfaces",
    "simulated_interfaces",
]

RUNTIME_STOPPED, RUNTIME_PLAYING = 1, 2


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
