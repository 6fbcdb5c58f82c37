"""Shared helpers of the reliability tests: the CLI in-process and as a subprocess.

In-process calls (``cli_main``) are used wherever a failure stays inside Python; a real
subprocess (``cli_proc``) wherever the process itself may die (Drake aborts, SIGKILL).
Every helper that expects a failure checks the contract of docs/reliability.md: a
non-zero exit, exactly one non-empty line on stderr, never a traceback.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drake_duallqr.learning.demos import generate_demonstrations


class CliResult:
    def __init__(self, rc, out, err):
        self.rc, self.out, self.err = rc, out, err

    @property
    def lines(self):
        return [line for line in self.err.strip().splitlines() if line.strip()]

    def one_line_error(self) -> str:
        """The single stderr line of a failed command (asserts the contract)."""
        assert self.rc != 0, f"expected a failure, got exit 0; stdout: {self.out[-500:]}"
        assert "Traceback" not in self.err, self.err
        assert len(self.lines) == 1, self.err
        return self.lines[0]


@pytest.fixture
def cli_main(capfd):
    """``duallqr ARGS`` in this process: CliResult(exit status, stdout, stderr)."""
    from drake_duallqr.cli import main

    def run(*args):
        capfd.readouterr()
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # argparse exits; main() itself returns
            rc = exc.code
        out, err = capfd.readouterr()
        return CliResult(rc, out, err)

    return run


def cli_proc(*args, timeout=300, **kw) -> CliResult:
    """``duallqr ARGS`` as a separate process."""
    r = subprocess.run([sys.executable, "-m", "drake_duallqr.cli", *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw)
    return CliResult(r.returncode, r.stdout, r.stderr)


@pytest.fixture
def demos_df():
    """A small valid demonstration table (2 demonstrations, ~320 samples each)."""
    return generate_demonstrations(2, seed=3)


# ----------------------------------------------------------------------------- processes
def children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def descendants(pid: int) -> list[int]:
    out = []
    for c in children(pid):
        out += [c] + descendants(c)
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for(predicate, timeout=120.0, period=0.02):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if predicate():
            return True
        time.sleep(period)
    return False


@pytest.fixture
def tools():
    """The helpers above for test modules (conftest is not importable under importlib mode)."""
    from types import SimpleNamespace

    return SimpleNamespace(cli_proc=cli_proc, children=children, descendants=descendants, alive=alive, wait_for=wait_for)
