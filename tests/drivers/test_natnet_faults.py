"""The Motive emulator's faults without sockets or real time: the schedule's defaults and
what stall, late and out_of_order do to the frames on their way out."""

import pytest

from drake_duallqr.drivers.natnet_faults import FaultSchedule, FaultyStream, parse_fault


def test_parse_fault_names_and_values():
    assert parse_fault("stall") == ("stall", None) and parse_fault("late:0.2") == ("late", 0.2)
    for bad in ("explode", "late", "stall:-1", "lose_body:nan", "stall:x"):
        with pytest.raises(ValueError, match="NatNet fault"):
            parse_fault(bad)


def test_the_schedule_defaults():
    faults = FaultSchedule()
    faults.add("stall", None, None, now=10.0)  # a bare stall lasts 1 s
    faults.add("lose_body", 12.0, None, now=10.0)  # others last forever
    faults.add("late:0.2", None, 0.5, now=10.0)
    faults.add("missing_body:0.3", 5.0, None, now=10.0)  # the value is the duration
    assert faults.active("stall", 10.0) is True and faults.active("stall", 11.0) is None
    assert faults.active("lose_body", 11.9) is None and faults.active("lose_body", 1e9) is True
    assert faults.active("late", 10.4) == 0.2 and faults.active("late", 10.5) is None
    assert faults.active("missing_body", 5.29) is True and faults.active("missing_body", 5.3) is None
    faults.clear()
    assert faults.active("lose_body", 1e9) is None


def _run(stream, frames, send_at=lambda t: t):
    out = []
    for k in frames:
        t = k / 240.0
        if not stream.stalled(t):
            stream.push(k, k, t)
        out += [(k, p) for p in stream.due(send_at(t))]
    return out


def test_a_clean_stream_sends_each_frame_when_made():
    stream = FaultyStream(FaultSchedule())
    assert _run(stream, range(1, 6)) == [(k, k) for k in range(1, 6)] and stream.next_due() is None


def test_late_frames_wait_and_a_stall_sends_none():
    faults = FaultSchedule()
    faults.add("late:0.1", 0.0, None, now=0.0)
    stream = FaultyStream(faults)
    assert _run(stream, range(1, 4)) == [] and stream.next_due() == pytest.approx(1 / 240 + 0.1)
    assert list(stream.due(1.0)) == [1, 2, 3]
    faults.clear()
    faults.add("stall", 0.0, None, now=0.0)
    assert _run(stream, range(10, 20)) == [] and stream.next_due() is None


def test_out_of_order_sends_reversed_threes_and_an_old_frame():
    faults = FaultSchedule()
    stream = FaultyStream(faults)
    _run(stream, range(1, 31))
    faults.add("out_of_order", 31 / 240.0, None, now=0.0)
    sent = [p for _, p in _run(stream, range(31, 37))]
    assert sent == [33, 32, 31, 33 - FaultyStream.OLD, 36, 35, 34, 36 - FaultyStream.OLD]
