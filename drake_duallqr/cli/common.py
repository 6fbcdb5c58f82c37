"""What the commands share: the one-line error, printing, progress, the worker count.

What goes where (docs/cli.md): results (tables, metrics, JSON) on stdout, through
``print`` or :func:`print_json`; progress, notes (:func:`say`, :func:`note`) and
warnings (:func:`warning`) on stderr. ``--quiet`` silences the progress and the notes.
"""

from __future__ import annotations

import json
import sys

__all__ = [
    "UserError",
    "Interrupted",
    "EXIT_STOP_UNCONFIRMED",
    "print_json",
    "table",
    "Progress",
    "Counted",
    "workers",
    "note",
    "say",
    "warning",
    "conventions",
    "switches",
]


class UserError(Exception):
    """An error the user can fix; printed as one line. ``status``: the exit status (1;
    :data:`EXIT_STOP_UNCONFIRMED` for a robot not seen to stop)."""

    def __init__(self, message: str = "", status: int = 1):
        super().__init__(message)
        self.status = status


class Interrupted(KeyboardInterrupt):
    """A command's interruption with something to say (what was kept); its text follows
    "interrupted" on the one line."""


#: Exit status of a robot run whose stop was not confirmed (the arm not seen at rest).
EXIT_STOP_UNCONFIRMED = 4


def _json_safe(obj):
    """Non-finite floats become null: strict JSON parsers (jq) reject Infinity and NaN."""
    if isinstance(obj, float) and not (obj == obj and abs(obj) != float("inf")):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def print_json(obj) -> None:
    print(json.dumps(_json_safe(json.loads(json.dumps(obj, default=float))), sort_keys=True))


def table(rows, headers) -> str:
    widths = [max(len(str(r[i])) for r in rows + [headers]) for i in range(len(headers))]

    def line(r):
        return "  ".join(str(v).rjust(w) if i else str(v).ljust(w) for i, (v, w) in enumerate(zip(r, widths)))

    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows])


def conventions(args, base):
    """--conventions NAME (or ``base``), then every --convention NAME=VALUE on top."""
    from drake_duallqr.conventions import named

    c = named(args.conventions) if args.conventions else base
    return c.with_assignments(args.convention) if args.convention else c


def switches(d: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in d.items())


def note(args, text: str) -> None:
    """A note on stderr (not an error), unless ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(f"duallqr {args.command}: note: {text}", file=sys.stderr)


def say(args, text: str) -> None:
    """A line of what the command did (``wrote ...``) or where to look, on stderr, unless ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr, flush=True)


def warning(args, text: str) -> None:
    """A warning on stderr, ``--quiet`` or not: the command went on, but the user should know."""
    print(f"duallqr {args.command}: warning: {text}", file=sys.stderr)


def workers(args):
    """``--workers`` clamped to the cores this process may use, with a note when it was
    more (a process per chunk beyond the cores only adds memory and start-up)."""
    from drake_duallqr.experiments.runner import usable_cores

    n = args.workers
    if n is not None and not args.scheduler and n > usable_cores():
        note(args, f"--workers {n} is more than the {usable_cores()} usable cores; using {usable_cores()}")
        n = usable_cores()
    return n


class Progress:
    """done/total, rate and ETA on stderr: one updating line on a terminal, sparse lines otherwise."""

    def __init__(self, label: str, quiet: bool = False):
        self.label = label
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, p) -> None:
        import time

        if self.quiet:
            return
        now = time.perf_counter()
        final = p.done >= p.total
        if not final and now - self._last < (0.2 if self.tty else 10.0):
            return
        self._last = now
        eta = "--" if p.eta_s == float("inf") else f"{p.eta_s:.0f} s"
        msg = f"{self.label}: {p.done}/{p.total} runs, {p.rate:.1f} runs/s, ETA {eta}" + (
            f", {p.failed} not ok" if p.failed else ""
        )
        if self.tty:
            print("\r\033[K" + msg, end="\n" if final else "", file=sys.stderr, flush=True)
        else:
            print(msg, file=sys.stderr, flush=True)


class Counted:
    """(done, total, elapsed) in the shape Progress reads."""

    def __init__(self, done, total, elapsed):
        self.done, self.total, self.failed = done, total, 0
        self.rate = done / elapsed if elapsed > 0 else 0.0
        self.eta_s = (total - done) / self.rate if self.rate > 0 else float("inf")
