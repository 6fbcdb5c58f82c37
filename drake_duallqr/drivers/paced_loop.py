"""The robot loop's clock discipline: ticks at fixed periods on a clock, the ticks that
overran (missed periods) counted and the schedule slipped by them, and the jitter of the
send instants. Pure Python and numpy; the clock is one of :mod:`drake_duallqr.drivers.clocks`."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PacedLoop"]


class PacedLoop:
    """Call ``step(k)`` for k = 0, 1, ... with tick k starting at ``t0 + k period``
    (+ the slip so far) on ``clock`` (``now()``, ``sleep_until(t)``).

    After :meth:`run`: ``ticks`` done, ``missed`` (ticks whose work ended after the next
    tick's start; ``missed_at`` the first 20 of them, as k * period), ``slip_s`` (total
    overrun), ``work_max_s`` (longest tick), ``began`` (each tick's start on the clock:
    the send instants' jitter is how far successive starts are from one period apart).
    ``t0``: the clock's time at the start of :meth:`run` (None before); ``ticks``,
    ``missed`` and ``t0`` may be read from another thread while the loop runs."""

    def __init__(self, clock, period: float):
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"loop period must be a positive time in s, got {period}")
        self.clock, self.period = clock, float(period)
        self.ticks = self.missed = 0
        self.slip_s = self.work_max_s = 0.0
        self.missed_at = []
        self.began = []
        self.t0 = None

    def run(self, n: int, step) -> None:
        """Run up to ``n`` ticks; stop early when ``step`` returns True."""
        clock, h = self.clock, self.period
        self.t0 = t0 = clock.now()
        for k in range(n):
            start = t0 + self.slip_s + k * h
            clock.sleep_until(start)
            began = clock.now()
            self.began.append(began)
            done = step(k)
            end = clock.now()
            self.ticks += 1
            self.work_max_s = max(self.work_max_s, end - began)
            if end > start + h:
                self.missed += 1
                if len(self.missed_at) < 20:
                    self.missed_at.append(round(k * h, 4))
                self.slip_s += end - (start + h)
            if done:
                return

    def stats(self) -> dict:
        """Counts, and the jitter of the send instants: p50, p99 and max of
        ``|interval between successive tick starts - period|``, ms."""
        jitter = np.abs(np.diff(np.asarray(self.began)) - self.period) * 1e3 if len(self.began) > 1 else np.zeros(1)
        return {
            "ticks": self.ticks,
            "missed_periods": self.missed,
            "missed_fraction": self.missed / max(self.ticks, 1),
            "missed_at_s": list(self.missed_at),
            "schedule_slip_s": self.slip_s,
            "tick_work_max_s": self.work_max_s,
            "send_jitter_p50_ms": float(np.percentile(jitter, 50)),
            "send_jitter_p99_ms": float(np.percentile(jitter, 99)),
            "send_jitter_max_ms": float(np.max(jitter)),
        }
