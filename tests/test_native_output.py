"""What C++ libraries write to fds 1 and 2 (ur_rtde's warnings) is captured, given back
as lines, and the descriptors restored: --json stays one document, a failure one line."""

import os

from drake_duallqr._native_output import MAX_LINES, captured


def test_writes_to_both_descriptors_are_captured_and_the_descriptors_restored(capfd):
    before = (os.fstat(1).st_ino, os.fstat(2).st_ino)
    with captured() as lines:
        os.write(2, b"RTDEControlInterface: Could not receive data from robot...\n")
        os.write(1, b"RTDEControlInterface: Robot is disconnected, reconnecting...\n\n")
    assert lines == [
        "RTDEControlInterface: Could not receive data from robot...",
        "RTDEControlInterface: Robot is disconnected, reconnecting...",
    ]
    assert (os.fstat(1).st_ino, os.fstat(2).st_ino) == before
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"


def test_only_the_last_lines_are_kept_and_an_exception_still_restores():
    before = os.fstat(2).st_ino
    try:
        with captured() as lines:
            for i in range(MAX_LINES + 10):
                os.write(2, f"line {i}\n".encode())
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert len(lines) == MAX_LINES and lines[-1] == f"line {MAX_LINES + 9}"
    assert os.fstat(2).st_ino == before
