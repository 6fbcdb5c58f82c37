"""The clocks the drivers and the apple sources take: ``now() -> s`` and
``sleep_until(t)``. A :class:`SimulatedClock` jumps (tests are deterministic and never
sleep); a :class:`WallClock` is real time."""

from __future__ import annotations

import time as _time

__all__ = ["SimulatedClock", "WallClock"]


class SimulatedClock:
    """Simulated seconds: ``sleep_until`` jumps there at once."""

    def __init__(self, start: float = 0.0):
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def sleep_until(self, t: float) -> None:
        self._t = max(self._t, float(t))


class WallClock:
    """``time.monotonic`` seconds; ``sleep_until`` sleeps."""

    def now(self) -> float:
        return _time.monotonic()

    def sleep_until(self, t: float) -> None:
        remaining = t - _time.monotonic()
        if remaining > 0.0:
            _time.sleep(remaining)
