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

from drake_duallqr.learning.synthetic import generate_demonstrations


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
    r = subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )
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

    return SimpleNamespace(
        cli_proc=cli_proc, children=children, descendants=descendants, alive=alive, wait_for=wait_for
    )


# ----------------------------------------------------------------------------- files
def snapshot(*roots) -> dict:
    """Every file and directory under ``roots``: path -> SHA-256 of its bytes (None for
    a directory). Two equal snapshots: nothing was created, changed or removed."""
    import hashlib

    out = {}
    for root in roots:
        root = Path(root)
        if not root.exists():
            out[str(root)] = "absent"
            continue
        for p in [root, *sorted(root.rglob("*"))]:
            out[str(p)] = None if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


@pytest.fixture
def read_only_dir(tmp_path):
    """A directory holding one file, ``kept.txt``, in which nothing can be created.

    As an ordinary user, ``chmod 555``; as root (which permissions do not stop), a
    read-only tmpfs mounted on it, the file written before the remount."""
    d = tmp_path / "read_only"
    d.mkdir()
    if os.geteuid() != 0:
        (d / "kept.txt").write_text("keep me")
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=1m", "duallqr-test", str(d)], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("root without mount(8): no way to make a read-only directory here")
    try:
        (d / "kept.txt").write_text("keep me")
        subprocess.run(["mount", "-o", "remount,ro", str(d)], check=True, capture_output=True)
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


@pytest.fixture
def files():
    """Helpers for the file-safety tests (conftest is not importable under importlib mode)."""
    from types import SimpleNamespace

    return SimpleNamespace(snapshot=snapshot)


@pytest.fixture
def refused(cli_main):
    """``refused(*ARGS, keep=(PATH, ...), status=1)``: run ``duallqr ARGS``, check it fails
    with one line and ``status``, and that nothing under ``keep`` changed; the line."""

    def run(*args, keep=(), status=1):
        before = snapshot(*keep)
        r = cli_main(*args)
        line = r.one_line_error()
        assert r.rc == status, (r.rc, line)
        assert snapshot(*keep) == before, "a refused command changed files"
        return line

    return run
