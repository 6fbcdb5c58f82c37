"""A loopback RTDE server: the robot side of UR's Real-Time Data Exchange protocol (v2),
serving a :class:`~drake_duallqr.drivers.rtde_sim.SimulatedUr5e`, so that the *real*
``rtde_receive.RTDEReceiveInterface`` can be tested without a robot.

Protocol (UR's RTDE guide; all integers big-endian): every package is ``uint16 size``
(header included), ``uint8 type``, payload. The client asks

* ``V`` REQUEST_PROTOCOL_VERSION (``uint16`` version) -> ``uint8`` accepted;
* ``v`` GET_URCONTROL_VERSION -> ``uint32`` major, minor, bugfix, build;
* ``O`` CONTROL_PACKAGE_SETUP_OUTPUTS (``double`` frequency, comma-separated names) ->
  ``uint8`` recipe id, comma-separated types (``NOT_FOUND`` for names not served);
* ``I`` CONTROL_PACKAGE_SETUP_INPUTS (names) -> recipe id, types;
* ``S`` CONTROL_PACKAGE_START / ``P`` PAUSE -> ``uint8`` accepted;

then the server streams ``U`` DATA_PACKAGEs (recipe id, the values in recipe order) at the
requested frequency, and applies the client's ``U`` packages to its inputs (standard
digital outputs). Only the outputs in :data:`OUTPUT_TYPES` are served (the fields the
driver reads and ur_rtde's default recipe); unknown ones are ``NOT_FOUND``.

Safety of the test set-up: the server binds loopback addresses only (127.0.0.0/8, ::1),
serves at most four clients at once (a thread each), and stops by itself after ``max_seconds``. It runs in a
child process (:func:`loopback_rtde_server`): ur_rtde's constructors block in C++
holding the GIL, so a server thread in the client's process would never run.
"""

from __future__ import annotations

import contextlib
import ipaddress
import multiprocessing
import select
import socket
import struct
import threading
import time

import numpy as np

__all__ = ["RTDE_PORT", "OUTPUT_TYPES", "INPUT_TYPES", "serve", "loopback_rtde_server"]

RTDE_PORT = 30004  # fixed by UR (ur_rtde's interfaces take no port)
CONTROLLER_VERSION = (5, 11, 0, 0)
MAX_CLIENTS = 4

#: RTDE type of every output served (UR's RTDE guide).
OUTPUT_TYPES = {
    **dict.fromkeys(
        [
            "timestamp",
            "actual_execution_time",
            "speed_scaling",
            "target_speed_fraction",
            "actual_momentum",
            "actual_main_voltage",
            "actual_robot_voltage",
            "actual_robot_current",
            "standard_analog_input0",
            "standard_analog_input1",
            "standard_analog_output0",
            "standard_analog_output1",
            "payload",
        ],
        "DOUBLE",
    ),
    **dict.fromkeys(
        [
            "target_q",
            "target_qd",
            "target_qdd",
            "target_current",
            "target_moment",
            "actual_q",
            "actual_qd",
            "actual_current",
            "joint_control_output",
            "actual_TCP_pose",
            "actual_TCP_speed",
            "actual_TCP_force",
            "target_TCP_pose",
            "target_TCP_speed",
            "joint_temperatures",
            "actual_joint_voltage",
            "ft_raw_wrench",
            "payload_inertia",
        ],
        "VECTOR6D",
    ),
    **dict.fromkeys(["actual_tool_accelerometer", "payload_cog"], "VECTOR3D"),
    **dict.fromkeys(["actual_digital_input_bits", "actual_digital_output_bits"], "UINT64"),
    **dict.fromkeys(["robot_mode", "safety_mode"], "INT32"),
    **dict.fromkeys(["runtime_state", "robot_status_bits", "safety_status_bits"], "UINT32"),
    "joint_mode": "VECTOR6INT32",
    **{f"output_int_register_{i}": "INT32" for i in range(48)},
    **{f"output_double_register_{i}": "DOUBLE" for i in range(48)},
    **dict.fromkeys(["output_bit_registers0_to_31", "output_bit_registers32_to_63"], "UINT32"),
    **{f"output_bit_register_{i}": "BOOL" for i in range(64, 128)},
    **{f"input_int_register_{i}": "INT32" for i in range(48)},
    **{f"input_double_register_{i}": "DOUBLE" for i in range(48)},
    **dict.fromkeys(["input_bit_registers0_to_31", "input_bit_registers32_to_63"], "UINT32"),
}
#: RTDE inputs the server accepts (this module's robot acts on the standard digital
#: outputs only; :mod:`drake_duallqr.drivers.ur_emulator` keeps them all in its registers).
INPUT_TYPES = {
    **dict.fromkeys(
        [
            "standard_digital_output_mask",
            "standard_digital_output",
            "tool_digital_output_mask",
            "tool_digital_output",
            "configurable_digital_output_mask",
            "configurable_digital_output",
            "standard_analog_output_mask",
            "standard_analog_output_type",
        ],
        "UINT8",
    ),
    **dict.fromkeys(["standard_analog_output_0", "standard_analog_output_1", "speed_slider_fraction"], "DOUBLE"),
    "speed_slider_mask": "UINT32",
    "external_force_torque": "VECTOR6D",
    **{f"input_int_register_{i}": "INT32" for i in range(48)},
    **{f"input_double_register_{i}": "DOUBLE" for i in range(48)},
    **{f"input_bit_register_{i}": "BOOL" for i in range(64, 128)},
    **dict.fromkeys(["input_bit_registers0_to_31", "input_bit_registers32_to_63"], "UINT32"),
}
_FORMATS = {
    "DOUBLE": "d",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "BOOL": "?",
}


def _check_loopback(host: str) -> None:
    try:
        ok = ipaddress.ip_address(host).is_loopback
    except ValueError:
        ok = False
    if not ok:
        raise ValueError(f"the RTDE test server binds loopback addresses only (127.0.0.0/8, ::1), got {host!r}")


def _values(robot, names) -> list:
    """The current value of every requested output of ``robot`` (zeros where not modelled)."""
    return flatten(names, _known(robot), OUTPUT_TYPES)


def flatten(names, known: dict, types=None) -> list:
    """The flat values of the outputs ``names`` in recipe order: ``known[name]()`` where
    given, else 0; vectors broadcast to their length (ints for VECTOR6INT32)."""
    types = OUTPUT_TYPES if types is None else types
    out = []
    for name in names:
        typ = types[name]
        v = known[name]() if name in known else 0
        if typ.startswith("VECTOR"):
            v = np.broadcast_to(np.asarray(v, dtype=float), (int(typ[6]),))
            cast = int if "INT" in typ else float
            out.extend(cast(x) for x in v)
        elif typ == "DOUBLE":
            out.append(float(v))
        elif typ == "BOOL":
            out.append(bool(v))
        else:
            out.append(int(v))
    return out


def _known(robot) -> dict:
    robot.update()
    from drake_duallqr.ur5e.kinematics import ur_tcp_pose

    known = {
        "timestamp": lambda: robot._t,
        "actual_q": lambda: robot.model.q,
        "actual_qd": lambda: robot.model.qd,
        "target_q": lambda: robot.model.target,
        "actual_TCP_pose": lambda: ur_tcp_pose(robot.model.q),
        "robot_mode": lambda: robot.robot_mode,
        "safety_mode": lambda: robot.safety_mode,
        "runtime_state": lambda: 2 if robot.program_running else 1,
        "robot_status_bits": lambda: int(robot.robot_mode >= 4) | int(robot.program_running) << 1,
        "safety_status_bits": lambda: 1 << (robot.safety_mode - 1) if 1 <= robot.safety_mode <= 7 else 0,
        "standard_analog_input0": lambda: robot.pressure_bar * robot.vacuum.volts_per_bar,
        "actual_digital_output_bits": lambda: robot.digital_out,
        "speed_scaling": lambda: 1.0,
        "target_speed_fraction": lambda: 1.0,
    }
    return known


def _send(conn, kind: str, payload: bytes = b"") -> None:
    conn.sendall(struct.pack(">HB", 3 + len(payload), ord(kind)) + payload)


def _recv_exact(conn, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        if time.monotonic() > deadline:
            raise TimeoutError("RTDE test server: time is up")
        r, _, _ = select.select([conn], [], [], 0.05)
        if r:
            chunk = conn.recv(n - len(data))
            if not chunk:
                raise EOFError
            data += chunk
    return data


def _group(names, flat) -> dict:
    """The values of an input package by name (vectors as tuples) from its flat unpacking."""
    values, i = {}, 0
    for name in names:
        typ = INPUT_TYPES.get(name, "")
        n = int(typ[6]) if typ.startswith("VECTOR") else 1
        values[name] = flat[i] if n == 1 else tuple(flat[i : i + n])
        i += n
    return values


def _session(conn, robot, deadline: float, stop=None) -> None:
    """One client: answer set-up requests; stream data packages while started.

    ``robot`` is the session's view of the shared robot: ``values(names) -> list`` (the
    flat values of the outputs, in recipe order) and ``apply(values: dict)`` (a client's
    input package by name), each taking the robot's lock (:class:`_Locked`; the UR
    controller emulator has its own). ``stop``: anything with ``is_set()``."""
    outputs, out_fmt, period, started, next_send = [], ">B", 0.008, False, 0.0
    inputs = {}  # recipe id -> (names, struct format)
    while time.monotonic() < deadline and not (stop is not None and stop.is_set()):
        wait = max(0.0, next_send - time.monotonic()) if started else 0.05
        r, _, _ = select.select([conn], [], [], min(wait, 0.05))
        if r:
            size, kind = struct.unpack(">HB", _recv_exact(conn, 3, deadline))
            body = _recv_exact(conn, size - 3, deadline)
            kind = chr(kind)
            if kind == "V":
                (version,) = struct.unpack(">H", body)
                _send(conn, "V", struct.pack(">B", int(version in (1, 2))))
            elif kind == "v":
                _send(conn, "v", struct.pack(">IIII", *CONTROLLER_VERSION))
            elif kind == "O":
                (frequency,) = struct.unpack(">d", body[:8])
                outputs = [n for n in body[8:].decode().split(",") if n]
                types = [OUTPUT_TYPES.get(n, "NOT_FOUND") for n in outputs]
                _send(conn, "O", struct.pack(">B", 1) + ",".join(types).encode())
                if "NOT_FOUND" not in types:
                    out_fmt = ">B" + "".join(_FORMATS[t] for t in types)
                period = 1.0 / min(max(frequency, 1.0), 500.0)
                if hasattr(robot, "setup"):
                    robot.setup("outputs", frequency, outputs)
            elif kind == "I":
                names = [n for n in body.decode().split(",") if n]
                types = [INPUT_TYPES.get(n, "NOT_FOUND") for n in names]
                recipe = len(inputs) + 1
                inputs[recipe] = (names, ">" + "".join(_FORMATS.get(t, "") for t in types))
                if hasattr(robot, "setup"):  # the emulator records the recipes clients set up
                    robot.setup("inputs", recipe, names)
                _send(conn, "I", struct.pack(">B", recipe) + ",".join(types).encode())
            elif kind == "S":
                started = bool(outputs) and out_fmt != ">B"
                _send(conn, "S", struct.pack(">B", int(started)))
                next_send = time.monotonic()
            elif kind == "P":
                started = False
                _send(conn, "P", struct.pack(">B", 1))
            elif kind == "U" and body and body[0] in inputs:
                names, fmt = inputs[body[0]]
                flat = struct.unpack(fmt, body[1:])
                robot.apply(_group(names, flat))
        if started and time.monotonic() >= next_send:
            _send(conn, "U", struct.pack(out_fmt, 1, *robot.values(outputs)))
            next_send += period


def serve(
    host: str = "127.0.0.1",
    port: int = RTDE_PORT,
    max_seconds: float = 10.0,
    q0=None,
    q_target=None,
    ready=None,
    stop=None,
) -> int:
    """Serve RTDE clients until ``max_seconds`` have passed (or ``stop`` is set).

    The robot is a wall-clock :class:`SimulatedUr5e` at ``q0`` (default START_Q); with
    ``q_target`` it servos there (look-ahead 0.03 s, gain 600) from the start, so a client
    sees the joints move. ``ready``: a multiprocessing connection told ``"ok"`` once the
    socket listens (or the error text); ``stop``: a multiprocessing Event that ends it
    early. Returns the number of sessions served (one thread each, at most four at once).
    """
    from drake_duallqr.drivers.clocks import WallClock
    from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
    from drake_duallqr.protocol import START_Q

    try:
        _check_loopback(host)
        if not 0.0 < max_seconds <= 120.0:
            raise ValueError(f"max_seconds must be in (0, 120], got {max_seconds}")
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        listener = socket.socket(family, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind((host, port))
        listener.listen(MAX_CLIENTS)
    except (OSError, ValueError) as exc:
        if ready is not None:
            ready.send(f"{type(exc).__name__}: {exc}")
        return 0
    robot = SimulatedUr5e(START_Q if q0 is None else q0, clock=WallClock())
    if q_target is not None:
        robot.model.servo(np.asarray(q_target, dtype=float))
    deadline = time.monotonic() + max_seconds
    if ready is not None:
        ready.send("ok")
    lock = threading.Lock()
    threads = []
    with listener:
        while time.monotonic() < deadline and not (stop is not None and stop.is_set()):
            r, _, _ = select.select([listener], [], [], 0.05)
            if not r:
                continue
            conn, _ = listener.accept()
            threads = [t for t in threads if t.is_alive()]
            if len(threads) >= MAX_CLIENTS:
                conn.close()
                continue
            thread = threading.Thread(target=_client, args=(conn, _Locked(robot, lock), deadline, stop), daemon=True)
            thread.start()
            threads.append(thread)
    for thread in threads:
        thread.join(timeout=1.0)
    return len(threads)


class _Locked:
    """The robot seen by one session thread: every access under the server's lock."""

    def __init__(self, robot, lock):
        self._robot, self._lock = robot, lock

    def values(self, names):
        with self._lock:
            return _values(self._robot, names)

    def apply(self, values: dict):
        if "standard_digital_output_mask" in values:
            self.set_digital_out(values["standard_digital_output_mask"], values["standard_digital_output"])

    def set_digital_out(self, mask, level):
        with self._lock:
            self._robot.digital_out = (self._robot.digital_out & ~mask) | (level & mask)


def _client(conn, robot, deadline, stop) -> None:
    with conn:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with contextlib.suppress(EOFError, TimeoutError, ConnectionError, OSError):
            _session(conn, robot, deadline, stop)


@contextlib.contextmanager
def loopback_rtde_server(
    host: str = "127.0.0.1", port: int = RTDE_PORT, max_seconds: float = 20.0, q0=None, q_target=None
):
    """Run :func:`serve` in a child process for the ``with`` block; yields ``host``.

    Raises OSError with the server's reason if it cannot listen (e.g. the port is taken).
    The child stops by itself after ``max_seconds``; on leaving the block it is told to
    stop and joined, and terminated (this child only) if it has not ended 5 s later.
    """
    _check_loopback(host)
    ctx = multiprocessing.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    stop = ctx.Event()
    process = ctx.Process(target=serve, args=(host, port, max_seconds, q0, q_target, child, stop), daemon=True)
    process.start()
    try:
        deadline = time.monotonic() + 60.0
        while not parent.poll(0.1):
            if not process.is_alive() or time.monotonic() > deadline:
                raise OSError(f"the RTDE test server did not start (exit code {process.exitcode})")
        status = parent.recv()
        if status != "ok":
            raise OSError(f"the RTDE test server cannot listen on {host}:{port}: {status}")
        yield host
    finally:
        stop.set()
        process.join(timeout=5.0)
        if process.is_alive():
            process.terminate()
            process.join(timeout=5.0)
