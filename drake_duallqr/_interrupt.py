"""Ctrl-C, SIGTERM and SIGHUP, remembered, and all three handled as Ctrl-C.

A supervisor stops a program with SIGTERM (systemd, ``docker stop``, ``kill``) and a
closing terminal sends SIGHUP: on a robot each must do what Ctrl-C does (stop the arm
first, keep what is done, one line, exit). So inside :func:`watch` all of
:data:`SIGNALS` raise KeyboardInterrupt, and :func:`received` says which one arrived.

An interrupt that lands inside an import or a C++ call can come back as another
exception (pydrake raises ImportError "initialization failed" when it arrives during its
import). Inside :func:`watch`, :func:`seen` says whether a signal arrived, so such an
exception still ends as an interruption (the runner's
:class:`~drake_duallqr.experiments.runner.RunInterrupted`, the CLI's status 128 + the
signal's number). :func:`deferred` holds the signals back during a block that must not
be cut (pydrake's import: cut in its logging set-up, Drake prints a 40-line "Could not
initialize pydrake" trace to stderr itself) and raises after; :func:`held` holds them
without raising (stopping a robot: a second Ctrl-C must not cut the stop short).
"""

import os
import signal
from contextlib import contextmanager

__all__ = ["SIGNALS", "watch", "seen", "received", "name", "deferred", "held"]

#: The signals handled as Ctrl-C.
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_SEEN = [None]  # the first signal number received inside watch(), or None


def seen() -> bool:
    """True when one of :data:`SIGNALS` arrived inside the current :func:`watch`."""
    return _SEEN[0] is not None


def received():
    """The number of the signal that arrived inside the current :func:`watch` (None: none)."""
    return _SEEN[0]


def name(signum) -> str:
    """``SIGTERM`` for 15, ...; ``SIGINT`` for None."""
    return signal.Signals(signum if signum is not None else signal.SIGINT).name


def _note(signum) -> None:
    if _SEEN[0] is None:
        _SEEN[0] = signum


def _handler(signum, frame):
    _note(signum)
    raise KeyboardInterrupt


def _install(handler, signals=SIGNALS) -> dict:
    """Install ``handler`` for each of ``signals``; the previous handlers (empty when not
    on the main thread, where Python allows no handler)."""
    previous = {}
    try:
        for s in signals:
            previous[s] = signal.signal(s, handler)
    except ValueError:  # not the main thread: Python's own handlers stay
        _restore(previous)
        return {}
    return previous


def _restore(previous: dict) -> None:
    for s, h in previous.items():
        signal.signal(s, h)


def _import_native_libraries() -> None:
    """numpy (and so OpenBLAS) imported before SIGTERM and SIGHUP get a Python handler.
    A Python handler runs between bytecodes only: a process stuck in C code (OpenBLAS
    start-up spins forever under a small address-space limit) would then ignore SIGTERM,
    where the default action ends it at once; numpy's import is where such a spin
    happens. Ctrl-C keeps its handler throughout."""
    try:
        import numpy  # noqa: F401
    except ImportError:
        pass


@contextmanager
def watch():
    """Record the signals (each raising KeyboardInterrupt) until the block ends."""
    _SEEN[0] = None
    previous = _install(_handler, (signal.SIGINT,))
    _import_native_libraries()
    previous.update(_install(_handler, SIGNALS[1:]))
    try:
        yield
    finally:
        _restore(previous)
        _SEEN[0] = None


@contextmanager
def held():
    """The signals during the block are recorded (:func:`seen`) but raise nothing."""
    previous = _install(lambda signum, frame: _note(signum))
    try:
        yield
    finally:
        _restore(previous)


@contextmanager
def deferred():
    """A signal during the block is held, and raised as KeyboardInterrupt when it ends."""
    pending = []

    def hold(signum, frame):
        pending.append(signum)
        _note(signum)

    previous = _install(hold)
    if not previous:
        yield
        return
    try:
        yield
    finally:
        _restore(previous)
        if pending:  # delivered now, to whatever would have received it
            before = previous.get(pending[0])
            if callable(before):  # ours, or Python's default_int_handler: KeyboardInterrupt
                before(pending[0], None)
            elif before == signal.SIG_DFL:  # the default action (SIGTERM, SIGHUP: the end)
                os.kill(os.getpid(), pending[0])
