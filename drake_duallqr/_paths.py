"""Paths in messages, and output paths checked before a command does any work.

Every output is validated before the run (so a run never fails at its end, with some
files written and others not) and then written atomically (:mod:`drake_duallqr._atomic`).
The checks: the suffix is one the writer produces, the output is none of the command's
inputs (the same file, through any link), the directory exists (a file's parent; a
directory output's parent) and is a directory, and a file can be created in it (a
probe, so a read-only file system, missing permissions or a full inode table show
here). Each failure is one ``ValueError`` line naming the path and the cause.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

__all__ = ["quote", "same_file", "check_not_input", "check_writable_dir", "check_output_file", "check_output_dir"]


def quote(path) -> str:
    """A path for a one-line message: quoted, with newlines and other control
    characters escaped (``'a\\nb.csv'``), so no file name can split the line."""
    return repr(os.fspath(path))


def same_file(a, b) -> bool:
    """True when ``a`` and ``b`` name the same file or directory (links resolved)."""
    a, b = Path(a), Path(b)
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def _cause(exc: OSError) -> str:
    if exc.errno == errno.EROFS:
        return "read-only file system"
    return (exc.strerror or str(exc)).lower()


def check_writable_dir(directory, what: str) -> None:
    """Refuse unless a file can be created (and removed) in ``directory``.

    ``what`` names the output in the message, e.g. ``"--out 'a/m.npz'"``."""
    d = Path(directory)
    if not d.exists():
        anc = _existing_ancestor(d)
        if anc.is_dir():
            raise ValueError(f"cannot write {what}: the directory {quote(d)} does not exist")
        raise ValueError(f"cannot write {what}: {quote(anc)} is a file, not a directory")
    if not d.is_dir():
        raise ValueError(f"cannot write {what}: {quote(d)} is a file, not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=".duallqr-probe-", dir=d)
    except OSError as exc:
        raise ValueError(f"cannot write {what}: {quote(d)} is not writable ({_cause(exc)})") from None
    os.close(fd)
    os.unlink(probe)


def check_not_input(path, what: str, inputs) -> None:
    """Refuse an output that is one of ``inputs`` (``{label: path}``; the same file
    through any link counts, None entries are skipped)."""
    for label, src in inputs.items():
        if src is not None and same_file(path, src):
            raise ValueError(
                f"{what} is the input {label} {quote(src)}: an output never overwrites an input; choose another name"
            )


def check_output_file(path, option: str, suffixes, inputs=None) -> Path:
    """Check an output file before the run (see the module docstring).

    Parameters
    ----------
    path : the output file.
    option : its option, for messages (``"--out"``).
    suffixes : the suffixes its writer produces (``(".npz",)``), lower case.
    inputs : ``{label: path}`` of the command's input files (None entries skipped).
    """
    p = Path(path)
    what = f"{option} {quote(p)}"
    check_not_input(p, what, inputs or {})
    suffix = p.suffix.lower()
    if suffix not in suffixes:
        raise ValueError(
            f"unsupported output type {suffix or '(none)'!r} (expected {' or '.join(suffixes)}) for {what}"
        )
    if p.is_dir():
        raise ValueError(f"cannot write {what}: it is a directory")
    check_writable_dir(p.parent, what)
    return p


def check_output_dir(path, option: str, inputs=None, create_parents: bool = False) -> Path:
    """Check an output directory before the run: not an input, not a file, writable;
    when it does not exist yet, its parent must (``create_parents``: any existing
    ancestor will do, for a command's default such as ``results/paper``)."""
    p = Path(path)
    what = f"{option} {quote(p)}"
    check_not_input(p, what, inputs or {})
    if os.path.lexists(p) and not p.is_dir():
        raise ValueError(f"{what} exists and is not a directory")
    if p.is_dir():
        check_writable_dir(p, what)
    elif create_parents:
        anc = _existing_ancestor(p)
        if not anc.is_dir():
            raise ValueError(f"cannot write {what}: {quote(anc)} is a file, not a directory")
        check_writable_dir(anc, what)
    else:
        check_writable_dir(p.parent, what)
    return p
