"""The synthetic stand-in demonstrations (the paper's 40 human ones are not public).

:func:`generate_demonstrations` makes a seeded, human-like demonstration table in the
layout of :mod:`drake_duallqr.learning.demos`: minimum-jerk submovements (Flash & Hogan)
from a start pose near the paper's start configuration to a goal near the central test
goal (docs/demonstrations.md).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from drake_duallqr.learning.demos import COLUMNS, POSE_COLUMNS
from drake_duallqr.limits import MAX_DEMO_RATE_HZ, MAX_DEMOS, MAX_GENERATED_SAMPLES
from drake_duallqr.poses import compose_pose, relative_pose, rpy_to_matrix, to_frame
from drake_duallqr.protocol import CENTRAL_GOAL

__all__ = ["NOMINAL_START_POSE", "APPROACH_SPREAD", "GOAL_SPREAD", "START_SPREAD", "generate_demonstrations"]

# Tool pose at the paper's start joint configuration (drake_duallqr.protocol.START_Q) in
# the world; tests/test_models.py checks it against the UR5e model.
NOMINAL_START_POSE = np.array([0.3164029, -0.27635444, 0.63992271, 0.00271091, -0.00289276, -0.00102021])


def _min_jerk(tau):
    """Minimum-jerk position profile 10 s^3 - 15 s^4 + 6 s^5 on clipped s in [0, 1]."""
    s = np.clip(tau, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def _submovements(t, starts, ends, deltas):
    """Superposition of minimum-jerk submovements (Flash & Hogan): sum_i d_i s_i(t)."""
    out = np.zeros((t.size, deltas.shape[1]))
    for t0, t1, d in zip(starts, ends, deltas):
        out += _min_jerk((t - t0) / (t1 - t0))[:, None] * d
    return out


# Generator spread. ``APPROACH_SPREAD`` scales the variation that reaches the final
# approach (approach direction, late orientation alignment). The constants inside
# ``_one_demo`` were calibrated once so that the *mean over seeds 0-9* of the paper's one
# published demonstration statistic (fraction of final-approach poses within limits) is
# 0.88; seed 0 then lands where it lands (docs/demonstrations.md). Never tuned per test.
APPROACH_SPREAD = 1.0
GOAL_SPREAD = np.array([0.1, 0.2, 0.05, 0.2, 0.02, 0.2])  # uniform half-ranges, as the test goals
START_SPREAD = np.array([0.02, 0.02, 0.02, 0.03, 0.03, 0.03])


def _one_demo(
    rng: np.random.Generator, rate_hz: float, spread: float, start_spread=START_SPREAD, goal_spread=GOAL_SPREAD
):
    """Times (T,) and world poses (T, 6) of one synthetic demonstration."""
    x_WS = NOMINAL_START_POSE + rng.uniform(-1, 1, 6) * start_spread
    goal = CENTRAL_GOAL + rng.uniform(-1, 1, 6) * goal_spread
    x_WT = compose_pose(x_WS, goal)

    duration = rng.uniform(14.5, 17.5)
    t = np.arange(0.0, duration + 0.5 / rate_hz, 1.0 / rate_hz)
    t = t[t <= duration]

    # Positions in the target frame T: start -> via-point -> pre-grasp -> goal (origin).
    p_TS = relative_pose(x_WT, x_WS)[:3]
    # The final approach comes in along +Y_T from a pre-grasp point whose direction
    # varies: a little sideways (x), more from above or below (z) as people do.
    approach = np.array([rng.normal(0.0, 0.48 * spread), 1.0, rng.normal(0.1, 0.82 * spread)])
    p_pre = rng.uniform(0.11, 0.17) * approach / np.linalg.norm(approach)
    p_via = 0.5 * (p_TS + p_pre) + rng.normal(0.0, 0.04, 3) + np.array([0.0, 0.05, 0.03])
    knots = np.stack([p_TS, p_via, p_pre, np.zeros(3)])
    f_via, f_pre = rng.uniform(0.3, 0.42), rng.uniform(0.62, 0.74)
    starts = duration * np.array([0.0, f_via - 0.22, f_pre - 0.08])
    ends = duration * np.array([f_via + 0.1, f_pre + 0.06, 1.0])
    starts = np.maximum(starts, 0.0)
    p_T = p_TS + _submovements(t, starts, ends, np.diff(knots, axis=0))

    # Orientation relative to the target (the paper's angle offsets), aligned in two
    # submovements: the bulk early, a small residual correction late in the approach.
    a_S = to_frame(x_WS, x_WT)[3:]
    residual = rng.normal(0.0, 0.055 * spread, 3) * np.array([1.0, 0.6, 1.0])
    bulk_end = rng.uniform(0.55, 0.75)
    late_start, late_end = rng.uniform(0.7, 0.85), rng.uniform(0.93, 1.0)
    a_T = a_S + _submovements(
        t,
        duration * np.array([rng.uniform(0.05, 0.2), late_start]),
        duration * np.array([bulk_end, late_end]),
        np.stack([residual - a_S, -residual]),
    )

    # Back to the world: positions exactly, angles with the same offsets.
    R_WT = rpy_to_matrix(x_WT[3:])
    x_W = np.empty((t.size, 6))
    x_W[:, :3] = p_T @ R_WT.T + x_WT[:3]
    x_W[:, 3:] = a_T + x_WT[3:]
    # Small motion-capture noise, the last sample included (it defines the end frame).
    x_W[:, :3] += rng.normal(0.0, 0.0002, (t.size, 3))
    x_W[:, 3:] += rng.normal(0.0, 0.001, (t.size, 3))
    return t, x_W


def generate_demonstrations(
    n_demos: int = 40,
    seed: int = 0,
    rate_hz: float = 20.0,
    spread: float = APPROACH_SPREAD,
    start_spread=START_SPREAD,
    goal_spread=GOAL_SPREAD,
) -> pd.DataFrame:
    """A seeded synthetic demonstration table (columns :data:`COLUMNS`).

    Human-like approaches to a 10 cm cube: minimum-jerk submovements through a random
    via-point and a pre-grasp point, a final approach along the cube's +Y axis with a
    varying direction, orientation aligned early with a late residual correction, speed
    and timing varying per demonstration, and small sensor noise. ``start_spread`` and
    ``goal_spread`` (6,): uniform half-ranges of the start pose (world) and of the goal
    (start frame); the random draws do not depend on them, so a seed gives the same
    demonstrations with only these spreads changed.
    """
    if not 2 <= n_demos <= MAX_DEMOS:
        raise ValueError(
            f"n_demos must be >= 2, got {n_demos}"
            if n_demos < 2
            else f"n_demos must be at most {MAX_DEMOS} (limits.MAX_DEMOS), got {n_demos}"
        )
    if not 0 < rate_hz <= MAX_DEMO_RATE_HZ:
        raise ValueError(f"rate_hz must be in (0, {MAX_DEMO_RATE_HZ:g}] Hz (limits.MAX_DEMO_RATE_HZ), got {rate_hz}")
    if n_demos * 17.5 * rate_hz > MAX_GENERATED_SAMPLES:  # 17.5 s: the longest demonstration
        raise ValueError(
            f"{n_demos} demonstrations at {rate_hz:g} Hz are up to {n_demos * 17.5 * rate_hz:.3g} samples; "
            f"at most {MAX_GENERATED_SAMPLES:.3g} are generated (limits.MAX_GENERATED_SAMPLES)"
        )
    spreads = [np.asarray(v, dtype=float) for v in (start_spread, goal_spread)]
    for name, v in zip(("start_spread", "goal_spread"), spreads):
        if v.shape != (6,) or not np.all(np.isfinite(v) & (v >= 0)):
            raise ValueError(f"{name} must be 6 finite half-ranges >= 0 (x, y, z, roll, pitch, yaw), got {v.tolist()}")
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(n_demos):
        t, x = _one_demo(rng, rate_hz, spread, *spreads)
        frames.append(pd.DataFrame({"demo": i, "t": t, **{c: x[:, j] for j, c in enumerate(POSE_COLUMNS)}}))
    return pd.concat(frames, ignore_index=True)[COLUMNS]
