"""SIGTERM and SIGHUP (S-rows) are handled as Ctrl-C by every command: what a supervisor
(systemd, ``docker stop``, ``kill``) and a closing terminal send. On the robot: the arm is
stopped first and the stop confirmed from its joint speeds, what was done is kept, one
line names the signal, and the process ends by that signal (a shell's 143 / 129)."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from drake_duallqr.experiments.sweep import read_results

SIGNALS = [signal.SIGTERM, signal.SIGHUP]


def _start(args, cwd=None):
    return subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        cwd=cwd,
    )


def _signal(tools, proc, ready, signum, group):
    try:
        assert tools.wait_for(ready, timeout=120), "the command never got going"
        everyone = [proc.pid] + tools.descendants(proc.pid)
        (os.killpg if group else os.kill)(proc.pid, signum)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert tools.wait_for(lambda: not [p for p in everyone if tools.alive(p)], timeout=10), "processes left behind"
    return out, err


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_during_execute_stops_the_arm_confirms_it_and_writes_the_log(tmp_path, tools, signum):
    proc = _start(
        ["execute", "--robot", "sim", "--apple", "sim", "--json", "--out", "run.parquet", "--commands", "cmd.parquet"],
        cwd=tmp_path,
    )
    started = time.monotonic()
    # A few seconds into the approach (the arm moving), as in a supervisor's stop.
    out, err = _signal(tools, proc, lambda: time.monotonic() - started > 8.0, signum, group=signum == signal.SIGHUP)
    assert proc.returncode == -signum, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert re.fullmatch(
        rf"duallqr execute: interrupted by {signum.name} after \d+ ticks \(the arm was seen at rest [0-9.]+ s after the stop request "
        r"\(after stopJ: .*\)\); wrote run\.parquet, cmd\.parquet",
        lines[0],
    ), lines[0]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["status"] == "interrupted" and summary["interrupted"] == signum.name
    assert (
        summary["stop"]["steps"] == ["stopJ"]
        and summary["stop_confirmed"]
        and summary["stop"]["reason"] == f"interrupted by {signum.name}"
    )
    commands = pd.read_parquet(tmp_path / "cmd.parquet")
    assert (
        (commands["action"] == "send").sum() == summary["ticks_commanded"] > 100
    )  # the arm was moving when the signal came
    assert len(pd.read_parquet(tmp_path / "run.parquet")) > 30


ARGS = [
    "sweep",
    "--controllers",
    "dual,single,inf",
    "--rho=-1,-0.5,0,0.5,1",
    "--axes",
    "x,y",
    "--amplitudes",
    "high",
    "--goals",
    "central",
    "--quiet",
    "--workers",
    "2",
]


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_to_a_sweeps_process_group_keeps_the_saved_runs(tmp_path, tools, signum):
    """Sent to the whole group (systemd's default, a closing terminal): the workers end or
    ignore it, the parent says how far it got, and the saved rows are whole."""
    out = tmp_path / "s"
    proc = _start(ARGS + ["--out", out])
    _, err = _signal(tools, proc, lambda: list(out.glob("part-*.parquet")), signum, group=True)
    assert proc.returncode == -signum, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    m = re.fullmatch(
        rf"duallqr sweep: interrupted by {signum.name} with (\d+) of 45 runs saved in '.*s': rerun the same command to continue",
        lines[0],
    )
    assert m, lines[0]
    assert int(m.group(1)) == len(read_results(out)) > 0


def test_main_in_process_returns_128_plus_the_signal(monkeypatch, capsys):
    """``main`` (the tests' entry) returns the shell's status; ``run`` then ends the process by the signal."""
    import drake_duallqr.cli.core_parsers as core_parsers
    from drake_duallqr.cli import main

    monkeypatch.setattr(
        core_parsers, "cmd_show", lambda args: os.kill(os.getpid(), signal.SIGTERM) or time.sleep(5) or 0
    )
    assert main(["show"]) == 143
    assert capsys.readouterr().err.strip() == "duallqr show: interrupted by SIGTERM"
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # handlers restored after the command
