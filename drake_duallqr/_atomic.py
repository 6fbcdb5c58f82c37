"""Atomic, durable file writes: a hidden temporary beside the target, synced, renamed over.

A crash or an error while writing leaves the previous file intact (and a hidden
temporary that readers of Parquet datasets ignore, being "."-prefixed). Each write has
its own temporary (``.NAME.RANDOM.tmp``, made by :func:`tempfile.mkstemp` in the
target's directory), so two commands writing one output at the same time never write
into each other's file: the target ends as one of the two, whole. The temporary's data
are flushed to the disk (``fsync``) before the rename and the directory after it, so a
power cut leaves the old file or the new one, never a zero-byte or truncated file under
the target's name. An operating system error while writing (a full disk, a read-only
file system) is re-raised as one ``OSError`` line naming the target, not the temporary,
and the temporary is removed.
"""

import errno
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from drake_duallqr._paths import quote

__all__ = ["atomic_path", "fsync_path", "write_parquet", "write_text"]

# mkstemp makes its file 0600; the output gets the mode a plain open() would give it.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def fsync_path(path, directory: bool = False) -> None:
    """Flush a written file (or a directory's entries) to the disk."""
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path, suffix: str = ""):
    """Yield a fresh temporary path to write; on success it is synced and replaces ``path``.

    ``suffix`` is appended to the temporary name for writers that insist on one
    (``numpy.savez`` adds ``.npz`` otherwise, matplotlib picks its format by it)."""
    path = Path(path)
    tmp = None
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent)
        os.close(fd)
        tmp = Path(name)
        os.chmod(tmp, 0o666 & ~_UMASK)
        yield tmp
        fsync_path(tmp)
        os.replace(tmp, path)
        fsync_path(path.parent, directory=True)
    except OSError as exc:
        reason = (exc.strerror or str(exc)).lower() if exc.errno != errno.EROFS else "read-only file system"
        raise OSError(f"cannot write {quote(path)}: {reason}") from None
    finally:
        if tmp is not None and tmp.exists():
            tmp.unlink()


def write_parquet(path, df) -> Path:
    """Write the DataFrame ``df`` to ``path`` atomically (no index)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        df.to_parquet(tmp, index=False)
    return path


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
