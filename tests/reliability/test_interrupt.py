"""Ctrl-C (C-rows): SIGINT to the whole process group, as a terminal sends it. Workers
stay quiet, the parent prints one line saying how far it got and how to go on, the
process ends by SIGINT (a shell's status 130; ``main`` in-process returns 130), no process
is left, and what was kept is whole."""

import os
import re
import shutil
import signal
import subprocess
import sys

import pytest

from drake_duallqr.experiments.sweep import read_results
from drake_duallqr.learning.tpgmm import default_model_path

ARGS = [
    "sweep",
    "--controllers",
    "dual,single,inf",
    "--rho=-1,-0.5,0,0.5,1",
    "--axes",
    "x,y",
    "--amplitudes",
    "high",
    "--goals",
    "central",
    "--quiet",
]
N_RUNS = 3 * 5 * 3


def _start(args):
    # A session of its own: SIGINT to its process group reaches the workers too, as Ctrl-C would.
    return subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _interrupt(tools, proc, ready):
    try:
        assert tools.wait_for(ready, timeout=120), "the command never got going"
        group = [proc.pid] + tools.descendants(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert tools.wait_for(lambda: not [p for p in group if tools.alive(p)], timeout=10), "processes left behind"
    return err


@pytest.mark.parametrize("workers", ["2", "1"])
def test_ctrl_c_during_a_sweep_says_how_to_resume_and_the_resume_completes(tmp_path, tools, cli_main, workers):
    out = tmp_path / "s"
    proc = _start(ARGS + ["--workers", workers, "--out", out])
    err = _interrupt(tools, proc, lambda: list(out.glob("part-*.parquet")))
    assert proc.returncode == -signal.SIGINT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err  # before: a KeyboardInterrupt traceback per worker
    m = re.fullmatch(
        rf"duallqr sweep: interrupted with (\d+) of {N_RUNS} runs saved in '.*s': rerun the same command to continue",
        lines[0],
    )
    assert m, lines[0]
    kept = read_results(out)
    assert int(m.group(1)) == len(kept) > 0  # the count is what is on disk
    r = cli_main(*ARGS, "--workers", workers, "--out", out, "--json")
    assert r.rc == 0, r.err
    assert len(read_results(out)) == N_RUNS and read_results(out)["run_id"].is_unique
    again = read_results(out).set_index("run_id").loc[kept["run_id"]].reset_index()
    assert again.equals(kept.reset_index(drop=True))  # the saved rows, as they were


def test_ctrl_c_during_grasp_writes_nothing(tmp_path, tools):
    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    out = tmp_path / "g"
    proc = _start(["grasp", "--rho=0", "--trials", "2", "--workers", "1", "--quiet", "--model", model, "--out", out])
    # pydrake imported and the first trial running: the process holds > 150 MB by then.
    rss = lambda: (
        int(next(l for l in open(f"/proc/{proc.pid}/status") if l.startswith("VmRSS")).split()[1])
        if tools.alive(proc.pid)
        else 0
    )
    err = _interrupt(tools, proc, lambda: rss() > 150_000)
    assert proc.returncode == -signal.SIGINT, err
    # The signal lands during the first trial, or (on a loaded machine) while the runner is
    # still starting: then the generic line, with nothing run and nothing written either.
    assert re.fullmatch(r"duallqr grasp: interrupted( after [01] of 2 runs; nothing was written)?", err.strip()), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]  # not even the output directory


def test_ctrl_c_while_training_keeps_the_old_model(tmp_path, cli_main, files, monkeypatch):
    from drake_duallqr.learning import tpgmm

    out = tmp_path / "model.npz"
    shutil.copy(default_model_path(), out)
    monkeypatch.setattr(tpgmm, "fit_tpgmm", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    before = files.snapshot(tmp_path)
    r = cli_main("train", "--out", out, "--quiet")
    assert r.rc == 130 and r.lines == ["duallqr train: interrupted"], r.err
    assert files.snapshot(tmp_path) == before


def test_ctrl_c_in_the_middle_of_writing_the_model_keeps_the_old_one(tmp_path, cli_main, files, monkeypatch):
    import numpy as np

    out = tmp_path / "model.npz"
    shutil.copy(default_model_path(), out)

    def interrupted(path, **arrays):
        with open(path, "wb") as f:
            f.write(b"PK half")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", interrupted)
    before = files.snapshot(tmp_path)
    r = cli_main("train", "--out", out, "--quiet")
    assert r.rc == 130, r.err
    assert files.snapshot(tmp_path) == before  # the old bytes, and no temporary


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.5, 0.8])
def test_ctrl_c_during_start_up_is_one_line(tmp_path, delay):
    """SIGINT while the program is still importing numpy, pandas and pydrake (a grasp-preset
    run takes seconds more, so the signal always lands before the work is done). Before: a
    KeyboardInterrupt traceback, or pydrake's 40-line 'Could not initialize pydrake'."""
    import time

    proc = _start(["simulate", "--preset", "grasp", "--no-replay", "--axis", "none"])
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    # Always ended by SIGINT (a shell shows 130): after our one line, or, when the signal
    # beat our handler (the interpreter's first milliseconds), without a word; never done
    # (the run takes seconds), never a traceback.
    assert proc.returncode == -signal.SIGINT, (proc.returncode, err)
    assert "Traceback" not in err and out == ""
    assert err.strip() in ("", "duallqr: interrupted", "duallqr simulate: interrupted"), err


def test_the_entry_point_ends_an_interrupted_command_by_sigint_and_others_by_their_status(monkeypatch):
    """``run`` (the ``duallqr`` script, ``python -m``): status 130 becomes an uncaught
    KeyboardInterrupt with the traceback hook silenced, so CPython ends the process by
    SIGINT after its clean-up; any other status is the exit status."""
    import drake_duallqr.cli as cli

    for status in (0, 1, 2, 3, 70, 141):
        monkeypatch.setattr(cli, "main", lambda status=status: status)
        with pytest.raises(SystemExit) as exc:
            cli.run()
        assert exc.value.code == status
    monkeypatch.setattr(cli, "main", lambda: 130)
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)  # restored after the test
    with pytest.raises(KeyboardInterrupt):
        cli.run()
    assert sys.excepthook(KeyboardInterrupt, KeyboardInterrupt(), None) is None
