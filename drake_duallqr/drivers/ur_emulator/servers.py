"""The emulator's sockets and loops, run in one (child) process by :func:`run`.

Ports (fixed by UR; ur_rtde's interfaces take none): 29999 dashboard, 30001 / 30002 /
30003 script servers (primary, secondary, real-time: each accepts a ``def ...: ... end``
program; they stream no robot state here), 30004 RTDE (sessions from
:mod:`drake_duallqr.drivers.rtde_server`, on the shared register file). URCap mode: on
``urcap_request[:PORT]`` the emulator connects to ``host:PORT`` (ur_rtde's
ScriptSender, 50002), sends ``request_program\\n`` and runs the program it gets.
A thread per connection (at most :data:`MAX_CLIENTS` per port), one 500 Hz loop thread
(:meth:`Controller.tick`), and the main loop: accepts, the control channel, the RTDE
listener closed while ``rtde_drop`` refuses connections. Everything ends by
``max_seconds``.
"""

from __future__ import annotations

import contextlib
import select
import socket
import sys
import threading
import time

from drake_duallqr.drivers.rtde_server import _check_loopback, _client
from drake_duallqr.drivers.ur_emulator.controller import Controller
from drake_duallqr.drivers.ur_emulator.dashboard import GREETING, answer

__all__ = ["DASHBOARD_PORT", "SCRIPT_PORTS", "RTDE_PORT", "URCAP_PORT", "MAX_CLIENTS", "MAX_SECONDS", "run"]

DASHBOARD_PORT, SCRIPT_PORTS, RTDE_PORT, URCAP_PORT = 29999, (30001, 30002, 30003), 30004, 50002
MAX_CLIENTS = 8
MAX_SECONDS = 24 * 3600.0
PERIOD = 0.002


def _listen(host: str, port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.bind((host, port))
        s.listen(MAX_CLIENTS)
    except OSError:
        s.close()
        raise
    return s


class _Stop:
    """``is_set()`` for a session: the emulator stops, or (RTDE) ``rtde_drop`` ends it."""

    def __init__(self, event, controller=None):
        self.event, self.c = event, controller
        self.generation = controller.rtde_generation if controller is not None else None

    def is_set(self) -> bool:
        return self.event.is_set() or (self.c is not None and self.c.rtde_generation != self.generation)


def _lines(conn, stop, deadline):
    """Lines from ``conn`` until EOF, ``stop`` or the deadline (bounded waits)."""
    buffer = b""
    while not stop.is_set() and time.monotonic() < deadline:
        r, _, _ = select.select([conn], [], [], 0.05)
        if not r:
            continue
        chunk = conn.recv(65536)
        if not chunk:
            return
        buffer += chunk
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            yield line.decode(errors="replace")


def _dashboard(conn, c: Controller, stop, deadline) -> None:
    if c.dashboard_refused:
        return
    conn.sendall((GREETING + "\n").encode())
    for line in _lines(conn, stop, deadline):
        if c.dashboard_refused:
            return
        reply, close = answer(c, line)
        conn.sendall((reply + "\n").encode())
        if close:
            return


def _programs(lines, c: Controller, source: str) -> None:
    """Collect ``def``/``sec`` ... ``end`` programs (column 0) from ``lines`` and load each."""
    program = None
    for line in lines:
        if program is None:
            if line.startswith(("def ", "sec ")):
                program = [line]
            elif line.strip():
                c.log(f"{source}: ignored script line {line.strip()[:60]!r}")
            continue
        program.append(line)
        if line.rstrip() == "end":
            c.load_script("\n".join(program) + "\n", source)
            program = None


def _script_server(conn, c: Controller, stop, deadline, port) -> None:
    _programs(_lines(conn, stop, deadline), c, f"script port {port}")


def _urcap(host: str, port: int, c: Controller, stop, deadline) -> None:
    """Play the External Control URCap: ask ur_rtde's ScriptSender for the program."""
    give_up = min(deadline, time.monotonic() + 10.0)
    while not stop.is_set() and time.monotonic() < give_up:
        try:
            conn = socket.create_connection((host, port), timeout=0.5)
        except OSError:
            time.sleep(0.1)
            continue
        with conn:
            conn.sendall(b"request_program\n")
            c.log(f"URCap: requested the program from {host}:{port}")
            text = _read_until_quiet(conn, stop, min(deadline, time.monotonic() + 5.0))
        # The URCap runs what it gets as the body of its program node (ur_rtde sends its
        # script without the "def rtde_control():" wrapper).
        if text.strip():
            c.load_script("def external_control():\n" + text + ("" if text.endswith("\n") else "\n") + "end\n", "URCap")
        return
    c.log(f"URCap: nobody listens on {host}:{port}")


def _read_until_quiet(conn, stop, deadline, quiet: float = 0.3) -> str:
    """Everything ``conn`` sends until it closes or stays quiet ``quiet`` s after data."""
    data, last = b"", None
    while not stop.is_set() and time.monotonic() < deadline:
        r, _, _ = select.select([conn], [], [], 0.05)
        if r:
            chunk = conn.recv(65536)
            if not chunk:
                break
            data, last = data + chunk, time.monotonic()
        elif last is not None and time.monotonic() - last > quiet:
            break
    return data.decode(errors="replace")


class _View:
    """A session's view of the controller for :func:`rtde_server._session`."""

    def __init__(self, c: Controller, session: int):
        self.values, self.apply, self.c, self.session = c.values, c.apply, c, session

    def setup(self, kind, key, names) -> None:
        with self.c.lock:
            self.c.recipes.setdefault(self.session, []).append((kind, key, list(names)))
            while len(self.c.recipes) > 8:
                del self.c.recipes[min(self.c.recipes)]


def _handle(target, conn, *args) -> None:
    with conn:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with contextlib.suppress(EOFError, TimeoutError, ConnectionError, OSError):
            target(conn, *args)


def _ticker(c: Controller, stop, deadline) -> None:
    next_tick = time.monotonic()
    while not stop.is_set() and time.monotonic() < deadline:
        c.tick()
        next_tick += PERIOD
        delay = next_tick - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.1:  # fell far behind (a loaded machine): do not try to catch up
            next_tick = time.monotonic()


def run(
    host: str = "127.0.0.1", q0=None, apple=None, max_seconds: float = 60.0, channel=None, stop=None, ports=None
) -> dict:
    """Serve the emulated controller on ``host`` until ``max_seconds`` pass, ``stop`` (an
    Event) is set or the channel says ``("stop",)``. Returns the final state.

    ``channel``: a multiprocessing connection. It is sent ``("ready", None)`` once every
    port listens, or ``("error", text)``; then it is read for ``("inject", fault, at)``,
    ``("state",)`` (each answered ``("ok", value)`` or ``("error", text)``) and ``("stop",)``.
    ``ports``: overrides ``{"dashboard": 29999, "script": (30001, 30002, 30003), "rtde": 30004}``.
    """
    from drake_duallqr.protocol import START_Q

    # Many threads share the GIL; a short switch interval keeps the 500 Hz loop and the
    # streams on time (the default 5 ms would let one thread hold it for 2.5 periods).
    sys.setswitchinterval(0.0005)
    ports = {"dashboard": DASHBOARD_PORT, "script": SCRIPT_PORTS, "rtde": RTDE_PORT, **(ports or {})}
    listeners, kinds = {}, {}
    try:
        _check_loopback(host)
        if not 0.0 < float(max_seconds) <= MAX_SECONDS:
            raise ValueError(f"max_seconds must be in (0, {MAX_SECONDS:g}], got {max_seconds}")
        c = Controller(START_Q if q0 is None else q0, apple, horizon=min(float(max_seconds), 10.0))
        for kind, port in [
            ("dashboard", ports["dashboard"]),
            *[("script", p) for p in ports["script"]],
            ("rtde", ports["rtde"]),
        ]:
            s = _listen(host, port)
            listeners[s], kinds[s] = port, kind
    except (OSError, ValueError) as exc:
        for s in listeners:
            s.close()
        if channel is not None:
            channel.send(("error", f"{type(exc).__name__}: {exc}"))
        return {}
    deadline = time.monotonic() + float(max_seconds)
    done = threading.Event()
    threads = [threading.Thread(target=_ticker, args=(c, done, deadline), daemon=True)]
    threads[0].start()
    if channel is not None:
        channel.send(("ready", None))
    counts = {}
    try:

        def sync_rtde_listener():  # closed while rtde_drop refuses connections
            rtde = [s for s, k in kinds.items() if k == "rtde"]
            if c.rtde_refused() and rtde:
                rtde[0].close()
                del listeners[rtde[0]], kinds[rtde[0]]
            elif not rtde and not c.rtde_refused():
                with contextlib.suppress(OSError):
                    s = _listen(host, ports["rtde"])
                    listeners[s], kinds[s] = ports["rtde"], "rtde"

        while time.monotonic() < deadline and not done.is_set() and not (stop is not None and stop.is_set()):
            sync_rtde_listener()
            with c.lock:
                urcap, c.urcap_requests = c.urcap_requests, []
            for port in urcap:
                t = threading.Thread(target=_urcap, args=(host, port, c, done, deadline), daemon=True)
                t.start()
                threads.append(t)
            waitables = list(listeners) + ([channel] if channel is not None else [])
            ready, _, _ = select.select(waitables, [], [], 0.02)
            for s in ready:
                if s is channel:
                    _serve_channel(channel, c, done, sync_rtde_listener)
                    continue
                conn, _ = s.accept()
                port, kind = listeners[s], kinds[s]
                threads = [t for t in threads if t.is_alive()]
                if sum(getattr(t, "port", None) == port for t in threads) >= MAX_CLIENTS:
                    conn.close()
                    continue
                if kind == "dashboard":
                    target, args = _handle, (_dashboard, conn, c, _Stop(done), deadline)
                elif kind == "script":
                    target, args = _handle, (_script_server, conn, c, _Stop(done), deadline, port)
                else:
                    c.log(f"RTDE session connected (generation {c.rtde_generation})")
                    target, args = _client, (conn, _View(c, counts.get(port, 0)), deadline, _Stop(done, c))
                t = threading.Thread(target=target, args=args, daemon=True)
                t.port = port
                t.start()
                threads.append(t)
                counts[port] = counts.get(port, 0) + 1
    finally:
        done.set()
        for s in listeners:
            s.close()
        for t in threads:
            t.join(timeout=1.0)
    state = c.state()
    state["connections"] = counts
    return state


def _serve_channel(channel, c: Controller, done, after_inject) -> None:
    try:
        message = channel.recv()
    except (EOFError, OSError):
        done.set()  # the parent went away
        return
    try:
        if message[0] == "stop":
            done.set()
            channel.send(("ok", None))
        elif message[0] == "inject":
            c.inject(message[1], message[2])
            after_inject()  # rtde_drop / clear take effect before the caller goes on
            channel.send(("ok", None))
        elif message[0] == "state":
            channel.send(("ok", c.state()))
        else:
            channel.send(("error", f"unknown request {message[0]!r}"))
    except (ValueError, TypeError) as exc:
        channel.send(("error", f"{type(exc).__name__}: {exc}"))
