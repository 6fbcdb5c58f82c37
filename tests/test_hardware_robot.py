"""A real UR5e or URSim: skipped unless DUALLQR_ROBOT_HOST names one (CI has none).

``DUALLQR_ROBOT_HOST=192.168.1.10 pytest -m hardware`` runs the dry run (reads the robot,
sends nothing; ur_rtde's control interface still uploads its script). The live run moves
the arm towards a simulated apple in the air, so it also needs DUALLQR_ROBOT_LIVE=1; run
it on URSim first, and on a real arm only with the workspace clear and a hand on the
e-stop. ``DUALLQR_APPLE`` picks the apple source (default sim)."""

import json
import os
import subprocess
import sys

import pytest

HOST = os.environ.get("DUALLQR_ROBOT_HOST")
pytestmark = [
    pytest.mark.hardware,
    pytest.mark.skipif(not HOST, reason="needs a real UR5e or URSim at DUALLQR_ROBOT_HOST"),
]


def _execute(*args):
    cmd = [
        sys.executable,
        "-m",
        "drake_duallqr.cli",
        "execute",
        "--robot",
        HOST,
        "--apple",
        os.environ.get("DUALLQR_APPLE", "sim"),
        "--json",
        *args,
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 3), r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_dry_run_reads_the_robot_and_sends_nothing():
    out = _execute("--dry-run")
    assert out["dry_run"] and out["robot"] == HOST and out["fault"] == ""
    assert out["ticks"] > 1000 and out["missed_periods"] < 0.01 * out["ticks"]


@pytest.mark.skipif(os.environ.get("DUALLQR_ROBOT_LIVE") != "1", reason="moves the arm: set DUALLQR_ROBOT_LIVE=1")
def test_a_live_run_follows_the_commands():
    out = _execute()
    assert out["status"] in ("ok", "ik_stuck") and out["fault"] == ""
    assert out["ik_error_max_m"] < 0.05 and out["missed_periods"] < 0.01 * out["ticks"]
