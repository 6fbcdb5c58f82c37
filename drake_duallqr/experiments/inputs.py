"""An experiment's model, read once: a private copy its worker processes load.

Workers build their Rigs from a model *path*, each when its first task arrives, so
a model file rewritten in place while an experiment runs (``duallqr train --out m.npz``
in another terminal) would feed the later tasks a different model than the earlier
ones, without a word. :func:`pinned_model` reads the file's bytes once, hashes those
bytes, and gives the workers a private file holding exactly them.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["pinned_model"]


@contextmanager
def pinned_model(path, local: bool = True):
    """Yield ``(path to use, sha256 of its bytes)`` for a user's model file ``path``.

    ``local``: the workers run on this machine, so a private copy in a temporary
    directory (removed afterwards) is used; otherwise (a remote Dask cluster, which
    could not see it) the path itself, as before. ``""`` or None, the shipped model, is
    part of the installation and is used as it is (sha256 None)."""
    if not path:
        yield path, None
        return
    from drake_duallqr.learning.tpgmm import load_model

    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"model file is a directory: {path}")
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    content = path.read_bytes()
    load_model(path, content)  # a bad model fails here, in its own words
    sha = hashlib.sha256(content).hexdigest()
    if not local:
        yield str(path), sha
        return
    d = tempfile.mkdtemp(prefix="duallqr-model-")
    try:
        copy = Path(d) / f"model-{sha[:16]}.npz"
        copy.write_bytes(content)
        yield str(copy), sha
    finally:
        shutil.rmtree(d, ignore_errors=True)
