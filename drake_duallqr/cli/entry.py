"""``duallqr``'s entry point: parse, run the command, and turn every failure into one line.

Exit status: 0 done; 1 refused by the program's checks or by the environment (a
missing or read-only directory, a full disk, a worker that died); 2 refused by argparse;
3 a simulation or robot run that ran but did not end ``ok``; 4 a robot run whose stop
was not confirmed (the arm was not seen at rest: check the robot); 70 a bug (``internal
error``; ``DUALLQR_DEBUG=1`` shows the traceback); 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP
(each handled as Ctrl-C; the process then ends by that signal:
:func:`drake_duallqr.cli.run`); 141 the reader of stdout went away
(``duallqr ... | head``: quiet, as Unix tools do). stderr carries exactly one line on a
failure: control characters in it are escaped, so a path holding a newline cannot split
it, and Drake's log and numpy's RuntimeWarnings stay off it unless ``--verbose``.
"""

from __future__ import annotations

import errno
import os
import signal
import sys

from drake_duallqr.cli.common import Interrupted, UserError
from drake_duallqr.cli.parser import build_parser

__all__ = ["main"]

_VALUE_OPTIONS = ("--rho", "--goal", "--extra-frame", "--start-q", "--base-pose")  # their values may start with '-'
EXIT_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a tool killed by a closed pipe


def _join_negative_values(argv):
    """``--rho -1,0,1`` -> ``--rho=-1,0,1``: argparse would read ``-1,0,1`` as an option."""
    out, it = [], iter(argv)
    for a in it:
        out.append(a)
        if a in _VALUE_OPTIONS:
            v = next(it, None)
            if v is None:
                break
            if len(v) > 1 and v[0] == "-" and (v[1].isdigit() or v[1] == "."):
                out[-1] = f"{a}={v}"
            else:
                out.append(v)
    return out


def one_line(text: str) -> str:
    """``text`` with newlines and other control characters escaped (``\\n``)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def _detach_stdout() -> None:
    """Point stdout at /dev/null: the interpreter's last flush would fail again and print
    'Exception ignored ... BrokenPipeError' on stderr."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # AttributeError: no stdout at all (>&-)
        pass


class StdoutError(OSError):
    """Writing to stdout failed (the reader went away, a full disk): raised by the guard
    :func:`main` puts around ``sys.stdout``, so it is never taken for another OS error
    (a robot's socket, a file)."""


class _GuardedStdout:
    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        if self._stream is None:  # started with stdout closed (>&-): Python made it None
            raise StdoutError(errno.EBADF, "it is closed")
        try:
            return self._stream.write(text)
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror or str(exc)) from None

    def flush(self):
        if self._stream is None:
            return
        try:
            self._stream.flush()
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror or str(exc)) from None

    def __getattr__(self, name):  # isatty, fileno, encoding ...
        return getattr(self._stream, name)


def _cwd_gone() -> bool:
    try:
        os.getcwd()
    except FileNotFoundError:  # the directory the command was started in has been deleted
        return True
    return False


def _error(command: str, text: str, status: int = 1) -> int:
    if _cwd_gone():  # every relative path fails, with a reason that does not say why
        text = f"{text} (the current directory has been deleted: cd to an existing one, or give absolute paths)"
    print(f"duallqr{' ' + command if command else ''}: error: {one_line(text)}", file=sys.stderr)
    return status


def _os_error(command: str, exc: OSError) -> int:
    reason = (exc.strerror or str(exc)).lower()
    if exc.errno in (errno.EMFILE, errno.ENFILE):  # say which limit
        from drake_duallqr._limits_os import descriptor_limit

        reason += f" (the limit, ulimit -n, is {descriptor_limit()})"
    if exc.errno is not None and exc.filename is not None:  # e.g. raised by a library, naming its file
        return _error(command, f"{exc.filename!r}: {reason}")
    return _error(command, str(exc) if exc.errno is None else reason)


def main(argv=None) -> int:
    from drake_duallqr import _interrupt

    real_stdout, sys.stdout = sys.stdout, _GuardedStdout(sys.stdout)
    try:
        with _interrupt.watch():
            try:
                return _main(argv)
            except KeyboardInterrupt:  # before the command started (imports, parsing)
                return _interrupted("", "")
    finally:
        sys.stdout = real_stdout


def _main(argv) -> int:
    from drake_duallqr import _interrupt
    from drake_duallqr._quiet import quiet

    argv = _join_negative_values(sys.argv[1:] if argv is None else [str(a) for a in argv])
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit:  # --help, --version, a usage error: argparse's text out before its exit
            sys.stdout.flush()
            raise
    except StdoutError as exc:  # into a closed pipe or onto a full disk
        return _failed("", exc, False)
    verbose_before = os.environ.get("DUALLQR_VERBOSE")
    if getattr(args, "verbose", False):
        os.environ["DUALLQR_VERBOSE"] = "1"  # worker processes inherit it
    quiet()
    try:
        status = args.func(args)
        sys.stdout.flush()  # a full disk or a closed pipe shows here, not at exit
        return status
    except BaseException as exc:  # each kind is sorted out in _failed
        if isinstance(exc, SystemExit):  # a usage error a command reports as argparse does
            raise
        return _failed(args.command, exc, _interrupt.seen())
    finally:
        if verbose_before is None:
            os.environ.pop("DUALLQR_VERBOSE", None)
        else:
            os.environ["DUALLQR_VERBOSE"] = verbose_before


def _interrupted(cmd: str, detail: str) -> int:
    """The one line of an interruption and its status, 128 + the signal's number (130 for
    Ctrl-C); the signal is named unless it was Ctrl-C."""
    from drake_duallqr import _interrupt

    signum = _interrupt.received()
    by = "" if signum in (None, signal.SIGINT) else f" by {_interrupt.name(signum)}"
    print(f"duallqr{' ' + cmd if cmd else ''}: interrupted{by}{' ' + detail if detail else ''}", file=sys.stderr)
    return 128 + int(signum if signum is not None else signal.SIGINT)


def _failed(cmd: str, exc: BaseException, interrupted: bool) -> int:
    """The one line and the exit status of a command that raised ``exc``."""
    from drake_duallqr._limits_os import is_out_of_memory, out_of_memory
    from drake_duallqr.experiments.runner import RunAborted, RunInterrupted  # stdlib only: cheap for every command

    if is_out_of_memory(exc):  # first: what follows imports modules, which needs memory
        return _error(cmd, out_of_memory())
    if isinstance(exc, StdoutError):
        _detach_stdout()
        if exc.errno == errno.EPIPE:  # the reader went away: quiet, as Unix tools are
            return EXIT_PIPE
        return _error(cmd, f"cannot write to standard output: {(exc.strerror or str(exc)).lower()}")  # (cmd "": --help)
    if isinstance(exc, RunInterrupted):  # Ctrl-C in an experiment: how far it got, how to go on
        return _interrupted(cmd, one_line(exc))
    if isinstance(exc, KeyboardInterrupt) or interrupted:  # Ctrl-C, maybe turned into another error on its way
        return _interrupted(cmd, one_line(exc) if isinstance(exc, Interrupted) else "")
    from drake_duallqr._extras import MissingExtraError
    from drake_duallqr.drivers.safety import SafetyFault  # numpy only

    if isinstance(exc, (UserError, RunAborted, ValueError, ConnectionError, MissingExtraError, SafetyFault)):
        # RunAborted: a worker died; the message says what was saved and how to continue.
        # ConnectionError, MissingExtraError, SafetyFault: the robot, an extra, a refusal.
        return _error(cmd, str(exc), getattr(exc, "status", 1))
    if isinstance(exc, OSError):  # FileNotFoundError, PermissionError, a full disk, a read-only file system
        return _os_error(cmd, exc)
    if os.environ.get("DUALLQR_DEBUG"):  # a bug, not a user error: one line, the traceback on request
        raise exc
    print(
        f"duallqr {cmd}: internal error: {type(exc).__name__}: {one_line(exc)} (set DUALLQR_DEBUG=1 for the traceback)",
        file=sys.stderr,
    )
    return 70
