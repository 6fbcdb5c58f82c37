"""Apple-pose sources: the pendulum against its closed form, stream sampling and ages,
log replay and its errors, NatNet frames through natnet's own types, calibration, specs."""

import math
import sys

import numpy as np
import pandas as pd
import pytest

from drake_duallqr._extras import MissingExtraError
from drake_duallqr.drivers.apple_sources import PendulumApple, ReplayApple, parse_apple_spec
from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.drivers.natnet_apple import NatNetApple, load_calibration
from drake_duallqr.models import APPLE_ROD_LENGTH
from drake_duallqr.poses import compose_pose, relative_pose

REST = np.array([0.5, -0.2, 0.4, 0.0, 0.0, 0.3])


def test_small_swing_is_the_damped_linear_oscillator():
    theta0 = 0.001  # the nonlinear frequency shift (theta0^2 / 16) is then below 1e-7
    apple = PendulumApple(REST, amplitude=theta0, clock=SimulatedClock())
    w0, a = apple.omega, apple.decay
    wd = math.sqrt(w0**2 - a**2)
    for t in np.linspace(0.0, 30.0, 61):
        closed = theta0 * math.exp(-a * t) * (math.cos(wd * t) + a / wd * math.sin(wd * t))
        assert apple.angle(t) == pytest.approx(closed, abs=1e-5 * theta0)
    # A compound pendulum of ~0.34 m swings at about 0.85 Hz; the amplitude's time constant ~12 s.
    assert 2 * math.pi / w0 == pytest.approx(1.17, abs=0.02) and 1 / a == pytest.approx(12.0, rel=0.1)


def test_swing_is_along_the_target_x_axis_from_an_extreme():
    apple = PendulumApple(REST, clock=SimulatedClock())
    x0 = relative_pose(REST, apple.pose_at(0.0))
    # Released at 0.3 rad: 0.1 m along -X_T (the rod length is 0.1 / sin 0.3), no Y motion, pitch 0.3.
    np.testing.assert_allclose(x0, [-0.1, 0.0, APPLE_ROD_LENGTH * (1 - math.cos(0.3)), 0.0, 0.3, 0.0], atol=1e-12)
    half = relative_pose(REST, apple.pose_at(math.pi / apple.omega))  # about half a period later
    assert half[0] > 0.09 and abs(half[1]) < 1e-12


def test_stream_sampling_rate_and_latency_give_the_age():
    clock = SimulatedClock()
    apple = PendulumApple(REST, rate=100.0, latency=0.02, clock=clock)
    apple.start()
    assert apple.latest() is None  # nothing has arrived yet
    for t in np.arange(0.02, 1.0, 0.0037):
        clock.sleep_until(t)
        pose = apple.latest()
        assert 0.02 - 1e-9 <= pose.age < 0.03 + 1e-9
        np.testing.assert_allclose(pose.x_WT, apple.pose_at(pose.stamp))


def test_latest_before_start_is_an_error():
    with pytest.raises(RuntimeError, match="start"):
        PendulumApple(REST, clock=SimulatedClock()).latest()


def _log(tmp_path, suffix=".csv", **override):
    t = np.arange(0.0, 1.0, 0.01) + 100.0
    df = pd.DataFrame(
        {
            "t": t,
            "x": 0.5 + 0.1 * np.sin(t),
            "y": -0.2,
            "z": 0.4,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": np.linspace(3.1, 3.2, t.size),
        }
    )
    for k, v in override.items():
        df[k] = v
    path = tmp_path / f"log{suffix}"
    df.to_parquet(path) if suffix == ".parquet" else df.to_csv(path, index=False)
    return path, df


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_replay_plays_the_log_against_the_clock(tmp_path, suffix):
    path, df = _log(tmp_path, suffix)
    clock = SimulatedClock(5.0)
    apple = ReplayApple(path, clock=clock)
    apple.start()
    pose = apple.latest()
    np.testing.assert_allclose(pose.x_WT, df.iloc[0, 1:].to_numpy(dtype=float))
    assert pose.age == 0.0
    clock.sleep_until(5.0 + 0.555)
    pose = apple.latest()
    np.testing.assert_allclose(pose.x_WT[0], df["x"].iloc[55])
    assert pose.age == pytest.approx(0.005)
    clock.sleep_until(5.0 + 3.0)  # past the end: the last pose, ageing
    pose = apple.latest()
    assert pose.age == pytest.approx(3.0 - 0.99)
    # Angles across +-pi stay continuous (unwrapped) and interpolate.
    assert apple.pose_at(10.0)[5] == pytest.approx(3.2)


@pytest.mark.parametrize(
    "override, message",
    [
        ({"z": np.nan}, "column 'z' has a missing"),
        ({"t": 1.0}, "t is not increasing"),
    ],
)
def test_bad_logs_raise_one_line(tmp_path, override, message):
    path, _ = _log(tmp_path, **override)
    with pytest.raises(ValueError, match=message):
        ReplayApple(path)


def test_bad_log_files(tmp_path):
    path = tmp_path / "a.csv"
    pd.DataFrame({"t": [0, 1], "x": [0, 0]}).to_csv(path, index=False)
    with pytest.raises(ValueError, match="missing columns y, z, roll, pitch, yaw"):
        ReplayApple(path)
    (tmp_path / "a.txt").write_text("t,x\n")
    with pytest.raises(ValueError, match="unsupported type"):
        ReplayApple(tmp_path / "a.txt")
    with pytest.raises(FileNotFoundError):
        ReplayApple(tmp_path / "none.csv")


def _frame(natnet, bodies, number=1, timestamp=0.0):
    suffix = natnet.FrameSuffix(0, 0, timestamp, None, None, None, 0, False, False)
    return natnet.DataFrame(natnet.FramePrefix(number), (), (), tuple(bodies), (), (), (), (), (), suffix)


def test_natnet_rigid_body_through_the_calibration():
    natnet = pytest.importorskip("natnet", reason="the robot extra")  # installed by .ci/run
    clock = SimulatedClock()
    # Motive is Y-up: the mocap frame M has +Y_M up = +Z_W; X_W_M = Rx(pi/2), offset 1 m along X_W.
    X_W_M = np.array([1.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0])
    X_B_T = np.array([0.0, 0.0, 0.04, 0.0, 0.0, 0.0])
    client = natnet.NatNetClient()  # not connected: frames are fed through its own event
    source = NatNetApple("127.0.0.1", "apple", X_W_M=X_W_M, X_B_T=X_B_T, latency=0.005, clock=clock, client=client)
    super(NatNetApple, source).start()  # the time origin only: no socket
    assert source.latest() is None
    desc = natnet.RigidBodyDescription("apple", 7, -1, (0.0, 0.0, 0.0), None, ())
    client.on_data_description_received_event.call(natnet.DataDescriptions((), (desc,), (), (), (), (), ()))
    q = (0.0, math.sin(0.25), 0.0, math.cos(0.25))  # (qx, qy, qz, qw): 0.5 rad about Y_M (up)
    other = natnet.RigidBody(3, (9.0, 9.0, 9.0), (0.0, 0.0, 0.0, 1.0), None, True, 0.0)
    apple = natnet.RigidBody(7, (0.2, 1.5, -0.3), q, None, True, 0.0)
    clock.sleep_until(0.5)
    client.on_data_frame_received_event.call(_frame(natnet, [other, apple]))
    clock.sleep_until(0.52)
    pose = source.latest()
    expected = compose_pose(compose_pose(X_W_M, [0.2, 1.5, -0.3, 0.0, 0.5, 0.0]), X_B_T)
    np.testing.assert_allclose(pose.x_WT, expected, atol=1e-12)
    np.testing.assert_allclose(pose.x_WT[:3], [1.2, 0.3, 1.5 + 0.0], atol=0.05)  # up is +Z_W
    assert pose.age == pytest.approx(0.025) and pose.stamp == pytest.approx(0.5)
    lost = natnet.RigidBody(7, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), None, False, 0.0)
    client.on_data_frame_received_event.call(_frame(natnet, [lost], number=2))  # tracking lost: ignored
    np.testing.assert_allclose(source.latest().x_WT, expected, atol=1e-12)
    assert source.newest_frame == 2 and source.rejected == 0


def test_natnet_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "natnet", None)
    with pytest.raises(MissingExtraError, match=r"drake_duallqr\[robot\]"):
        NatNetApple("127.0.0.1", "apple")


def test_calibration_file(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_text("X_W_M: [1, 0, 0, 1.5707963, 0, 0]\n")
    cal = load_calibration(path)
    np.testing.assert_allclose(cal["X_W_M"], [1, 0, 0, 1.5707963, 0, 0])
    np.testing.assert_array_equal(cal["X_B_T"], np.zeros(6))
    path.write_text("X_W_M: [1, 0]\n")
    with pytest.raises(ValueError, match="X_W_M must be a pose"):
        load_calibration(path)
    path.write_text("X_WM: [1, 0, 0, 0, 0, 0]\n")
    with pytest.raises(ValueError, match="unknown keys X_WM"):
        load_calibration(path)


def test_apple_specs():
    assert parse_apple_spec("sim") == ("sim",)
    assert parse_apple_spec("replay:runs/a.csv") == ("replay", "runs/a.csv")
    assert parse_apple_spec("natnet:192.168.1.5,apple") == ("natnet", "192.168.1.5", "apple")
    assert parse_apple_spec("natnet:192.168.1.5") == ("natnet", "192.168.1.5", None)
    for bad in ("", "replay:", "natnet:", "optitrack:1.2.3.4"):
        with pytest.raises(ValueError, match="expected sim, replay:FILE or natnet:SERVER"):
            parse_apple_spec(bad)


def test_natnet_frames_never_go_back_and_late_ones_age():
    natnet = pytest.importorskip("natnet", reason="the robot extra")
    clock = SimulatedClock(100.0)
    client = natnet.NatNetClient()
    source = NatNetApple("127.0.0.1", 7, clock=clock, client=client)
    super(NatNetApple, source).start()

    def feed(number, x, stamp):
        rb = natnet.RigidBody(7, (x, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), None, True, 0.0)
        client.on_data_frame_received_event.call(_frame(natnet, [rb], number, stamp))

    for k in range(10):  # on time: 1 ms after Motive's stamp (other clock: +50 s)
        clock.sleep_until(100.0 + k / 240 + 0.001)
        feed(k + 1, k, 50.0 + k / 240)
    assert source.latest().age == pytest.approx(0.0)
    feed(5, -1.0, 50.0 + 4 / 240)  # old and repeated frames are dropped
    feed(10, -1.0, 50.0 + 9 / 240)
    assert source.latest().x_WT[0] == 9.0 and source.rejected == 2
    clock.sleep_until(100.0 + 10 / 240 + 0.201)  # frame 11 arrives 0.2 s late
    feed(11, 10.0, 50.0 + 10 / 240)
    pose = source.latest()
    assert pose.x_WT[0] == 10.0 and pose.age == pytest.approx(0.2, abs=1e-4)
    clock.sleep_until(clock.now() + 0.004)  # then on time again: the excess goes
    feed(12, 11.0, clock.now() - 50.0 - 0.001)  # (the late frame did not raise the floor)
    assert source.latest().age == pytest.approx(0.0, abs=1e-4)
    clock.sleep_until(clock.now() + 3.0)  # Motive restarted: numbers and stamps from zero
    for k in range(3):
        feed(k + 1, 20.0 + k, k / 240)
    pose = source.latest()
    assert pose.x_WT[0] == 22.0 and source.newest_frame == 3 and pose.age == pytest.approx(0.0)


def test_natnet_chooses_unicast_for_a_loopback_server():
    pytest.importorskip("natnet", reason="the robot extra")
    local = NatNetApple("127.0.0.12", "apple")
    assert (local.use_multicast, local.local_address) == (False, "127.0.0.1")
    assert local._client.use_multicast is False and local._client.local_ip_address == "127.0.0.1"
    remote = NatNetApple("192.168.1.5", "apple")
    assert (remote.use_multicast, remote.local_address) == (True, "0.0.0.0")
    assert NatNetApple("192.168.1.5", use_multicast=False, local_address="192.168.1.7").use_multicast is False
