"""Resource limits (X rows): each command runs as a process under the limit
(``resource.setrlimit`` in ``preexec_fn``, as ``ulimit`` sets it) with a timeout, and ends
in seconds: it works, or it prints one line naming the limit."""

import resource
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from drake_duallqr._limits_os import MIN_ADDRESS_SPACE


def _limited(args, limit, value, timeout=120, **kw):
    def preexec():
        resource.setrlimit(limit, (value, value))

    t0 = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
        **kw,
    )
    return r, time.monotonic() - t0


def _one_line(r):
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_show_under_450_mib_of_address_space_runs(tmp_path):
    """Before: OpenBLAS's start-up spun at full CPU for ever (still running after 20 s)."""
    r, took = _limited(["show"], resource.RLIMIT_AS, MIN_ADDRESS_SPACE, cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "K =" in r.stdout or "components" in r.stdout


@pytest.mark.parametrize("mb", [200, 300, 400])
def test_show_under_a_smaller_limit_is_one_line_at_once(tmp_path, mb):
    """Before: at 300-440 MB a spin for ever or OpenBLAS's own 'Memory allocation still
    failed' line; at 200 MB a MemoryError traceback."""
    r, took = _limited(["show"], resource.RLIMIT_AS, mb << 20, timeout=30, cwd=tmp_path)
    line = _one_line(r)
    assert (
        line.startswith("duallqr show: error: the address-space limit (ulimit -v) is ")
        and "needs at least 472 MB" in line
    ), line
    assert took < 10


def test_a_simulation_beyond_the_limit_is_one_line_naming_it(tmp_path):
    r, took = _limited(
        ["simulate", "--out", tmp_path / "s.parquet"], resource.RLIMIT_AS, MIN_ADDRESS_SPACE, cwd=tmp_path
    )
    line = _one_line(r)
    assert (
        line
        == "duallqr simulate: error: out of memory: the address-space limit (ulimit -v) is 472 MB; raise it (this command needs more)"
    ), line
    assert not (tmp_path / "s.parquet").exists() and took < 60


def test_train_under_1_gib_runs(tmp_path):
    r, took = _limited(
        ["train", "--out", tmp_path / "m.npz", "--quiet", "-K", "3"],
        resource.RLIMIT_AS,
        1 << 30,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (tmp_path / "m.npz").is_file()


def test_a_sweep_under_16_descriptors_is_one_line_before_any_worker_starts(tmp_path):
    """Before: 'too many open files', then the fork server's EOFError traceback."""
    args = [
        "sweep",
        "--rho=0,1",
        "--controllers",
        "dual",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "2",
        "--quiet",
        "--out",
        tmp_path / "s",
    ]
    r, took = _limited(args, resource.RLIMIT_NOFILE, 16, timeout=60, cwd=tmp_path)
    line = _one_line(r)
    assert line == (
        "duallqr sweep: error: 2 worker processes need about 32 open files; the limit (ulimit -n) is 16: "
        "raise it or run with --workers 1"
    ), line
    assert not list((tmp_path / "s").glob("*.parquet"))


def test_the_same_sweep_with_one_worker_runs_under_16_descriptors(tmp_path):
    args = [
        "sweep",
        "--rho=0",
        "--controllers",
        "dual",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "1",
        "--quiet",
        "--out",
        tmp_path / "s",
    ]
    r, _ = _limited(args, resource.RLIMIT_NOFILE, 16, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_a_file_of_100000_demonstrations_is_refused_before_training(tmp_path, cli_main):
    """Before: train reached 5.2 GB and was still running after 90 s."""
    n = 100_000
    df = pd.DataFrame(
        {
            "demo": np.repeat(np.arange(n), 10),
            "t": np.tile(np.arange(10) * 0.05, n),
            "x": 0.4,
            "y": 0.1,
            "z": 0.3,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": 0.0,
        }
    )
    df["x"] += np.random.default_rng(0).normal(0, 0.01, len(df))
    df.to_parquet(tmp_path / "big.parquet")
    t0 = time.monotonic()
    r = cli_main("train", "--demos", tmp_path / "big.parquet", "--out", tmp_path / "m.npz")
    assert r.one_line_error().endswith(
        "big.parquet: 100,000 demonstrations; at most 10,000 are read (limits.MAX_DEMOS)"
    )
    assert time.monotonic() - t0 < 30 and not (tmp_path / "m.npz").exists()


def test_the_authors_cross_pairing_is_bounded_before_it_is_made():
    from drake_duallqr.learning.demos import check_training_size

    check_training_size(40, 96, "cross")  # the shipped set: 153,600 points
    with pytest.raises(
        ValueError, match=r"200 x 200 pairs x 96 samples are 3,840,000 points to fit; at most 1,000,000"
    ):
        check_training_size(200, 96, "cross")


def test_a_file_size_limit_is_one_line_and_the_old_file_is_kept(tmp_path):
    """ulimit -f: Python ignores SIGXFSZ, so the write fails with EFBIG; the atomic writer
    names the target and removes its temporary."""
    (tmp_path / "d.csv").write_text("the old demonstrations")
    r, took = _limited(
        ["demos", "--out", "d.csv", "--n", "40"], resource.RLIMIT_FSIZE, 64 << 10, timeout=60, cwd=tmp_path
    )
    assert _one_line(r) == "duallqr demos: error: cannot write 'd.csv': file too large"
    assert (tmp_path / "d.csv").read_text() == "the old demonstrations"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.csv"]
