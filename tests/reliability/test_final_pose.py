"""Demonstrations end at their recorded final pose (K rows): the grasp pose the end frame
learns from, whether the demonstration comes from a bag or a CSV/Parquet file."""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.learning.bags import resampling_grid
from drake_duallqr.learning.demos import POSE_COLUMNS, demonstrations_from_table


def _ramp(n, rate):
    t = np.arange(n) / rate
    s = t / t[-1]
    x = np.stack([0.3 + 0.2 * s, -0.1 + 0 * s, 0.4 + 0 * s, 0 * s, 0 * s, 0.5 * s], axis=1)
    return t, x


def test_a_200_pose_bag_at_20_hz_ends_at_its_last_pose(tmp_path):
    """Before: the last row was x 0.499, yaw 0.4975 (the pose at 9.9 s, not 9.95 s)."""
    pytest.importorskip("rosbags", reason="the ros extra")
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    from drake_duallqr.learning.bags import demonstrations_from_bags, read_bag_poses
    from drake_duallqr.poses import pose_to_matrix, rotation_to_quaternion

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types

    def write(path, t, x):
        with Writer(path, version=8) as w:
            conn = w.add_connection("/tool_pose", "geometry_msgs/msg/PoseStamped", typestore=store)
            for ti, xi in zip(t, x):
                q = rotation_to_quaternion(pose_to_matrix(xi)[:3, :3])
                sec = int(np.floor(1000.0 + ti))
                stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((1000.0 + ti - sec) * 1e9)))
                msg = T["geometry_msgs/msg/PoseStamped"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link"),
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=xi[0], y=xi[1], z=xi[2]),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
                    ),
                )
                w.write(conn, int((1000.0 + ti) * 1e9), store.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
        return path

    bags = [write(tmp_path / f"run{i}", *_ramp(n, 20.0)) for i, n in enumerate((200, 157))]
    df = demonstrations_from_bags(bags, "/tool_pose", rate_hz=20.0)
    for bag, (_, g) in zip(bags, df.groupby("demo", sort=False)):
        t_read, x_read = read_bag_poses(bag, "/tool_pose")
        np.testing.assert_allclose(g[POSE_COLUMNS].to_numpy()[-1], x_read[-1], rtol=0, atol=1e-12)
        assert g["t"].iloc[-1] == pytest.approx(t_read[-1] - t_read[0], abs=1e-12)
    last = df.groupby("demo", sort=False).tail(1)
    np.testing.assert_allclose(last[["x", "yaw"]].to_numpy(), [[0.5, 0.5], [0.5, 0.5]], atol=1e-9)


@pytest.mark.parametrize("t_end, rate", [(9.95, 20.0), (10.0, 20.0), (1.234, 10.0), (7.0001, 30.0), (0.5, 20.0)])
def test_the_bag_grid_is_at_the_rate_and_ends_at_the_last_time(t_end, rate):
    g = resampling_grid(t_end, rate)
    assert g[0] == 0.0 and g[-1] == t_end and np.all(np.diff(g) > 0)
    steps = np.diff(g) * rate
    np.testing.assert_allclose(steps[:-1], 1.0, atol=1e-9)
    assert 0.5 - 1e-9 <= steps[-1] < 1.5


@pytest.mark.parametrize("n, rate", [(200, 20.0), (157, 20.0), (333, 120.0), (11, 7.0)])
def test_a_file_demonstration_ends_at_its_recorded_final_pose(n, rate):
    """demos.py time-normalises to [0, 1] and resamples on linspace(0, 1, N), whose last
    point is exactly 1: the final pose is kept bit for bit (checked, not changed)."""
    rows = []
    for d in range(2):
        t, x = _ramp(n + d, rate)
        rows.append(pd.DataFrame({"demo": d, "t": t + 3.3, **dict(zip(POSE_COLUMNS, x.T))}))
    table = pd.concat(rows, ignore_index=True)
    demos = demonstrations_from_table(table, n_samples=96)
    for d, (_, g) in enumerate(table.groupby("demo")):
        assert np.array_equal(demos.x_W[d, -1], g[POSE_COLUMNS].to_numpy()[-1])
        assert np.array_equal(demos.x_W[d, 0], g[POSE_COLUMNS].to_numpy()[0])


def test_more_bags_than_demonstrations_are_read_is_refused_before_any_is_opened(tmp_path):
    from drake_duallqr.learning.bags import demonstrations_from_bags

    with pytest.raises(ValueError, match=r"10,001 bags; at most 10,000 demonstrations are read \(limits.MAX_DEMOS\)"):
        demonstrations_from_bags([tmp_path / f"missing{i}" for i in range(10_001)], "/tool_pose")
