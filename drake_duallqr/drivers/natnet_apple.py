"""OptiTrack Motive over NatNet as an apple-pose source (the interface of
:mod:`~drake_duallqr.drivers.apple_sources`), and its calibration.

:class:`NatNetApple` wraps PyPI ``natnet`` (the ``robot`` extra): a rigid body by name or
id, mapped into the world with a calibration ``X_W_M`` (mocap frame M in the world) and
``X_B_T`` (target in the rigid body), read by :func:`load_calibration`.
"""

from __future__ import annotations

import ipaddress
import math
import threading
from pathlib import Path

import numpy as np

from drake_duallqr._extras import require
from drake_duallqr.drivers.apple_sources import ApplePose, TimedSource, as_pose6
from drake_duallqr.poses import matrix_to_pose, pose_to_matrix

__all__ = ["NatNetApple", "load_calibration", "quaternion_xyzw_to_matrix"]


def quaternion_xyzw_to_matrix(q) -> np.ndarray:
    """Rotation (3, 3) of a quaternion in NatNet's and ROS's order ``(x, y, z, w)``."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or not np.linalg.norm(q) > 1e-9:
        raise ValueError(f"quaternion (x, y, z, w) must be 4 finite values, not all zero; got {q.tolist()}")
    return Rotation.from_quat(q).as_matrix()


class NatNetApple(TimedSource):
    """An OptiTrack rigid body over NatNet as the apple's target frame.

    Parameters
    ----------
    server : Motive's IP address. ``body``: rigid-body name or id (None: the only one).
    X_W_M, X_B_T : calibration poses (6,): the mocap frame in the world, the target in the
        rigid body (:func:`load_calibration`). ``latency``: Motive's reported system
        latency (s), added to the time since a frame was received.
    local_address, use_multicast : NatNet client settings (Motive's streaming pane). None
        (default): unicast from 127.0.0.1 for a loopback server (Motive on this machine,
        or :mod:`~drake_duallqr.drivers.natnet_server`), multicast from 0.0.0.0 otherwise.
    client : a ``natnet.NatNetClient`` (made from the settings when None).

    Frames are taken newest first: one whose frame number is not above the newest seen is
    dropped (counted in :attr:`rejected`), so out-of-order or repeated UDP frames never
    move the pose back; after :attr:`RESYNC_S` s of nothing but such frames (Motive
    restarted) the stream is followed again. A frame without the body, or with its
    tracking-valid flag clear, leaves the last pose ageing. Late frames: the delay of each
    frame (receive time minus Motive's frame timestamp, two different clocks) is compared
    with the smallest seen (a floor rising by at most :attr:`DRIFT` s/s, for clock drift);
    the excess is added to the age. A stream late from its first frame cannot be told.
    """

    RESYNC_S = 2.0
    DRIFT = 2e-4
    CONNECT_ATTEMPT_S = 1.0
    MODELDEF_RETRY_S = 1.0

    def __init__(
        self,
        server: str,
        body=None,
        X_W_M=(0.0,) * 6,
        X_B_T=(0.0,) * 6,
        latency: float = 0.0,
        clock=None,
        local_address=None,
        use_multicast=None,
        client=None,
    ):
        super().__init__(clock)
        self.server, self.body = server, body
        self._T_W_M = pose_to_matrix(as_pose6(X_W_M, "calibration X_W_M"))
        self._T_B_T = pose_to_matrix(as_pose6(X_B_T, "calibration X_B_T"))
        if not (math.isfinite(latency) and latency >= 0.0):
            raise ValueError(f"NatNet latency must be non-negative (s), got {latency}")
        self.latency = float(latency)
        loopback = _is_loopback(server)
        self.use_multicast = (not loopback) if use_multicast is None else bool(use_multicast)
        self.local_address = local_address or ("127.0.0.1" if loopback and not self.use_multicast else "0.0.0.0")
        if client is None:
            natnet = require("natnet", "robot", "OptiTrack apple poses (--apple natnet:...)")
            client = natnet.NatNetClient(
                server_ip_address=server, local_ip_address=self.local_address, use_multicast=self.use_multicast
            )
        self._client = client
        self._names = {}
        self._lock = threading.Lock()
        self._latest = None  # (x_WT, received, excess delay, frame number)
        self._newest = None  # the newest frame number seen
        self._accepted_at = None
        self._floor = None  # (smallest frame delay seen, when)
        self._modeldef_at = None  # when the model definitions were last requested (None: not connected)
        self.rejected = 0
        self.frames = 0
        client.on_data_description_received_event.handlers.append(self._on_descriptions)
        client.on_data_frame_received_event.handlers.append(self._on_frame)

    def start(self, timeout: float = 5.0) -> None:
        """Connect (the connect request is re-sent every second: UDP may lose it), ask for
        the model definitions and receive frames in the client's threads."""
        super().start()
        deadline = self.clock.now() + timeout
        while True:
            attempt = min(self.CONNECT_ATTEMPT_S, max(deadline - self.clock.now(), 0.1))
            try:
                self._client.connect(attempt)
                break
            except TimeoutError:
                if self.clock.now() >= deadline:
                    raise ConnectionError(
                        f"no NatNet server answered at {self.server} within {timeout:g} s (Motive streaming on? local interface? unicast/multicast as in Motive?)"
                    ) from None
        self._request_modeldef()
        self._client.run_async()

    def close(self) -> None:
        self._client.shutdown()

    @property
    def server_info(self):
        """The server's ``natnet.ServerInfo`` (application, versions), None before :meth:`start`."""
        return self._client.server_info

    @property
    def names(self) -> dict:
        """Rigid-body name -> id from the model definitions (empty until they arrive)."""
        return dict(self._names)

    @property
    def newest_frame(self):
        """The newest NatNet frame number seen (None before the first)."""
        return self._newest

    @property
    def pose_frame(self):
        """The frame number of the pose :meth:`latest` gives (None before the first)."""
        with self._lock:
            return None if self._latest is None else self._latest[3]

    def _request_modeldef(self) -> None:
        self._modeldef_at = self.clock.now()
        self._client.request_modeldef()

    def _on_descriptions(self, descriptions) -> None:
        self._names = {rb.name: rb.id_num for rb in descriptions.rigid_bodies}

    def _body_id(self, bodies):
        if self.body is None:
            ids = {rb.id_num for rb in bodies}
            return ids.pop() if len(ids) == 1 else None
        if isinstance(self.body, int) or str(self.body).isdigit():
            return int(self.body)
        return self._names.get(self.body)

    def _on_frame(self, frame) -> None:
        received = self.clock.now()
        number = frame.prefix.frame_number if frame.prefix is not None else None
        if number is not None and self._newest is not None and number <= self._newest:
            if received - self._accepted_at < self.RESYNC_S:
                self.rejected += 1
                return
            self._floor = None  # nothing new for RESYNC_S s: the server restarted, follow it
        if number is not None:
            self._newest, self._accepted_at = number, received
        self.frames += 1
        excess = self._excess_delay(frame, received)
        body_id = self._body_id(frame.rigid_bodies)
        if (
            body_id is None
            and self.body is not None
            and self._modeldef_at is not None
            and received - self._modeldef_at >= self.MODELDEF_RETRY_S
        ):
            self._request_modeldef()  # the model definitions (UDP) were lost: ask again
        for rb in frame.rigid_bodies:
            if rb.id_num != body_id or rb.tracking_valid is False:
                continue
            T_M_B = np.eye(4)
            T_M_B[:3, :3] = quaternion_xyzw_to_matrix(rb.rot)  # NatNet: (qx, qy, qz, qw)
            T_M_B[:3, 3] = rb.pos
            x_WT = matrix_to_pose(self._T_W_M @ T_M_B @ self._T_B_T)
            with self._lock:
                self._latest = (x_WT, received, excess, number)

    def _excess_delay(self, frame, received) -> float:
        """How much later than the quickest frame so far this one arrived (s, >= 0)."""
        stamp = getattr(frame.suffix, "timestamp", None)
        if stamp is None or not math.isfinite(stamp):
            return 0.0
        delay = received - stamp
        if self._floor is not None:
            floor = self._floor[0] + self.DRIFT * (received - self._floor[1])
            if floor <= delay:
                self._floor = (floor, received)
                return delay - floor
        self._floor = (delay, received)
        return 0.0

    def latest(self):
        self._now()
        with self._lock:
            latest = self._latest
        if latest is None:
            return None
        x_WT, received, excess, _ = latest
        return ApplePose(x_WT.copy(), self.clock.now() - received + excess + self.latency, received - excess - self._t0)


def _is_loopback(host) -> bool:
    if str(host).lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def load_calibration(path) -> dict:
    """``{"X_W_M": (6,), "X_B_T": (6,)}`` from a YAML or JSON file (each key optional,
    default zeros; values ``[x, y, z, roll, pitch, yaw]`` in m and rad)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"calibration file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"calibration file {path}: not YAML/JSON ({(str(exc).splitlines() or [''])[0]})") from None
    if not isinstance(data, dict):
        raise ValueError(f"calibration file {path}: expected a mapping with X_W_M and X_B_T")
    unknown = sorted(set(data) - {"X_W_M", "X_B_T"})
    if unknown:
        raise ValueError(
            f"calibration file {path}: unknown keys {', '.join(map(str, unknown))} (expected X_W_M, X_B_T)"
        )
    return {k: as_pose6(data.get(k, [0.0] * 6), f"{path}: {k}") for k in ("X_W_M", "X_B_T")}
