"""Demonstrations: loading a user's files, their layout and checks, and statistics.

A demonstration file is a table (CSV or Parquet) with one row per recorded sample and
the columns ``demo, t, x, y, z, roll, pitch, yaw``: the end-effector pose in the world
(metres, radians, sxyz), ``t`` in seconds, ``demo`` any label. Each demonstration is
time-normalised and resampled to a common length N. The start frame of a demonstration
is its first pose, the end frame its last pose (docs/protocol.md, "Learning").

The paper's 40 human demonstrations are not public;
:func:`drake_duallqr.learning.synthetic.generate_demonstrations` makes a seeded,
human-like stand-in (see docs/demonstrations.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr._atomic import atomic_path
from drake_duallqr.limits import MAX_ANGLE_RAD, MAX_DEMOS, MAX_TRAINING_POINTS
from drake_duallqr.poses import encode_in_frame, relative_pose, unwrap_pose_angles

__all__ = [
    "COLUMNS",
    "POSE_COLUMNS",
    "PAIRINGS",
    "Demonstrations",
    "load_demonstrations",
    "read_demonstration_table",
    "write_demonstration_table",
    "demonstration_statistics",
    "default_demonstrations_path",
    "check_variation",
    "check_training_size",
]

POSE_COLUMNS = ["x", "y", "z", "roll", "pitch", "yaw"]
COLUMNS = ["demo", "t"] + POSE_COLUMNS
MIN_SAMPLES = 10
MAX_FILE_BYTES = 1 << 30  # demonstration files above 1 GiB are refused before reading
MAX_POSITION_M = 100.0  # |x|, |y|, |z| above this are not metres (millimetres?)
DEFAULT_N = 96  # 16 s at the paper's 6 Hz control rate
#: How demonstrations become GMM sequences: each with its own frames (the paper), or
#: every start frame with every end frame (the authors' code: M x M sequences).
PAIRINGS = ("matched", "cross")


@dataclass(frozen=True)
class Demonstrations:
    """Demonstrations resampled to a common length.

    Attributes
    ----------
    x_W : (M, N, 6) end-effector pose vectors in the world, angles unwrapped in time.
    time : (N,) task time in percent, ``linspace(0, 100, N)``.
    durations : (M,) recorded duration of each demonstration in seconds.
    labels : (M,) the ``demo`` labels of the file, in order.
    """

    x_W: np.ndarray
    time: np.ndarray
    durations: np.ndarray
    labels: tuple

    @property
    def n_demos(self) -> int:
        return self.x_W.shape[0]

    @property
    def n_samples(self) -> int:
        return self.x_W.shape[1]

    def frames(self, extra_frames=None) -> np.ndarray:
        """(M, J, 6) task frames: the start frame (first pose), the end frame (last pose)
        and any ``extra_frames`` (M, J - 2, 6) given in the world per demonstration (e.g.
        a via-point or an obstacle frame)."""
        f = np.stack([self.x_W[:, 0], self.x_W[:, -1]], axis=1)
        if extra_frames is None:
            return f
        extra = np.asarray(extra_frames, dtype=float)
        if extra.ndim != 3 or extra.shape[0] != self.n_demos or extra.shape[2] != 6:
            raise ValueError(f"extra_frames must have shape ({self.n_demos}, J - 2, 6), got {extra.shape}")
        if not np.all(np.isfinite(extra)):
            raise ValueError("extra_frames has NaN/inf entries")
        return np.concatenate([f, extra], axis=1)

    def in_frames(self, extra_frames=None, transform: str = "proper") -> np.ndarray:
        """(M, J, N, 6) each demonstration in each task frame.

        ``transform`` is the frame-transform convention of
        :func:`~drake_duallqr.poses.encode_in_frame`: ``"proper"`` (the paper's) or
        ``"mirrored"`` (the authors' code)."""
        f = self.frames(extra_frames)
        local = encode_in_frame(self.x_W[:, None, :, :], f[:, :, None, :], transform)
        return unwrap_pose_angles(local, axis=2)

    def encoding(self, extra_frames=None, transform: str = "proper", pairing: str = "matched") -> np.ndarray:
        """(S * N, 1 + 6 J) GMM data ``[t, x_S, x_T, x_3, ...]`` stacked over S sequences.

        ``pairing="matched"``: one sequence per demonstration, in its own frames (S = M).
        ``pairing="cross"``: the authors' start x end cross product (S = M * M, two
        frames only): sequence ``e * M + s`` is demonstration s in its start frame beside
        demonstration e in its end frame; ``s == e`` are the matched sequences."""
        if pairing not in PAIRINGS:
            raise ValueError(f"pairing must be one of {', '.join(PAIRINGS)}, got {pairing!r}")
        local = self.in_frames(extra_frames, transform)
        M, J, N = local.shape[:3]
        if pairing == "cross":
            if J != 2:
                raise ValueError(
                    f"cross pairing pairs start and end frames only; it takes no extra frames (got {J - 2})"
                )
            t = np.broadcast_to(self.time[:, None], (M, M, N, 1))
            x_S = np.broadcast_to(local[None, :, 0], (M, M, N, 6))
            x_E = np.broadcast_to(local[:, None, 1], (M, M, N, 6))
            return np.concatenate([t, x_S, x_E], axis=-1).reshape(M * M * N, 13)
        t = np.broadcast_to(self.time, (M, N))[..., None]
        return np.concatenate([t] + [local[:, j] for j in range(J)], axis=-1).reshape(M * N, 1 + 6 * J)


def default_demonstrations_path() -> Path:
    """The shipped default set (seed 0, 40 demonstrations)."""
    return Path(__file__).resolve().parent.parent / "data" / "demonstrations.parquet"


def read_demonstration_table(path, max_bytes: int = MAX_FILE_BYTES) -> pd.DataFrame:
    """Read and validate a demonstration table; raise ValueError with one clear reason."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"demonstration file is a directory: {path}")
    if not path.is_file():
        raise FileNotFoundError(f"demonstration file not found: {path}")
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv", ".txt"):
        raise ValueError(f"unsupported demonstration file type '{suffix}' (expected .csv or .parquet)")
    size = path.stat().st_size
    if size > max_bytes:
        # Refused before reading: a table this size would take many times its size in memory.
        raise ValueError(
            f"demonstration file {path} is {size / 1e9:.2f} GB; at most {max_bytes / 1e9:.2f} GB is read (record at a lower rate or split the set)"
        )
    try:
        df = pd.read_parquet(path) if suffix == ".parquet" else pd.read_csv(path)
    except Exception as exc:  # pandas/pyarrow raise many types for corrupt files
        reason = (str(exc).splitlines() or [""])[0]
        raise ValueError(f"cannot read demonstration file {path}: {type(exc).__name__}: {reason}") from None
    if suffix != ".parquet":
        # pandas renames a repeated header ("x", "x.1") and turns surplus fields of the
        # first row into an index: both would silently pick one of two columns.
        _check_csv_layout(path, df)
    return validate_demonstration_table(df, str(path))


def _check_csv_layout(path: Path, df: pd.DataFrame) -> None:
    import csv

    with open(path, newline="", encoding="utf-8-sig", errors="replace") as f:
        header = [h.strip() for h in next(csv.reader(f), [])]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise ValueError(f"{path}: duplicated columns: {', '.join(dup)}")
    if not isinstance(df.index, pd.RangeIndex):
        raise ValueError(f"{path}: the first row has more fields than the header's {len(header)} columns")


def _label(v):
    """A demo label for messages: numpy scalars as plain Python values."""
    return repr(v.item() if isinstance(v, np.generic) else v)


def validate_demonstration_table(df: pd.DataFrame, source: str = "table") -> pd.DataFrame:
    """Check columns, values and per-demonstration sampling; return a clean copy."""
    cols = [str(c).strip() for c in df.columns]
    dup = sorted({c for c in cols if cols.count(c) > 1})
    if dup:
        raise ValueError(f"{source}: duplicated columns: {', '.join(dup)}")
    df = df.copy()
    df.columns = cols
    missing = [c for c in COLUMNS if c not in cols]
    if missing:
        raise ValueError(f"{source}: missing columns: {', '.join(missing)} (expected {', '.join(COLUMNS)})")
    if len(df) == 0:
        raise ValueError(f"{source}: no rows")
    compound = df["demo"].map(lambda v: isinstance(v, (list, tuple, dict, set, np.ndarray)))
    if compound.any():
        r = int(np.argmax(compound.to_numpy()))
        raise ValueError(
            f"{source}: column 'demo' holds {type(df['demo'].iloc[r]).__name__} values (first at row {r}); a label must be one value, e.g. 0 or 'demo_0'"
        )
    if df["demo"].isna().any():
        raise ValueError(f"{source}: column 'demo' has empty labels (first at row {int(np.argmax(df['demo'].isna()))})")
    for c in ["t"] + POSE_COLUMNS:
        values = pd.to_numeric(df[c], errors="coerce")
        bad = values.isna() & df[c].notna()
        if bad.any():
            r = int(np.argmax(bad.to_numpy()))
            raise ValueError(f"{source}: column '{c}' has a non-numeric value {df[c].iloc[r]!r} at row {r}")
        finite = np.isfinite(values.to_numpy(dtype=float))
        if not finite.all():
            r = int(np.argmax(~finite))
            raise ValueError(f"{source}: column '{c}' has NaN/inf at row {r} (demo {_label(df['demo'].iloc[r])})")
        df[c] = values.astype(float)
        if c in ("x", "y", "z") and np.any(np.abs(df[c].to_numpy()) > MAX_POSITION_M):
            r = int(np.argmax(np.abs(df[c].to_numpy()) > MAX_POSITION_M))
            raise ValueError(
                f"{source}: column '{c}' has {df[c].iloc[r]:g} at row {r}; positions are in metres and |{c}| must be at most {MAX_POSITION_M:g} (millimetres?)"
            )
        if c in ("roll", "pitch", "yaw") and np.any(np.abs(df[c].to_numpy()) > MAX_ANGLE_RAD):
            r = int(np.argmax(np.abs(df[c].to_numpy()) > MAX_ANGLE_RAD))
            raise ValueError(
                f"{source}: column '{c}' has {df[c].iloc[r]:g} at row {r}; angles are in radians and |{c}| must be at most 2 pi = {MAX_ANGLE_RAD:.4g} (degrees?)"
            )
    groups = df.groupby("demo", sort=False)
    if groups.ngroups < 2:
        raise ValueError(f"{source}: {groups.ngroups} demonstration(s); at least 2 are needed")
    if groups.ngroups > MAX_DEMOS:  # before any per-demonstration work: 1e5 of them took 5 GB and minutes
        raise ValueError(
            f"{source}: {groups.ngroups:,} demonstrations; at most {MAX_DEMOS:,} are read (limits.MAX_DEMOS)"
        )
    for label, g in groups:
        if len(g) < MIN_SAMPLES:
            raise ValueError(f"{source}: demo {_label(label)} has {len(g)} samples; at least {MIN_SAMPLES} are needed")
        dt = np.diff(g["t"].to_numpy())
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0))
            raise ValueError(
                f"{source}: demo {_label(label)} has non-increasing t at sample {i + 1} "
                f"({g['t'].iloc[i]:g} -> {g['t'].iloc[i + 1]:g})"
            )
    return df[COLUMNS]


def resample(t: np.ndarray, x: np.ndarray, n: int) -> np.ndarray:
    """Time-normalise one demonstration ``(T,) (T, 6)`` and resample it linearly to n."""
    x = unwrap_pose_angles(x)
    s = (t - t[0]) / (t[-1] - t[0])
    grid = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(grid, s, x[:, i]) for i in range(6)], axis=-1)


def demonstrations_from_table(df: pd.DataFrame, n_samples: int = DEFAULT_N) -> Demonstrations:
    """Resample a validated table into :class:`Demonstrations`."""
    if n_samples < MIN_SAMPLES:
        raise ValueError(f"n_samples must be >= {MIN_SAMPLES}, got {n_samples}")
    xs, durations, labels = [], [], []
    for label, g in df.groupby("demo", sort=False):
        t = g["t"].to_numpy()
        xs.append(resample(t, g[POSE_COLUMNS].to_numpy(), n_samples))
        durations.append(t[-1] - t[0])
        labels.append(label)
    return Demonstrations(
        x_W=np.stack(xs),
        time=np.linspace(0.0, 100.0, n_samples),
        durations=np.asarray(durations),
        labels=tuple(labels),
    )


def check_training_size(n_demos: int, n_samples: int, pairing: str = "matched") -> None:
    """Refuse, before any array is made, more EM points than limits.MAX_TRAINING_POINTS."""
    n = n_demos * n_samples * (n_demos if pairing == "cross" else 1)
    if n > MAX_TRAINING_POINTS:
        how = f"{n_demos} x {n_demos} pairs" if pairing == "cross" else f"{n_demos} demonstrations"
        raise ValueError(
            f"{how} x {n_samples} samples are {n:,} points to fit; at most {MAX_TRAINING_POINTS:,} (limits.MAX_TRAINING_POINTS)"
        )


def check_variation(demos: Demonstrations, tol: float = 1e-9) -> None:
    """Refuse a set EM cannot learn from: no demonstration moves (every covariance would
    be zero), or every demonstration is the same trajectory (one demonstration repeated:
    its covariances are singular, held up by the regulariser alone, and the model's
    variances say nothing). ValueError, one line."""
    moves = np.ptp(demos.x_W, axis=1).max(axis=1) > tol  # (M,)
    if not moves.any():
        raise ValueError(
            f"none of the {demos.n_demos} demonstrations moves (each holds one pose throughout): "
            "there is no motion to learn; record demonstrations of the task"
        )
    same = np.abs(demos.x_W - demos.x_W[:1]).max(axis=(1, 2)) <= tol
    if same.all():
        raise ValueError(
            f"the {demos.n_demos} demonstrations are one trajectory repeated (identical after resampling): "
            "a TP-GMM learns its variances from how demonstrations differ; at least 2 different ones are needed"
        )


def load_demonstrations(path=None, n_samples: int = DEFAULT_N) -> Demonstrations:
    """Load, validate and resample a demonstration file (default: the shipped set)."""
    return demonstrations_from_table(read_demonstration_table(path or default_demonstrations_path()), n_samples)


def write_demonstration_table(df: pd.DataFrame, path) -> Path:
    """Write a table atomically (temporary file + rename), CSV or Parquet by suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise ValueError(f"unsupported output type '{suffix}' (expected .csv or .parquet)")
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            df.to_csv(tmp, index=False, float_format="%.9g")
        else:
            df.to_parquet(tmp, index=False)
    return path


def demonstration_statistics(df: pd.DataFrame) -> dict:
    """Statistics of a demonstration table, computed as the paper's metric.

    The end-effector is expressed in each demonstration's end frame (its last pose,
    exact relative pose); the final approach is the last stretch with |y| < 0.05 m.
    Pools the final-approach samples of all demonstrations.
    """
    from drake_duallqr.metrics import LIMITS, accurate_mask, final_approach_mask, path_distance

    final, lengths, straight, path_m, path_rad, durations = [], [], [], [], [], []
    for _, g in df.groupby("demo", sort=False):
        x_W = unwrap_pose_angles(g[POSE_COLUMNS].to_numpy())
        x_TE = relative_pose(x_W[-1], x_W)
        final.append(x_TE[final_approach_mask(x_TE)])
        lengths.append(len(g))
        straight.append(float(np.linalg.norm(x_W[-1, :3] - x_W[0, :3])))
        tr, rot = path_distance(x_W)
        path_m.append(tr)
        path_rad.append(rot)
        durations.append(float(g["t"].iloc[-1] - g["t"].iloc[0]))
    fa = np.concatenate(final)
    axes = dict(zip(POSE_COLUMNS, range(6)))
    return {
        "n_demos": len(lengths),
        "n_samples": int(sum(lengths)),
        "n_final_approach": int(len(fa)),
        "fraction_within_limits": float(accurate_mask(fa).mean()) if len(fa) else 0.0,
        "limits": dict(LIMITS),
        "mad": {k: float(np.median(np.abs(fa[:, i]))) for k, i in axes.items()},
        "duration_s": _summary(durations),
        "straight_distance_m": _summary(straight),
        "path_length_m": _summary(path_m),
        "path_length_rad": _summary(path_rad),
    }


def _summary(v) -> dict:
    v = np.asarray(v, dtype=float)
    return {
        "mean": float(v.mean()),
        "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "min": float(v.min()),
        "max": float(v.max()),
    }
