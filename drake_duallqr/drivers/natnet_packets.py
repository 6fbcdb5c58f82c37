"""NatNet packets as Motive writes them (protocol 3.1), from the byte layout; numpy only.

Layout (OptiTrack's NatNet SDK, PacketClient.cpp and the Python sample NatNetClient.py,
and the parsers of the installed client, PyPI ``natnet`` 0.3.0 = mje-nz/python_natnet:
natnet/server_info.py, data_descriptions.py, data_frame.py; read, not copied):

* every packet: ``uint16 message id``, ``uint16 payload size`` (bytes after these 4),
  payload; little-endian. Ids: 0 NAT_CONNECT, 1 NAT_SERVERINFO, 2 NAT_REQUEST,
  3 NAT_RESPONSE, 4 NAT_REQUEST_MODELDEF, 5 NAT_MODELDEF, 6 NAT_REQUEST_FRAMEOFDATA,
  7 NAT_FRAMEOFDATA, 8 NAT_MESSAGESTRING, 9 NAT_DISCONNECT, 10 NAT_KEEPALIVE,
  100 NAT_UNRECOGNIZED_REQUEST. Client requests carry a NUL-terminated string
  (NAT_CONNECT: "Ping");
* NAT_SERVERINFO: ``char name[256]``, ``uint8 app version[4]``, ``uint8 NatNet version[4]``,
  then (3.0+) ``uint64`` high-res clock frequency, ``uint16`` data port, ``uint8``
  multicast, ``uint8[4]`` multicast group (the 0.3.0 client reads the first three only);
* NAT_MODELDEF (3.x): ``uint32`` dataset count; per dataset ``uint32`` type (1: rigid
  body): name\\0, ``int32`` id, ``int32`` parent (-1: none), ``float32[3]`` offset,
  ``uint32`` marker count, ``float32[3]`` per marker, ``int32`` active label per marker
  (4.0+ adds marker names, 4.1+ a ``uint32`` size after each type);
* NAT_FRAMEOFDATA (3.x): ``uint32`` frame number; marker sets (``uint32`` count; per set
  name\\0, ``uint32`` n, ``float32[3]`` x n); ``uint32`` unlabeled markers (0 here); rigid
  bodies (``uint32`` count; per body ``int32`` id, ``float32[3]`` position, ``float32[4]``
  qx qy qz qw, ``float32`` mean marker error, ``int16`` params: bit 0 tracking valid);
  ``uint32`` skeletons (0); labeled markers (``uint32`` count; ``int32`` id =
  body << 16 | marker, ``float32[3]``, ``float32`` size, ``int16`` params, ``float32``
  residual); ``uint32`` force plates (0); ``uint32`` devices (0); suffix: ``uint32``
  SMPTE timecode (h << 24 | m << 16 | s << 8 | frame), ``uint32`` subframe, ``float64``
  timestamp (s), ``uint64`` camera mid-exposure, data received and transmit stamps
  (high-res clock ticks), ``int16`` params (bit 0 recording, bit 1 models changed);
  ``int32`` end of data (0). 4.x adds ``uint32`` sizes after each count (4.1), assets
  (4.1) and precision timestamps after the transmit stamp.
"""

from __future__ import annotations

import math
import socket
import struct

import numpy as np

__all__ = [
    "CLOCK_HZ",
    "COMMAND_PORT",
    "DATA_PORT",
    "MOTIVE_VERSION",
    "NATNET_VERSION",
    "frame_packet",
    "matrix_to_quaternion_xyzw",
    "model_definition_packet",
    "packet",
    "server_info_packet",
]

COMMAND_PORT, DATA_PORT = 1510, 1511
NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST, NAT_RESPONSE = 0, 1, 2, 3
NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_FRAMEOFDATA = 4, 5, 7
NAT_DISCONNECT, NAT_KEEPALIVE, NAT_UNRECOGNIZED_REQUEST = 9, 10, 100
NATNET_VERSION = (3, 1, 0, 0)
MOTIVE_VERSION = (2, 3, 0, 0)  # Motive 2.x streams NatNet 3.x
CLOCK_HZ = 1_000_000_000  # the high-res stamps here are ns of time.time()
DATASET_RIGID_BODY = 1


def packet(message_id: int, payload: bytes = b"") -> bytes:
    """A NatNet packet: ``uint16`` id, ``uint16`` payload size, payload (little-endian)."""
    if len(payload) > 0xFFFF:
        raise ValueError(f"NatNet payload of {len(payload)} bytes exceeds 65535")
    return struct.pack("<HH", message_id, len(payload)) + payload


def _cstr(s: str) -> bytes:
    return s.encode("utf-8") + b"\0"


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


def server_info_packet(data_port: int, app: str = "Motive", version=MOTIVE_VERSION, natnet=NATNET_VERSION) -> bytes:
    """NAT_SERVERINFO of a unicast server."""
    name = app.encode("utf-8")[:255].ljust(256, b"\0")
    tail = struct.pack("<QHB", CLOCK_HZ, data_port, 0) + socket.inet_aton("0.0.0.0")
    return packet(NAT_SERVERINFO, name + bytes(version) + bytes(natnet) + tail)


def model_definition_packet(name: str, body_id: int, markers) -> bytes:
    """NAT_MODELDEF with one rigid body (no parent, zero offset), ``markers`` (n, 3) m."""
    markers = np.asarray(markers, dtype="<f4").reshape(-1, 3)
    n = len(markers)
    rb = _cstr(name) + struct.pack("<ii3fI", body_id, -1, 0.0, 0.0, 0.0, n)
    rb += markers.tobytes() + struct.pack(f"<{n}i", *range(1, n + 1))
    return packet(NAT_MODELDEF, struct.pack("<II", 1, DATASET_RIGID_BODY) + rb)


def frame_packet(
    number: int,
    name: str,
    body_id: int,
    T_M_B,
    markers,
    timestamp: float,
    mid_exposure: int,
    received: int,
    transmit: int,
    elapsed: float,
    valid: bool = True,
    present: bool = True,
) -> bytes:
    """NAT_FRAMEOFDATA with one rigid body at ``T_M_B`` (4, 4) and its ``markers`` (n, 3,
    body frame). ``valid`` False: tracking lost (flag clear, zero pose, no markers);
    ``present`` False: the body is not in the frame. Stamps in :data:`CLOCK_HZ` ticks,
    ``timestamp`` and ``elapsed`` (for the SMPTE timecode, 30 fps) in s."""
    T = np.asarray(T_M_B, dtype=float)
    pos, quat = T[:3, 3], matrix_to_quaternion_xyzw(T[:3, :3])
    pts = (np.asarray(markers, dtype=float) @ T[:3, :3].T + pos).astype("<f4")
    if not valid:
        pos, quat = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    n = len(pts) if present and valid else 0
    out = [struct.pack("<I", number & 0xFFFFFFFF)]
    out.append(struct.pack("<I", 1) + _cstr(name) + struct.pack("<I", n) + pts[:n].tobytes())  # marker sets
    out.append(struct.pack("<I", 0))  # unlabeled ("other") markers
    if present:
        out.append(struct.pack("<Ii3f4ffh", 1, body_id, *pos, *quat, 2e-4 if valid else 0.0, 1 if valid else 0))
    else:
        out.append(struct.pack("<I", 0))
    out.append(struct.pack("<I", 0))  # skeletons
    out.append(
        struct.pack("<I", n)
        + b"".join(struct.pack("<i3ffhf", (body_id << 16) | (i + 1), *pts[i], 0.014, 0, 1e-4) for i in range(n))
    )
    out.append(struct.pack("<II", 0, 0))  # force plates, devices
    s = int(elapsed)
    timecode = ((s // 3600) % 24) << 24 | ((s // 60) % 60) << 16 | (s % 60) << 8 | int((elapsed - s) * 30) % 30
    out.append(struct.pack("<IIdQQQhi", timecode, number % 8, timestamp, mid_exposure, received, transmit, 0, 0))
    return packet(NAT_FRAMEOFDATA, b"".join(out))
