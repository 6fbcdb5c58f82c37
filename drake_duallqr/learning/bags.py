"""Demonstrations from rosbag2 files (sqlite3 or MCAP), read with ``rosbags`` (the ``ros``
extra; no ROS install). One bag is one demonstration.

Two ways to find the end-effector pose in a bag:

* a ``geometry_msgs/msg/PoseStamped`` topic (``topic="/tool_pose"``); with ``frame``
  given, every message's ``header.frame_id`` must be that frame;
* a TF pair (``frame="base_link"``, ``topic="tool0"``: the child frame): the chain from
  ``frame`` to the child through ``/tf`` and ``/tf_static`` (``tf2_msgs/msg/TFMessage``),
  composed at every ``/tf`` message that moves a link of the chain.

Message stamps (``header.stamp``) are the time axis where set, else the bag's receive
time. Poses are sorted by time (repeated stamps dropped), angles unwrapped, and resampled
linearly at ``rate_hz`` into the demonstration table of :mod:`drake_duallqr.learning.demos`
(columns ``demo, t, x, y, z, roll, pitch, yaw``; ``demo`` the bag's name). Poses are taken
in the bag's frame: record in the robot's ``base_link`` (the project's world).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr.learning.demos import COLUMNS, MIN_SAMPLES, POSE_COLUMNS, validate_demonstration_table
from drake_duallqr.limits import MAX_DEMOS, MAX_GENERATED_SAMPLES
from drake_duallqr.poses import matrix_to_rpy, unwrap_pose_angles

__all__ = ["POSE_STAMPED", "TF_MESSAGE", "read_bag_poses", "demonstrations_from_bags"]

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
TF_TOPICS = ("/tf", "/tf_static")


def _rosbags():
    from drake_duallqr._extras import require

    rosbag2 = require("rosbags.rosbag2", "ros", "reading rosbag2 files")
    typesys = require("rosbags.typesys", "ros", "reading rosbag2 files")
    return rosbag2, typesys


def _stamp(msg, bag_ns: int) -> float:
    s = msg.header.stamp
    return s.sec + 1e-9 * s.nanosec if (s.sec or s.nanosec) else 1e-9 * bag_ns


def _transform(translation, q, where: str) -> np.ndarray:
    """``X`` (4, 4) of a ROS translation and quaternion (x, y, z, w)."""
    from scipy.spatial.transform import Rotation

    quat = np.array([q.x, q.y, q.z, q.w], dtype=float)
    if not (np.all(np.isfinite(quat)) and np.linalg.norm(quat) > 1e-9):
        raise ValueError(f"{where}: the orientation quaternion is zero or not finite")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quat).as_matrix()
    T[:3, 3] = translation.x, translation.y, translation.z
    return T


def _open(bag: Path, rosbag2):
    if not bag.exists():
        raise FileNotFoundError(f"bag not found: {bag}")
    directory = bag.parent if bag.is_file() else bag  # a bag's .db3 / .mcap file names its folder
    try:
        reader = rosbag2.Reader(directory)
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, FileNotFoundError, ... for what is not a bag
        raise ValueError(
            f"{bag}: not a readable rosbag2 ({type(exc).__name__}: {(str(exc).splitlines() or [''])[0]})"
        ) from None
    return reader


def _deserializer(reader, typesys):
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    return lambda raw, conn: store.deserialize_cdr(raw, conn.msgtype)


def _pose_topic(reader, deserialize, bag, topic, frame):
    conns = [c for c in reader.connections if c.topic == topic]
    wrong = {c.msgtype for c in conns} - {POSE_STAMPED}
    if wrong:
        raise ValueError(
            f"{bag}: topic {topic} has type {', '.join(sorted(wrong))}; expected {POSE_STAMPED} (or a TF child frame with --frame)"
        )
    times, poses = [], []
    for conn, ns, raw in reader.messages(connections=conns):
        msg = deserialize(raw, conn)
        if frame is not None and msg.header.frame_id.lstrip("/") != frame.lstrip("/"):
            raise ValueError(f"{bag}: {topic} is in frame {msg.header.frame_id!r}, not {frame!r}")
        times.append(_stamp(msg, ns))
        poses.append(_transform(msg.pose.position, msg.pose.orientation, f"{bag}: {topic} at t = {times[-1]:.3f} s"))
    return times, poses


def _tf_chain(reader, deserialize, bag, child, frame):
    conns = [c for c in reader.connections if c.topic in TF_TOPICS]
    if not conns:
        topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise ValueError(f"{bag}: no topic {child} and no /tf to find frame {child!r} in {frame!r} (topics: {topics})")
    wrong = {c.msgtype for c in conns} - {TF_MESSAGE}
    if wrong:
        raise ValueError(f"{bag}: /tf has type {', '.join(sorted(wrong))}; expected {TF_MESSAGE}")
    child, frame = child.lstrip("/"), frame.lstrip("/")
    edges = {}  # child -> (parent, X_parent_child)
    times, poses = [], []
    for conn, ns, raw in reader.messages(connections=conns):
        msg = deserialize(raw, conn)
        moved = set()
        for tr in msg.transforms:
            name = tr.child_frame_id.lstrip("/")
            edges[name] = (
                tr.header.frame_id.lstrip("/"),
                _transform(tr.transform.translation, tr.transform.rotation, f"{bag}: /tf {name}"),
            )
            moved.add(name)
            stamp = _stamp(tr, ns)
        if conn.topic == "/tf_static" or not moved:
            continue
        # Walk from the child up to the base frame (a TF tree has one parent per frame).
        X, name, chain = np.eye(4), child, set()
        while name != frame and name in edges and name not in chain:
            chain.add(name)
            parent, X_pc = edges[name]
            X = X_pc @ X
            name = parent
        if name == frame and chain & moved:
            times.append(stamp)
            poses.append(X)
    if not poses:
        known = ", ".join(sorted(edges)) or "none"
        raise ValueError(f"{bag}: /tf has no chain from {frame!r} to {child!r} (frames: {known})")
    return times, poses


def read_bag_poses(bag, topic: str, frame: str | None = None):
    """``(t (T,) s, x (T, 6))`` of the tool in one bag, sorted, stamps unique, angles unwrapped."""
    rosbag2, typesys = _rosbags()
    bag = Path(bag)
    if not isinstance(topic, str) or not topic:
        raise ValueError("a bag's pose topic (or TF child frame) must be given (--topic)")
    reader = _open(bag, rosbag2)
    try:
        deserialize = _deserializer(reader, typesys)
        if any(c.topic == topic for c in reader.connections):
            times, poses = _pose_topic(reader, deserialize, bag, topic, frame)
        elif frame is not None:
            times, poses = _tf_chain(reader, deserialize, bag, topic, frame)
        else:
            topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
            raise ValueError(
                f"{bag}: no topic {topic} (topics: {topics}); for a TF pair give the base frame with --frame"
            )
    finally:
        reader.close()
    t = np.asarray(times, dtype=float)
    order = np.argsort(t, kind="stable")
    t = t[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    T = np.stack(poses)[order][keep]
    t = t[keep]
    if len(t) < MIN_SAMPLES:
        raise ValueError(f"{bag}: {len(t)} poses on {topic}; at least {MIN_SAMPLES} are needed for a demonstration")
    x = np.concatenate([T[:, :3, 3], matrix_to_rpy(T[:, :3, :3])], axis=1)
    return t, unwrap_pose_angles(x)


def resampling_grid(t_end: float, rate_hz: float) -> np.ndarray:
    """Times ``0, 1/rate, 2/rate, ...`` and then ``t_end`` itself, so a resampled
    demonstration ends at its recorded final pose (the grasp pose its end frame learns
    from). Grid points within half a step of ``t_end`` give way to it, so the last step
    lies between half a step and one and a half. (``arange(0, t_end + step / 2, step)`` kept
    where ``<= t_end`` lost the last pose whenever ``t_end`` was off the grid, and to
    rounding even when it was on it: 200 poses at 20 Hz ended at 9.9 s, not 9.95 s.)"""
    step = 1.0 / rate_hz
    n = int(np.floor(t_end / step + 0.5))  # the points k * step with k * step < t_end - step / 2
    grid = np.arange(n) * step
    return np.append(grid[grid < t_end - 0.5 * step], t_end)


def demonstrations_from_bags(bags, topic: str, frame: str | None = None, rate_hz: float = 20.0) -> pd.DataFrame:
    """The demonstration table (:data:`~drake_duallqr.learning.demos.COLUMNS`) of ``bags``,
    one demonstration each, resampled at ``rate_hz`` (t from 0 in each)."""
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"resampling rate must be positive (Hz), got {rate_hz}")
    bags = list(bags)
    if len(bags) > MAX_DEMOS:  # one bag is one demonstration
        raise ValueError(f"{len(bags):,} bags; at most {MAX_DEMOS:,} demonstrations are read (limits.MAX_DEMOS)")
    frames, labels, total = [], set(), 0
    for bag in bags:
        t, x = read_bag_poses(bag, topic, frame)
        t = t - t[0]
        total += int(t[-1] * rate_hz) + 2
        if total > MAX_GENERATED_SAMPLES:  # before the grid is made: hours of poses at a high rate
            raise ValueError(
                f"{bag}: the bags so far resample to more than {MAX_GENERATED_SAMPLES:.0e} samples at {rate_hz:g} Hz "
                f"(limits.MAX_GENERATED_SAMPLES); resample at a lower --rate"
            )
        grid = resampling_grid(t[-1], rate_hz)
        if len(grid) < MIN_SAMPLES:
            raise ValueError(
                f"{bag}: {t[-1]:.3f} s of poses give {len(grid)} samples at {rate_hz:g} Hz; at least {MIN_SAMPLES} are needed"
            )
        label = Path(bag).name if Path(bag).is_dir() else Path(bag).parent.name
        if label in labels:
            raise ValueError(f"two bags are named {label!r}: one bag is one demonstration, name them apart")
        labels.add(label)
        columns = {c: np.interp(grid, t, x[:, i]) for i, c in enumerate(POSE_COLUMNS)}
        frames.append(pd.DataFrame({"demo": label, "t": grid, **columns}))
    if not frames:
        raise ValueError("no bags given")
    return validate_demonstration_table(pd.concat(frames, ignore_index=True)[COLUMNS], "bags")
