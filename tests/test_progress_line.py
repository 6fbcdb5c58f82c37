"""``duallqr execute``'s progress line: its text from given counters, the redraws on a
terminal from a daemon thread, the line ended with a newline, and the terminal's own
stderr still reached while the robot libraries' output is captured."""

import io
import os
import subprocess
import sys
import threading

from drake_duallqr._native_output import terminal_stream
from drake_duallqr.cli.progress_line import ProgressLine, progress_text


class FakeTty(io.StringIO):
    def isatty(self):
        return True


def test_the_text_has_elapsed_planned_ticks_missed_and_the_state():
    p = {"elapsed_s": 7.46, "planned_s": 16.0, "ticks": 880, "missed_periods": 11, "state": "approaching"}
    assert progress_text(p) == "execute: 7.5 / 16.0 s, 880 ticks, 11 missed periods (1.2%), approaching"
    start = {"elapsed_s": 0.0, "planned_s": 16.0, "ticks": 0, "missed_periods": 0, "state": None}
    assert progress_text(start) == "execute: 0.0 / 16.0 s, 0 ticks, 0 missed periods (0.0%)"  # no state known


def test_the_line_is_redrawn_from_a_daemon_thread_and_ends_with_a_newline():
    reads, given = [], []
    three = threading.Event()

    def read():
        reads.append(threading.current_thread())
        if len(reads) >= 3:
            three.set()
        n = len(reads)
        given.append(
            {"elapsed_s": n / 2, "planned_s": 16.0, "ticks": 60 * n, "missed_periods": n - 1, "state": "grasped"}
        )
        return given[-1]

    tty = FakeTty()
    line = ProgressLine(tty, interval=0.01)
    line.start(read)
    thread = line._thread
    assert thread.daemon
    assert three.wait(10.0)
    line.stop()
    assert not thread.is_alive() and line._thread is None
    assert reads[0] is thread and reads[-1] is threading.current_thread()  # the last draw: stop's own
    out = tty.getvalue()
    draws = out.split("\r\033[K")
    assert draws[0] == "" and len(draws) == len(reads) + 1 >= 4
    assert draws[1:] == [progress_text(p) for p in given[:-1]] + [progress_text(given[-1]) + "\n"]


def test_stop_before_start_writes_nothing_and_a_failing_stream_does_not_raise():
    tty = FakeTty()
    ProgressLine(tty).stop()
    assert tty.getvalue() == ""

    class Closed(FakeTty):
        def write(self, s):
            raise OSError("the terminal went away")

    line = ProgressLine(Closed(), interval=0.01)
    line.start(lambda: {"elapsed_s": 0.0, "planned_s": 1.0, "ticks": 0, "missed_periods": 0, "state": None})
    line.stop()  # no exception: a display only


def test_only_a_terminal_gets_a_stream():
    with terminal_stream(io.StringIO()) as s:
        assert s is None
    fake = FakeTty()
    with terminal_stream(fake) as s:  # no descriptor: written to as it is
        assert s is fake


PROBE = """
import os, sys
from drake_duallqr._native_output import captured, terminal_stream
with terminal_stream() as tty, captured() as said:
    os.write(2, b"ur_rtde: reconnecting\\n")
    tty.write("\\rprogress line\\n")
    tty.flush()
print(said, file=sys.stderr)
"""


def test_the_terminal_stream_reaches_the_terminal_while_fds_1_and_2_are_captured(tmp_path):
    import pty

    master, slave = pty.openpty()
    try:
        r = subprocess.run(
            [sys.executable, "-c", PROBE], stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, timeout=120
        )
        os.close(slave)
        slave = None
        got = b""
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the pty's other end is closed and drained
                break
            if not chunk:
                break
            got += chunk
    finally:
        os.close(master)
        if slave is not None:
            os.close(slave)
    assert r.returncode == 0, got
    text = got.decode().replace("\r\n", "\n")
    assert "\rprogress line\n" in text  # on the terminal during the capture
    assert "['ur_rtde: reconnecting']" in text and text.count("ur_rtde: reconnecting") == 1  # captured, not shown


def test_an_error_clears_the_line_for_its_own_and_a_bad_read_draws_nothing():
    tty = FakeTty()
    line = ProgressLine(tty, interval=0.01)
    line.start(lambda: {"elapsed_s": 1.0, "planned_s": 16.0, "ticks": 120, "missed_periods": 0, "state": "starting"})
    line.stop(keep=False)
    assert tty.getvalue().endswith("\r\033[K")  # the last write: the line cleared, no newline
    assert "\n" not in tty.getvalue()

    def broken():
        raise KeyError("ticks")

    tty = FakeTty()
    line = ProgressLine(tty, interval=0.01)
    line.start(broken)
    line.stop()
    assert set(tty.getvalue().split("\r\033[K")) == {""}  # cleared, never a half line or a traceback
