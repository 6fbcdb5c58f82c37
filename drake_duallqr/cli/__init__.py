"""The ``duallqr`` command line: argument parsing, checks, progress and printing only.

Modules: :mod:`.parser` (``duallqr`` and its exit statuses), :mod:`.help` (the help's
layout, the two groups of commands, the examples, did-you-mean), :mod:`.core_parsers`,
:mod:`.robot_parsers` and :mod:`.experiment_parsers` (every command's options, by group),
:mod:`.options` (their value types), :mod:`.commands` (demos, train, show, simulate),
:mod:`.experiments` (sweep, grasp, ablation, beyond, report), :mod:`.common` (what they
share), :mod:`.entry` (the entry point and its exit statuses: every failure is one line
on stderr).

This module imports nothing heavy, so that Ctrl-C while the rest loads (numpy, pandas,
a few hundred milliseconds) still ends with one line and status 130.

:func:`main` returns the exit status (tests call it in-process); :func:`run` is the
process's entry point (the ``duallqr`` script, ``python -m drake_duallqr.cli``).
"""

import sys

__all__ = ["main", "run", "build_parser", "cli_reference"]


def main(argv=None) -> int:
    """``duallqr ARGS`` (default ``sys.argv[1:]``); returns the exit status."""
    args = sys.argv[1:] if argv is None else [str(a) for a in argv]
    cmd = next((a for a in args if not a.startswith("-")), "")
    try:
        from drake_duallqr import _limits_os

        _hold_closed_standard_descriptors()
        too_small = _limits_os.check_address_space()
        if too_small:  # OpenBLAS's start-up would spin or exit in its own words
            print(f"duallqr{' ' + cmd if cmd else ''}: error: {too_small}", file=sys.stderr)
            return 1
        _limits_os.fit_threads_to_the_address_space()  # before anything imports numpy
        from drake_duallqr.cli.entry import main as run
    except KeyboardInterrupt:
        print("duallqr: interrupted", file=sys.stderr)
        return 130
    except (MemoryError, ImportError, OSError) as exc:  # memory ran out while loading
        return _out_of_memory(cmd, exc)
    try:
        return run(argv)
    except (MemoryError, ImportError, OSError) as exc:  # ... or while reporting another failure
        return _out_of_memory(cmd, exc)


def _out_of_memory(cmd: str, exc: BaseException) -> int:
    from drake_duallqr import _limits_os

    if not _limits_os.is_out_of_memory(exc):
        raise exc
    print(f"duallqr{' ' + cmd if cmd else ''}: error: {_limits_os.out_of_memory()}", file=sys.stderr)
    return 1


def _hold_closed_standard_descriptors() -> None:
    """Put /dev/null on a closed descriptor 0, 1 or 2 (``duallqr ... >&-``): the next file
    opened would otherwise get that number, and anything written to "stdout" (a C
    library's printf, a child process) would land in that file. Python has already set
    ``sys.stdout`` to None; writing to it is then the one-line stdout error."""
    import os

    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            null = os.open(os.devnull, os.O_RDWR)  # the lowest free number: fd itself
            if null != fd:
                os.dup2(null, fd)
                os.close(null)


def run() -> None:
    """Run :func:`main` on ``sys.argv`` and exit with its status.

    After Ctrl-C (status 130, its one line printed) the process ends as Python ends on an
    uncaught KeyboardInterrupt: clean-up and ``atexit`` first, then death by SIGINT, which
    a shell reports as status 130 and which stops a shell loop around ``duallqr``. Always
    this way, because CPython ends by SIGINT anyway when the interrupt landed inside
    code an extension ran with ``PyRun_String`` (pandas' import does), under ``python -m``;
    a plain ``sys.exit(130)`` would make the status depend on where the signal landed.
    After SIGTERM (143) or SIGHUP (129), handled as Ctrl-C, the process ends by that signal.
    """
    status = main()
    if status == 130:
        sys.stderr.flush()
        sys.excepthook = lambda *exc: None  # the one line is out; no traceback after it
        raise KeyboardInterrupt
    if status in (129, 143):  # SIGHUP, SIGTERM: handled as Ctrl-C, then ended by the signal itself
        import atexit
        import os
        import signal

        sys.stdout.flush()
        sys.stderr.flush()
        atexit._run_exitfuncs()
        signal.signal(status - 128, signal.SIG_DFL)
        os.kill(os.getpid(), status - 128)
    sys.exit(status)


def build_parser():
    """The argparse parser of every command (:func:`drake_duallqr.cli.parser.build_parser`)."""
    from drake_duallqr.cli.parser import build_parser

    return build_parser()


def cli_reference() -> str:
    """Markdown CLI reference (docs/cli.md), :func:`drake_duallqr.cli.parser.cli_reference`."""
    from drake_duallqr.cli.parser import cli_reference

    return cli_reference()
