"""The emulated ur_rtde control script: its main loop on the register file, 500 Hz.

ur_rtde 1.6's ``scripts/rtde_control.script`` (uploaded by ``RTDEControlInterface``) is a
loop of ``sync()`` periods that reads the command id from ``input_int_register_0`` (+ the
register offset, 24 with ``FLAG_UPPER_RANGE_REGISTERS``) and answers in
``output_int_register_0`` (+ offset): 1 = ready for a command, 2 = done with it.

* Real-time commands (ids 24 servoL, 11 servoJ, 9 speedJ, 10 speedL, 6 force mode, 25
  tool contact, 26 get step time, 27 joint history, 38 joint torques, 58 flange pose, and
  in 1.6.5 also 66..71: direct torque, mass matrix, Jacobian, ...) are
  processed *every* period while their id stays in the register, and the script signals
  ready after each; ur_rtde does not wait for "done" for these.
* Command 0 (ur_rtde's "clear command"): not executing, signal ready.
* Any other id is processed once (``executing_cmd``), blocking motion commands (stopJ,
  stopL, speedStop, servoStop) block the loop until the arm is at rest, then the script
  signals done (2) and waits for the clear (0) before signalling ready again.
* 255 (STOP_SCRIPT) ends the loop: the program stops, nothing is signalled.

Emulated here: 11 servoJ (doubles 0..5 q, 6 speed, 7 acceleration, 8 time, 9 look-ahead,
10 gain), 9 speedJ (0..5 qd, 6 acceleration, 7 time), 16 servoStop and 15 speedStop
(double 0 deceleration), 34 stopJ and 33 stopL (double 0 deceleration, int 1 async),
47 isSteady (answer in output int 1), 26 getStepTime (output double 0), 31 protective
stop, 35 setWatchdog (double 0 minimum frequency; action "stop"), 255. Other ids are
counted as unsupported and signalled done without motion. stopL/servoStop decelerate
the *joints* at the given rate (a joint-space stand-in for the tool-space stopl), and
stopJ/stopL also end servoing and speeding (on the controller the servo thread would keep
servoing to its last target).
"""

from __future__ import annotations

import math
import re
from collections import deque

import numpy as np

from drake_duallqr.ur5e.servoj import ServoJModel, check_servoj_arguments

__all__ = [
    "NO_CMD",
    "SPEEDJ",
    "SERVOJ",
    "GET_STEPTIME",
    "SPEED_STOP",
    "SERVO_STOP",
    "PROTECTIVE_STOP",
    "STOPL",
    "STOPJ",
    "SET_WATCHDOG",
    "IS_STEADY",
    "STOP_SCRIPT",
    "REALTIME_COMMANDS",
    "READY",
    "DONE",
    "ArmModel",
    "ControlScript",
    "register_offset",
]

NO_CMD, SPEEDJ, SERVOJ, SPEED_STOP, SERVO_STOP = 0, 9, 11, 15, 16
GET_STEPTIME, PROTECTIVE_STOP, STOPL, STOPJ, SET_WATCHDOG, IS_STEADY, STOP_SCRIPT = 26, 31, 33, 34, 35, 47, 255
#: Ids the script processes every period and answers with "ready" (1.6.5's main loop; 1.6.0's
#: lacks 66..71, the torque/Jacobian commands added since).
REALTIME_COMMANDS = frozenset({24, 11, 9, 10, 6, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71})
READY, DONE = 1, 2  # output_int_register_0 (+ offset): UR_CONTROLLER_RDY_FOR_CMD / _DONE_WITH_CMD
STEADY_SPEED = 1e-4  # rad/s: is_steady() and "at rest"


def register_offset(script: str) -> int:
    """The int register offset ur_rtde injected: it inserts ``24`` (or ``0``) right after
    the line ``global reg_offset_int = # int register offset``, so the value opens the
    next line."""
    match = re.search(r"global\s+reg_offset_int\s*=\s*(?:#[^\n]*\n)?\s*(\d+)", script)
    return int(match.group(1)) if match else 0


class ArmModel(ServoJModel):
    """:class:`ServoJModel` plus a ``"speed"`` mode for speedJ: each joint's speed ramps to
    the commanded one at the commanded acceleration (clipped to the speed limits)."""

    def speed(self, qd, acceleration: float) -> None:
        qd = np.asarray(qd, dtype=float)
        if qd.shape != (6,) or not np.all(np.isfinite(qd)) or not (math.isfinite(acceleration) and acceleration > 0):
            raise ValueError("speedJ needs 6 finite joint speeds and a positive acceleration")
        self._speed_target = np.clip(qd, -self._vmax, self._vmax)
        self._acceleration = float(acceleration)
        self.mode = "speed"

    def advance(self, duration: float) -> None:
        if self.mode != "speed":
            return super().advance(duration)
        n = max(1, math.ceil(float(duration) / self._period - 1e-9))
        h = float(duration) / n
        for _ in range(n):
            dv = np.clip(self._speed_target - self.qd, -self._acceleration * h, self._acceleration * h)
            qd = self.qd + dv
            self.q = self.q + 0.5 * (self.qd + qd) * h
            self.qd = qd
        self.target = self.q.copy()
        self._s = self.q.copy()


class ControlScript:
    """One run of the uploaded control script on ``controller``'s registers.

    ``controller`` provides ``robot`` (SimulatedUr5e with an :class:`ArmModel`),
    ``in_int``, ``in_double``, ``out_int``, ``out_double`` (lists of 48), ``cmd_seq`` (a
    count of packages that wrote the command register), ``executed`` / ``unsupported``
    (dicts id -> count), ``servoj_delay`` (s) and ``protective_stop()``; ``tick(now)`` is
    called under the controller's lock every 2 ms. ``running`` turns False when the
    script ends (255, or a servoJ argument the controller would refuse).
    """

    def __init__(self, controller, offset: int = 0):
        self.c, self.offset = controller, int(offset)
        self.running = True
        self.executing = False
        self.blocking = None  # a blocking command in progress (its id)
        self.servoing = self.speeding = False
        self.watchdog = None  # minimum frequency (Hz) once set
        self.error = None
        self._seq = None
        self._delayed = deque()  # (due time, q, lookahead, gain) under servoj_delay
        self.c.out_int[2 + self.offset] = 0  # reset_async_progress()
        self._signal(READY)

    # -------------------------------------------------------------- registers
    def _cmd(self) -> int:
        return int(self.c.in_int[self.offset])

    def _d(self, i: int) -> float:
        return float(self.c.in_double[self.offset + i])

    def _i(self, i: int) -> int:
        return int(self.c.in_int[self.offset + i])

    def _signal(self, value: int) -> None:
        self.c.out_int[self.offset] = value

    # -------------------------------------------------------------- main loop
    def tick(self, now: float) -> None:
        """One ``sync()`` period of the script's main loop at time ``now`` (monotonic s)."""
        model = self.c.robot.model
        while self._delayed and self._delayed[0][0] <= now:
            _, q, lookahead, gain = self._delayed.popleft()
            if self.servoing:
                model.servo(q, lookahead, gain)
        if self.blocking is not None:
            if model.mode == "idle":
                self.c.executed[self.blocking] = self.c.executed.get(self.blocking, 0) + 1
                self.blocking = None
                self._signal(DONE)
            return
        cmd = self._cmd()
        new = self.c.cmd_seq != self._seq
        if cmd in REALTIME_COMMANDS:
            self._process(cmd, new)
            if self.running:
                self._signal(READY)
        elif cmd == NO_CMD:
            self.executing = False
            self._signal(READY)
        elif not self.executing:
            self._process(cmd, True)
            self.executing = True
        self._seq = self.c.cmd_seq

    def _process(self, cmd: int, new: bool) -> None:
        c, model = self.c, self.c.robot.model
        if new and cmd not in (STOPJ, STOPL, SPEED_STOP, SERVO_STOP):
            c.executed[cmd] = c.executed.get(cmd, 0) + 1
        if cmd == SERVOJ:
            q = np.array([self._d(i) for i in range(6)])
            try:
                lookahead, gain = check_servoj_arguments(self._d(9), self._d(10), self._d(8))
            except ValueError as exc:  # the controller's runtime error ends the program
                self.error = str(exc)
                self.running = False
                return
            self.servoing, self.speeding = True, False
            if c.servoj_delay > 0.0:
                if new:
                    self._delayed.append((c.clock.now() + c.servoj_delay, q, lookahead, gain))
            else:
                model.servo(q, lookahead, gain)
        elif cmd == SPEEDJ:
            self.speeding, self.servoing = True, False
            model.speed([self._d(i) for i in range(6)], max(self._d(6), 1e-6))
        elif cmd == GET_STEPTIME:
            c.out_double[self.offset] = 0.002
        elif cmd in (STOPJ, STOPL, SPEED_STOP, SERVO_STOP):
            self.servoing = self.speeding = False
            self._delayed.clear()
            model.stop(max(self._d(0), 1e-6))
            asynchronous = cmd in (STOPJ, STOPL) and self._i(1) == 1
            if asynchronous or model.mode == "idle":
                c.executed[cmd] = c.executed.get(cmd, 0) + 1
                self._signal(DONE)
            else:
                self.blocking = cmd  # the loop waits here until the arm is at rest
        elif cmd == IS_STEADY:
            steady = model.mode == "idle" or bool(np.all(np.abs(model.qd) < STEADY_SPEED))
            c.out_int[1 + self.offset] = int(steady)
            self._signal(DONE)
        elif cmd == PROTECTIVE_STOP:
            c.protective_stop()  # the program is paused: nothing more is signalled
        elif cmd == SET_WATCHDOG:
            self.watchdog = self._d(0) if self._d(0) > 0 else None
            self._signal(DONE)
        elif cmd == STOP_SCRIPT:
            self.running = False
        else:
            if new:
                c.unsupported[cmd] = c.unsupported.get(cmd, 0) + 1
            self._signal(DONE)
