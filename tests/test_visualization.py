"""The replay camera frames the arm and the apple: every framed point inside the view."""

import numpy as np
import pytest

from drake_duallqr.protocol import CENTRAL_GOAL, START_Q
from drake_duallqr.ur5e.plant import goal_world_pose, start_tool_pose
from drake_duallqr.visualization import ASPECT, CAMERA_FOV_DEG, VIEW_DIRECTION, frame_camera, write_log_replay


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
