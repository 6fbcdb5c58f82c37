"""A simulated UR5e behind ur_rtde's Python API (``--robot sim`` and the driver's tests).

:class:`SimulatedUr5e` is one robot: joints under the servoJ model
(:class:`drake_duallqr.ur5e.servoj.ServoJModel`, UR5e speed limits), the tool pose from
the project's UR5e kinematics, digital outputs, and a vacuum sensor on analog input 0
whose reading drops while the suction output is on and the cup mouth is at the apple.
Thin classes mirror the ur_rtde interfaces a driver uses, with the same method names,
argument order, defaults and return types (ur_rtde 1.6):
:mod:`~drake_duallqr.drivers.rtde_sim_interfaces` (control, receive, IO, dashboard;
``simulated_interfaces``).

Time: a :class:`~drake_duallqr.drivers.clocks.SimulatedClock` (``waitPeriod`` jumps to
the period's end at once: tests are deterministic and never sleep) or a
:class:`~drake_duallqr.drivers.clocks.WallClock` (real time). The robot integrates
lazily up to the clock's time whenever any interface is called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.drivers.safety import ROBOT_MODE_RUNNING, SAFETY_MODE_NORMAL
from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS
from drake_duallqr.ur5e.kinematics import forward_kinematics
from drake_duallqr.ur5e.servoj import UR_CONTROL_PERIOD, ServoJModel

__all__ = ["VacuumParameters", "SimulatedUr5e", "SAFETY_MODE_PROTECTIVE_STOP"]

SAFETY_MODE_PROTECTIVE_STOP = 3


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
        X_WE = forward_kinematics(self.model.q)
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
