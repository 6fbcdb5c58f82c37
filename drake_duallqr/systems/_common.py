"""Small helpers shared by the systems: control-step indexing."""

from __future__ import annotations

import math

# Control instants are k / rate; floating-point times land a hair below an exact
# multiple, so round within a tolerance far below any control period.
_STEP_EPS = 1e-6


def step_index(t: float, rate_hz: float, n_steps: int) -> int:
    """Control step ``k = floor(t * rate)`` clamped to ``0..n_steps-1``."""
    return min(max(int(math.floor(t * rate_hz + _STEP_EPS)), 0), n_steps - 1)
