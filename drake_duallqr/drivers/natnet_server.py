"""A loopback NatNet server: the Motive side of OptiTrack's NatNet protocol, streaming the
pendulum apple as a rigid body, so that the *real* ``natnet`` client (PyPI ``natnet``
0.3.0, the one :class:`~drake_duallqr.drivers.natnet_apple.NatNetApple` wraps) can be
tested without Motive, and faults injected. numpy (and scipy, for the pendulum) only.

Facts (byte layout and sources: :mod:`~drake_duallqr.drivers.natnet_packets`):

* ports on the one loopback address (127.0.0.0/8 only): commands UDP 1510 (NAT_CONNECT 0
  -> NAT_SERVERINFO 1, NAT_REQUEST_MODELDEF 4 -> NAT_MODELDEF 5, NAT_REQUEST 2 ->
  NAT_RESPONSE 3 with an ``int32``, NAT_KEEPALIVE 10, NAT_DISCONNECT 9), data UDP 1511
  (NAT_FRAMEOFDATA 7 at ``rate_hz``, 240 Hz by default);
* versions: application "Motive" 2.3, NatNet 3.1. The 0.3.0 client parses every 3.x field
  exactly; for 4.x it reads 4.1's dataset sizes but not the precision timestamps that
  OptiTrack's own 4.x clients expect after the transmit stamp (it would misread the
  suffix params), so 3.1 is the version it reads best;
* unicast only: the 0.3.0 client's unicast data socket is bound to an ephemeral port it
  never tells the server, so frames go (from port 1511) to the address its NAT_CONNECT
  came from, its command socket, whose thread parses frames too; clients silent for
  3 s are dropped (the client sends a keep-alive per packet it receives). Multicast on
  loopback would need the fixed port 1511 shared by every test. Hence NatNetApple uses
  unicast for a loopback server;
* frame ``k`` is sent at ``t0 + k / rate_hz`` (``time.time()``), captured (mid-exposure)
  ``latency`` s earlier; its timestamp is ``k / rate_hz``; its high-res stamps are ns of
  ``time.time()`` (received at 3/4 of the latency, transmitted at the end).

The body follows ``PendulumApple(x_WT_rest, angle).pose_at(t - epoch)`` at each frame's
mid-exposure ``t``, so another process using the same law and epoch (the UR emulator's
vacuum) agrees on the apple. Poses are in the world unless ``X_W_M`` (the mocap frame,
e.g. :data:`MOTIVE_Y_UP`) or ``X_B_T`` is given; :meth:`NatNetServerEmulator.calibration`
is then what :func:`~drake_duallqr.drivers.natnet_apple.load_calibration` must give.

The server is a thread of the caller's process (the natnet client is pure Python and
blocks in ``recvfrom`` without the GIL; measured 238-240 frames/s with it in the same
process). Faults (:meth:`NatNetServerEmulator.inject`, or from another process a
NAT_REQUEST ``"Emulator,FAULT[,AT]"``; the names and what each does:
:mod:`~drake_duallqr.drivers.natnet_faults`): ``at`` is in seconds since the server
started (None: now).
"""

from __future__ import annotations

import ipaddress
import math
import select
import socket
import struct
import threading
import time

import numpy as np

from drake_duallqr.drivers.natnet_faults import FaultSchedule, FaultyStream
from drake_duallqr.drivers.natnet_packets import (
    CLOCK_HZ,
    COMMAND_PORT,
    DATA_PORT,
    MOTIVE_VERSION,
    NAT_CONNECT,
    NAT_DISCONNECT,
    NAT_KEEPALIVE,
    NAT_REQUEST,
    NAT_REQUEST_MODELDEF,
    NAT_RESPONSE,
    NAT_UNRECOGNIZED_REQUEST,
    NATNET_VERSION,
    frame_packet,
    model_definition_packet,
    packet,
    server_info_packet,
)

__all__ = [
    "COMMAND_PORT",
    "DATA_PORT",
    "MARKERS",
    "MOTIVE_VERSION",
    "MOTIVE_Y_UP",
    "NATNET_VERSION",
    "NatNetServerEmulator",
    "serve",
]

#: Motive's default Y-up mocap frame in the Z-up world (+Y_M = +Z_W): roll pi/2.
MOTIVE_Y_UP = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0])
CLIENT_TIMEOUT_S = 3.0
CATCH_UP_TICKS = 12  # behind by more (50 ms at 240 Hz): skip ahead, do not burst
#: Four markers of the apple body (m, body frame): a tetrahedron of 3.5 cm.
MARKERS = np.array([[0.035, 0.0, 0.0], [-0.0175, 0.0303, 0.0], [-0.0175, -0.0303, 0.0], [0.0, 0.0, 0.035]])


def _check_loopback(host: str) -> None:
    try:
        ok = ipaddress.ip_address(host).version == 4 and ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"the NatNet emulator binds IPv4 loopback addresses only (127.0.0.0/8), not {host!r}")


class NatNetServerEmulator:
    """Motive on a loopback address, streaming the pendulum apple at ``rate_hz``.

    Parameters
    ----------
    host : an IPv4 loopback address (127.0.0.0/8); ``command_port``/``data_port`` on it.
    apple : ``(x_WT_rest (6,), release_angle_rad, epoch)``, epoch in ``time.time()`` s.
    rate_hz, body_name, body_id : the stream and its one rigid body.
    X_W_M, X_B_T : mocap frame in the world, target in the body (default identity).
    latency : s from mid-exposure to transmit (the frame's age when sent).
    max_seconds : the server stops by itself after this long.
    start : start the server thread now (else :meth:`start`).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        apple=None,
        rate_hz: float = 240.0,
        body_name: str = "apple",
        body_id: int = 1,
        X_W_M=None,
        X_B_T=None,
        latency: float = 0.004,
        max_seconds: float = 600.0,
        command_port: int = COMMAND_PORT,
        data_port: int = DATA_PORT,
        start: bool = True,
    ):
        from drake_duallqr.drivers.apple_sources import PendulumApple  # scipy, no pydrake
        from drake_duallqr.poses import pose_to_matrix

        _check_loopback(host)
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
            raise ValueError(f"NatNet frame rate must be in (0, 1000] Hz, got {rate_hz}")
        if not (math.isfinite(max_seconds) and max_seconds > 0.0):
            raise ValueError(f"max_seconds must be positive, got {max_seconds}")
        if not (math.isfinite(latency) and 0.0 <= latency < 1.0):
            raise ValueError(f"latency must be in [0, 1) s, got {latency}")
        x_rest, angle, epoch = (
            apple if apple is not None else (np.array([0.6, 0.0, 0.5, 0.0, 0.0, 0.0]), 0.3, time.time())
        )
        self.pendulum = PendulumApple(x_rest, amplitude=angle)
        self.epoch = float(epoch)
        self.host, self.rate_hz, self.latency, self.max_seconds = (
            host,
            float(rate_hz),
            float(latency),
            float(max_seconds),
        )
        self.body_name, self.body_id = str(body_name), int(body_id)
        self.X_W_M = np.zeros(6) if X_W_M is None else np.asarray(X_W_M, dtype=float)
        self.X_B_T = np.zeros(6) if X_B_T is None else np.asarray(X_B_T, dtype=float)
        self._T_M_W = np.linalg.inv(pose_to_matrix(self.X_W_M))
        self._T_T_B = np.linalg.inv(pose_to_matrix(self.X_B_T))
        self._pose_to_matrix = pose_to_matrix
        self.pendulum.prepare(max(time.time() - self.epoch, 0.0) + min(self.max_seconds, 20.0))
        self._prefetching = None
        self._faults = FaultSchedule()
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._clients = {}  # address -> last time heard
        self._stats = dict.fromkeys(
            ["frames", "ticks", "connects", "modeldefs", "requests", "dropped_commands", "keepalives"], 0
        )
        self._cmd = self._data = None
        try:
            self._cmd = self._bind(command_port)
            self._data = self._bind(data_port)
        except OSError:
            self.close()
            raise
        self._thread = None
        self.t0 = None
        if start:
            self.start()

    def _bind(self, port):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((self.host, port))
        s.setblocking(False)
        return s

    # --- control -----------------------------------------------------------------
    def start(self) -> NatNetServerEmulator:
        if self._thread is None:
            self.t0 = time.time()
            self._thread = threading.Thread(target=self._run, name=f"natnet-emulator-{self.host}", daemon=True)
            self._thread.start()
        return self

    def now(self) -> float:
        """Seconds since the server started."""
        return time.time() - self.t0 if self.t0 is not None else 0.0

    def inject(self, fault: str, at=None, duration=None) -> None:
        """Schedule ``fault`` (see :mod:`~drake_duallqr.drivers.natnet_faults`) ``at`` s after
        the start (None: now)."""
        self._faults.add(fault, at, duration, self.now())

    def clear(self) -> None:
        """End every fault now."""
        self._faults.clear()

    def active(self, name: str, now=None):
        """The value (or True) of the fault ``name`` active at ``now`` (None if none)."""
        return self._faults.active(name, self.now() if now is None else now)

    def stats(self) -> dict:
        with self._lock:
            return {**self._stats, "clients": len(self._clients), "seconds": self.now()}

    def calibration(self) -> dict:
        """``{"X_W_M", "X_B_T"}`` the client must use (the streamed frame and body)."""
        return {"X_W_M": self.X_W_M.copy(), "X_B_T": self.X_B_T.copy()}

    def write_calibration(self, path) -> None:
        """Write :meth:`calibration` as YAML for ``load_calibration`` (``--calibration``)."""
        from pathlib import Path

        Path(path).write_text("".join(f"{k}: {[float(x) for x in v]}\n" for k, v in self.calibration().items()))

    def stop(self, timeout: float = 2.0) -> None:
        """Stop streaming and close the sockets (waits at most ``timeout`` s)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self.close()

    def close(self) -> None:
        for s in (self._cmd, self._data):
            if s is not None:
                s.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # --- packets -------------------------------------------------------------------
    def server_info(self) -> bytes:
        return server_info_packet(self._data.getsockname()[1])

    def model_definition(self) -> bytes:
        return model_definition_packet(self.body_name, self.body_id, MARKERS)

    def body_in_mocap(self, t_capture: float) -> np.ndarray:
        """``T_M_B`` (4, 4) at ``t_capture`` (``time.time()`` s)."""
        T_W_T = self._pose_to_matrix(self.pendulum.pose_at(t_capture - self.epoch))
        return self._T_M_W @ T_W_T @ self._T_T_B

    def frame(self, k: int, t_capture: float, valid: bool = True, present: bool = True) -> bytes:
        """NAT_FRAMEOFDATA for frame ``k`` captured at ``t_capture`` (``time.time()`` s)."""
        mid, lat = round(t_capture * CLOCK_HZ), round(self.latency * CLOCK_HZ)
        return frame_packet(
            k,
            self.body_name,
            self.body_id,
            self.body_in_mocap(t_capture),
            MARKERS,
            k / self.rate_hz,
            mid,
            mid + (3 * lat) // 4,
            mid + lat,
            t_capture - self.t0,
            valid,
            present,
        )

    # --- the loop ------------------------------------------------------------------------
    def _reply(self, data: bytes, addr, now: float) -> None:
        if len(data) < 4:
            return
        msg, size = struct.unpack_from("<HH", data)
        body = bytes(data[4 : 4 + size]).partition(b"\0")[0].decode("utf-8", "replace")
        dropped = self.active("drop_command", now)
        with self._lock:
            if addr in self._clients:
                self._clients[addr] = now
            if msg == NAT_KEEPALIVE:
                self._stats["keepalives"] += 1
                return
            if msg == NAT_DISCONNECT:
                self._clients.pop(addr, None)
                return
            if dropped or (msg == NAT_REQUEST_MODELDEF and self.active("drop_modeldef", now)):
                self._stats["dropped_commands"] += 1
                return
        if msg == NAT_CONNECT:
            with self._lock:
                self._clients[addr] = now
                self._stats["connects"] += 1
            self._cmd.sendto(self.server_info(), addr)
        elif msg == NAT_REQUEST_MODELDEF:
            with self._lock:
                self._stats["modeldefs"] += 1
            self._cmd.sendto(self.model_definition(), addr)
        elif msg == NAT_REQUEST:
            with self._lock:
                self._stats["requests"] += 1
            self._cmd.sendto(packet(NAT_RESPONSE, struct.pack("<i", self._command(body))), addr)
        else:
            self._cmd.sendto(packet(NAT_UNRECOGNIZED_REQUEST), addr)

    def _command(self, text: str) -> int:
        """A NAT_REQUEST: ``Emulator,FAULT[,AT]`` injects (0 or -1); Motive's others: 0."""
        parts = [p.strip() for p in text.split(",")]
        if parts[0] == "Bitstream":
            return -1  # a 3.x server cannot change its bitstream version
        if parts[0] != "Emulator" or len(parts) < 2:
            return 0
        try:
            self.inject(parts[1], at=float(parts[2]) if len(parts) > 2 else None)
        except ValueError:
            return -1
        return 0

    def _prefetch(self, t: float) -> None:
        """Integrate the next pendulum segment in the background (~20 ms, not in a tick)."""
        seg = int((t + self.pendulum.SEGMENT_S) // self.pendulum.SEGMENT_S)
        if self._prefetching is not None and len(self.pendulum._segments) < seg:
            self._prefetching.join()  # the segment needed now is being integrated: wait, never do it twice
        if len(self.pendulum._segments) <= seg and (self._prefetching is None or not self._prefetching.is_alive()):
            self._prefetching = threading.Thread(
                target=self.pendulum.angle, args=(seg * self.pendulum.SEGMENT_S,), daemon=True
            )
            self._prefetching.start()

    def _run(self) -> None:
        period, k, stream = 1.0 / self.rate_hz, 0, FaultyStream(self._faults)
        try:
            while not self._stop.is_set():
                now = self.now()
                if now >= self.max_seconds:
                    break
                t_tick = (k + 1) * period
                due = stream.next_due()
                deadline = t_tick if due is None else min(t_tick, due)
                ready, _, _ = select.select([self._cmd, self._data], [], [], max(0.0, min(deadline - now, 0.05)))
                now = self.now()
                for sock in ready:
                    while True:
                        try:
                            data, addr = sock.recvfrom(65536)
                        except OSError:  # drained (or an ICMP error report): next time
                            break
                        self._reply(data, addr, now)
                if now >= t_tick:
                    behind = int(now / period) - k
                    k = k + 1 if behind <= CATCH_UP_TICKS else int(now / period)
                    self._tick(k, now, stream)
                self._send_due(stream, self.now())
        finally:
            self._stop.set()

    def _tick(self, k, now, stream) -> None:
        with self._lock:
            self._stats["ticks"] += 1
            self._clients = {a: t for a, t in self._clients.items() if now - t < CLIENT_TIMEOUT_S}
        t_capture = self.t0 + k / self.rate_hz - self.latency
        self._prefetch(t_capture - self.epoch)
        if stream.stalled(now):
            return
        pkt = self.frame(
            k, t_capture, valid=not self.active("lose_body", now), present=not self.active("missing_body", now)
        )
        stream.push(k, pkt, now)

    def _send_due(self, stream, now) -> None:
        with self._lock:
            clients = list(self._clients)
        for p in stream.due(now):
            for addr in clients:
                try:
                    self._data.sendto(p, addr)
                except OSError:
                    pass
            with self._lock:
                self._stats["frames"] += 1 if clients else 0


def serve(host: str = "127.0.0.1", apple=None, max_seconds: float = 3600.0, faults=(), log=print, **kwargs) -> dict:
    """Run an emulator in the foreground until Ctrl-C or ``max_seconds``; ``faults`` are
    ``(fault, at)`` pairs. Returns its :meth:`~NatNetServerEmulator.stats`."""
    server = NatNetServerEmulator(host, apple, max_seconds=max_seconds, start=False, **kwargs)
    for fault, at in faults:
        server.inject(fault, at=at)
    server.start()
    log(
        f"NatNet emulator (Motive {'.'.join(map(str, MOTIVE_VERSION))}, NatNet {'.'.join(map(str, NATNET_VERSION))}) "
        f"on {host}:{COMMAND_PORT}/{DATA_PORT}, {server.rate_hz:g} Hz, body {server.body_name!r}; Ctrl-C stops"
    )
    try:
        while server._thread.is_alive():
            server._thread.join(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return server.stats()
