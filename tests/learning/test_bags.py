"""Demonstrations from rosbag2 files written here with rosbags: PoseStamped topics (sqlite3
and MCAP), a TF chain, one-line errors for bad bags, and the CLI round trip to a model."""

import json

import numpy as np
import pandas as pd
import pytest

rosbags = pytest.importorskip("rosbags", reason="the ros extra")  # installed by .ci/run
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from drake_duallqr.cli import main  # noqa: E402
from drake_duallqr.learning.bags import demonstrations_from_bags, read_bag_poses  # noqa: E402
from drake_duallqr.learning.synthetic import generate_demonstrations  # noqa: E402
from drake_duallqr.poses import compose_pose, pose_to_matrix, rotation_to_quaternion  # noqa: E402

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types


def _time(t):
    sec = int(np.floor(t))
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _pose_msg(x, t, frame="base_link"):
    q = rotation_to_quaternion(pose_to_matrix(x)[:3, :3])  # [w, x, y, z]
    header = T["std_msgs/msg/Header"](stamp=_time(t), frame_id=frame)
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x[0], y=x[1], z=x[2]),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
    )
    return T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)


def _tf_msg(parent, child, x, t):
    q = rotation_to_quaternion(pose_to_matrix(x)[:3, :3])
    tr = T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=x[0], y=x[1], z=x[2]),
        rotation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
    )
    stamped = T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](stamp=_time(t), frame_id=parent), child_frame_id=child, transform=tr
    )
    return T["tf2_msgs/msg/TFMessage"](transforms=[stamped])


def write_pose_bag(
    path, t, x, topic="/tool_pose", storage=StoragePlugin.SQLITE3, msgtype="geometry_msgs/msg/PoseStamped"
):
    with Writer(path, version=8, storage_plugin=storage) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=STORE)
        for ti, xi in zip(t, x):
            msg = _pose_msg(xi, 1000.0 + ti) if msgtype.endswith("PoseStamped") else T[msgtype](data="x")
            writer.write(conn, int((1000.0 + ti) * 1e9), STORE.serialize_cdr(msg, msgtype))
    return path


def _demo(seed=0, n=2):
    df = generate_demonstrations(n_demos=n, seed=seed, rate_hz=20.0)
    return [(g["t"].to_numpy(), g[["x", "y", "z", "roll", "pitch", "yaw"]].to_numpy()) for _, g in df.groupby("demo")]


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_pose_stamped_bag_reads_back_exactly(tmp_path, storage):
    (t, x), _ = _demo()
    bag = write_pose_bag(tmp_path / "demo0", t, x, storage=storage)
    t_read, x_read = read_bag_poses(bag, "/tool_pose")
    np.testing.assert_allclose(t_read - t_read[0], t - t[0], atol=2e-9)
    np.testing.assert_allclose(x_read, x, atol=1e-9)


def test_bags_become_a_demonstration_table_resampled(tmp_path):
    demos = _demo(n=3)
    bags = [write_pose_bag(tmp_path / f"run{i}", t, x) for i, (t, x) in enumerate(demos)]
    df = demonstrations_from_bags(bags, "/tool_pose", rate_hz=10.0)
    assert list(df["demo"].unique()) == ["run0", "run1", "run2"]
    g = df[df["demo"] == "run1"]
    np.testing.assert_allclose(np.diff(g["t"])[:-1], 0.1, atol=1e-12)  # at the rate, then the last recorded time
    t, x = demos[1]
    np.testing.assert_allclose(g[["x", "y", "z"]].to_numpy()[:-1], x[::2, :3][: len(g) - 1], atol=1e-8)
    np.testing.assert_allclose(g[["x", "y", "z"]].to_numpy()[-1], x[-1, :3], atol=1e-8)  # ends at the final pose
    assert g["t"].iloc[-1] == pytest.approx(t[-1] - t[0], abs=1e-6)


def test_tf_chain_via_a_base_frame(tmp_path):
    (t, x), _ = _demo()
    X_world_base = np.array([0.1, 0.2, 0.0, 0.0, 0.0, np.pi])  # a static link above the base
    with Writer(tmp_path / "tf", version=8) as writer:
        static = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=STORE)
        tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=STORE)
        writer.write(
            static,
            int(1000e9),
            STORE.serialize_cdr(_tf_msg("world", "base_link", X_world_base, 1000.0), "tf2_msgs/msg/TFMessage"),
        )
        for ti, xi in zip(t, x):
            writer.write(
                tf,
                int((1000.0 + ti) * 1e9),
                STORE.serialize_cdr(_tf_msg("base_link", "tool0", xi, 1000.0 + ti), "tf2_msgs/msg/TFMessage"),
            )
            # An unrelated frame moving too: it must not add samples.
            writer.write(
                tf,
                int((1000.0 + ti) * 1e9) + 1,
                STORE.serialize_cdr(_tf_msg("world", "camera", xi, 1000.0 + ti + 1e-3), "tf2_msgs/msg/TFMessage"),
            )
    t_read, x_read = read_bag_poses(tmp_path / "tf", "tool0", frame="world")
    assert len(t_read) == len(t)
    np.testing.assert_allclose(x_read[:, :3], compose_pose(X_world_base, x)[:, :3], atol=1e-9)
    _, x_base = read_bag_poses(tmp_path / "tf", "tool0", frame="base_link")
    np.testing.assert_allclose(x_base, x, atol=1e-9)


def test_bad_bags_give_one_line_errors(tmp_path):
    (t, x), _ = _demo()
    good = write_pose_bag(tmp_path / "good", t, x)
    cases = [
        (lambda: read_bag_poses(good, "/missing"), r"no topic /missing \(topics: /tool_pose\)"),
        (lambda: read_bag_poses(good, "tool0", frame="base_link"), "no topic tool0 and no /tf"),
        (lambda: read_bag_poses(good, "/tool_pose", frame="world"), "in frame 'base_link', not 'world'"),
        (
            lambda: read_bag_poses(write_pose_bag(tmp_path / "few", t[:5], x[:5]), "/tool_pose"),
            "5 poses on /tool_pose; at least 10",
        ),
        (
            lambda: read_bag_poses(write_pose_bag(tmp_path / "str", t, x, msgtype="std_msgs/msg/String"), "/tool_pose"),
            "has type std_msgs/msg/String; expected geometry_msgs/msg/PoseStamped",
        ),
        (lambda: read_bag_poses(tmp_path / "nothing", "/tool_pose"), "bag not found"),
        (lambda: demonstrations_from_bags([good], "/tool_pose"), "at least 2 are needed"),
        (lambda: demonstrations_from_bags([good, good], "/tool_pose"), "two bags are named 'good'"),
    ]
    (tmp_path / "notabag").mkdir()
    cases.append((lambda: read_bag_poses(tmp_path / "notabag", "/tool_pose"), "not a readable rosbag2"))
    for call, message in cases:
        with pytest.raises((ValueError, FileNotFoundError), match=message) as info:
            call()
        assert "\n" not in str(info.value)


def test_cli_from_bags_to_a_trained_model(tmp_path, capsys):
    demos = _demo(seed=1, n=6)
    bags = [
        str(write_pose_bag(tmp_path / f"demo{i}", t, x, storage=StoragePlugin.MCAP)) for i, (t, x) in enumerate(demos)
    ]
    out = tmp_path / "demos.parquet"
    assert main(["demos", "--from-bag", *bags, "--topic", "/tool_pose", "--out", str(out), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert stats["n_demos"] == 6
    df = pd.read_parquet(out)
    assert df["demo"].nunique() == 6 and list(df.columns) == ["demo", "t", "x", "y", "z", "roll", "pitch", "yaw"]
    model = tmp_path / "model.npz"
    assert main(["train", "--demos", str(out), "-K", "3", "--out", str(model), "--json"]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["n_demos"] == 6 and np.isfinite(info["log_likelihood"]) and model.is_file()


def test_cli_bag_errors_are_one_line(tmp_path, capsys):
    (t, x), _ = _demo()
    bag = str(write_pose_bag(tmp_path / "a", t, x))
    assert main(["demos", "--from-bag", bag, "--topic", "/nope", "--out", str(tmp_path / "d.csv")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("duallqr demos: error:") and "no topic /nope" in err and "\n" not in err
    with pytest.raises(SystemExit) as exc:
        main(["demos", "--from-bag", bag, "--out", str(tmp_path / "d.csv")])
    assert exc.value.code == 2 and "--topic" in capsys.readouterr().err


def test_without_the_ros_extra_the_cli_names_it(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    assert main(["demos", "--from-bag", str(tmp_path), "--topic", "/p", "--out", str(tmp_path / "d.csv")]) == 1
    err = capsys.readouterr().err.strip()
    assert "pip install 'drake_duallqr[ros]'" in err and "\n" not in err


def test_learning_and_bags_do_not_import_pydrake():
    import subprocess
    import sys

    code = "import sys, drake_duallqr.learning.bags, drake_duallqr.ur5e.servoj; print('pydrake' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def test_bags_of_simulated_runs_give_back_a_working_model(tmp_path, capsys):
    """The robot round trip: the tool pose of simulated runs (the shipped model reaching
    six goals) recorded as bags, converted with demos --from-bag, trained, and the new
    model simulated against an oscillating target."""
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    station = Rig(preset("paper"))
    bags = []
    for goal in ("central", "x+", "y+", "y-", "z+", "yaw-"):
        run = station.run(Run(goal=goal, axis="none", amplitude="none"))
        assert run.metrics["accuracy"] == 1.0
        bags.append(str(write_pose_bag(tmp_path / f"run_{goal}", run.t, run.x_WE, storage=StoragePlugin.MCAP)))
    demos, model = tmp_path / "demos.parquet", tmp_path / "model.npz"
    assert main(["demos", "--from-bag", *bags, "--topic", "/tool_pose", "--out", str(demos), "--quiet"]) == 0
    assert pd.read_parquet(demos)["demo"].nunique() == 6
    assert main(["train", "--demos", str(demos), "-K", "4", "--out", str(model), "--quiet"]) == 0
    capsys.readouterr()
    trained = Rig(preset("paper", model=str(model)))
    for goal, axis, level in (("central", "x", "low"), ("y+", "none", "none")):
        result = trained.run(Run(goal=goal, axis=axis, amplitude=level))
        assert result.status == "ok" and result.metrics["accuracy"] >= 0.88, (goal, axis, result.metrics)
