"""The NatNet emulator's faults (:class:`~drake_duallqr.drivers.natnet_server.
NatNetServerEmulator`): their names, when each is in effect, and what they do to the
stream of frames.

``stall[:S]`` no frames for S s (default 1); ``lose_body[:S]`` tracking-valid flag
cleared, zero pose; ``missing_body[:S]`` body absent from frames; ``late:D`` frames sent
D s late; ``out_of_order[:S]`` frames sent in reversed threes plus a 0.1 s old one after
each; ``drop_command[:S]`` connect, model-definition and command requests unanswered;
``drop_modeldef[:S]`` model definitions only. ``S`` defaults to forever (``duration=``
overrides). Times are server seconds (since the server started).
"""

from __future__ import annotations

import heapq
import math
import threading

__all__ = ["FAULTS", "FaultSchedule", "FaultyStream", "parse_fault"]

FAULTS = ("stall", "lose_body", "missing_body", "late", "out_of_order", "drop_command", "drop_modeldef")


def parse_fault(fault: str):
    """``"name[:value]"`` -> (name, value or None); ValueError for unknown names/values."""
    name, _, value = str(fault).partition(":")
    if name not in FAULTS:
        raise ValueError(f"unknown NatNet fault {fault!r}: expected one of {', '.join(FAULTS)} (with :SECONDS)")
    try:
        v = float(value) if value else None
    except ValueError:
        v = None
    if (value and (v is None or not math.isfinite(v) or v < 0.0)) or (name == "late" and v is None):
        raise ValueError(
            f"NatNet fault {fault!r}: {'late needs :SECONDS' if name == 'late' else 'value must be seconds >= 0'}"
        )
    return name, v


class FaultSchedule:
    """The injected faults, each in effect over an interval of server seconds (thread-safe)."""

    def __init__(self):
        self._faults = []  # [start, end, name, value] in server seconds
        self._lock = threading.Lock()

    def add(self, fault: str, at, duration, now: float) -> None:
        """Schedule ``fault`` (``"name[:value]"``) from ``at`` (None: ``now``) for ``duration``
        s (None: the fault's default, see the module docstring)."""
        name, value = parse_fault(fault)
        start = now if at is None else float(at)
        if duration is None and name != "late":
            duration = 1.0 if (name == "stall" and value is None) else value
        end = math.inf if duration is None else start + float(duration)
        with self._lock:
            self._faults.append([start, end, name, value])

    def clear(self) -> None:
        """End every fault."""
        with self._lock:
            self._faults.clear()

    def active(self, name: str, now: float):
        """The value (or True) of the fault ``name`` active at ``now`` (None if none)."""
        with self._lock:
            for start, end, n, value in self._faults:
                if n == name and start <= now < end:
                    return True if value is None or n != "late" else value
        return None


class FaultyStream:
    """The frames on their way out, in the order and at the times the schedule's ``stall``,
    ``late`` and ``out_of_order`` faults give them (one server loop's, not thread-safe)."""

    HISTORY = 48  # frames kept for out_of_order's old one
    OLD = 24  # out_of_order's old frame: this many frames back (0.1 s at 240 Hz)

    def __init__(self, schedule: FaultSchedule):
        self.schedule = schedule
        self._queue = []  # (send time, order, packet), a heap
        self._held = []  # frames held back by out_of_order
        self._history = {}  # frame number -> packet

    def stalled(self, now: float) -> bool:
        """Whether a stall is in effect (then the frames held back are dropped)."""
        if self.schedule.active("stall", now):
            self._held.clear()
            return True
        return False

    def push(self, k: int, pkt: bytes, now: float) -> None:
        """Queue frame ``k`` made at ``now``."""
        self._history[k] = pkt
        self._history.pop(k - self.HISTORY, None)
        late = self.schedule.active("late", now) or 0.0
        if self.schedule.active("out_of_order", now):
            self._held.append(pkt)
            if len(self._held) < 3:
                return
            old = k - self.OLD
            batch = self._held[::-1] + ([self._history[old]] if old in self._history else [])
            self._held.clear()
        else:
            batch, self._held[:] = self._held[::-1] + [pkt], []
        for i, p in enumerate(batch):
            heapq.heappush(self._queue, (now + late, k * 8 + i, p))

    def next_due(self):
        """When the next queued frame is due (None: none queued)."""
        return self._queue[0][0] if self._queue else None

    def due(self, now: float):
        """The queued frames due by ``now``, earliest first (each taken off the queue)."""
        while self._queue and self._queue[0][0] <= now:
            yield heapq.heappop(self._queue)[2]
