"""What a sweep varies per run without rebuilding the Diagram: :class:`Run` (goal, the
target's oscillation, the pendulum's release), and the goal and amplitude it names
resolved to numbers (:func:`goal_pose`, :func:`resolve_amplitude`). Pure data; the
levels and goals are :mod:`drake_duallqr.protocol`'s. Re-exported by
:mod:`drake_duallqr.scenario`.
"""

# (No ``from __future__ import annotations``: pydrake's YAML loader reads the field types.)
import math
from dataclasses import dataclass
from typing import Union

import numpy as np

from drake_duallqr.protocol import AMPLITUDES, AXES, FREQUENCY, GOALS, POSITION_AXES

__all__ = ["Goal", "Amplitude", "Run", "goal_pose", "resolve_amplitude"]

# typing.Union, not X | Y: pydrake's yaml_load_typed reads these as variants.
Goal = Union[list[float], str]  # noqa: UP007
Amplitude = Union[str, float]  # noqa: UP007


@dataclass
class Run:
    """What a sweep varies without rebuilding: the goal and the target's motion.

    ``goal``: a :data:`~drake_duallqr.protocol.GOALS` name or 6 numbers, the target in
    the start frame. ``amplitude`` / ``amplitude2``: a level (none, low, medium, high) or
    a number (m on position axes, rad on orientation axes). ``release_angle`` (rad) and
    ``release_phase`` (0: at rest at the extreme) set the Pendulum's release."""

    goal: Goal = "central"
    axis: str = "x"
    amplitude: Amplitude = "high"
    frequency: float = FREQUENCY
    phase: float = 0.0
    decay_tau: float = math.inf
    axis2: str = "none"
    amplitude2: Amplitude = 0.0
    release_angle: float = 0.30
    release_phase: float = 0.0


def goal_pose(goal) -> np.ndarray:
    """A goal name or 6-vector -> the target pose in the start frame (6,)."""
    if isinstance(goal, str):
        if goal not in GOALS:
            raise ValueError(f"unknown goal '{goal}' (expected one of {', '.join(GOALS)} or x,y,z,roll,pitch,yaw)")
        return GOALS[goal].copy()
    g = np.asarray(goal, dtype=float)
    if g.shape != (6,) or not np.all(np.isfinite(g)):
        raise ValueError(f"a goal must be 6 finite numbers x,y,z,roll,pitch,yaw, got {goal!r}")
    return g


def resolve_amplitude(axis: str, amplitude) -> float:
    """Amplitude level name or number -> metres (position axes) or radians."""
    if axis not in AXES:
        raise ValueError(f"unknown axis '{axis}' (expected one of {', '.join(AXES)})")
    if isinstance(amplitude, str):
        if amplitude not in AMPLITUDES:
            try:
                amplitude = float(amplitude)
            except ValueError:
                raise ValueError(
                    f"unknown amplitude '{amplitude}' (expected none, low, medium, high or a number)"
                ) from None
        else:
            pos, rot = AMPLITUDES[amplitude]
            return 0.0 if axis == "none" else (pos if axis in POSITION_AXES else rot)
    a = float(amplitude)
    if not (math.isfinite(a) and 0.0 <= a <= 1.0):
        raise ValueError(f"amplitude must be in [0, 1] (m or rad), got {a}")
    return 0.0 if axis == "none" else a
