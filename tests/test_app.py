"""``duallqr app``: the live page's loop without a browser (button presses come from an
injected source, the sliders are set on the server), its page after one scripted run in
headless Chromium, and the command serving until Ctrl-C or SIGTERM."""

import re
import signal
import subprocess
import sys
import urllib.request

import numpy as np
import pytest

from drake_duallqr import app as A
from drake_duallqr import models as M
from drake_duallqr.poses import compose_pose, relative_pose
from drake_duallqr.protocol import GOAL_NAMES
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset
from drake_duallqr.visualization import CAMERA_FOV_DEG, TOOL_PATH, make_meshcat, pivot_positions


class Buttons:
    """Button presses for the app: ``press(name)`` clicks once; ``at[name] = t`` clicks
    once when the run under way reaches ``t`` s (for Stop and Push)."""

    def __init__(self):
        self.counts, self.at, self.app = {}, {}, None

    def press(self, name):
        self.counts[name] = self.counts.get(name, 0) + 1

    def __call__(self, name):
        t = self.at.get(name)
        if t is not None and self.app is not None and self.app.station.context.get_time() >= t - 1e-9:
            del self.at[name]
            self.press(name)
        return self.counts.get(name, 0)


@pytest.fixture
def page():
    """``(app, buttons, meshcat)``: the paper preset's app on a Meshcat of its own, runs unpaced."""
    meshcat = make_meshcat()
    buttons = Buttons()
    app = A.App(meshcat, "paper", realtime_rate=0.0, clicks=buttons)
    buttons.app = app
    return app, buttons, meshcat


def test_at_rest_the_page_has_its_controls_and_no_run(page):
    app, _, meshcat = page
    assert set(A.CONTROLS) <= set(meshcat.GetSliderNames()) | set(meshcat.GetButtonNames())
    assert app.labels() == {A.NEXT: "next: dual, rho 0.0, x high, central", A.LAST: "last: no run yet: press Run"}
    assert app.builds == 1 and app.runs == 0 and not meshcat.HasPath(TOOL_PATH)
    assert app.poll() is None  # nothing pressed, nothing changed


def test_a_run_press_runs_the_simulate_run_and_draws_the_tool_path(page):
    app, buttons, meshcat = page
    buttons.press(A.RUN)
    assert app.poll() == "run" and app.runs == 1
    assert app.poll() is None and app.runs == 1  # one press, one run
    result = app.last
    # The run in steps is the run `duallqr simulate` makes in one go.
    reference = Rig(preset("paper"), model=app.model).run(Run())
    np.testing.assert_array_equal(result.t, reference.t)
    np.testing.assert_allclose(result.x_WE, reference.x_WE, rtol=0, atol=1e-12)
    assert result.status == "ok" and result.metrics["accuracy"] == reference.metrics["accuracy"]
    assert meshcat.HasPath(TOOL_PATH)
    assert meshcat.GetSliderValue(A.SIM_TIME) == pytest.approx(16.0)
    assert meshcat.GetSliderValue(A.ACCURACY) == pytest.approx(result.metrics["accuracy"], abs=1e-3)
    assert app.labels()[A.LAST] == f"last: ok, accuracy {result.metrics['accuracy']:.3f}"


def test_stop_ends_the_run_early(page):
    app, buttons, meshcat = page
    buttons.at[A.STOP] = 2.0
    buttons.press(A.RUN)
    app.poll()
    assert app.stopped and app.last.t[-1] <= 2.0 + 1e-9 and len(app.last.t) > 30
    assert meshcat.GetSliderValue(A.SIM_TIME) == pytest.approx(2.0)
    assert app.labels()[A.LAST] == "last: stopped at 2.0 s, no final approach yet"
    # Stop pressed between runs is ignored: the next run goes to the end.
    buttons.press(A.STOP)
    buttons.press(A.RUN)
    app.poll()
    assert not app.stopped and app.last.t[-1] > 15.9


def test_the_station_is_rebuilt_only_when_the_controller_or_rho_change(page):
    app, buttons, meshcat = page
    first = app.station

    def run():
        buttons.press(A.RUN)
        assert app.poll() == "run"
        return app.last

    meshcat.SetSliderValue(A.GOAL, GOAL_NAMES.index("x+"))
    meshcat.SetSliderValue(A.AXIS, 5)  # pitch
    meshcat.SetSliderValue(A.AMPLITUDE, 1)  # low
    r = run()
    assert (r.run.goal, r.run.axis, r.run.amplitude) == ("x+", "pitch", "low")
    assert app.station is first and app.builds == 1
    assert app.labels()[A.NEXT] == "next: dual, rho 0.0, pitch low, x+"
    meshcat.SetSliderValue(A.RHO, 0.3)
    assert run().scenario.rho == 0.3 and app.station is not first and app.builds == 2
    meshcat.SetSliderValue(A.CONTROLLER, 1)
    assert run().scenario.controller == "inf" and app.builds == 3
    meshcat.SetSliderValue(A.GOAL, GOAL_NAMES.index("central"))
    assert app.poll() == "settings" and app.builds == 3  # the apple shown at rest on the new goal


def test_push_is_the_same_shove_every_time_and_keeps_the_apple_where_it_was(page):
    app, buttons, meshcat = page
    plain = app.run()
    pushed = []
    for _ in range(2):
        buttons.at[A.PUSH] = 4.0
        pushed.append(app.run())
    assert app.pushes == 1 and app.labels()[A.LAST].endswith(", 1 push")
    np.testing.assert_array_equal(pushed[0].x_WT, pushed[1].x_WT)
    before = plain.t < 4.0 - 1e-9
    np.testing.assert_array_equal(pushed[0].x_WT[before], plain.x_WT[before])
    # Along the target's own x: the displacement continuous at the push, its amplitude
    # one step (0.05 m) larger after it.
    rest = app.station.target_default_pose("central")
    d = lambda r: relative_pose(rest, r.x_WT)[:, 0]  # noqa: E731
    dp, d0 = d(pushed[0]), d(plain)
    steps = np.abs(np.diff(dp))
    assert steps.max() < 1.5 * np.abs(np.diff(d0)).max()  # no jump, only a faster swing
    after = plain.t > 4.0 + 2 * np.pi
    assert np.abs(d0[after]).max() == pytest.approx(0.15, abs=2e-3)
    assert np.abs(dp[after]).max() == pytest.approx(0.20, abs=2e-3)
    # An apple at rest is set swinging along its x from where it is.
    still = app.run(A.Settings(axis="none", amplitude="none"))
    buttons.at[A.PUSH] = 4.0
    shoved = app.run(A.Settings(axis="none", amplitude="none"))
    ds, dn = d(shoved), d(still)
    assert np.abs(dn).max() < 1e-9 and np.abs(ds[shoved.t < 4.0 - 1e-9]).max() < 1e-9
    assert np.abs(ds).max() == pytest.approx(A.PUSH_POSITION_M, abs=2e-3)


def test_the_pendulum_push_swings_it_faster():
    meshcat = make_meshcat()
    buttons = Buttons()
    app = A.App(meshcat, "grasp", realtime_rate=0.0, clicks=buttons)
    buttons.app = app
    assert A.AXIS not in meshcat.GetSliderNames()  # the pendulum is the oscillation
    assert app.labels()[A.NEXT] == "next: dual, rho 0.0, pendulum, central"
    plain = app.run(until_s=1.0)
    buttons.at[A.PUSH] = 0.5
    pushed = app.run(until_s=1.0)
    before, after = plain.t < 0.5 - 1e-9, plain.t > 0.6
    np.testing.assert_array_equal(pushed.x_WT[before], plain.x_WT[before])
    assert np.abs(pushed.x_WT[after, :3] - plain.x_WT[after, :3]).max() > 0.02


def _project(camera, target, p, width, height):
    """Pixel (column, row) of the world points ``p`` (n, 3) in Meshcat's default camera."""
    forward = (target - camera) / np.linalg.norm(target - camera)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.atleast_2d(p) - camera
    depth = rel @ forward
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2.0)
    u = width / 2.0 * (1.0 + (rel @ right) / depth / (tan_v * width / height))
    v = height / 2.0 * (1.0 - (rel @ up) / depth / tan_v)
    return np.c_[u, v].round().astype(int)


def _near(mask, uv, r):
    """For each pixel of ``uv``: whether ``mask`` holds within ``r`` pixels of it."""
    h, w = mask.shape
    return np.array(
        [mask[max(0, y - r) : y + r + 1, max(0, x - r) : x + r + 1].any() for x, y in uv if 0 <= x < w and 0 <= y < h]
    )


def test_the_page_after_a_run_shows_the_floor_the_rod_and_the_tool_path(replay_view):
    meshcat = make_meshcat()
    app = A.App(meshcat, "grasp", realtime_rate=0.0, clicks=Buttons())
    result = app.run(until_s=5.0)  # the arm well on its way (the whole run: 13 s more)
    v = replay_view(meshcat.web_url(), controls=True)
    # The page's controls panel: the sliders, the buttons, then the two label buttons.
    labels = [A.CONTROLLER, A.RHO, A.GOAL, A.RUN, A.STOP, A.PUSH, A.SIM_TIME, A.ACCURACY]
    assert v["controls"][-10:] == labels + list(app.labels().values()), v["controls"]
    assert app.labels()[A.LAST] == "last: ok, no final approach yet"  # 5 s of 16
    img = v["image"]
    h, w = img.shape[:2]
    camera, target = app.camera
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    # The colours the scene gives them (visualization.FLOOR_RGBA, ROD_RGBA, TOOL_PATH_RGBA), lit.
    green = (g > r + 0.1) & (g > b + 0.1)
    yellow = (r > 0.45) & (g > 0.35) & (b < 0.25) & (np.abs(r - g) < 0.25)
    magenta = (r > 0.6) & (b > 0.6) & (g < 0.4)
    # The floor: green around points of it in view, away from the arm.
    floor = np.array([[0.4, 0.3, 0.0], [0.2, -0.5, 0.0], [-0.3, -0.3, 0.0]])
    assert _near(green, _project(camera, target, floor, w, h), 2).all()
    assert green.mean() > 0.2
    # The rod: yellow along it, from the pivot to the apple's top, where the run left the apple.
    scene = app.station.scene.diagram
    x_WT = scene.GetOutputPort("x_WT").Eval(scene.GetMyContextFromRoot(app.station.context))
    centre = compose_pose(x_WT, np.array([0.0, -M.APPLE_RADIUS, 0.0, 0.0, 0.0, 0.0]))[:3]
    pivot = pivot_positions(x_WT[None])[0]
    along = np.array([pivot + f * (centre - pivot) for f in (0.2, 0.4, 0.6, 0.8)])
    assert _near(yellow, _project(camera, target, along, w, h), 4).all()
    # The tool path: magenta by the logged tool positions.
    near = _near(magenta, _project(camera, target, result.x_WE[::5, :3], w, h), 3)
    assert len(near) > 20 and near.mean() > 0.8 and magenta.sum() > 30, (near.mean(), magenta.sum())
    assert v["red"] > 10  # and the apple


def _serve(*args):
    proc = subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", "app", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    lines = []
    while not any("serving" in line for line in lines):
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
    return proc, lines


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_the_command_serves_the_page_until_interrupted(signum):
    proc, lines = _serve()
    try:
        assert lines and lines[-1].startswith("duallqr app: serving"), "".join(lines) + proc.stderr.read()
        url = re.fullmatch(r"meshcat: (http://localhost:\d+)\n", lines[0]).group(1)
        assert "meshcat" in urllib.request.urlopen(url, timeout=10).read().decode().lower()
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # As every command's interruption: one line, then the end by that signal (130, 143).
    by = "" if signum == signal.SIGINT else f" by {signum.name}"
    assert err.strip().splitlines() == [f"duallqr app: interrupted{by} after 0 runs"], err
    assert proc.returncode == -signum and out == ""


def test_the_help_says_what_push_does():
    from drake_duallqr.cli.app import HELP

    text = " ".join(HELP.split())
    assert f"by {A.PUSH_POSITION_M:g} m ({A.PUSH_ANGLE_RAD:g} rad" in text
    assert f"swings {A.PUSH_SWING_RAD_S:g} rad/s faster" in text
