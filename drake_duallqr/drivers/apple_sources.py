"""Apple-pose sources with one interface: the latest pose of the target frame ``T`` in the
world (robot ``base_link``) and its age.

Every source takes a clock (``now() -> s``; :class:`~drake_duallqr.drivers.clocks.
SimulatedClock` or :class:`~drake_duallqr.drivers.clocks.WallClock`), is started once
(:meth:`start`: time zero for the replay and the pendulum, the connection for NatNet),
and answers :meth:`latest` with an :class:`ApplePose` ``(x_WT (6,), age s, stamp s)`` or
None before its first pose. ``age`` is how old the measurement is now; the safety
watchdog holds the arm when it grows.

* :class:`PendulumApple`: the grasp experiment's fake apple on a rod, a damped
  (nonlinear) pendulum swinging along ``X_T``, released from an extreme, sampled like a
  motion-capture stream (rate and latency);
* :class:`ReplayApple`: a recorded pose log (CSV or Parquet, columns ``t, x, y, z, roll,
  pitch, yaw``, world frame, seconds) played back against the clock;
* :class:`~drake_duallqr.drivers.natnet_apple.NatNetApple`: OptiTrack Motive over
  NatNet, in :mod:`~drake_duallqr.drivers.natnet_apple` with its calibration.

:func:`parse_apple_spec` reads ``--apple`` for all three.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from drake_duallqr.models import APPLE_MASS, APPLE_PIVOT_DAMPING, APPLE_RADIUS, APPLE_ROD_LENGTH, P_BASE_TARGET
from drake_duallqr.poses import matrix_to_pose, pose_to_matrix, unwrap_pose_angles

__all__ = [
    "ApplePose",
    "TimedSource",
    "PendulumApple",
    "ReplayApple",
    "POSE_LOG_COLUMNS",
    "as_pose6",
    "read_pose_log",
    "parse_apple_spec",
]

POSE_LOG_COLUMNS = ["t", "x", "y", "z", "roll", "pitch", "yaw"]
GRAVITY = 9.81


class ApplePose(NamedTuple):
    """A measured apple pose: ``x_WT`` (6,), its ``age`` now (s), its ``stamp`` (s, source clock)."""

    x_WT: np.ndarray
    age: float
    stamp: float


def as_pose6(x, name) -> np.ndarray:
    """``x`` as a pose (6,) of finite floats; ValueError naming ``name`` otherwise."""
    x = np.asarray(x, dtype=float)
    if x.shape != (6,) or not np.all(np.isfinite(x)):
        raise ValueError(
            f"{name} must be a pose [x, y, z, roll, pitch, yaw] of 6 finite values, got {x.tolist() if x.ndim else x!r}"
        )
    return x


class TimedSource:
    """What every source shares: its clock (default a WallClock) and time zero at :meth:`start`."""

    def __init__(self, clock):
        if clock is None:
            from drake_duallqr.drivers.clocks import WallClock

            clock = WallClock()
        self.clock = clock
        self._t0 = None

    def start(self) -> None:
        self._t0 = self.clock.now()

    def prepare(self, duration: float) -> None:
        """Precompute what :meth:`latest` needs over the next ``duration`` s, so that no
        real-time tick pays for it (nothing to do here; the pendulum integrates)."""

    @property
    def started_at(self):
        """The clock's time at :meth:`start` (None before)."""
        return self._t0

    def _now(self) -> float:
        if self._t0 is None:
            raise RuntimeError(f"{type(self).__name__}.start() must be called before latest()")
        return self.clock.now() - self._t0

    def close(self) -> None:
        """Nothing to release (NatNet overrides)."""


class PendulumApple(TimedSource):
    """The fake apple on a damped pendulum (the paper's grasp experiment).

    Parameters
    ----------
    x_WT_rest : (6,) the target frame at zero pendulum angle (Z up, Y towards the robot).
    amplitude : release angle, rad (default 0.3: 0.1 m and 0.3 rad, the "medium" levels).
    rate, latency : the measurement stream's frame rate (Hz) and delay (s).
    clock : see the module docstring.

    The pendulum (rod length, apple mass and radius, pivot damping from models.py) turns
    about ``+Y_T`` at the pivot above the apple; the nonlinear equation
    ``I th'' = -m g L sin th - c th'`` (``I = m L^2 + 2/5 m r^2``) is integrated once.
    """

    def __init__(self, x_WT_rest, amplitude: float = 0.3, rate: float = 120.0, latency: float = 0.0, clock=None):
        super().__init__(clock)
        self.x_WT_rest = as_pose6(x_WT_rest, "x_WT_rest")
        if not (math.isfinite(amplitude) and abs(amplitude) < math.pi / 2):
            raise ValueError(f"pendulum amplitude must be below pi/2 rad, got {amplitude}")
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"pose stream rate must be positive (Hz), got {rate}")
        if not (math.isfinite(latency) and latency >= 0.0):
            raise ValueError(f"pose latency must be non-negative (s), got {latency}")
        self.rate, self.latency = float(rate), float(latency)
        L = APPLE_ROD_LENGTH
        inertia = APPLE_MASS * L**2 + 0.4 * APPLE_MASS * APPLE_RADIUS**2
        self.omega = math.sqrt(APPLE_MASS * GRAVITY * L / inertia)  # small-angle rad/s
        self.decay = APPLE_PIVOT_DAMPING / (2.0 * inertia)  # amplitude decay rate, 1/s
        self._segments = []  # dense solutions over consecutive SEGMENT_S-long intervals
        self._y0 = (float(amplitude), 0.0)
        self._X_W_pivot = pose_to_matrix(self.x_WT_rest)
        self._X_W_pivot[:3, 3] -= self._X_W_pivot[:3, :3] @ P_BASE_TARGET

    SEGMENT_S = 10.0

    def prepare(self, duration: float) -> None:
        """Integrate the swing over ``duration`` s now (a 10 s segment costs ~20 ms: more
        than a 120 Hz tick)."""
        self.angle(duration)

    def angle(self, t: float) -> float:
        """Pendulum angle (rad) at ``t`` s after release (integrated on demand, 10 s at a time)."""
        from scipy.integrate import solve_ivp

        t = max(float(t), 0.0)
        i = int(t // self.SEGMENT_S)
        w2, c = self.omega**2, 2.0 * self.decay
        while len(self._segments) <= i:
            t0 = len(self._segments) * self.SEGMENT_S
            y0 = self._y0 if not self._segments else self._segments[-1](t0)
            sol = solve_ivp(
                lambda _, y: (y[1], -w2 * math.sin(y[0]) - c * y[1]),
                (t0, t0 + self.SEGMENT_S),
                y0,
                method="DOP853",
                rtol=1e-10,
                atol=1e-12,
                dense_output=True,
            )
            self._segments.append(sol.sol)
        return float(self._segments[i](t)[0])

    def pose_at(self, t: float) -> np.ndarray:
        """True ``x_WT`` (6,) at ``t`` s after release."""
        th = self.angle(t)
        c, s = math.cos(th), math.sin(th)
        X = np.eye(4)
        X[:3, :3] = [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
        X_pivot_T = X.copy()
        X_pivot_T[:3, 3] = X[:3, :3] @ P_BASE_TARGET
        return matrix_to_pose(self._X_W_pivot @ X_pivot_T)

    def latest(self):
        now = self._now()
        # The newest frame that has arrived: taken at k / rate, delivered latency later.
        k = math.floor((now - self.latency) * self.rate + 1e-9)
        if k < 0:
            return None
        stamp = k / self.rate
        return ApplePose(self.pose_at(stamp), now - stamp, stamp)


def read_pose_log(path) -> pd.DataFrame:
    """Read and validate a pose log (CSV or Parquet, :data:`POSE_LOG_COLUMNS`); one-line errors.

    Checked like a demonstration file (:mod:`drake_duallqr.learning.demos`), before the
    arm gets a command: its size, every value a finite number, ``t`` increasing and in
    seconds, positions in metres within a plausible workspace, angles in radians."""
    from drake_duallqr.learning.demos import MAX_FILE_BYTES
    from drake_duallqr.limits import MAX_ANGLE_RAD, MAX_POSE_LOG_REACH_M, MAX_POSE_LOG_ROWS

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"pose log not found: {path}")
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise ValueError(f"pose log {path}: unsupported type '{suffix}' (expected .csv or .parquet)")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ValueError(
            f"pose log {path} is {path.stat().st_size / 1e9:.2f} GB; at most {MAX_FILE_BYTES / 1e9:.2f} GB is read"
        )
    try:
        df = pd.read_parquet(path) if suffix == ".parquet" else pd.read_csv(path)
    except Exception as exc:  # pandas/pyarrow raise many types for corrupt files
        raise ValueError(
            f"cannot read pose log {path}: {type(exc).__name__}: {(str(exc).splitlines() or [''])[0]}"
        ) from None
    df.columns = [str(c).strip() for c in df.columns]
    missing = [c for c in POSE_LOG_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(
            f"pose log {path}: missing columns {', '.join(missing)} (expected {', '.join(POSE_LOG_COLUMNS)})"
        )
    if len(df) < 2:
        raise ValueError(f"pose log {path}: {len(df)} rows; at least 2 are needed")
    if len(df) > MAX_POSE_LOG_ROWS:
        raise ValueError(f"pose log {path}: {len(df):,} rows; at most {MAX_POSE_LOG_ROWS:,} (limits.MAX_POSE_LOG_ROWS)")
    values = df[POSE_LOG_COLUMNS].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(
            f"pose log {path}: column '{POSE_LOG_COLUMNS[c]}' has a missing or non-numeric value at row {r}"
        )
    dt = np.diff(values[:, 0])
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ValueError(
            f"pose log {path}: t is not increasing at row {i + 1} ({values[i, 0]:g} -> {values[i + 1, 0]:g})"
        )
    if np.median(dt) > 1.0:  # a tracker streams at tens of Hz or more
        raise ValueError(f"pose log {path}: t is in seconds and its median step is {np.median(dt):g} s (milliseconds?)")
    reach = np.linalg.norm(values[:, 1:4], axis=1)
    if np.any(reach > MAX_POSE_LOG_REACH_M):
        r = int(np.argmax(reach > MAX_POSE_LOG_REACH_M))
        raise ValueError(
            f"pose log {path}: the apple at row {r} is {reach[r]:g} m from the robot's base; positions are in metres "
            f"and at most {MAX_POSE_LOG_REACH_M:g} m away (millimetres?)"
        )
    angles = np.abs(values[:, 4:7])
    if np.any(angles > MAX_ANGLE_RAD):
        r, c = np.argwhere(angles > MAX_ANGLE_RAD)[0]
        name = POSE_LOG_COLUMNS[4 + c]
        raise ValueError(
            f"pose log {path}: column '{name}' has {values[r, 4 + c]:g} at row {r}; angles are in radians and "
            f"|{name}| must be at most 2 pi = {MAX_ANGLE_RAD:.4g} (degrees?)"
        )
    return pd.DataFrame(values, columns=POSE_LOG_COLUMNS)


class ReplayApple(TimedSource):
    """A recorded pose log replayed against the clock (time zero at :meth:`start` is the
    log's first ``t``). After the last row the last pose stays, ageing."""

    def __init__(self, path, clock=None):
        super().__init__(clock)
        df = read_pose_log(path)
        self.t = df["t"].to_numpy() - df["t"].iloc[0]
        self.x_WT = unwrap_pose_angles(df[POSE_LOG_COLUMNS[1:]].to_numpy())

    def pose_at(self, t: float) -> np.ndarray:
        """``x_WT`` (6,) linearly interpolated at ``t`` s into the log (held outside it)."""
        return np.array([np.interp(t, self.t, self.x_WT[:, i]) for i in range(6)])

    def latest(self):
        now = self._now()
        i = int(np.searchsorted(self.t, now, side="right")) - 1
        if i < 0:
            return None
        return ApplePose(self.x_WT[i].copy(), now - self.t[i], float(self.t[i]))


def parse_apple_spec(spec: str) -> tuple:
    """``--apple`` values: ``sim`` -> ("sim",); ``replay:FILE`` -> ("replay", FILE);
    ``natnet:SERVER[,BODY]`` -> ("natnet", SERVER, BODY or None)."""
    if not isinstance(spec, str):
        raise ValueError(f"apple source must be a string, got {spec!r}")
    if spec == "sim":
        return ("sim",)
    kind, sep, rest = spec.partition(":")
    if kind == "replay" and sep and rest:
        return ("replay", rest)
    if kind == "natnet" and sep and rest:
        server, _, body = rest.partition(",")
        if server:
            return ("natnet", server, body or None)
    raise ValueError(f"apple source {spec!r}: expected sim, replay:FILE or natnet:SERVER[,BODY]")
