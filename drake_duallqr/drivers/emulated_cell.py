"""The robot cell emulated on one loopback address: the UR e-Series controller
(:mod:`~drake_duallqr.drivers.ur_emulator`, a child process) and OptiTrack Motive
(:mod:`~drake_duallqr.drivers.natnet_server`, a thread), agreeing on the pendulum apple.

The apple hangs at the paper's central goal in the start frame of the arm's start pose
(as ``--apple sim``), released at ``release_angle`` when the cell starts; both emulators
evaluate the same pendulum law at the same wall-clock epoch, so the controller's vacuum
seals on the apple Motive streams. ``duallqr emulate``, the rehearsal tests and
``benchmarks/bench_rehearsal.py`` all start the cell this way.
"""

from __future__ import annotations

import time

from drake_duallqr.poses import compose_pose
from drake_duallqr.protocol import CENTRAL_GOAL, START_Q
from drake_duallqr.ur5e.kinematics import tool_pose

__all__ = ["ROBOT_FAULTS", "MOCAP_FAULTS", "parse_fault_spec", "EmulatedCell"]

#: The controller's faults (drivers.ur_emulator) and the motion capture's (drivers.natnet_faults).
ROBOT_FAULTS = (
    "script_silent",
    "program_stop",
    "rtde_drop",
    "protective_stop",
    "emergency_stop",
    "dashboard_refuse",
    "servoj_delay",
    "clear",
)
MOCAP_FAULTS = ("stall", "lose_body", "missing_body", "late", "out_of_order", "drop_command", "drop_modeldef")


def parse_fault_spec(spec: str) -> tuple:
    """``NAME[:VALUE][@SECONDS]`` -> ``(target, "NAME[:VALUE]", seconds or None)``;
    ``target`` is ``robot`` or ``mocap``. ValueError names what is wrong."""
    text, _, at = str(spec).partition("@")
    name = text.partition(":")[0]
    if name in ROBOT_FAULTS:
        target = "robot"
    elif name in MOCAP_FAULTS:
        target = "mocap"
    else:
        raise ValueError(
            f"unknown fault {name!r}: the robot's are {', '.join(ROBOT_FAULTS)}; the motion capture's {', '.join(MOCAP_FAULTS)}"
        )
    if not at:
        return target, text, None
    try:
        seconds = float(at)
    except ValueError:
        raise ValueError(f"fault {spec!r}: the time after '@' must be seconds, got {at!r}") from None
    if not 0.0 <= seconds < 1e6:
        raise ValueError(f"fault {spec!r}: the time must be in [0, 1e6) s, got {at!r}")
    return target, text, seconds


class EmulatedCell:
    """Both emulators on ``host`` (a loopback address); ``stop()`` (or leaving the
    ``with`` block) stops both. OSError / ValueError when either cannot start (the other
    is stopped then)."""

    def __init__(self, host: str = "127.0.0.1", release_angle: float = 0.3, max_seconds: float = 3600.0, q0=START_Q):
        from drake_duallqr.drivers.natnet_server import NatNetServerEmulator
        from drake_duallqr.drivers.ur_emulator import UrControllerEmulator

        self.host, self.release_angle = host, float(release_angle)
        self.apple = (compose_pose(tool_pose(q0), CENTRAL_GOAL), self.release_angle, time.time())
        self.ur = UrControllerEmulator(host, q0=q0, apple=self.apple, max_seconds=max_seconds)
        try:
            self.mocap = NatNetServerEmulator(host, apple=self.apple, body_name="apple", max_seconds=max_seconds)
        except BaseException:
            self.ur.stop()
            raise

    def inject(self, spec: str, now: bool = False) -> None:
        """Inject ``NAME[:VALUE][@SECONDS]`` (seconds after start) into the emulator it
        belongs to; ``now``: ignore the time, inject at once."""
        target, fault, at = parse_fault_spec(spec)
        (self.ur if target == "robot" else self.mocap).inject(fault, at=None if now else at)

    def executed(self, command_id: int) -> int:
        """How many commands of ``command_id`` the emulated control script has run (11: servoJ)."""
        return self.ur.state()["executed"].get(command_id, 0)

    def inject_after(self, spec: str, servoj: int, proc, timeout: float = 90.0) -> bool:
        """Inject ``spec`` once the control script has run ``servoj`` servoJ commands (a
        client's run under way), unless the client process ``proc`` ended first or
        ``timeout`` s passed. True when injected."""
        import time

        deadline = time.monotonic() + timeout
        while self.executed(11) < servoj and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        if proc.poll() is not None:
            return False
        self.inject(spec, now=True)
        return True

    def stop(self) -> None:
        try:
            self.mocap.stop()
        finally:
            self.ur.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
