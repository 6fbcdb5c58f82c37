"""`duallqr execute` as a user runs it: end to end in real time on the simulated robot, the
dry run, the replay of the run in a real browser, one-line errors, and the progress line
on a terminal (none with --json or --quiet, nor off a terminal)."""

import io
import json
import subprocess
import sys

import pandas as pd
import pytest

import drake_duallqr.drivers.clocks as clocks
import drake_duallqr.drivers.rtde_sim as rtde_sim
from drake_duallqr.cli import main

REPORTED = (
    "accuracy",
    "time_to_grasp_s",
    "success",
    "missed_periods",
    "ticks",
    "schedule_slip_s",
    "ticks_held",
    "steps_capped",
    "targets_refused",
    "apple_age_mean_s",
    "apple_age_max_s",
    "status",
    "fault",
    "robot",
    "apple",
    "dry_run",
)


@pytest.fixture(scope="module")
def realtime_run(tmp_path_factory):
    """The acceptance run: the simulated UR5e and apple on the wall clock (~16 s)."""
    d = tmp_path_factory.mktemp("execute")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "drake_duallqr.cli",
            "execute",
            "--robot",
            "sim",
            "--apple",
            "sim",
            "--rho",
            "-1.2",
            "--json",
            "--out",
            "run.parquet",
            "--record",
            "run.html",
            "--commands",
            "commands.parquet",
        ],
        capture_output=True,
        text=True,
        cwd=d,
        timeout=240,
    )
    out = json.loads(r.stdout.strip().splitlines()[-1])
    # A loaded host misses periods; the run then says so (status late, exit 3, one line),
    # which is what this test holds it to, rather than to the host's speed.
    late = out["missed_fraction"] > 0.01
    assert (out["status"], r.returncode) == (("late", 3) if late else ("ok", 0)), r.stderr
    said = r.stderr.splitlines()
    if late:
        assert said[0].startswith("duallqr execute: warning: the 120 Hz loop missed "), r.stderr
        said = said[1:]
    assert said == ["wrote run.parquet", "wrote commands.parquet", "wrote run.html"], r.stderr  # the notes
    return d, out, r


def test_execute_runs_end_to_end_in_real_time_and_reports(realtime_run):
    d, out, r = realtime_run
    assert set(REPORTED) <= set(out)
    assert out["status"] in ("ok", "late") and out["success"] and out["accuracy"] >= 0.88
    assert out["stop_confirmed"] and out["stop"]["steps"] == ["stopJ"] and 0.0 <= out["fault_to_stop_s"] < 2.0
    assert 0.0 <= out["send_jitter_p50_ms"] <= out["send_jitter_p99_ms"] <= out["send_jitter_max_ms"]
    assert 10.0 < out["time_to_grasp_s"] < 16.0
    # Real time: the run took its simulated duration on the wall clock (whatever the load,
    # each tick waits for its start; missed periods only make it longer).
    assert out["wall_time_s"] >= out["ticks"] / 120.0 - 0.1
    assert out["missed_periods"] >= 0 and out["ticks"] > 1200
    samples = pd.read_parquet(d / "run.parquet")
    assert {"t", "ee_x", "target_yaw", "ee_in_target_y", "pressure_bar", "grasped", "q0", "apple_age_s"} <= set(
        samples.columns
    )
    commands = pd.read_parquet(d / "commands.parquet")
    assert (commands["action"] == "send").sum() == out["ticks_commanded"]
    assert "Traceback" not in r.stderr


def test_the_replay_of_a_run_frames_the_arm_and_the_apple(realtime_run, replay_view):
    d, _, _ = realtime_run
    assert (d / "run.html").stat().st_size > 100_000
    v = replay_view(d / "run.html")
    assert v["red"] > 10, "the apple is not visible"
    # The arm and the apple fill the view (the old default camera: 0.19 of the width,
    # 0.5 % of the pixels on the arm).
    assert v["width"] > 0.35 and v["height"] > 0.25 and v["arm"] > 0.015, v


def test_a_dry_run_sends_nothing(tmp_path, capsys, monkeypatch):
    made = []

    class CountedUr5e(rtde_sim.SimulatedUr5e):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            made.append(self)

    monkeypatch.setattr(rtde_sim, "SimulatedUr5e", CountedUr5e)
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)  # no sleeping in this test
    assert main(["execute", "--dry-run", "--json", "--out", str(tmp_path / "dry.parquet")]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    (robot,) = made
    assert robot.servo_commands == 0 and robot.io_commands == 0 and robot.stops == 0
    assert out["dry_run"] and out["ticks_commanded"] == out["ticks"] > 1800
    assert len(pd.read_parquet(tmp_path / "dry.parquet")) > 400


@pytest.mark.parametrize(
    "args, message",
    [
        (["--apple", "moon"], "apple source 'moon': expected sim, replay:FILE or natnet:SERVER[,BODY]"),
        (["--apple", "replay:/nonexistent.csv"], "pose log not found"),
        (["--gain", "5000"], "servoJ gain must be in [100, 2000]"),
        (["--max-pose-age", "0.5", "--max-stale", "0.2"], "max stale time"),
        (["--robot", "127.0.0.1", "--apple", "sim"], "cannot connect to the robot at 127.0.0.1"),
    ],
)
def test_errors_are_one_line(args, message, tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", "execute", *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert r.returncode == 1
    ours = [l for l in r.stderr.splitlines() if l.startswith("duallqr execute:")]
    assert len(ours) == 1 and message in ours[0], r.stderr
    assert "Traceback" not in r.stderr


def test_a_robot_that_is_not_ready_is_refused_in_one_line(capsys, monkeypatch):
    class Stopped(rtde_sim.SimulatedUr5e):
        def __init__(self, *a, **k):
            super().__init__(*a, safety_mode=3, **k)

    monkeypatch.setattr(rtde_sim, "SimulatedUr5e", Stopped)
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)
    assert main(["execute"]) == 1
    err = capsys.readouterr().err.strip()
    assert err == "duallqr execute: error: robot not ready: safety mode 3 (protective stop), expected 1 (normal)"
    tty = FakeTty()  # on a terminal: the progress line cleared, the one error line in its place
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["execute"]) == 1
    assert tty.getvalue().startswith("\r\033[K") and tty.getvalue().split("\r\033[K")[-1] == f"{err}\n"


def test_a_fault_during_the_run_writes_the_log_and_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)
    log = tmp_path / "short.csv"
    pd.DataFrame({"t": [0.0, 0.5, 1.0], "x": 0.5, "y": 0.0, "z": 0.3, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}).to_csv(
        log, index=False
    )
    assert main(["execute", "--apple", f"replay:{log}", "--out", str(tmp_path / "s.parquet")]) == 1
    captured = capsys.readouterr()
    assert "status                  fault" in captured.out
    err = captured.err.strip()
    assert err.startswith("duallqr execute: error: safety stop at t = ") and "stale" in err and "\n" not in err
    assert (tmp_path / "s.parquet").is_file()


def test_without_the_robot_extra_the_error_names_it(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rtde_control", None)
    assert main(["execute", "--robot", "robot.invalid"]) == 1  # never dialled: the import fails first
    err = capsys.readouterr().err.strip()
    assert "pip install 'drake_duallqr[robot]'" in err and "\n" not in err


class FakeTty(io.StringIO):
    def isatty(self):
        return True


def test_on_a_terminal_the_progress_line_ends_before_the_summary(capsys, monkeypatch):
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)
    tty = FakeTty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["execute", "--dry-run"]) == 0
    draws = tty.getvalue().split("\r\033[K")
    assert draws[0] == "" and len(draws) >= 2  # at least the last state, drawn when the run ended
    assert all(d.startswith("execute: ") and "\n" not in d for d in draws[1:-1])
    assert draws[-1].startswith("execute: ") and draws[-1].endswith(", ended\n")
    out = capsys.readouterr().out
    assert "real time " in out and "\r" not in out  # the summary as before, on stdout


@pytest.mark.parametrize("option", ["--json", "--quiet"])
def test_no_progress_line_with_json_or_quiet(option, capsys, monkeypatch):
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)
    tty = FakeTty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["execute", "--dry-run", option]) == 0
    assert tty.getvalue() == ""
    out = capsys.readouterr().out
    if option == "--json":
        assert json.loads(out)["dry_run"] is True  # exactly one document on stdout


def test_no_progress_line_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    monkeypatch.setattr(clocks, "WallClock", clocks.SimulatedClock)
    assert main(["execute", "--dry-run"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "real time " in captured.out
