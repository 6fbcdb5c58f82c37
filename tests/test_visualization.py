"""The replay camera frames the arm and the apple: every framed point inside the view;
the scene's floor, target triad and pendulum rod, and the tool path drawn after a run."""

import numpy as np
import pytest

from drake_duallqr import models as M
from drake_duallqr.protocol import CENTRAL_GOAL, START_Q
from drake_duallqr.ur5e.plant import goal_world_pose, start_tool_pose
from drake_duallqr.visualization import (
    ASPECT,
    CAMERA_FOV_DEG,
    TOOL_PATH,
    TOOL_PATH_RGBA,
    VIEW_DIRECTION,
    draw_tool_path,
    frame_camera,
    pivot_positions,
    show_run,
    write_log_replay,
)


class Camera:
    """Records SetCameraPose (a Meshcat stand-in: no server needed)."""

    def SetCameraPose(self, camera, target):
        self.camera, self.target = np.asarray(camera), np.asarray(target)


def _project(camera, target, p):
    """(horizontal, vertical) tangent of each point's angle off the view axis."""
    forward = (target - camera) / np.linalg.norm(target - camera)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = p - camera
    depth = rel @ forward
    return (rel @ right) / depth, (rel @ up) / depth, depth


def test_the_arm_the_tool_path_and_the_apple_fill_the_view_without_leaving_it():
    rng = np.random.default_rng(0)
    x_WE = np.c_[np.linspace([0.3, -0.3, 0.4], [0.55, 0.0, 0.35], 50), np.zeros((50, 3))]
    x_WT = np.c_[np.array([0.55, 0.0, 0.35]) + rng.normal(0.0, 0.05, (50, 3)), np.zeros((50, 3))]
    x_WT[3] = np.nan  # ignored
    cam = Camera()
    camera, target = frame_camera(cam, q=np.tile(START_Q, (5, 1)), x_WE=x_WE, x_WT=x_WT)
    np.testing.assert_allclose(cam.camera, camera)
    np.testing.assert_allclose((camera - target) / np.linalg.norm(camera - target), VIEW_DIRECTION)
    points = np.vstack([np.zeros(3), x_WE[:, :3], x_WT[np.all(np.isfinite(x_WT), axis=1), :3]])
    h, v, depth = _project(camera, target, points)
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    assert np.all(depth > 0)
    assert np.all(np.abs(h) <= tan_v * ASPECT) and np.all(np.abs(v) <= tan_v)
    # ... and fill it: the extreme point sits near the edge (within the 1.15 margin, padding).
    assert max(np.max(np.abs(h)) / (tan_v * ASPECT), np.max(np.abs(v)) / tan_v) > 0.6
    # Much closer than the old fixed camera at (1.4, -1.3, 1.1), 1.7 m from its target.
    assert np.linalg.norm(camera - target) < 1.4


def test_the_default_frames_the_start_pose_and_the_central_goal():
    cam = Camera()
    camera, target = frame_camera(cam, x_WT=goal_world_pose(CENTRAL_GOAL)[None])
    _, _, depth = _project(camera, target, start_tool_pose()[None, :3])
    assert 0.5 < np.linalg.norm(camera - target) < 1.4 and depth[0] > 0


def test_a_replay_needs_two_samples(tmp_path):
    with pytest.raises(ValueError, match="at least 2 samples"):
        write_log_replay(tmp_path / "r.html", [0.0], START_Q[None], np.zeros((1, 6)), meshcat=Camera())


class Scene(Camera):
    """A Meshcat stand-in that also records the lines drawn."""

    def __init__(self):
        self.lines, self.deleted = {}, []

    def SetLine(self, path, vertices, line_width, rgba):
        self.lines[path] = (np.asarray(vertices), rgba)

    def Delete(self, path):
        self.deleted.append(path)


def test_the_tool_path_is_a_magenta_line_of_the_finite_positions():
    x_WE = np.c_[np.linspace([0.3, -0.3, 0.4], [0.55, 0.0, 0.35], 10), np.zeros((10, 3))]
    x_WE[4] = np.nan
    scene = Scene()
    draw_tool_path(scene, x_WE)
    vertices, rgba = scene.lines[TOOL_PATH]
    np.testing.assert_array_equal(vertices, x_WE[np.isfinite(x_WE[:, 0]), :3].T)
    assert (rgba.r(), rgba.g(), rgba.b()) == TOOL_PATH_RGBA[:3]
    draw_tool_path(scene, x_WE[:1])  # one point is no path
    assert scene.deleted == [TOOL_PATH]


def test_after_a_pendulum_run_the_camera_keeps_the_pivot_in_view():
    from types import SimpleNamespace

    from drake_duallqr.scenario import Pendulum

    x_WT = np.tile(goal_world_pose(CENTRAL_GOAL), (20, 1))
    x_WT[:, 0] += 0.1 * np.sin(np.linspace(0.0, 6.0, 20))
    x_WE = np.c_[np.linspace(start_tool_pose()[:3], x_WT[-1, :3], 20), np.zeros((20, 3))]
    result = SimpleNamespace(x_WE=x_WE, x_WT=x_WT, scenario=SimpleNamespace(target=Pendulum()))
    scene = Scene()
    show_run(scene, result)
    assert TOOL_PATH in scene.lines
    pivot = pivot_positions(x_WT)
    # The rod's top: the rod's length above the apple's centre, at rest.
    np.testing.assert_allclose(pivot[0, 2] - x_WT[0, 2], M.APPLE_ROD_LENGTH, atol=1e-3)
    h, v, depth = _project(scene.camera, scene.target, pivot)
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    assert np.all(depth > 0) and np.all(np.abs(h) <= tan_v * ASPECT) and np.all(np.abs(v) <= tan_v)


@pytest.mark.parametrize("preset_name", ["paper", "grasp"])
def test_the_scene_has_a_floor_the_target_triad_and_the_pendulum_its_rod(preset_name):
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset
    from drake_duallqr.visualization import make_meshcat

    meshcat = make_meshcat()
    station = Rig(preset(preset_name), meshcat=meshcat)
    station.reset(Run())  # the visualizer's initialisation sends the geometry
    root = "/drake/visualizer"
    assert meshcat.HasPath(f"{root}/floor")
    assert meshcat.HasPath(f"{root}/apple/apple/_frames/target_triad/z-axis")
    assert meshcat.HasPath(f"{root}/apple/apple/apple/rod") == (preset_name == "grasp")


def test_a_log_replay_draws_the_tool_path_from_the_joints(tmp_path):
    from drake_duallqr.visualization import make_meshcat

    meshcat = make_meshcat()
    t = np.linspace(0.0, 1.0, 31)
    q = START_Q + np.outer(t, [0.2, 0.1, 0.0, 0.0, 0.0, 0.0])
    x_WT = np.tile(goal_world_pose(CENTRAL_GOAL), (31, 1))
    path = write_log_replay(tmp_path / "r.html", t, q, x_WT, meshcat=meshcat)
    assert path.stat().st_size > 100_000 and meshcat.HasPath(TOOL_PATH)
