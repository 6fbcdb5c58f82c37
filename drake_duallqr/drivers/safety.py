"""Safety checks for the real-robot loop, as pure functions and small classes.

The authors' executor streams servoJ targets with no checks. Here, before the loop and at
every tick (120 Hz):

* :func:`check_ready`: refuse to start unless the robot mode is *running*, the safety
  mode *normal* and the control script's program is running (the robot's own words,
  read through ur_rtde's ``getRobotMode`` / ``getSafetyMode`` / ``isProgramRunning``);
* :class:`JointStepLimiter`: cap the step between two successive joint targets against
  the UR5e joint speed limits (scaled down as a whole, so the joint-space direction is
  kept);
* :class:`WorkspaceBox`: an axis-aligned box around the start pose and the target, with a
  margin; a target whose tool position leaves it is refused;
* :class:`StalePoseWatchdog`: hold position while the apple pose is older than a limit,
  and fault when it has been stale for too long;
* :class:`SafetyGuard`: the three per-tick checks in one decision, ``send`` / ``hold`` /
  ``stop``, with counters for the run's report.

Stopping (``stopJ`` on a fault and on Ctrl-C) is the driver's job: these classes decide,
they never talk to the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS

__all__ = [
    "ROBOT_MODE_RUNNING",
    "SAFETY_MODE_NORMAL",
    "ROBOT_MODES",
    "SAFETY_MODES",
    "SafetyFault",
    "check_ready",
    "JointStepLimiter",
    "WorkspaceBox",
    "StalePoseWatchdog",
    "Decision",
    "SafetyGuard",
]

#: UR robot modes (RTDE ``robot_mode``) and safety modes (``safety_mode``), RTDE guide.
ROBOT_MODES = {
    -1: "no controller",
    0: "disconnected",
    1: "confirm safety",
    2: "booting",
    3: "power off",
    4: "power on",
    5: "idle",
    6: "backdrive",
    7: "running",
    8: "updating firmware",
}
SAFETY_MODES = {
    1: "normal",
    2: "reduced",
    3: "protective stop",
    4: "recovery",
    5: "safeguard stop",
    6: "system emergency stop",
    7: "robot emergency stop",
    8: "violation",
    9: "fault",
    10: "validate joint id",
    11: "undefined safety mode",
    12: "automatic mode safeguard stop",
    13: "system three position enabling stop",
}
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1


class SafetyFault(RuntimeError):
    """The robot must not move (or must stop): one line saying why."""


def check_ready(receive, control) -> None:
    """Raise :class:`SafetyFault` unless the robot is running, in normal safety mode and
    the control program is running. ``receive`` / ``control`` are ur_rtde's
    ``RTDEReceiveInterface`` / ``RTDEControlInterface`` (or the simulated ones)."""
    mode = int(receive.getRobotMode())
    if mode != ROBOT_MODE_RUNNING:
        raise SafetyFault(
            f"robot not ready: robot mode {mode} ({ROBOT_MODES.get(mode, 'unknown')}), expected {ROBOT_MODE_RUNNING} (running): power on and release the brakes"
        )
    safety = int(receive.getSafetyMode())
    if safety != SAFETY_MODE_NORMAL:
        raise SafetyFault(
            f"robot not ready: safety mode {safety} ({SAFETY_MODES.get(safety, 'unknown')}), expected {SAFETY_MODE_NORMAL} (normal)"
        )
    if not control.isProgramRunning():
        raise SafetyFault(
            "robot not ready: the RTDE control program is not running (remote control mode? External Control URCap?)"
        )


class JointStepLimiter:
    """Cap ``q_cmd - q_prev`` so that no joint exceeds ``fraction * v_max * dt``.

    Parameters
    ----------
    dt : control period, s (1/120 on the robot).
    velocity_limits : (6,) rad/s (default the UR5e's).
    fraction : share of the limits allowed (0 < fraction <= 1; default 0.5).
    """

    def __init__(self, dt: float, velocity_limits=UR5E_JOINT_VELOCITY_LIMITS, fraction: float = 0.5):
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive time in s, got {dt}")
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction of the joint speed limits must be in (0, 1], got {fraction}")
        vmax = np.asarray(velocity_limits, dtype=float)
        if vmax.shape != (6,) or np.any(~np.isfinite(vmax)) or np.any(vmax <= 0.0):
            raise ValueError(f"velocity_limits must be 6 positive values (rad/s), got {velocity_limits!r}")
        self.max_step = fraction * vmax * dt

    def limit(self, q_cmd, q_prev) -> tuple:
        """``(q, scale)``: the capped target (6,) and the factor applied (1.0 if none)."""
        q_cmd = np.asarray(q_cmd, dtype=float)
        q_prev = np.asarray(q_prev, dtype=float)
        step = q_cmd - q_prev
        ratio = float(np.max(np.abs(step) / self.max_step))
        if ratio <= 1.0:
            return q_cmd.copy(), 1.0
        scale = 1.0 / ratio
        return q_prev + scale * step, scale


@dataclass(frozen=True)
class WorkspaceBox:
    """An axis-aligned box in the world (m): ``lower <= p <= upper``."""

    lower: tuple
    upper: tuple

    def __post_init__(self):
        lo, hi = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError(f"workspace box corners must be 3 finite values each, got {self.lower!r}, {self.upper!r}")
        if np.any(hi <= lo):
            raise ValueError(f"workspace box upper corner {tuple(hi)} must exceed the lower {tuple(lo)} on every axis")

    @classmethod
    def around(cls, *points, margin: float = 0.15) -> WorkspaceBox:
        """The bounding box of ``points`` (each (3,) or a pose (6,)), grown by ``margin`` m."""
        if not (math.isfinite(margin) and margin > 0.0):
            raise ValueError(f"workspace margin must be a positive distance in m, got {margin}")
        p = np.stack([np.asarray(x, dtype=float)[:3] for x in points])
        return cls(tuple(p.min(axis=0) - margin), tuple(p.max(axis=0) + margin))

    def contains(self, p) -> bool:
        p = np.asarray(p, dtype=float)[:3]
        return bool(np.all(p >= self.lower) and np.all(p <= self.upper))


class StalePoseWatchdog:
    """``ok`` while the pose is fresh, ``hold`` while it is older than ``max_age``, and
    ``stop`` once it has been stale for ``max_stale`` seconds in a row."""

    def __init__(self, max_age: float = 0.1, max_stale: float = 1.0):
        if not (math.isfinite(max_age) and max_age > 0.0):
            raise ValueError(f"max pose age must be a positive time in s, got {max_age}")
        if not (math.isfinite(max_stale) and max_stale >= max_age):
            raise ValueError(f"max stale time must be at least the max pose age {max_age} s, got {max_stale}")
        self.max_age, self.max_stale = float(max_age), float(max_stale)
        self._stale_since = None

    def check(self, age, now: float) -> str:
        """Classify a pose of ``age`` seconds (None or NaN: no pose at all) at time ``now``."""
        if age is not None and math.isfinite(age) and age <= self.max_age:
            self._stale_since = None
            return "ok"
        if self._stale_since is None:
            self._stale_since = now
        return "stop" if now - self._stale_since >= self.max_stale else "hold"


class Decision(NamedTuple):
    """What to do this tick: ``action`` in ``send`` / ``hold`` / ``stop``; ``q`` the target
    to send (for ``hold``, the last one sent); ``reason`` empty for a plain ``send``."""

    action: str
    q: np.ndarray
    reason: str


@dataclass
class SafetyGuard:
    """Per-tick checks in order: stale pose, workspace, joint step.

    ``forward_kinematics`` maps joints (6,) to the tool position (3,) or pose (6,).
    Counters: ``capped`` (steps scaled down), ``held`` (ticks held), ``refused``
    (targets outside the box).
    """

    limiter: JointStepLimiter
    workspace: WorkspaceBox
    watchdog: StalePoseWatchdog
    forward_kinematics: object
    capped: int = 0
    held: int = 0
    refused: int = 0
    _last: np.ndarray = field(default=None, repr=False)

    def start(self, q_actual) -> None:
        """Begin from the measured joints; refuse if the tool is already outside the box."""
        self._last = np.asarray(q_actual, dtype=float).copy()
        p = np.asarray(self.forward_kinematics(self._last))[:3]
        if not self.workspace.contains(p):
            raise SafetyFault(f"tool at {np.round(p, 3).tolist()} m is outside the workspace box {self.workspace}")

    def decide(self, q_cmd, pose_age, now: float) -> Decision:
        if self._last is None:
            raise RuntimeError("SafetyGuard.start(q_actual) must be called before decide()")
        status = self.watchdog.check(pose_age, now)
        if status == "stop":
            return Decision("stop", self._last.copy(), f"apple pose stale for {self.watchdog.max_stale:g} s")
        if status == "hold":
            self.held += 1
            return Decision("hold", self._last.copy(), f"apple pose older than {self.watchdog.max_age:g} s")
        q_cmd = np.asarray(q_cmd, dtype=float)
        if q_cmd.shape != (6,) or not np.all(np.isfinite(q_cmd)):
            self.held += 1
            return Decision("hold", self._last.copy(), "joint target not finite")
        q, scale = self.limiter.limit(q_cmd, self._last)
        p = np.asarray(self.forward_kinematics(q))[:3]
        if not self.workspace.contains(p):
            self.refused += 1
            self.held += 1
            return Decision(
                "hold", self._last.copy(), f"target tool position {np.round(p, 3).tolist()} m outside the workspace box"
            )
        self._last = q
        if scale < 1.0:
            self.capped += 1
            return Decision("send", q.copy(), f"joint step scaled by {scale:.3f} to the speed limit")
        return Decision("send", q.copy(), "")
