"""A loopback NatNet server: the Motive side of OptiTrack's NatNet protocol, streaming the
pendulum apple as a rigid body, so that the *real* ``natnet`` client (PyPI ``natnet``
0.3.0, the one :class:`~drake_duallqr.drivers.apple_sources.NatNetApple` wraps) can be
tested without Motive, and faults can be injected.

Facts (OptiTrack NatNet SDK: PacketClient.cpp / the Python sample NatNetClient.py, and
the installed client's parsers, natnet/nat_net_client.py, data_frame.py,
data_descriptions.py; read, not copied):

* ports: commands UDP 1510 (requests in, replies out), data UDP 1511 (frames out);
* every packet: ``uint16 message id``, ``uint16 payload size`` (bytes after these 4),
  payload; all little-endian. Ids: 0 NAT_CONNECT, 1 NAT_SERVERINFO, 2 NAT_REQUEST,
  3 NAT_RESPONSE, 4 NAT_REQUEST_MODELDEF, 5 NAT_MODELDEF, 7 NAT_FRAMEOFDATA,
  9 NAT_DISCONNECT, 10 NAT_KEEPALIVE, 100 NAT_UNRECOGNIZED_REQUEST;
* NAT_SERVERINFO: ``char name[256]``, ``uint8 app version[4]``, ``uint8 NatNet version[4]``,
  then (3.0+) ``uint64`` high-res clock frequency, ``uint16`` data port, ``uint8``
  multicast, ``uint8[4]`` multicast group (the 0.3.0 client reads only the first three);
* NAT_MODELDEF (3.x): ``uint32`` dataset count; per dataset ``uint32`` type (1 rigid
  body): name\\0, ``int32`` id, ``int32`` parent (-1), ``float32[3]`` offset, ``uint32``
  marker count, ``float32[3]`` per marker, ``int32`` active label per marker;
* NAT_FRAMEOFDATA (3.x): ``uint32`` frame number; marker sets (``uint32`` count; name\\0,
  ``uint32`` n, ``float32[3]`` x n); ``uint32`` unlabeled markers (0); rigid bodies
  (``uint32`` count; ``int32`` id, ``float32[3]`` position, ``float32[4]`` qx qy qz qw,
  ``float32`` mean marker error, ``int16`` params, bit 0 tracking valid); ``uint32``
  skeletons (0); labeled markers (``uint32`` count; ``int32`` id = body<<16 | marker,
  ``float32[3]``, ``float32`` size, ``int16`` params, ``float32`` residual); ``uint32``
  force plates (0); ``uint32`` devices (0); suffix ``uint32`` timecode (SMPTE
  h<<24|m<<16|s<<8|frame), ``uint32`` subframe, ``float64`` timestamp (s since start),
  ``uint64`` camera mid-exposure, data received, transmit (high-res ticks, here ns of
  ``time.time()``), ``int16`` params; ``int32`` end-of-data 0.

Version: NatNet 3.1 (Motive 2.x). The 0.3.0 client parses every 3.x field exactly; for
4.x it reads 4.1's dataset sizes but not the precision timestamps OptiTrack's own 4.x
clients expect after the transmit stamp (its suffix params would be misread).

Unicast only: the 0.3.0 client's unicast data socket is bound to an ephemeral port it
never tells the server, so frames go (from port 1511) to the address its NAT_CONNECT came
from, the command socket, whose thread parses frames too. Loopback multicast would need
the fixed port 1511 shared by every test. Hence NatNetApple uses unicast for a loopback
server.

The body follows ``PendulumApple(x_WT_rest, angle).pose_at(time.time() - epoch)`` at each
frame's mid-exposure (``latency`` s before it is sent), so another process using the same
law (the UR emulator's vacuum) agrees. Poses are in the world unless ``X_W_M`` (the mocap
frame, e.g. :data:`MOTIVE_Y_UP`) is given; :meth:`NatNetServerEmulator.calibration` is
then what :func:`~drake_duallqr.drivers.apple_sources.load_calibration` should load.

Faults (:meth:`NatNetServerEmulator.inject`, or a NAT_REQUEST ``"Emulator,FAULT[,AT]"``
from another process): ``stall[:S]`` no frames for S s (default 1); ``lose_body[:S]``
tracking-valid bit cleared, zero pose; ``missing_body[:S]`` body absent from frames;
``late:D`` frames sent D s late; ``out_of_order[:S]`` frames sent in reversed threes plus
a 0.1 s old one after each; ``drop_command[:S]`` connect, model-definition and command
requests unanswered; ``drop_modeldef[:S]`` model definitions only. ``S`` defaults to
forever (``duration=`` overrides); ``at`` is seconds since the server started.
"""

from __future__ import annotations

import heapq
import ipaddress
import math
import select
import socket
import struct
import threading
import time

import numpy as np

__all__ = ["COMMAND_PORT", "DATA_PORT", "NATNET_VERSION", "MOTIVE_VERSION", "MOTIVE_Y_UP", "FAULTS",
           "NatNetServerEmulator", "serve", "packet", "matrix_to_quaternion_xyzw"]

COMMAND_PORT, DATA_PORT = 1510, 1511
NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST, NAT_RESPONSE = 0, 1, 2, 3
NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_FRAMEOFDATA = 4, 5, 7
NAT_DISCONNECT, NAT_KEEPALIVE, NAT_UNRECOGNIZED_REQUEST = 9, 10, 100
NATNET_VERSION = (3, 1, 0, 0)
MOTIVE_VERSION = (2, 3, 0, 0)
CLOCK_HZ = 1_000_000_000  # high-res stamps are ns
#: Motive's default Y-up mocap frame in the Z-up world (+Y_M = +Z_W): roll pi/2.
MOTIVE_Y_UP = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0])
FAULTS = ("stall", "lose_body", "missing_body", "late", "out_of_order", "drop_command", "drop_modeldef")
CLIENT_TIMEOUT_S = 3.0  # a client silent this long (the 0.3.0 one sends keep-alives) is dropped
#: Four markers of the apple body (m, in the body frame): a tetrahedron of 3.5 cm.
MARKERS = np.array([[0.035, 0.0, 0.0], [-0.0175, 0.0303, 0.0], [-0.0175, -0.0303, 0.0], [0.0, 0.0, 0.035]])


def packet(message_id: int, payload: bytes = b"") -> bytes:
    """A NatNet packet: ``uint16`` id, ``uint16`` payload size, payload (little-endian)."""
    if len(payload) > 0xFFFF:
        raise ValueError(f"NatNet payload of {len(payload)} bytes exceeds 65535")
    return struct.pack("<HH", message_id, len(payload)) + payload


def matrix_to_quaternion_xyzw(R) -> np.ndarray:
    """Unit quaternion ``(qx, qy, qz, qw)`` (``qw >= 0``) of a rotation matrix (3, 3)."""
    R = np.asarray(R, dtype=float)
    q = np.empty(4)
    tr = np.trace(R)
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[:] = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q[i], q[j], q[k] = 0.25 * s, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def _check_loopback(host: str) -> None:
    try:
        ok = ipaddress.ip_address(host).version == 4 and ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"the NatNet emulator binds IPv4 loopback addresses only (127.0.0.0/8), not {host!r}")


def _cstr(s: str) -> bytes:
    return s.encode("utf-8") + b"\0"


def parse_fault(fault: str):
    """``"name[:value]"`` -> (name, value or None); ValueError for unknown names/values."""
    name, _, value = str(fault).partition(":")
    if name not in FAULTS:
        raise ValueError(f"unknown NatNet fault {fault!r}: expected one of {', '.join(FAULTS)} (with :SECONDS)")
    try:
        v = float(value) if value else None
    except ValueError:
        v = None
    if (value and (v is None or not math.isfinite(v) or v < 0.0)) or (name == "late" and v is None):
        raise ValueError(f"NatNet fault {fault!r}: {'late needs :SECONDS' if name == 'late' else 'value must be seconds >= 0'}")
    return name, v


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

    def __init__(self, host: str = "127.0.0.1", apple=None, rate_hz: float = 240.0, body_name: str = "apple",
                 body_id: int = 1, X_W_M=None, X_B_T=None, latency: float = 0.004, max_seconds: float = 600.0,
                 command_port: int = COMMAND_PORT, data_port: int = DATA_PORT, start: bool = True):
        from drake_duallqr.drivers.apple_sources import PendulumApple  # scipy, no pydrake
        from drake_duallqr.poses import pose_to_matrix

        _check_loopback(host)
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
            raise ValueError(f"NatNet frame rate must be in (0, 1000] Hz, got {rate_hz}")
        if not (math.isfinite(max_seconds) and max_seconds > 0.0):
            raise ValueError(f"max_seconds must be positive, got {max_seconds}")
        if not (math.isfinite(latency) and 0.0 <= latency < 1.0):
            raise ValueError(f"latency must be in [0, 1) s, got {latency}")
        x_rest, angle, epoch = apple if apple is not None else (np.array([0.6, 0.0, 0.5, 0.0, 0.0, 0.0]), 0.3, time.time())
        self.pendulum = PendulumApple(x_rest, amplitude=angle)
        self.epoch = float(epoch)
        self.host, self.rate_hz, self.latency, self.max_seconds = host, float(rate_hz), float(latency), float(max_seconds)
        self.body_name, self.body_id = str(body_name), int(body_id)
        self.X_W_M = np.zeros(6) if X_W_M is None else np.asarray(X_W_M, dtype=float)
        self.X_B_T = np.zeros(6) if X_B_T is None else np.asarray(X_B_T, dtype=float)
        self._T_M_W = np.linalg.inv(pose_to_matrix(self.X_W_M))
        self._T_T_B = np.linalg.inv(pose_to_matrix(self.X_B_T))
        self._pose_to_matrix = pose_to_matrix
        self.pendulum.prepare(max(time.time() - self.epoch, 0.0) + min(self.max_seconds, 20.0))
        self._prefetching = None
        self._faults = []  # [start, end, name, value] in server seconds
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._clients = {}  # address -> last time heard
        self._stats = dict.fromkeys(["frames", "ticks", "connects", "modeldefs", "requests", "dropped_commands", "keepalives"], 0)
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
    def start(self) -> "NatNetServerEmulator":
        if self._thread is None:
            self.t0 = time.time()
            self._thread = threading.Thread(target=self._run, name=f"natnet-emulator-{self.host}", daemon=True)
            self._thread.start()
        return self

    def now(self) -> float:
        """Seconds since the server started."""
        return time.time() - self.t0 if self.t0 is not None else 0.0

    def inject(self, fault: str, at=None, duration=None) -> None:
        """Schedule ``fault`` (see the module docstring) ``at`` s after the start (None: now)."""
        name, value = parse_fault(fault)
        start = self.now() if at is None else float(at)
        if duration is None and name != "late":
            duration = 1.0 if (name == "stall" and value is None) else value
        end = math.inf if duration is None else start + float(duration)
        with self._lock:
            self._faults.append([start, end, name, value])

    def clear(self) -> None:
        """End every fault now."""
        with self._lock:
            self._faults.clear()

    def active(self, name: str, now=None):
        """The value (or True) of the fault ``name`` active at ``now`` (None if none)."""
        now = self.now() if now is None else now
        with self._lock:
            for start, end, n, value in self._faults:
                if n == name and start <= now < end:
                    return True if value is None or n != "late" else value
        return None

    def stats(self) -> dict:
        with self._lock:
            return {**self._stats, "clients": len(self._clients), "seconds": self.now()}

    def calibration(self) -> dict:
        """``{"X_W_M", "X_B_T"}`` the client must use (the streamed frame and body)."""
        return {"X_W_M": self.X_W_M.copy(), "X_B_T": self.X_B_T.copy()}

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
        name = "Motive".encode().ljust(256, b"\0")
        tail = struct.pack("<QHB", CLOCK_HZ, self._data.getsockname()[1], 0) + socket.inet_aton("0.0.0.0")
        return packet(NAT_SERVERINFO, name + bytes(MOTIVE_VERSION) + bytes(NATNET_VERSION) + tail)

    def model_definition(self) -> bytes:
        rb = _cstr(self.body_name) + struct.pack("<ii3fI", self.body_id, -1, 0.0, 0.0, 0.0, len(MARKERS))
        rb += MARKERS.astype("<f4").tobytes() + struct.pack(f"<{len(MARKERS)}i", *range(1, len(MARKERS) + 1))
        return packet(NAT_MODELDEF, struct.pack("<II", 1, 1) + rb)

    def body_in_mocap(self, t_capture: float) -> np.ndarray:
        """``T_M_B`` (4, 4) at ``t_capture`` (``time.time()`` s)."""
        T_W_T = self._pose_to_matrix(self.pendulum.pose_at(t_capture - self.epoch))
        return self._T_M_W @ T_W_T @ self._T_T_B

    def frame(self, k: int, t_capture: float, valid: bool = True, present: bool = True) -> bytes:
        """NAT_FRAMEOFDATA for frame ``k`` captured at ``t_capture`` (``time.time()`` s)."""
        T = self.body_in_mocap(t_capture)
        pos, quat = T[:3, 3], matrix_to_quaternion_xyzw(T[:3, :3])
        markers = (MARKERS @ T[:3, :3].T + pos).astype("<f4")
        if not valid:
            pos, quat = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
        n = len(MARKERS) if present and valid else 0
        out = [struct.pack("<I", k & 0xFFFFFFFF)]
        out.append(struct.pack("<I", 1) + _cstr(self.body_name) + struct.pack("<I", n) + markers[:n].tobytes())
        out.append(struct.pack("<I", 0))  # unlabeled ("other") markers
        out.append(struct.pack("<I", 1) + struct.pack("<i3f4ffh", self.body_id, *pos, *quat, 0.0002 if valid else 0.0, 1 if valid else 0)
                   if present else struct.pack("<I", 0))
        out.append(struct.pack("<I", 0))  # skeletons
        out.append(struct.pack("<I", n) + b"".join(struct.pack("<i3ffhf", (self.body_id << 16) | (i + 1), *markers[i], 0.014, 0, 0.0001)
                                                   for i in range(n)))
        out.append(struct.pack("<II", 0, 0))  # force plates, devices
        elapsed = t_capture - self.t0
        s = int(elapsed)
        timecode = ((s // 3600) % 24) << 24 | ((s // 60) % 60) << 16 | (s % 60) << 8 | int((elapsed - s) * 30) % 30
        mid = int(round(t_capture * CLOCK_HZ))
        lat = int(round(self.latency * CLOCK_HZ))
        out.append(struct.pack("<IIdQQQhi", timecode, k % 8, k / self.rate_hz, mid, mid + (3 * lat) // 4, mid + lat, 0, 0))
        return packet(NAT_FRAMEOFDATA, b"".join(out))

    # --- the loop ------------------------------------------------------------------------
    def _reply(self, data: bytes, addr, now: float) -> None:
        if len(data) < 4:
            return
        msg, size = struct.unpack_from("<HH", data)
        body = bytes(data[4:4 + size]).partition(b"\0")[0].decode("utf-8", "replace")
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
        if len(self.pendulum._segments) <= seg and (self._prefetching is None or not self._prefetching.is_alive()):
            self._prefetching = threading.Thread(target=self.pendulum.angle, args=(seg * self.pendulum.SEGMENT_S,), daemon=True)
            self._prefetching.start()

    def _run(self) -> None:
        period, k, queue, held, history = 1.0 / self.rate_hz, 0, [], [], {}
        try:
            while not self._stop.is_set():
                now = self.now()
                if now >= self.max_seconds:
                    break
                t_tick = (k + 1) * period
                deadline = min([t_tick] + [q[0] for q in queue[:1]])
                ready, _, _ = select.select([self._cmd, self._data], [], [], max(0.0, min(deadline - now, 0.05)))
                now = self.now()
                for sock in ready:
                    while True:
                        try:
                            data, addr = sock.recvfrom(65536)
                        except (BlockingIOError, InterruptedError):
                            break
                        self._reply(data, addr, now)
                if now >= t_tick:
                    behind = int(now / period) - k
                    k = k + 1 if behind <= 2 else int(now / period)  # skip, never burst, when far behind
                    self._tick(k, now, queue, held, history)
                self._send_due(queue, self.now())
        finally:
            self._stop.set()

    def _tick(self, k, now, queue, held, history) -> None:
        with self._lock:
            self._stats["ticks"] += 1
            self._clients = {a: t for a, t in self._clients.items() if now - t < CLIENT_TIMEOUT_S}
        t_capture = self.t0 + k / self.rate_hz - self.latency
        self._prefetch(t_capture - self.epoch)
        if self.active("stall", now):
            held.clear()
            return
        pkt = self.frame(k, t_capture, valid=not self.active("lose_body", now), present=not self.active("missing_body", now))
        history[k] = pkt
        history.pop(k - 48, None)
        late = self.active("late", now) or 0.0
        if self.active("out_of_order", now):
            held.append(pkt)
            if len(held) < 3:
                return
            batch = held[::-1] + ([history[k - 24]] if k - 24 in history else [])
            held.clear()
        else:
            batch, held[:] = held[::-1] + [pkt], []
        for i, p in enumerate(batch):
            heapq.heappush(queue, (now + late, k * 8 + i, p))

    def _send_due(self, queue, now) -> None:
        with self._lock:
            clients = list(self._clients)
        while queue and queue[0][0] <= now:
            p = heapq.heappop(queue)[2]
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
    log(f"NatNet emulator (Motive {'.'.join(map(str, MOTIVE_VERSION))}, NatNet {'.'.join(map(str, NATNET_VERSION))}) "
        f"on {host}:{COMMAND_PORT}/{DATA_PORT}, {server.rate_hz:g} Hz, body {server.body_name!r}; Ctrl-C stops")
    try:
        while server._thread.is_alive():
            server._thread.join(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return server.stats()
