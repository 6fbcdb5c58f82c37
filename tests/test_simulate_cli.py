"""`duallqr simulate` as a user runs it, and the Meshcat replay in a real browser."""

import json
import re
import subprocess
import sys

import pandas as pd
import pytest


def run(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", "simulate", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    r = run("--json", "--out", "samples.parquet", "--plot", "approach.png", cwd=d)
    assert r.returncode == 0, r.stderr
    return d, json.loads(r.stdout.strip().splitlines()[-1]), r


def test_default_run_prints_metrics_and_writes_a_replay(default_run):
    d, out, r = default_run
    for key in (
        "controller",
        "rho",
        "axis",
        "amplitude",
        "goal",
        "accuracy",
        "translation_m",
        "rotation_rad",
        "success",
        "time_to_grasp_s",
        "status",
    ):
        assert key in out
    assert (out["controller"], out["rho"], out["axis"], out["amplitude"], out["goal"]) == (
        "dual",
        0.0,
        "x",
        "high",
        "central",
    )
    assert out["status"] == "ok" and out["accuracy"] >= 0.88
    assert (d / "replay.html").stat().st_size > 100_000
    samples = pd.read_parquet(d / "samples.parquet")
    assert len(samples) > 400 and {"t", "ee_x", "target_yaw", "ee_in_target_y"} <= set(samples.columns)
    assert (d / "approach.png").stat().st_size > 10_000
    assert "Traceback" not in r.stderr


def test_replay_loads_nothing_from_the_network(default_run):
    d, _, _ = default_run
    html = (d / "replay.html").read_text()
    # No resource is fetched from outside the file: no external scripts, styles or images.
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=[\"']?(https?:)?//", html, re.I)
    assert not re.search(r"import\s+[^;]*from\s+[\"']https?://", html)


def test_replay_renders_the_arm_in_headless_chromium(default_run, replay_view):
    d, _, _ = default_run
    v = replay_view(d / "replay.html")
    # Not blank: the arm (grey-blue links) and the red apple stand out from the background.
    assert v["image"].std() > 0.02
    assert v["red"] > 10, "the apple is not visible"
    assert v["dark"] > 50, "the arm is not visible"
    # The default camera frames the arm and the apple (before: 0.19 of the width, 0.5 %
    # of the pixels on the arm).
    assert v["width"] > 0.35 and v["height"] > 0.25 and v["arm"] > 0.015, {k: v[k] for k in ("width", "height", "arm")}
    # The arm stands on the floor (green, visualization.FLOOR_RGBA), and the tool's path is
    # drawn (magenta, TOOL_PATH_RGBA): the floor fills the lower part of the view.
    r, g, b = (v["image"][..., i] for i in range(3))
    green = (g > r + 0.1) & (g > b + 0.1)
    h = green.shape[0]
    assert green[: h // 3].mean() < green[2 * h // 3 :].mean() and green[2 * h // 3 :].mean() > 0.5
    assert ((r > 0.6) & (b > 0.6) & (g < 0.4)).sum() > 30, "the tool path is not visible"


def test_bad_options_give_one_line(tmp_path):
    for args, msg in [
        (("--controller", "pid"), "invalid choice"),
        (("--goal", "1,2,3"), "six numbers"),
        (("--goal", "moon", "--no-replay"), "unknown goal"),
        (("--goal", "1.5,0,0,0,0,0", "--no-replay"), "reach"),
        (("--amplitude", "huge"), "amplitude"),
        (("--rho", "nan"), "finite"),
    ]:
        r = run(*args, cwd=tmp_path)
        assert r.returncode != 0
        lines = [l for l in r.stderr.splitlines() if l.strip() and not l.startswith("INFO")]
        assert len(lines) == 1 and msg in lines[0], r.stderr
        assert "Traceback" not in r.stderr


def test_a_run_that_does_not_end_ok_says_why_in_one_line(tmp_path):
    r = run("--controller", "single", "--rho", "-0.3", "--goal", "y+", "--no-replay", cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    why = [line for line in r.stdout.splitlines() if line.startswith("  why ")]
    assert len(why) == 1 and "behind its command at t =" in why[0] and "try a larger rho" in why[0]
    j = run("--controller", "single", "--rho", "-0.3", "--goal", "y+", "--no-replay", "--json", cwd=tmp_path)
    out = json.loads(j.stdout)
    assert j.returncode == 3 and out["status"] == "ik_stuck" and out["explanation"].startswith("ik_stuck: the tool")


def test_scenario_text_is_written_over_the_preset_and_the_flags_over_it(tmp_path):
    text = "{rho: 0.3, control_rate_hz: 12, arm: !KinematicArm {ik_rate_hz: 12}}"
    r = run("--scenario-text", text, "--rho", "-0.6", "--no-replay", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["rho"] == -0.6  # the flag wins over the text
    bad = run("--scenario-text", "{bogus: 1}", "--no-replay", cwd=tmp_path)
    assert bad.returncode != 0 and bad.stderr.strip().startswith("duallqr simulate: error: --scenario-text:")
    assert len(bad.stderr.strip().splitlines()) == 1
