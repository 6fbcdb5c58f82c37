"""Crash safety of ``duallqr sweep``: SIGKILL a worker, SIGKILL the parent (also in the
middle of writing a file); the rerun completes every run exactly once, every file readable.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from drake_duallqr.experiments.sweep import read_results
from drake_duallqr.experiments.sweep_design import plan_runs, run_id, sweep_spec

# 2 controllers x 5 rho x (none, x high) x 1 goal = 20 runs in 10 chunks: long enough
# to be killed in the middle, short enough for a test.
ARGS = [
    "sweep",
    "--controllers",
    "dual,single",
    "--rho=-1,-0.5,0,0.5,1",
    "--axes",
    "x",
    "--amplitudes",
    "high",
    "--goals",
    "central",
    "--quiet",
]
SPEC = sweep_spec(
    "paper",
    controllers=("dual", "single"),
    rhos=(-1.0, -0.5, 0.0, 0.5, 1.0),
    axes=("x",),
    amplitudes=("high",),
    goals=("central",),
)
# A 6-run sweep (3 chunks) for the kills inside a write, one worker.
SMALL_ARGS = [
    "sweep",
    "--controllers",
    "dual",
    "--rho=-1,0,1",
    "--axes",
    "x",
    "--amplitudes",
    "high",
    "--goals",
    "central",
    "--quiet",
    "--workers",
    "1",
]
SMALL_SPEC = sweep_spec(
    "paper", controllers=("dual",), rhos=(-1.0, 0.0, 1.0), axes=("x",), amplitudes=("high",), goals=("central",)
)


def _expected_ids(spec):
    return {run_id(spec.preset, c, r, *run) for (c, r), runs in plan_runs(spec) for run in runs}


def check_complete(out: Path, spec):
    """Every file readable, no temporary left, every run exactly once, nothing extra."""
    json.loads((out / "_sweep.json").read_text())
    files = sorted(p for p in out.glob("*.parquet") if not p.name.startswith("."))
    assert len(files) == 1, files  # compacted
    raw = pd.concat([pd.read_parquet(f) for f in files])
    assert raw["run_id"].is_unique
    assert set(raw["run_id"]) == _expected_ids(spec)
    assert set(read_results(out)["run_id"]) == _expected_ids(spec)
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def _start(args, out):
    return subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", *args, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _reap(tools, pids):
    """Kill (by pid) whatever we started that is still alive, then report it."""
    left = [p for p in pids if tools.alive(p)]
    for p in left:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


def _parts(out):
    return [p for p in out.glob("part-*.parquet")]


def test_sigkill_of_a_worker_stops_with_one_line_and_the_rerun_completes(tmp_path, tools, cli_main):
    out = tmp_path / "sweep"
    proc = _start(ARGS + ["--workers", "2"], out)
    started = []
    try:
        assert tools.wait_for(lambda: _parts(out)), "no chunk finished"
        # Workers are the forkserver's children, grandchildren of the sweep process.
        workers = lambda: [p for p in tools.descendants(proc.pid) if p not in tools.children(proc.pid)]
        assert tools.wait_for(workers, timeout=30)
        started = tools.descendants(proc.pid)
        os.kill(workers()[0], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=120)  # before the fix: waited forever
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [l for l in stderr.strip().splitlines() if l.strip()]
    assert proc.returncode not in (0, None) and "Traceback" not in stderr and len(lines) == 1, stderr
    assert "a sweep worker died (killed, or out of memory) after" in lines[0]
    assert "rerun the same command to continue" in lines[0]
    assert tools.wait_for(lambda: not [p for p in started if tools.alive(p)], timeout=30), "processes left behind"
    assert not _reap(tools, started)

    before = read_results(out)
    assert 0 < len(before) < SPEC.n_runs
    rerun = cli_main(*ARGS, "--workers", "1", "--out", out, "--json")
    assert rerun.rc == 0, rerun.err
    summary = json.loads(rerun.out.strip().splitlines()[-1])
    assert summary["skipped"] == len(before) and summary["ran"] == SPEC.n_runs - len(before)
    check_complete(out, SPEC)
    after = read_results(out).set_index("run_id").loc[before["run_id"]].reset_index()
    pd.testing.assert_frame_equal(after, before, check_like=True)  # kept, not rerun


def test_sigkill_of_the_parent_leaves_no_worker_and_the_rerun_completes(tmp_path, tools, cli_main):
    out = tmp_path / "sweep"
    proc = _start(ARGS + ["--workers", "2"], out)
    started = []
    try:
        assert tools.wait_for(lambda: _parts(out)), "no chunk finished"
        started = tools.descendants(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # Orphaned workers notice the parent is gone and exit (they used to wait forever).
    assert tools.wait_for(lambda: not [p for p in started if tools.alive(p)], timeout=30), "orphaned workers"
    assert not _reap(tools, started)
    done = len(read_results(out))
    assert 0 < done < SPEC.n_runs
    rerun = cli_main(*ARGS, "--workers", "2", "--out", out)
    assert rerun.rc == 0, rerun.err
    check_complete(out, SPEC)


# The parent dies inside a write: pandas' to_parquet writes half of the file, then the
# process SIGKILLs itself; or it dies between compaction's rename and its deletes.
KILL_SCRIPT = textwrap.dedent(
    """
    import io, os, signal, sys
    from pathlib import Path
    import pandas as pd

    where, n = sys.argv[1], int(sys.argv[2])
    calls = [0]
    if where == "write":
        _to_parquet = pd.DataFrame.to_parquet

        def to_parquet(self, path, *a, **k):
            calls[0] += 1
            if calls[0] == n:
                buf = io.BytesIO()
                _to_parquet(self, buf, *a, **k)
                data = buf.getvalue()
                with open(path, "wb") as f:
                    f.write(data[: len(data) // 2])
                os.kill(os.getpid(), signal.SIGKILL)
            return _to_parquet(self, path, *a, **k)

        pd.DataFrame.to_parquet = to_parquet
    else:
        _unlink = Path.unlink

        def unlink(self, *a, **k):
            calls[0] += 1
            if calls[0] == n:
                os.kill(os.getpid(), signal.SIGKILL)
            return _unlink(self, *a, **k)

        Path.unlink = unlink
    from drake_duallqr.cli import main
    sys.exit(main(sys.argv[3:]))
    """
)


@pytest.mark.parametrize(
    "where, n, parts_left",
    [("write", 2, 1), ("write", 4, 3), ("unlink", 1, 4)],
    ids=["writing_a_part", "writing_the_compacted_file", "between_compaction_and_cleanup"],
)
def test_sigkill_of_the_parent_while_writing(tmp_path, cli_main, where, n, parts_left):
    out = tmp_path / "sweep"
    p = subprocess.run(
        [sys.executable, "-c", KILL_SCRIPT, where, str(n), *SMALL_ARGS, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == -signal.SIGKILL, p.stderr
    files = sorted(p.name for p in out.glob("*.parquet") if not p.name.startswith("."))
    assert len(files) == parts_left, files
    for f in files:  # whatever is visible is complete
        pd.read_parquet(out / f)
    if where == "write":
        assert [q.name for q in out.iterdir() if q.name.endswith(".tmp")]  # the half-written file
    rerun = cli_main(*SMALL_ARGS, "--out", out)
    assert rerun.rc == 0, rerun.err
    check_complete(out, SMALL_SPEC)
