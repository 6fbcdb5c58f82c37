"""``duallqr execute``'s progress: one line on the terminal, redrawn about twice a second
while the run goes, from a daemon thread that reads the counters the control loop keeps
anyway (:meth:`~drake_duallqr.hardware_rig.HardwareRig.progress`), so the loop's
tick does no more work with the line than without it.

The line goes to a duplicate of stderr's descriptor taken before the robot libraries'
output is captured (:func:`~drake_duallqr._native_output.terminal_stream`), so it still
reaches the terminal while fds 1 and 2 point elsewhere.
"""

from __future__ import annotations

import threading

__all__ = ["progress_text", "ProgressLine"]

#: Seconds between two redraws.
INTERVAL_S = 0.5


def progress_text(p: dict) -> str:
    """The line for a :meth:`~drake_duallqr.hardware_rig.HardwareRig.progress`
    snapshot: elapsed / planned seconds, ticks, missed periods and their fraction, and
    the state when it is known."""
    ticks, missed = p["ticks"], p["missed_periods"]
    text = (
        f"execute: {p['elapsed_s']:.1f} / {p['planned_s']:.1f} s, {ticks} ticks, "
        f"{missed} missed periods ({missed / max(ticks, 1):.1%})"
    )
    return text + (f", {p['state']}" if p.get("state") else "")


class ProgressLine:
    """``text(read())`` on ``stream``, redrawn with ``\\r`` every ``interval`` s from a
    daemon thread between :meth:`start` and :meth:`stop`; :meth:`stop` draws the last
    state and ends the line with a newline (or clears it), so what is printed next starts
    on its own line."""

    def __init__(self, stream, text=progress_text, interval: float = INTERVAL_S):
        self.stream, self.text, self.interval = stream, text, float(interval)
        self._read = None
        self._done = threading.Event()
        self._thread = None

    def start(self, read) -> None:
        self._read = read
        self._done.clear()
        self._thread = threading.Thread(target=self._redraw, name="duallqr execute progress", daemon=True)
        self._thread.start()

    def _redraw(self) -> None:
        while not self._done.wait(self.interval):
            self._draw()

    def _draw(self, end: str = "") -> None:
        try:
            text = self.text(self._read())
        except Exception:  # a display only: a bad read must not touch the run (the line is cleared)
            text = end = ""
        self._write("\r\033[K" + text + end)

    def _write(self, s: str) -> None:
        try:
            self.stream.write(s)
            self.stream.flush()
        except (OSError, ValueError):  # the terminal went away (or its stream closed): the run goes on
            pass

    def stop(self, keep: bool = True) -> None:
        """Stop the thread (it wakes at once), then draw the last state and end the line
        (``keep``), or clear it for an error's line to take its place; a no-op before
        :meth:`start`."""
        if self._thread is None:
            return
        self._done.set()
        self._thread.join(timeout=2.0)  # a terminal that does not take the write (Ctrl-S) is left behind
        self._thread = None
        if keep:
            self._draw("\n")
        else:
            self._write("\r\033[K")
