"""Shared fixtures: a headless-Chromium screenshot of a Meshcat replay, measured; and
which tests share one pytest-xdist worker."""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

#: Test modules that serve or connect on loopback sockets (the UR controller's fixed ports
#: 29999 and 30001-30004, NatNet's 1510/1511, Dask's scheduler) or pace themselves in real
#: time. The suite runs on every core (``-n auto`` in pyproject.toml); these run on one
#: worker, one after another, as two at once could collide on a port or miss a deadline.
ONE_WORKER = frozenset(
    {
        "test_apple_sources.py",
        "test_connection.py",
        "test_natnet_faults.py",
        "test_natnet_server.py",
        "test_rtde_server.py",
        "test_rtde_sim.py",
        "test_safety.py",
        "test_stopping.py",
        "test_ur_emulator.py",
        "test_pose_logs.py",
        "test_ur5e_rtde_driver.py",
        "test_app.py",
        "test_execute_cli.py",
        "test_hardware_robot.py",
        "test_hardware_rig.py",
        "test_native_output.py",
        "test_rehearsal.py",
        "test_progress_line.py",
        "test_interrupt.py",  # signals sent at set delays into running commands
        "test_signals.py",
        "test_dask.py",
    }
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in ONE_WORKER:
            item.add_marker(pytest.mark.xdist_group("loopback"))


def _chromium():
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture
def replay_view(tmp_path):
    """``view(html) -> dict``: render a replay (a file, or a live page's URL) in headless
    Chromium (800 x 600, software GL) and measure the picture: ``image`` (h, w, 3),
    ``red`` (apple pixels), ``dark`` pixels, and the share of the width and height
    spanned by the arm (its light-blue links) and the apple together (``width``,
    ``height``), and the arm's share of the pixels (``arm``); with ``controls``, the
    labels of the page's controls panel (``controls``: a second run, ``--dump-dom``). Skips without Chromium, except in CI (.ci/run installs it)."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("chromium not installed")

    def view(html, controls=False):  # a replay file, or the URL of a live Meshcat page
        shot = tmp_path / "shot.png"
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-gl=angle",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=800,600",
            "--virtual-time-budget=8000",
            f"--screenshot={shot}",
            html.as_uri() if hasattr(html, "as_uri") else str(html),
        ]
        subprocess.run(cmd, capture_output=True, timeout=120)
        assert shot.is_file()
        labels = None
        if controls:  # the page's DOM once its scripts ran: the labels of its controls panel
            dom = subprocess.run(cmd[:-2] + ["--dump-dom", cmd[-1]], capture_output=True, text=True, timeout=120)
            labels = re.findall(r'class="property-name"[^>]*>([^<]*)<', dom.stdout)
        import matplotlib.image

        img = matplotlib.image.imread(shot)[..., :3]
        red = (img[..., 0] > 0.5) & (img[..., 1] < 0.25) & (img[..., 2] < 0.25)
        arm = img[..., 2] - img[..., 0] > 0.15  # the links' light blue; the background is grey
        ys, xs = np.nonzero(red | arm)
        span = lambda v, n: float(v.max() - v.min()) / n if v.size else 0.0
        return {
            "image": img,
            "red": int(red.sum()),
            "dark": int((img.mean(axis=-1) < 0.3).sum()),
            "arm": float(arm.mean()),
            "width": span(xs, img.shape[1]),
            "height": span(ys, img.shape[0]),
            "controls": labels,
        }

    return view
