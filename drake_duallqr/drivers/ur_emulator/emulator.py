"""The emulator in a child process (:class:`UrControllerEmulator`) and in the foreground
(:func:`serve_forever`, for the CLI)."""

from __future__ import annotations

import multiprocessing
import threading
import time

import numpy as np

from drake_duallqr.drivers.rtde_server import _check_loopback
from drake_duallqr.drivers.ur_emulator.controller import FAULTS
from drake_duallqr.drivers.ur_emulator.servers import MAX_SECONDS, run
from drake_duallqr.protocol import START_Q

__all__ = ["UrControllerEmulator", "serve_forever"]

START_TIMEOUT = 60.0  # s for the child to import and listen (a loaded 2-core machine)
REPLY_TIMEOUT = 5.0  # s for the child to answer a request


def _apple(apple):
    if apple is None:
        return None
    x_WT_rest, release_angle, epoch = apple
    x = np.asarray(x_WT_rest, dtype=float)
    if x.shape != (6,) or not np.all(np.isfinite(x)):
        raise ValueError(f"apple x_WT_rest must be 6 finite values, got {x_WT_rest!r}")
    return (x.tolist(), float(release_angle), float(epoch))


class UrControllerEmulator:
    """An emulated UR5e e-Series controller on a loopback address, in a child process
    (ur_rtde's constructors block in C++ holding the GIL, so the servers cannot be threads
    of the client's process).

    Parameters
    ----------
    host : a loopback address (127.0.0.0/8 or ::1); anything else is refused (ValueError).
        The ports are UR's fixed ones, so concurrent emulators need distinct addresses.
    q0 : (6,) start joints (default START_Q).
    apple : None or ``(x_WT_rest (6,), release_angle_rad, epoch)`` (wall-clock epoch, s):
        the vacuum seals on ``PendulumApple(x_WT_rest, release_angle).pose_at(time.time() - epoch)``.
    max_seconds : the child ends by itself after this long.
    start : start at once (else call :meth:`start`).
    """

    def __init__(self, host: str = "127.0.0.1", q0=START_Q, apple=None, max_seconds: float = 60.0, start: bool = True):
        _check_loopback(host)
        if not 0.0 < float(max_seconds) <= MAX_SECONDS:
            raise ValueError(f"max_seconds must be in (0, {MAX_SECONDS:g}], got {max_seconds}")
        self.host = host
        q0 = np.asarray(START_Q if q0 is None else q0, dtype=float)
        if q0.shape != (6,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be 6 finite joint positions (rad), got {q0.tolist()}")
        self.q0 = q0.tolist()
        self.apple = _apple(apple)
        self.max_seconds = float(max_seconds)
        self._process, self._channel, self._lock = None, None, threading.Lock()
        if start:
            self.start()

    def start(self) -> UrControllerEmulator:
        """Start the child; return once every port listens (OSError with the reason if not)."""
        if self._process is not None:
            raise RuntimeError("the emulator is already started")
        ctx = multiprocessing.get_context("spawn")
        self._channel, child = ctx.Pipe(duplex=True)
        self._process = ctx.Process(
            target=run,
            args=(self.host, self.q0, self.apple, self.max_seconds, child),
            daemon=True,
            name=f"ur-emulator-{self.host}",
        )
        self._process.start()
        child.close()
        deadline = time.monotonic() + START_TIMEOUT
        try:
            while not self._channel.poll(0.1):
                if not self._process.is_alive() or time.monotonic() > deadline:
                    raise OSError(f"the UR emulator on {self.host} did not start (exit code {self._process.exitcode})")
            status, text = self._channel.recv()
        except (EOFError, OSError) as exc:
            self.stop()
            raise OSError(f"the UR emulator on {self.host} did not start: {exc}") from None
        if status != "ready":
            self.stop()
            raise OSError(f"the UR emulator cannot listen on {self.host}: {text}")
        return self

    def _request(self, *message):
        with self._lock:
            if self._process is None or not self._process.is_alive():
                raise RuntimeError(f"the UR emulator on {self.host} is not running")
            self._channel.send(message)
            if not self._channel.poll(REPLY_TIMEOUT):
                raise TimeoutError(f"the UR emulator on {self.host} did not answer {message[0]!r}")
            status, value = self._channel.recv()
        if status != "ok":
            raise ValueError(value)
        return value

    def inject(self, fault: str, at: float | None = None) -> None:
        """Inject ``fault`` now, or ``at`` s after the emulator started. Faults:
        ``script_silent``, ``program_stop``, ``rtde_drop[:SECONDS]``, ``protective_stop``,
        ``emergency_stop``, ``dashboard_refuse``, ``servoj_delay:SECONDS``,
        ``urcap_request[:PORT]``, ``clear`` (ends the standing ones, releases the e-stop)."""
        if str(fault).partition(":")[0] not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; known: {', '.join(FAULTS)}")
        self._request("inject", str(fault), None if at is None else float(at))

    def state(self) -> dict:
        """The controller now: ``t``, ``q``, ``qd``, ``program_running``, ``robot_mode``,
        ``safety_mode``, ``commands`` / ``executed`` (by command id), ``last_motion`` (wall
        time), ``analog_input0``, ``sealed``, ``events``, ... (see Controller.state)."""
        return self._request("state")

    inspect = state

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the child (asked first, terminated after ``timeout`` s, this child only)."""
        process, self._process = self._process, None
        if process is None:
            return
        if process.is_alive():
            try:
                self._channel.send(("stop",))
            except (OSError, ValueError):
                pass
            process.join(timeout=timeout)
        if process.is_alive():
            process.terminate()
            process.join(timeout=timeout)
        self._channel.close()

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.is_alive()

    def __enter__(self):
        if self._process is None:
            self.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    def __del__(self):  # a forgotten emulator still ends its child (max_seconds bounds it anyway)
        try:
            self.stop(timeout=1.0)
        except (AttributeError, OSError, ValueError):
            return


def serve_forever(
    host: str = "127.0.0.1", q0=None, apple=None, max_seconds: float = 3600.0, faults=(), log=print
) -> dict:
    """Run the emulator in this process until Ctrl-C or ``max_seconds``; return its final
    state. ``faults``: ``(fault, at)`` pairs scheduled at start. ``log``: called with a line
    once it listens and on the way out."""
    import multiprocessing.connection as mpc

    _check_loopback(host)
    parent, child = mpc.Pipe(duplex=True)
    stop = threading.Event()
    result = {}

    def serve():
        result.update(run(host, q0, _apple(apple), max_seconds, child, stop))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    status, text = parent.recv() if parent.poll(START_TIMEOUT) else ("error", "did not start in time")
    if status != "ready":
        thread.join(timeout=5.0)
        raise OSError(f"the UR emulator cannot listen on {host}: {text}")
    for fault, at in faults:
        parent.send(("inject", fault, at))
        status, text = parent.recv()
        if status != "ok":
            stop.set()
            raise ValueError(text)
    log(f"UR controller emulator on {host} (dashboard 29999, script 30001-30003, RTDE 30004); Ctrl-C stops it")
    try:
        while thread.is_alive():
            thread.join(timeout=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        thread.join(timeout=5.0)
    log(f"UR controller emulator on {host} stopped")
    return result
