"""The emulated controller's state: the arm, the RTDE register file shared by every
session, the program (the uploaded control script), safety, the dashboard's answers and
the injected faults. Every method takes :attr:`Controller.lock`; the servers' threads and
the 500 Hz loop share one instance.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from drake_duallqr.drivers.clocks import WallClock
from drake_duallqr.drivers.rtde_server import OUTPUT_TYPES, flatten
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.ur_emulator.script import (
    ArmModel,
    ControlScript,
    register_offset,
)
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.kinematics import ur_tcp_pose

__all__ = ["Controller", "FAULTS", "POLYSCOPE_VERSION", "SERIAL_NUMBER", "safety_status_bits"]

#: What ``inject`` accepts (``servoj_delay:SECONDS``, ``rtde_drop[:SECONDS]`` take an argument).
FAULTS = (
    "script_silent",
    "program_stop",
    "rtde_drop",
    "protective_stop",
    "emergency_stop",
    "dashboard_refuse",
    "servoj_delay",
    "urcap_request",
    "clear",
)
POLYSCOPE_VERSION = "URSoftware 5.11.1.108318 (Nov 2021)"
SERIAL_NUMBER = "20235500001"
STOPPING, STOPPED, PLAYING, PAUSING, PAUSED = 0, 1, 2, 3, 4  # RTDE runtime_state
POWER_OFF, IDLE, RUNNING = 3, 5, 7  # robot_mode
NORMAL, PROTECTIVE_STOP, ROBOT_EMERGENCY_STOP = 1, 3, 7  # safety_mode
ROBOT_MODE_NAMES = {3: "POWER_OFF", 4: "POWER_ON", 5: "IDLE", 7: "RUNNING"}
SAFETY_MODE_NAMES = {1: "NORMAL", 3: "PROTECTIVE_STOP", 7: "ROBOT_EMERGENCY_STOP"}
RUNTIME_NAMES = {0: "STOPPING", 1: "STOPPED", 2: "PLAYING", 3: "PAUSING", 4: "PAUSED"}
STOP_DECELERATION = 10.0  # rad/s^2: program stopped or ended (a controlled stop)
HARD_DECELERATION = 40.0  # rad/s^2: protective and emergency stops
SCRIPT_START_DELAY = 0.05  # s from upload to the program running


def safety_status_bits(safety_mode: int) -> int:
    """RTDE ``safety_status_bits`` of a safety mode (bit 0 normal, 2 protective stopped,
    5 system / 6 robot emergency stopped, 7 emergency stopped, 10 stopped due to safety)."""
    return {
        1: 1 << 0,
        2: 1 << 1,
        3: 1 << 2 | 1 << 10,
        4: 1 << 3,
        5: 1 << 4 | 1 << 10,
        6: 1 << 5 | 1 << 7 | 1 << 10,
        7: 1 << 6 | 1 << 7 | 1 << 10,
        8: 1 << 8,
        9: 1 << 9,
    }.get(safety_mode, 0)


class Controller:
    """One emulated UR5e e-Series controller (wall clock).

    ``apple``: None or ``(x_WT_rest (6,), release_angle_rad, epoch)``; the apple's pose at
    wall time ``w`` is ``PendulumApple(x_WT_rest, release_angle).pose_at(w - epoch)``, so a
    NatNet emulator given the same triple agrees on it.
    """

    def __init__(self, q0=START_Q, apple=None, horizon: float = 30.0):
        self.lock = threading.RLock()
        self.clock = WallClock()
        self.t0, self.wall0 = self.clock.now(), time.time()
        self.robot = SimulatedUr5e(
            q0, clock=self.clock, apple=self._apple_function(apple, horizon), program_running=False
        )
        self.robot.model = ArmModel(q0)
        # Robot time 0 is now (the pendulum's preparation above may have taken seconds).
        self.wall0 = time.time() - (self.clock.now() - self.robot._t0)
        self.in_int, self.in_double = [0] * 48, [0.0] * 48
        self.out_int, self.out_double = [0] * 48, [0.0] * 48
        self.in_bits = self.out_bits = 0  # 64 bits each (bit registers 0..63)
        self.configurable_out = 0
        self.speed_slider = 1.0
        self.runtime_state = STOPPED
        self.script: ControlScript | None = None
        self._script_text, self._start_at = None, None
        self.cmd_seq, self.last_cmd_input = 0, self.t0
        self.commands, self.executed, self.unsupported = {}, {}, {}
        self.servoj_delay = 0.0
        self.silent = self.dashboard_refused = False
        self.rtde_refused_until = None  # monotonic s (inf: until cleared)
        self.rtde_generation = 0  # bumped by rtde_drop: sessions of older generations end
        self.estop_pressed = False
        self.uploads = 0
        self.ticks = 0  # 500 Hz periods run
        self.last_motion = None  # wall time of the last tick with the joints moving
        self.scheduled = []  # (t since start, fault, argument)
        self.events = []  # (t since start, text)
        self.urcap_requests = []  # ports to connect to (the server loop serves them)
        self._known = self._outputs()
        self.recipes = {}  # RTDE session number -> [(kind, recipe id or frequency, names)] (the last 8)

    def _apple_function(self, apple, horizon):
        if apple is None:
            return None
        from drake_duallqr.drivers.apple_sources import PendulumApple

        x_WT_rest, release_angle, epoch = apple
        pendulum = PendulumApple(np.asarray(x_WT_rest, dtype=float), float(release_angle), clock=self.clock)
        # The swing is integrated 10 s at a time (~20-90 ms each): up to ``horizon`` s from
        # now at start; later segments are integrated when first needed (a pause of the
        # loop every 10 s while the suction is on).
        pendulum.prepare(max(0.0, time.time() - float(epoch)) + float(horizon))
        # Robot time t (s since the robot was made, ~t0) is wall time wall0 + t.
        return lambda t: pendulum.pose_at(self.wall_time(t) - float(epoch))

    def wall_time(self, t: float) -> float:
        """The wall-clock time (``time.time()`` s) of robot time ``t``."""
        return self.wall0 + t

    def now(self) -> float:
        """Seconds since the controller started."""
        return self.clock.now() - self.t0

    def log(self, text: str) -> None:
        self.events.append((round(self.now(), 4), text))
        del self.events[:-200]

    # ----------------------------------------------------------------- RTDE
    @property
    def offset(self) -> int:
        return self.script.offset if self.script is not None else 0

    def _outputs(self) -> dict:
        """Output name -> value function (made once; :data:`OUTPUT_TYPES` gives the types)."""
        robot = self.robot
        known = {
            "timestamp": lambda: robot._t,
            "actual_q": lambda: robot.model.q,
            "actual_qd": lambda: robot.model.qd,
            "target_q": lambda: robot.model.target,
            "target_qd": lambda: robot.model.qd,
            "actual_TCP_pose": lambda: ur_tcp_pose(robot.model.q),
            "target_TCP_pose": lambda: ur_tcp_pose(robot.model.target),
            "robot_mode": lambda: robot.robot_mode,
            "safety_mode": lambda: robot.safety_mode,
            "runtime_state": lambda: self.runtime_state,
            "robot_status_bits": lambda: int(robot.robot_mode >= 4) | int(self.runtime_state == PLAYING) << 1,
            "safety_status_bits": lambda: safety_status_bits(robot.safety_mode),
            "standard_analog_input0": lambda: robot.pressure_bar * robot.vacuum.volts_per_bar,
            "actual_digital_output_bits": lambda: (
                robot.digital_out | self.configurable_out << 8 | robot.tool_digital_out << 16
            ),
            "speed_scaling": lambda: 1.0,
            "target_speed_fraction": lambda: self.speed_slider,
            "joint_mode": lambda: 253 if robot.robot_mode == RUNNING else 257,
            "actual_main_voltage": lambda: 48.0,
            "actual_robot_voltage": lambda: 48.0,
            "output_bit_registers0_to_31": lambda: self.out_bits & 0xFFFFFFFF,
            "output_bit_registers32_to_63": lambda: self.out_bits >> 32 & 0xFFFFFFFF,
            "input_bit_registers0_to_31": lambda: self.in_bits & 0xFFFFFFFF,
            "input_bit_registers32_to_63": lambda: self.in_bits >> 32 & 0xFFFFFFFF,
        }
        for i in range(48):
            known[f"output_int_register_{i}"] = lambda i=i: self.out_int[i]
            known[f"output_double_register_{i}"] = lambda i=i: self.out_double[i]
            known[f"input_int_register_{i}"] = lambda i=i: self.in_int[i]
            known[f"input_double_register_{i}"] = lambda i=i: self.in_double[i]
        return known

    def values(self, names) -> list:
        """The flat values of the RTDE outputs ``names`` now (a data package's payload)."""
        with self.lock:
            self.robot.update()
            return flatten(names, self._known, OUTPUT_TYPES)

    def apply(self, values: dict) -> None:
        """A client's RTDE input package (names -> values) into the register file."""
        with self.lock:
            robot = self.robot
            if "standard_digital_output_mask" in values:
                m = int(values["standard_digital_output_mask"])
                robot.digital_out = robot.digital_out & ~m | int(values.get("standard_digital_output", 0)) & m
                robot.io_commands += 1
            if "tool_digital_output_mask" in values:
                m = int(values["tool_digital_output_mask"])
                robot.tool_digital_out = robot.tool_digital_out & ~m | int(values.get("tool_digital_output", 0)) & m
            if "configurable_digital_output_mask" in values:
                m = int(values["configurable_digital_output_mask"])
                self.configurable_out = (
                    self.configurable_out & ~m | int(values.get("configurable_digital_output", 0)) & m
                )
            if values.get("speed_slider_mask") == 1 and "speed_slider_fraction" in values:
                self.speed_slider = min(max(float(values["speed_slider_fraction"]), 0.0), 1.0)
            for name, v in values.items():
                if name.startswith("input_int_register_"):
                    self.in_int[int(name[19:])] = int(v)
                elif name.startswith("input_double_register_"):
                    self.in_double[int(name[22:])] = float(v)
                elif name in ("input_bit_registers0_to_31", "input_bit_registers32_to_63"):
                    shift = 0 if name.endswith("31") else 32
                    self.in_bits = self.in_bits & ~(0xFFFFFFFF << shift) | int(v) << shift
            key = f"input_int_register_{self.offset}"
            if key in values:
                self.cmd_seq += 1
                self.last_cmd_input = self.clock.now()
                cmd = int(values[key])
                if cmd:
                    self.commands[cmd] = self.commands.get(cmd, 0) + 1

    # ------------------------------------------------------------- program
    def load_script(self, text: str, source: str) -> bool:
        """A program sent to a script port (or by the URCap): it replaces the running one
        and starts SCRIPT_START_DELAY later if the robot can run it."""
        with self.lock:
            self.uploads += 1
            stripped = text.strip()
            if not (stripped.startswith(("def ", "sec ")) and stripped.endswith("end")):
                self.log(f"{source}: ignored {len(text)} bytes that are not a def/sec ... end program")
                return False
            if self.robot.robot_mode != RUNNING or self.robot.safety_mode != NORMAL:
                self.log(
                    f"{source}: program refused (robot mode {self.robot.robot_mode}, safety mode {self.robot.safety_mode})"
                )
                return False
            if self.script is not None:
                self._end_program("replaced by a new program")
            self._script_text = stripped
            self._start_at = self.clock.now() + SCRIPT_START_DELAY
            self.log(f"{source}: program received ({len(text)} bytes, register offset {register_offset(stripped)})")
            return True

    def _start_program(self) -> None:
        self._start_at = None
        self.script = ControlScript(self, register_offset(self._script_text))
        self.runtime_state = PLAYING
        self.robot.program_running = True
        self.log("program running")

    def _end_program(self, reason: str, deceleration: float = STOP_DECELERATION) -> None:
        self.script, self._start_at = None, None
        self.runtime_state = STOPPED
        self.robot.program_running = False
        self.robot.model.stop(deceleration)
        self.log(f"program stopped: {reason}")

    def _pause_program(self, reason: str, deceleration: float) -> None:
        if self.runtime_state == PLAYING:
            self.runtime_state = PAUSED
        self.robot.program_running = False
        self.robot.model.stop(deceleration)
        self.log(f"program paused: {reason}")

    def protective_stop(self) -> None:
        with self.lock:
            self.robot.update()
            self._pause_program("protective stop", HARD_DECELERATION)
            self.robot.safety_mode = PROTECTIVE_STOP

    def tick(self) -> None:
        """One 2 ms period: due faults, the arm up to now, the script's main loop."""
        with self.lock:
            now = self.clock.now()
            self.ticks += 1
            for item in [s for s in self.scheduled if s[0] <= now - self.t0]:
                self.scheduled.remove(item)
                self._inject_now(item[1], item[2])
            self.robot.update()
            if np.any(np.abs(self.robot.model.qd) > 1e-6):
                self.last_motion = time.time()
            if self._start_at is not None and now >= self._start_at:
                self._start_program()
            script = self.script
            if script is None or self.runtime_state != PLAYING or self.silent:
                return
            if script.watchdog and now - self.last_cmd_input > 1.0 / script.watchdog:
                self._end_program(f"RTDE watchdog: no command input for over {1.0 / script.watchdog:.3f} s")
                return
            script.tick(now)
            if not script.running:
                self._end_program(script.error or "the script ended (STOP_SCRIPT)")

    # -------------------------------------------------------------- faults
    def inject(self, fault: str, at=None) -> None:
        """``fault`` (see FAULTS; ``name:ARG`` for an argument) now or ``at`` s after start."""
        name, _, arg = str(fault).partition(":")
        if name not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; known: {', '.join(FAULTS)}")
        value = float(arg) if arg else None
        if name == "servoj_delay" and not (value is not None and 0.0 <= value <= 10.0):
            raise ValueError("servoj_delay needs a delay in seconds, 0..10: 'servoj_delay:0.2'")
        with self.lock:
            if at is None:
                self._inject_now(name, value)
            else:
                self.scheduled.append((float(at), name, value))

    def _inject_now(self, name: str, value) -> None:
        self.log(f"fault: {name}" + ("" if value is None else f":{value:g}"))
        robot = self.robot
        robot.update()
        if name == "script_silent":
            self.silent = True  # the script stops answering; the arm keeps its servo target
            self.out_int[self.offset] = 0
        elif name == "program_stop":
            self._end_program("stopped from the pendant")
        elif name == "rtde_drop":
            self.rtde_generation += 1
            self.rtde_refused_until = float("inf") if value is None else self.clock.now() + value
        elif name == "protective_stop":
            self.protective_stop()
        elif name == "emergency_stop":
            self.estop_pressed = True
            self._end_program("emergency stop", HARD_DECELERATION)
            robot.safety_mode, robot.robot_mode = ROBOT_EMERGENCY_STOP, POWER_OFF
        elif name == "dashboard_refuse":
            self.dashboard_refused = True
        elif name == "servoj_delay":
            self.servoj_delay = value
        elif name == "urcap_request":
            self.urcap_requests.append(int(value) if value else 50002)
        elif name == "clear":  # releases the e-stop button too (power on + brake release follow)
            self.silent = self.dashboard_refused = False
            self.servoj_delay, self.rtde_refused_until = 0.0, None
            if self.estop_pressed:
                self.estop_pressed = False
                robot.safety_mode = NORMAL

    def rtde_refused(self) -> bool:
        with self.lock:
            until = self.rtde_refused_until
            if until is not None and self.clock.now() >= until:
                self.rtde_refused_until = until = None
            return until is not None

    # -------------------------------------------------------------- state
    def state(self) -> dict:
        with self.lock:
            robot = self.robot
            robot.update()
            return {
                "t": self.now(),
                "ticks": self.ticks,
                "q": robot.model.q.tolist(),
                "qd": robot.model.qd.tolist(),
                "target_q": robot.model.target.tolist(),
                "arm_mode": robot.model.mode,
                "program_running": self.runtime_state == PLAYING,
                "runtime_state": self.runtime_state,
                "robot_mode": robot.robot_mode,
                "safety_mode": robot.safety_mode,
                "register_offset": self.offset,
                "commands": dict(self.commands),
                "executed": dict(self.executed),
                "unsupported": dict(self.unsupported),
                "last_motion": self.last_motion,
                "digital_out": robot.digital_out,
                "analog_input0": robot.pressure_bar * robot.vacuum.volts_per_bar,
                "sealed": robot.sealed(),
                "uploads": self.uploads,
                "script_silent": self.silent,
                "servoj_delay": self.servoj_delay,
                "dashboard_refused": self.dashboard_refused,
                "rtde_refused": self.rtde_refused_until is not None,
                "rtde_generation": self.rtde_generation,
                "output_int_register_0": self.out_int[self.offset],
                "events": list(self.events[-30:]),
                "recipes": {k: list(v) for k, v in self.recipes.items()},
                "wall_time": self.wall_time(robot._t),
                "apple_x_WT": None if robot.apple is None else np.asarray(robot.apple(robot._t)).tolist(),
            }
