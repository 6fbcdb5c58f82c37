"""A sweep's directory: which files are its own, what a crash or a power cut left in it,
its private copy of the model, compaction, and the lock that keeps one sweep in it.

:mod:`drake_duallqr.experiments.sweep` drives the sweep; this module holds what it does
to its directory (every function takes the directory, none runs a simulation).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import re
import time
from contextlib import contextmanager
from pathlib import Path

from drake_duallqr._atomic import atomic_path
from drake_duallqr._paths import quote
from drake_duallqr.experiments import results as _results
from drake_duallqr.experiments.manifest import MANIFEST

__all__ = [
    "own_files",
    "check_contents",
    "set_aside_damaged",
    "compact",
    "read_model",
    "snapshot",
    "LOCK",
    "locked",
    "check_unlocked",
]

#: The lock file a running sweep holds (``flock``); hidden from Parquet readers.
LOCK = "_sweep.lock"

#: The names the sweep gives its files: parts, and the compacted results.
_OWN_FILE = re.compile(r"(part|results)-[^/]+\.parquet")


def own_files(out_dir: Path):
    """The sweep's own Parquet files in ``out_dir`` (never a file it did not write)."""
    return [f for f in _results.part_files(out_dir) if f.parent == out_dir and _OWN_FILE.fullmatch(f.name)]


def check_contents(out_dir: Path) -> None:
    """Refuse a directory whose Parquet data the sweep did not write: it would read them
    as its results, and compaction would fold them into its own file."""
    if not out_dir.is_dir():
        return
    files = _results.part_files(out_dir)
    own = set(own_files(out_dir))
    foreign = [f for f in files if f not in own]
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise ValueError(
            f"{quote(out_dir)} holds Parquet files no sweep wrote ({quote(foreign[0].relative_to(out_dir))}{more}); "
            "a sweep would read them as its results: choose a new or empty --out"
        )
    if files and not (out_dir / MANIFEST).exists():
        raise ValueError(
            f"{quote(out_dir)} holds sweep results but no {MANIFEST}, so nothing says which sweep they belong to; "
            "choose a new or empty --out"
        )


def set_aside_damaged(out_dir: Path) -> list:
    """Rename every own Parquet file of ``out_dir`` that does not read (zero bytes or cut
    short: what a power cut can leave) to ``NAME.damaged``, out of the readers' sight, so
    a resume runs its runs again; ``[(old name, new name)]``."""
    moved = []
    for f in own_files(out_dir):
        try:
            _results._read_part(f)
        except (ValueError, OSError):
            aside = f.with_name(f.name + ".damaged")
            f.rename(aside)
            moved.append((f.name, aside.name))
    return moved


def compact(out_dir: Path, read_results) -> Path:
    """Fold the parts of a complete sweep into one ``results-*.parquet`` (written before
    the parts are removed); ``read_results`` reads the directory."""
    # Temporary files of writes a crash interrupted; readers never see them. The sweep is
    # complete here, so nothing still writes one.
    for stale in list(out_dir.glob(".part-*.tmp*")) + list(out_dir.glob(".results-*.tmp*")):
        stale.unlink(missing_ok=True)
    parts = own_files(out_dir)
    if len(parts) <= 1:
        return parts[0] if parts else None
    df = read_results(out_dir)
    final = out_dir / f"results-{time.time_ns()}.parquet"
    with atomic_path(final) as tmp:
        df.to_parquet(tmp, index=False)
    for p in parts:
        p.unlink()
    return final


def read_model(spec):
    """``(path, bytes)`` of the sweep's model file, read once: the manifest's hash is of
    these bytes and the runs use them (:func:`snapshot`), so a model rewritten in place
    while the sweep runs changes neither."""
    from drake_duallqr.conventions import shipped_model_path
    from drake_duallqr.learning.tpgmm import load_model

    path = Path(spec.model or shipped_model_path(spec.conventions))
    if path.is_dir():
        raise IsADirectoryError(f"model file is a directory: {path}")
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    content = path.read_bytes()
    spec.conventions.check_model(load_model(path, content), f"model {path}")  # a bad or mismatched model fails here
    return path, content


def snapshot(out_dir: Path, content: bytes) -> Path:
    """The sweep's private copy of its model, ``_inputs/model-SHA.npz`` in its directory
    (hidden from Parquet readers), written once; workers load this file, never the user's."""
    snap = out_dir / "_inputs" / f"model-{hashlib.sha256(content).hexdigest()[:16]}.npz"
    if not (snap.is_file() and snap.read_bytes() == content):
        snap.parent.mkdir(exist_ok=True)
        with atomic_path(snap) as tmp:
            tmp.write_bytes(content)
    return snap


@contextmanager
def locked(out_dir: Path):
    """Hold ``out_dir``'s lock while a sweep runs in it: a second sweep started in the same
    directory meanwhile is refused (its manifest would race the first's, and both would
    run every run). The kernel drops the lock when the holder dies, even by SIGKILL."""
    fd = os.open(out_dir / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ValueError(_busy(out_dir)) from None
    try:
        yield
    finally:
        os.close(fd)


def check_unlocked(out_dir: Path) -> None:
    """Refuse, touching nothing, a directory another sweep is running in."""
    path = out_dir / LOCK
    if not path.is_file():
        return
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise ValueError(_busy(out_dir)) from None
    finally:
        os.close(fd)


def _busy(out_dir: Path) -> str:
    return (
        f"another sweep is running in {quote(out_dir)}: wait for it to end, or choose another --out "
        "(two sweeps in one directory would run every run twice)"
    )
