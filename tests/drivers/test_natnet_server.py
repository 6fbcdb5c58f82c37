"""The NatNet emulator against the REAL natnet client (through NatNetApple) over loopback:
connection and server info, model definitions, the 240 Hz stream following the pendulum
law, the mocap frame and its calibration, and every injected fault as the driver sees it."""

import math
import random
import threading
import time

import numpy as np
import pytest

pytest.importorskip("natnet", reason="the robot extra")  # installed by .ci/run

from drake_duallqr.drivers.apple_sources import PendulumApple, parse_apple_spec
from drake_duallqr.drivers.natnet_apple import NatNetApple, load_calibration
from drake_duallqr.drivers.natnet_server import (
    MARKERS,
    MOTIVE_Y_UP,
    NATNET_VERSION,
    NatNetServerEmulator,
    serve,
)
from drake_duallqr.drivers.safety import StalePoseWatchdog

REST = np.array([0.6, -0.1, 0.5, 0.0, 0.0, 0.2])
ANGLE = 0.3


def _server(index, **kwargs):
    """A server on 127.0.0.<10 + index>, or on a random loopback address if that one's
    ports are taken (other worktrees may run these tests at the same time)."""
    epoch = kwargs.pop("epoch", time.time())
    hosts = [f"127.0.0.{10 + index}"] + [
        f"127.{random.randint(100, 250)}.{random.randint(1, 250)}.{random.randint(1, 250)}" for _ in range(5)
    ]
    for host in hosts:
        try:
            return NatNetServerEmulator(host, apple=(REST, ANGLE, epoch), max_seconds=30.0, **kwargs)
        except OSError:
            continue
    raise OSError("no free loopback address for the NatNet emulator")


@pytest.fixture
def servers():
    started, sources = [], []

    def make(index, connect=True, body="apple", source_kwargs=None, **kwargs):
        server = _server(index, **kwargs)
        started.append(server)
        kind = parse_apple_spec(f"natnet:{server.host},{body}")  # as --apple natnet:HOST,apple
        source = NatNetApple(kind[1], kind[2], **(source_kwargs or {}))
        sources.append(source)
        if connect:
            source.start(timeout=3.0)
        return server, source

    yield make
    for source in sources:
        source.close()
    for server in started:
        server.stop()
        assert not server._thread.is_alive()


def _wait(condition, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.005)
    return False


def _ages(source, seconds):
    """``latest().age`` every 5 ms for ``seconds`` s."""
    ages, deadline = [], time.monotonic() + seconds
    while time.monotonic() < deadline:
        ages.append(source.latest().age)
        time.sleep(0.005)
    return np.array(ages)


def _expected(server, number):
    """The pendulum pose the server streamed in frame ``number``."""
    return PendulumApple(REST, ANGLE).pose_at(server.t0 + number / server.rate_hz - server.latency - server.epoch)


def _pose_and_frame(source):
    for _ in range(50):
        n = source.pose_frame
        pose = source.latest()
        if source.pose_frame == n:
            return pose, n
    raise AssertionError("pose and frame number never read consistently")


def test_connect_server_info_and_model_definition(servers):
    server, source = servers(0)
    info = source.server_info
    assert info.application_name == "Motive" and info.nat_net_protocol_version.components == NATNET_VERSION
    assert source.use_multicast is False  # loopback: unicast
    assert _wait(lambda: source.names == {"apple": 1})
    assert _wait(lambda: source.latest() is not None)
    stats = server.stats()
    assert stats["connects"] == 1 and stats["modeldefs"] == 1 and stats["clients"] == 1


def test_frames_at_240_hz_follow_the_pendulum(servers):
    server, source = servers(1)
    arrivals = []
    source._client.on_data_frame_received_event.handlers.append(lambda f: arrivals.append((time.monotonic(), f)))
    assert _wait(lambda: source.latest() is not None)
    time.sleep(1.2)
    t = np.array([a for a, _ in arrivals])
    window = t[(t >= t[0] + 0.1) & (t < t[0] + 1.1)]
    rate = len(window) / 1.0
    print(f"NatNet frames received: {rate:.1f} Hz over 1 s")
    assert 150.0 < rate < 300.0
    pendulum = PendulumApple(REST, ANGLE)
    for _, frame in arrivals[::20]:
        (rb,) = frame.rigid_bodies
        t_frame = frame.suffix.stamp_camera_mid_exposure / 1e9 - server.epoch  # the frame's time, pendulum clock
        expected = pendulum.pose_at(t_frame)
        np.testing.assert_allclose(rb.pos, expected[:3], atol=2e-6)
        assert rb.tracking_valid and frame.suffix.timestamp == pytest.approx(frame.prefix.frame_number / 240.0)
        assert frame.suffix.stamp_transmit - frame.suffix.stamp_camera_mid_exposure == pytest.approx(
            server.latency * 1e9, abs=2
        )
    numbers = [f.prefix.frame_number for _, f in arrivals]
    assert numbers == sorted(numbers) and source.rejected == 0
    pose, n = _pose_and_frame(source)
    np.testing.assert_allclose(pose.x_WT, _expected(server, n), atol=2e-6)
    # Fresh (since receipt: Motive's own latency is NatNetApple's ``latency`` argument);
    # waited for, as a loaded machine may delay one frame's thread.
    assert _wait(lambda: source.latest().age < 0.05, timeout=1.0)


def test_mocap_frame_and_calibration_file(servers, tmp_path):
    X_B_T = np.array([0.0, 0.0, 0.04, 0.0, 0.0, 0.0])
    server = _server(2, X_W_M=MOTIVE_Y_UP + [1.0, 0.0, 0.0, 0, 0, 0], X_B_T=X_B_T)
    path = tmp_path / "cal.yaml"
    server.write_calibration(path)
    source = NatNetApple(server.host, "apple", **load_calibration(path))
    raw = []
    source._client.on_data_frame_received_event.handlers.append(lambda f: raw.append(f.rigid_bodies[0].pos))
    try:
        source.start(timeout=3.0)
        assert _wait(lambda: source.pose_frame is not None)
        pose, n = _pose_and_frame(source)
        np.testing.assert_allclose(pose.x_WT, _expected(server, n), atol=2e-6)
        # Motive is Y-up: the apple's height (world z ~0.5 m) is the mocap y.
        assert abs(raw[-1][1] - 0.5) < 0.1 and abs(raw[-1][2]) < 0.2
    finally:
        source.close()
        server.stop()


def test_stall_ages_the_pose_until_the_watchdog_stops(servers):
    server, source = servers(3)
    assert _wait(lambda: source.latest() is not None)
    watchdog, decisions = StalePoseWatchdog(max_age=0.1, max_stale=0.3), []
    server.inject("stall:0.6")
    deadline = time.monotonic() + 0.55
    ages = []
    while time.monotonic() < deadline:
        ages.append(source.latest().age)
        decisions.append(watchdog.check(ages[-1], time.monotonic()))
        time.sleep(0.005)
    assert max(ages) > 0.45 and np.all(np.diff(ages[5:]) > 0)  # growing
    assert "hold" in decisions and decisions[-1] == "stop"
    assert _wait(lambda: source.latest().age < 0.05, timeout=1.0)  # streaming again


@pytest.mark.parametrize("index, fault", [(4, "lose_body"), (5, "missing_body")])
def test_lost_body_ages_the_pose_while_frames_still_arrive(servers, index, fault):
    server, source = servers(index)
    assert _wait(lambda: source.latest() is not None)
    before = source.newest_frame
    server.inject(f"{fault}:0.5")
    ages = _ages(source, 0.4)
    assert ages.max() > 0.3 and source.newest_frame > before + 50  # frames, no pose
    assert _wait(lambda: source.latest().age < 0.05, timeout=1.0)


def test_late_frames_show_in_the_age(servers):
    server, source = servers(6)
    assert _wait(lambda: source.latest() is not None)
    time.sleep(0.3)  # the quickest frame so far sets the delay floor
    server.inject("late:0.2", duration=0.9)
    time.sleep(0.35)
    late = _ages(source, 0.3)
    assert np.all(late > 0.18) and np.all(late < 0.3), (late.min(), late.max())
    pose, n = _pose_and_frame(source)
    np.testing.assert_allclose(pose.x_WT, _expected(server, n), atol=2e-6)  # a late frame, its own pose
    assert _wait(lambda: source.latest().age < 0.05, timeout=1.5)


def test_out_of_order_frames_never_move_the_pose_back(servers):
    server, source = servers(7)
    received = []
    source._client.on_data_frame_received_event.handlers.append(lambda f: received.append(f.prefix.frame_number))
    assert _wait(lambda: source.latest() is not None)
    server.inject("out_of_order:0.6")
    seen = []
    deadline = time.monotonic() + 0.6
    while time.monotonic() < deadline:
        pose, n = _pose_and_frame(source)
        seen.append(n)
        np.testing.assert_allclose(pose.x_WT, _expected(server, n), atol=2e-6)
        time.sleep(0.003)
    assert np.any(np.diff(received) < 0)  # the client did get them shuffled and old
    assert np.all(np.diff(seen) >= 0) and source.rejected > 20
    assert _wait(lambda: source.latest().age < 0.05, timeout=1.0)


def test_dropped_connect_is_retried(servers):
    server, source = servers(8, connect=False)
    server.inject("drop_command")
    with pytest.raises(ConnectionError, match="no NatNet server answered"):
        source.start(timeout=0.5)
    server.clear()
    server.inject("drop_command:0.8")
    t = time.monotonic()
    source.start(timeout=3.0)
    assert time.monotonic() - t > 0.7 and server.stats()["connects"] == 1 and server.stats()["dropped_commands"] >= 2
    assert _wait(lambda: source.latest() is not None)


def test_dropped_model_definition_is_requested_again(servers):
    server, source = servers(9, connect=False)
    server.inject("drop_modeldef:0.5")
    source.start(timeout=3.0)
    time.sleep(0.3)
    assert source.names == {} and source.latest() is None  # body "apple" unknown: no pose (stale)
    assert _wait(lambda: source.latest() is not None, timeout=2.5)
    assert server.stats()["modeldefs"] == 1 and server.stats()["dropped_commands"] >= 1


def test_fault_by_natnet_request_and_bad_arguments(servers):
    server, source = servers(10)
    assert source._client.send_command("Emulator,stall:0.3") > 0
    assert _wait(lambda: server.active("stall"), timeout=1.0)
    server.clear()
    server.inject("lose_body:0.2", at=server.now() + 0.3)  # at a time: seconds since the start
    assert not server.active("lose_body")
    assert _wait(lambda: server.active("lose_body"), timeout=1.0)
    assert _wait(lambda: not server.active("lose_body"), timeout=1.0)
    with pytest.raises(ValueError, match="loopback"):
        NatNetServerEmulator("192.168.1.5", start=False)
    with pytest.raises(ValueError, match="unknown NatNet fault"):
        server.inject("explode")
    with pytest.raises(ValueError, match="late needs"):
        server.inject("late")


def test_serve_is_bounded():
    result = {}
    host = "127.0.0.21"
    thread = threading.Thread(
        target=lambda: result.update(serve(host, (REST, ANGLE, time.time()), max_seconds=0.5, log=lambda *_: None))
    )
    t = time.monotonic()
    thread.start()
    thread.join(5.0)
    assert not thread.is_alive() and time.monotonic() - t < 3.0
    assert result["ticks"] > 0.3 * 240 and math.isfinite(result["seconds"])


def test_packets_are_exactly_what_the_client_parses():
    import natnet
    from natnet.packet_buffer import PacketBuffer

    from drake_duallqr.drivers.natnet_packets import (
        frame_packet,
        model_definition_packet,
        server_info_packet,
    )

    version = natnet.Version(*NATNET_VERSION)
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    for valid, present in [(True, True), (False, True), (True, False)]:
        data = frame_packet(77, "apple", 3, T, MARKERS, 1.5, 10, 20, 30, 3661.5, valid, present)
        buf = PacketBuffer(data)
        assert buf.read("<HH") == (7, len(data) - 4)
        frame = natnet.DataFrame.read_from_buffer(buf, version)
        assert buf.pointer == len(data) - 4  # all but the int32 end-of-data tag
        assert frame.prefix.frame_number == 77 and len(frame.rigid_bodies) == int(present)
        assert frame.suffix.timecode == 1 << 24 | 1 << 16 | 1 << 8 | 15 and frame.suffix.stamp_transmit == 30
        if present:
            assert frame.rigid_bodies[0].tracking_valid is valid
            np.testing.assert_allclose(frame.rigid_bodies[0].pos, [0.1, 0.2, 0.3] if valid else [0, 0, 0], atol=1e-7)
    data = model_definition_packet("apple", 3, MARKERS)
    buf = PacketBuffer(data)
    buf.read("<HH")
    (desc,) = natnet.DataDescriptions.read_from_buffer(buf, version).rigid_bodies
    assert buf.pointer == len(data) and (desc.name, desc.id_num, len(desc.markers)) == ("apple", 3, 4)
    data = server_info_packet(1511)
    assert len(data) == 4 + 256 + 8 + 8 + 2 + 1 + 4
    info = natnet.ServerInfo.read_from_buffer(PacketBuffer(data[4:]), None)
    assert (info.application_name, info.server_version.components) == ("Motive", (2, 3, 0, 0))
