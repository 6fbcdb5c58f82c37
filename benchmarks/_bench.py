"""Shared helpers of the benchmarks: timing loops, the machine description, output.

Not a test: nothing here asserts on speed. Every script prints a table and, with
``--json PATH``, writes its figures together with :func:`machine` so a number is never
quoted without the machine and the load it was measured under.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

__all__ = ["machine", "time_per_call", "load_average", "quiet_drake", "write_json", "add_common_args"]


def load_average() -> tuple:
    """(1, 5, 15)-minute load averages, or () where the OS has none."""
    try:
        return tuple(round(v, 2) for v in os.getloadavg())
    except OSError:
        return ()


def machine() -> dict:
    """CPU, cores, memory, OS and the versions that matter, plus the load right now."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem_gb = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    import numpy
    import pydrake

    try:
        from importlib.metadata import version

        drake_version = version("drake")
    except Exception:  # a source build of Drake has no distribution metadata
        drake_version = getattr(pydrake, "__version__", "unknown")
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gb": mem_gb,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "drake": drake_version,
        "numpy": numpy.__version__,
        "load_average": load_average(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def time_per_call(fn, n: int, repeat: int = 7, warmup: int = 1) -> dict:
    """Seconds per call of ``fn(i)`` for ``i = 0 .. n-1``, ``repeat`` times.

    Returns ``{"min": s, "median": s, "n": n, "repeat": repeat}``: the min of the
    per-repeat means is the figure least disturbed by other load, the median the typical.
    """
    for _ in range(warmup):
        for i in range(min(n, 10)):
            fn(i)
    means = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in range(n):
            fn(i)
        means.append((time.perf_counter() - t0) / n)
    return {"min": min(means), "median": statistics.median(means), "n": n, "repeat": repeat}


def quiet_drake() -> None:
    """Silence Drake's per-step warnings (a stuck IK is in the run's status)."""
    import logging

    import pydrake  # noqa: F401  (sets up the "drake" logger)

    logging.getLogger("drake").setLevel(logging.ERROR)


def add_common_args(parser) -> None:
    parser.add_argument("--json", metavar="PATH", help="also write the figures and the machine description as JSON")


def write_json(path, name: str, figures: dict) -> None:
    """Merge ``{name: figures, "machine": ...}`` into the JSON file at ``path``."""
    if not path:
        return
    p = Path(path)
    data = json.loads(p.read_text()) if p.exists() else {}
    data[name] = figures
    data.setdefault("machine", machine())
    data["machine"]["load_average_end"] = load_average()
    p.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    print(f"wrote {p}", file=sys.stderr)
