"""The whole cell rehearsed offline: ``duallqr execute --robot HOST --apple
natnet:HOST,apple`` with the REAL ur_rtde and natnet client libraries, over loopback
sockets, against the emulated UR e-Series controller and the emulated Motive. A grasp
that seals, and each injected fault ending in a stop seen from the arm's joint speeds (or
an explicit ``stop_unconfirmed``), one stderr line, and the log written.

The emulators run in this process's children (the UR controller) and threads (Motive);
``execute`` runs as the user runs it, in a subprocess, so that ur_rtde's client (which
busy-waits, and holds the GIL in its constructors) shares no interpreter with them."""

import itertools
import json
import signal
import subprocess
import sys

import pandas as pd
import pytest

pytest.importorskip("rtde_control", reason="the robot extra (ur-rtde)")
pytest.importorskip("natnet", reason="the robot extra (natnet)")

from drake_duallqr.drivers.emulated_cell import EmulatedCell  # noqa: E402

_HOSTS = (f"127.0.1.{i}" for i in itertools.count(10))


def _cell(release_angle=0.3):
    """An emulated cell on a fresh loopback address (UR's ports are fixed)."""
    last = None
    for _ in range(20):
        try:
            return EmulatedCell(next(_HOSTS), release_angle, max_seconds=120.0)
        except OSError as exc:
            last = exc
    pytest.fail(f"no loopback address could host the cell: {last}")


@pytest.fixture
def cell():
    made = []

    def make(**kwargs):
        made.append(_cell(**kwargs))
        return made[-1]

    yield make
    for c in made:
        c.stop()


def execute(cell, tmp_path, fault=None, after_servoj=240, extra=()):
    """Run execute against ``cell``; inject ``fault`` once the controller has executed
    ``after_servoj`` servoJ commands (~2 s of the approach). Returns (exit, summary, stderr lines)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drake_duallqr.cli",
            "execute",
            "--robot",
            cell.host,
            "--apple",
            f"natnet:{cell.host},apple",
            "--json",
            "--out",
            "run.parquet",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        if fault is not None:
            assert cell.inject_after(fault, after_servoj, proc), proc.communicate()[1]
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [l for l in out.strip().splitlines() if l.startswith("{")]
    return proc.returncode, json.loads(lines[-1]) if lines else None, err.strip().splitlines()


def test_a_whole_grasp_with_the_real_clients_seals_on_the_emulated_apple(cell, tmp_path):
    c = cell()
    rc, s, err = execute(c, tmp_path)
    assert s is not None, err
    assert s["success"] and s["status"] in ("ok", "late") and rc == (0 if s["status"] == "ok" else 3), (
        s["status"],
        s["fault"],
        err,
    )
    assert s["accuracy"] >= 0.88 and 5.0 < s["time_to_grasp_s"] < 20.0
    assert s["stop_confirmed"] and s["stop"]["steps"] == ["stopJ"]
    state = c.ur.state()
    assert state["executed"].get(16, 0) == 1  # servoStop at the seal, once
    # Every tick's servoJ reached the controller's registers; the script acts on the newest
    # of those that land in one 2 ms period (as a controller does), so it ran fewer.
    assert abs(state["commands"].get(11, 0) - s["ticks_commanded"]) <= 2 and s["ticks_commanded"] > 500
    assert 0.3 * s["ticks_commanded"] < state["executed"].get(11, 0) <= state["commands"][11]
    assert max(abs(v) for v in state["qd"]) < 0.01  # at rest, as the readings said
    assert len(pd.read_parquet(tmp_path / "run.parquet")) > 100


def test_duallqr_emulate_then_execute_grasps_as_the_docs_say(tmp_path):
    """The user's rehearsal, two commands: ``duallqr emulate``, then ``duallqr execute
    --robot HOST --apple natnet:HOST,apple``; SIGTERM ends the emulators cleanly."""
    host = next(_HOSTS)
    emu = subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", "emulate", "--host", host, "--seconds", "120"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        told = [emu.stderr.readline() for _ in range(4)]  # what it serves: notes, on stderr
        assert told[3].strip() == f"duallqr execute --robot {host} --apple natnet:{host},apple", told
        r = subprocess.run(
            [sys.executable, "-m", "drake_duallqr.cli", *told[3].split()[1:], "--json"],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )
        s = json.loads(r.stdout.strip().splitlines()[-1])
        assert s["success"] and s["stop_confirmed"] and s["status"] in ("ok", "late"), (
            s["status"],
            s["fault"],
            r.stderr,
        )
        assert r.returncode == (0 if s["status"] == "ok" else 3) and "Traceback" not in r.stderr
        emu.send_signal(signal.SIGTERM)
        out, err = emu.communicate(timeout=30)
    finally:
        if emu.poll() is None:
            emu.kill()
            emu.wait()
    assert emu.returncode == 0 and out == "", out  # a server has no results
    assert "controller: program running" in err and "emulators stopped by SIGTERM" in err


@pytest.mark.parametrize(
    "args, says",
    [
        (["--host", "10.0.0.1"], "loopback"),
        (["--fault", "meteor@3"], "unknown fault 'meteor'"),
        (["--fault", "stall@soon"], "must be seconds"),
    ],
)
def test_emulate_refuses_in_one_line(args, says):
    r = subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", "emulate", "--seconds", "5", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and says in r.stderr, r.stderr


# Each fault, as the driver sees it: how the run ends and what the one line says.
FAULTS = [
    ("protective_stop", "fault", 1, "safety mode 3 (protective stop)"),
    ("emergency_stop", "fault", 1, "emergency stop"),
    ("program_stop", "fault", 1, "program not running"),
    ("script_silent", "fault", 1, "servoJ failed"),
    ("stall:5", "fault", 1, "apple pose stale"),
    ("lose_body", "fault", 1, "apple pose stale"),
    ("late:0.3", "fault", 1, "apple pose stale"),
]


@pytest.mark.parametrize("fault, status, exit_status, says", FAULTS, ids=[f[0] for f in FAULTS])
def test_each_fault_ends_in_a_stop_seen_from_the_joint_speeds(cell, tmp_path, fault, status, exit_status, says):
    c = cell()
    rc, s, err = execute(c, tmp_path, fault)
    assert s is not None and len(err) == 1, err
    assert (s["status"], rc) == (status, exit_status), (s["status"], s["fault"], err)
    assert says in err[0] and "Traceback" not in err[0]
    assert s["stop_confirmed"] and "the arm was seen at rest" in err[0] and 0.0 <= s["fault_to_stop_s"] < 2.0
    assert (tmp_path / "run.parquet").is_file()
    assert max(abs(v) for v in c.ur.state()["qd"]) < 0.01  # and the emulator agrees


def test_a_control_script_that_never_answers_is_a_fault_from_the_joints_and_the_arm_is_seen_at_rest(cell, tmp_path):
    """The uploaded program not running its register loop from the start (a common field
    failure): ur_rtde's stopJ to it never returns (it is left in its thread), and the run
    says only what the joint speeds show."""
    c = cell()
    c.inject("script_silent", now=True)
    rc, s, err = execute(c, tmp_path)
    assert s is not None and len(err) == 1, err
    # ur_rtde's servoJ returns True all along (measured: 1,920 ticks of an unmoving arm, the
    # run ending ik_stuck, before the tracking check): the joints not following say it.
    assert (
        (s["status"], rc) == ("fault", 1)
        and "the arm does not follow its commands" in err[0]
        and "the arm was seen at rest" in err[0]
    ), err
    assert s["translation_m"] < 0.01 and c.executed(11) == 0  # nothing moved the arm
    assert (tmp_path / "run.parquet").is_file()


def test_a_dashboard_that_refuses_is_one_line_before_anything_moves(cell, tmp_path):
    c = cell()
    c.inject("dashboard_refuse", now=True)
    rc, s, err = execute(c, tmp_path)
    state = c.ur.state()
    if s is None:  # ur_rtde asks the dashboard while it connects: refused there
        assert (
            rc == 1
            and len(err) == 1
            and err[0].startswith(f"duallqr execute: error: cannot connect to the robot at {c.host}")
        ), err
        assert state["executed"].get(11, 0) == 0
    else:  # it did not need the dashboard: the run goes on, its stops have no last resort
        assert s["stop_confirmed"], (s["status"], err)


def test_servoj_commands_acted_on_late_still_end_in_a_confirmed_stop(cell, tmp_path):
    c = cell()
    rc, s, err = execute(c, tmp_path, "servoj_delay:0.05")
    assert s is not None, err
    assert s["stop_confirmed"] and "Traceback" not in "".join(err), (s["status"], s["fault"], err)
    assert rc == {"ok": 0, "late": 3, "ik_stuck": 3, "fault": 1}[s["status"]]


def test_rtde_dropped_mid_run_is_a_fault_whose_stop_cannot_be_confirmed(cell, tmp_path):
    """With the link down nothing can be read (ur_rtde's receive interface repeats its
    last values, which do not count), so the run must say the stop is unconfirmed."""
    c = cell()
    rc, s, err = execute(c, tmp_path, "rtde_drop")
    if rc in (-6, -11):  # SIGABRT, SIGSEGV inside ur_rtde: measured, reported, not ours to fix
        pytest.xfail(
            f"ur_rtde 1.6.5 killed the process ({rc}) while its own thread reconnected after the controller dropped the link"
        )
    assert s is not None and len(err) == 1, (rc, err)
    assert (
        (s["status"], rc) == ("stop_unconfirmed", 4)
        and "STOP UNCONFIRMED" in err[0]
        and "RTDE connection lost" in err[0]
    ), err
    assert (
        s["stop"]["steps"] == ["dashboard_stop"] and s["fault_to_stop_s"] is None
    )  # nothing sent into the disconnected control interface
    assert (tmp_path / "run.parquet").is_file()


def test_out_of_order_frames_never_move_the_apple_backwards_and_the_run_goes_on(cell, tmp_path):
    c = cell()
    rc, s, err = execute(c, tmp_path, "out_of_order")
    assert s is not None, err
    assert s["status"] in ("ok", "late") and s["fault"] == "" and s["stop_confirmed"], (s["status"], s["fault"], err)
