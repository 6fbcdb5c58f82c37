"""The process's operating-system limits (``ulimit -v``, ``ulimit -n``), read before
numpy is imported: pure standard library.

Under an address-space limit, OpenBLAS (numpy's and scipy's copies each) allocates a
buffer per thread when it is loaded and, when the allocation fails, retries for ever at
full CPU: ``duallqr show`` under ``ulimit -v 450000`` never ended. With one thread it
needs one buffer, and ``show`` runs in 168 MB. So under a finite ``RLIMIT_AS`` the entry
point sets ``OPENBLAS_NUM_THREADS=1`` (unless the user chose a value) before anything
imports numpy; worker processes inherit it. Below :data:`MIN_ADDRESS_SPACE` OpenBLAS's
start-up still fails in ways of its own (a spin for ever, or its own "Memory allocation
still failed" line and exit; measured between 300 and 440 MB), so such a limit is refused
at once (:func:`check_address_space`). Above it a command that needs more ends in a
``MemoryError`` (or a shared library that cannot be mapped), which the entry point
reports in one line naming the limit (:func:`out_of_memory`).
"""

from __future__ import annotations

import os
import resource

__all__ = [
    "MIN_ADDRESS_SPACE",
    "address_space_limit",
    "check_address_space",
    "fit_threads_to_the_address_space",
    "is_out_of_memory",
    "out_of_memory",
    "descriptor_limit",
]

_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS",)
#: The smallest address space the program starts in: 450 MiB (``ulimit -v 460800``),
#: where ``show`` runs (168 MB resident) and pydrake's commands fail in one line.
MIN_ADDRESS_SPACE = 450 << 20


def address_space_limit():
    """The soft ``RLIMIT_AS`` in bytes, or None when unlimited."""
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return None if soft == resource.RLIM_INFINITY else soft


def descriptor_limit():
    """The soft ``RLIMIT_NOFILE``, or None when unlimited."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    return None if soft == resource.RLIM_INFINITY else soft


def fit_threads_to_the_address_space() -> None:
    """One OpenBLAS thread under an address-space limit (see the module's docstring)."""
    if address_space_limit() is not None:
        for var in _THREAD_VARIABLES:
            os.environ.setdefault(var, "1")


def check_address_space():
    """The one line's reason when the address-space limit is below :data:`MIN_ADDRESS_SPACE`, else None."""
    limit = address_space_limit()
    if limit is not None and limit < MIN_ADDRESS_SPACE:
        return (
            f"the address-space limit (ulimit -v) is {limit / 1e6:.0f} MB; duallqr needs at least "
            f"{MIN_ADDRESS_SPACE / 1e6:.0f} MB (ulimit -v {MIN_ADDRESS_SPACE >> 10}) to start, its simulations more"
        )
    return None


def is_out_of_memory(exc: BaseException) -> bool:
    """A MemoryError, or an import that failed because a library could not be mapped."""
    if isinstance(exc, MemoryError):
        return True
    text = str(exc).lower()
    return isinstance(exc, (ImportError, OSError)) and (
        "failed to map segment" in text or "cannot allocate memory" in text
    )


def out_of_memory() -> str:
    """The one line's reason when memory ran out."""
    limit = address_space_limit()
    if limit is None:
        return "out of memory"
    return f"out of memory: the address-space limit (ulimit -v) is {limit / 1e6:.0f} MB; raise it (this command needs more)"
