"""The dashboard server's answers (port 29999): one line in, one line out.

The replies are the ones ur_rtde's ``DashboardClient`` parses (``src/dashboard_client.cpp``):
``stop`` must answer ``Stopped``, ``play`` ``Starting program``, ``pause`` ``Pausing
program``, ``unlock protective stop`` ``Protective stop releasing`` (else the client
raises or returns False); ``PolyscopeVersion`` is searched for ``\\d+.\\d+.\\d+.\\d+``;
``get serial number`` must be a number; ``running`` / ``is in remote control`` are
searched for ``true``. Unknown commands get the controller's ``could not understand``.
"""

from __future__ import annotations

from drake_duallqr.drivers.ur_emulator.controller import (
    IDLE,
    NORMAL,
    PAUSED,
    PLAYING,
    POLYSCOPE_VERSION,
    POWER_OFF,
    PROTECTIVE_STOP,
    ROBOT_MODE_NAMES,
    RUNNING,
    RUNTIME_NAMES,
    SAFETY_MODE_NAMES,
    SERIAL_NUMBER,
)

__all__ = ["GREETING", "answer"]

GREETING = "Connected: Universal Robots Dashboard Server"


def answer(c, line: str) -> tuple[str, bool]:
    """``(reply, close_after)`` of the controller ``c`` to one dashboard command."""
    cmd = line.strip()
    low = cmd.lower()
    robot = c.robot
    with c.lock:
        robot.update()
        if low == "polyscopeversion":
            return POLYSCOPE_VERSION, False
        if low == "version":
            return "Version: " + POLYSCOPE_VERSION.split()[1], False
        if low == "get serial number":
            return SERIAL_NUMBER, False
        if low == "get robot model":
            return "UR5", False
        if low == "is in remote control":
            return "true", False
        if low == "robotmode":
            return "Robotmode: " + ROBOT_MODE_NAMES.get(robot.robot_mode, str(robot.robot_mode)), False
        if low == "safetymode":
            return "Safetymode: " + SAFETY_MODE_NAMES.get(robot.safety_mode, str(robot.safety_mode)), False
        if low == "safetystatus":
            return "Safetystatus: " + SAFETY_MODE_NAMES.get(robot.safety_mode, str(robot.safety_mode)), False
        if low == "programstate":
            return f"{RUNTIME_NAMES.get(c.runtime_state, 'STOPPED')} <unnamed>", False
        if low == "running":
            return f"Program running: {str(c.runtime_state == PLAYING).lower()}", False
        if low == "get loaded program":  # a script sent to a script port is not a loaded program
            return "No program loaded", False
        if low == "isprogramsaved":
            return "false <unnamed>", False
        if low == "stop":
            if c.script is not None or c._start_at is not None:
                c._end_program("dashboard stop")
            return "Stopped", False
        if low == "pause":
            if c.runtime_state != PLAYING:
                return "Failed to execute: Pause", False
            c._pause_program("dashboard pause", 10.0)
            return "Pausing program", False
        if low == "play":  # resumes a paused script; a stopped one is gone (no .urp is loaded)
            if robot.robot_mode != RUNNING or robot.safety_mode != NORMAL or c.script is None:
                return "Failed to execute: Play", False
            if c.runtime_state == PAUSED:
                c.runtime_state, robot.program_running = PLAYING, True
                c.log("program resumed (dashboard play)")
            return "Starting program", False
        if low == "unlock protective stop":
            if robot.safety_mode != PROTECTIVE_STOP:
                return "Cannot unlock protective stop, safety mode is not protective stop", False
            robot.safety_mode = NORMAL
            c.log("protective stop released (dashboard)")
            return "Protective stop releasing", False
        if low == "power on":
            if c.estop_pressed:
                return "Failed to execute: power on (emergency stop)", False
            if robot.robot_mode == POWER_OFF:
                robot.robot_mode = IDLE
            return "Powering on", False
        if low == "power off":
            c._end_program("dashboard power off")
            robot.robot_mode = POWER_OFF
            return "Powering off", False
        if low == "brake release":
            if robot.robot_mode == IDLE:
                robot.robot_mode = RUNNING
            return "Brake releasing", False
        if low == "close safety popup":
            return "closing safety popup", False
        if low == "close popup":
            return "closing popup", False
        if low.startswith("popup "):
            return "showing popup", False
        if low.startswith("addtolog "):
            return "Added log message", False
        if low.startswith("load "):
            return f"File not found: {cmd[5:]}", False
        if low == "restart safety":
            return "Restarting safety", False
        if low == "shutdown":
            return "Shutting down", True
        if low == "quit":
            return "Disconnected", True
    return f"could not understand: '{cmd}'", False
