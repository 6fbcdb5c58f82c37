"""What C++ libraries print, kept off the terminal and reported.

ur_rtde writes its warnings straight to the process's stdout and stderr from C++
("RTDEControlInterface: Could not receive data from robot...", "Robot is disconnected,
reconnecting..."), which would break the command line's contract: one JSON document on
stdout with ``--json``, one line on stderr on a failure. :func:`captured` points file
descriptors 1 and 2 at a temporary file for the duration of a block and gives back the
lines written there, for the command to report in its own words. What must still reach
the terminal meanwhile (``execute``'s progress line) goes to :func:`terminal_stream`,
taken before the block.
"""

import os
import sys
import tempfile
from contextlib import contextmanager

__all__ = ["captured", "terminal_stream"]

MAX_LINES = 50


@contextmanager
def terminal_stream(stream=None):
    """Yields ``stream`` (default ``sys.stderr``) if it is a terminal, else None; a stream
    with a file descriptor as a text stream on a duplicate of it (closed at the end),
    which :func:`captured` does not redirect: entered before that block, what is written
    there reaches the terminal during it."""
    stream = sys.stderr if stream is None else stream
    if not stream.isatty():
        yield None
        return
    try:
        fd = stream.fileno()
    except (OSError, ValueError):  # no descriptor (a test's stream): nothing to redirect
        yield stream
        return
    try:
        tty = os.fdopen(os.dup(fd), "w", encoding="utf-8", errors="replace")
    except OSError:  # no descriptor to spare: no terminal
        yield None
        return
    try:
        yield tty
    finally:
        tty.close()


@contextmanager
def captured():
    """Capture what is written to fds 1 and 2 inside the block; yields a list that holds
    the non-empty lines (at most :data:`MAX_LINES`, the last ones) once the block ends."""
    lines = []
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no descriptor to spare, or none open: nothing to capture
        yield lines
        return
    sink = tempfile.TemporaryFile()
    try:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        yield lines
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)
        sink.seek(0)
        text = sink.read().decode("utf-8", errors="replace")
        sink.close()
        lines.extend([line.strip() for line in text.splitlines() if line.strip()][-MAX_LINES:])
