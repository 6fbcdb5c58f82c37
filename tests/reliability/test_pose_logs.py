"""The hardware station's inputs (H rows): a replayed pose log (``execute --apple
replay:FILE``) is checked like a demonstration file before the arm gets a command."""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.drivers.apple_sources import ReplayApple, read_pose_log


def _log(path, **change):
    t = np.arange(0.0, 2.0, 1 / 120)
    df = pd.DataFrame(
        {"t": t, "x": 0.5 + 0.05 * np.sin(3 * t), "y": -0.2, "z": 0.4, "roll": 0.0, "pitch": 0.1, "yaw": 3.0}
    )
    for k, f in change.items():
        df[k] = f(df[k]) if callable(f) else f
    df.to_csv(path, index=False)
    return path


CASES = {
    "millimetres": (
        dict(x=lambda v: v * 1000, y=lambda v: v * 1000, z=lambda v: v * 1000),
        r"the apple at row 0 is 6\d\d\.\d+ m from the robot's base; positions are in metres and at most 2 m away \(millimetres\?\)",
    ),
    "centimetres": (
        dict(x=lambda v: v * 100, y=lambda v: v * 100, z=lambda v: v * 100),
        r"m from the robot's base; .*\(millimetres\?\)",
    ),
    "out_of_the_workspace": (dict(x=3.0), r"the apple at row 0 is 3\.03\d* m from the robot's base"),
    "degrees": (
        dict(yaw=lambda v: np.degrees(v)),
        r"column 'yaw' has 171\.887 at row 0; angles are in radians and \|yaw\| must be at most 2 pi = 6\.283 \(degrees\?\)",
    ),
    "milliseconds": (
        dict(t=lambda v: v * 1000),
        r"t is in seconds and its median step is 8\.33333 s \(milliseconds\?\)",
    ),
    "nan": (dict(z=lambda v: v.where(v.index != 7)), r"column 'z' has a missing or non-numeric value at row 7"),
    "inf": (
        dict(roll=lambda v: v.where(v.index != 3, np.inf)),
        r"column 'roll' has a missing or non-numeric value at row 3",
    ),
    "time_backwards": (dict(t=lambda v: v.where(v.index != 5, 0.0)), r"t is not increasing at row 5"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_pose_log_is_refused_in_one_line(tmp_path, case):
    """Before: millimetres, centimetres, degrees, milliseconds and a target 3 m away were
    accepted and drove the arm for the whole run."""
    change, message = CASES[case]
    path = _log(tmp_path / "log.csv", **change)
    with pytest.raises(ValueError, match=message):
        read_pose_log(path)
    with pytest.raises(ValueError, match=message):
        ReplayApple(path)


def test_a_good_log_still_replays(tmp_path):
    apple = ReplayApple(_log(tmp_path / "log.csv"))
    assert apple.x_WT.shape == (240, 6)


def test_execute_refuses_it_before_anything_connects(tmp_path, cli_main, monkeypatch):
    import drake_duallqr.hardware_rig as hs

    def connected(*a, **k):
        raise AssertionError("the robot was connected")

    monkeypatch.setattr(hs, "open_rig", connected)
    path = _log(tmp_path / "mm.csv", x=lambda v: v * 1000, y=lambda v: v * 1000, z=lambda v: v * 1000)
    r = cli_main("execute", "--robot", "sim", "--apple", f"replay:{path}", "--out", tmp_path / "run.parquet")
    line = r.one_line_error()
    assert r.rc == 1 and line.startswith("duallqr execute: error: pose log ") and "(millimetres?)" in line, line
    assert not (tmp_path / "run.parquet").exists()


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--workspace-margin", "1000", "expected at most 1 m (limits), got 1000"),
        ("--max-pose-age", "1e9", "expected at most 1 s (limits), got 1e9"),
        ("--max-stale", "3600", "expected at most 10 s (limits), got 3600"),
        ("--mocap-latency", "5", "expected at most 1 s (limits), got 5"),
    ],
)
def test_a_safety_setting_that_would_guard_nothing_is_refused(tmp_path, cli_main, monkeypatch, option, value, message):
    """Before: a 1000 m workspace margin, or a watchdog that waits 1e9 s, ran the arm
    with that guard gone."""
    import drake_duallqr.hardware_rig as hs

    monkeypatch.setattr(
        hs, "open_rig", lambda *a, **k: (_ for _ in ()).throw(AssertionError("the robot was connected"))
    )
    r = cli_main("execute", "--robot", "sim", "--apple", "sim", option, value)
    assert (
        r.rc == 2
        and r.one_line_error() == f"duallqr execute: error: argument {option}: {message} (see duallqr execute --help)"
    )


def test_the_defaults_and_the_paper_settings_are_within_the_bounds():
    from drake_duallqr import limits
    from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings

    d = DriverSettings()
    assert d.workspace_margin * 4 <= limits.MAX_WORKSPACE_MARGIN_M
    assert d.max_pose_age * 10 <= limits.MAX_POSE_AGE_S and d.max_stale * 10 <= limits.MAX_STALE_S
    assert 0.011 * 50 <= limits.MAX_MOCAP_LATENCY_S
