"""stderr holds one line on a failure and nothing else (W-rows): no Meshcat or other
Drake log line, no Drake or numpy warning, no path that splits the line. The Drake
cases run as real processes: pydrake sets up its logging on import."""

import re
import subprocess
import sys

import numpy as np
import pytest

from drake_duallqr.learning.tpgmm import default_model_path


def _run(*args, cwd=None, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def test_a_refused_simulate_starts_no_meshcat_and_prints_one_line(tmp_path):
    """Before: 'INFO:drake:Meshcat listening for connections at http://localhost:7000'
    came first, then the error."""
    r = _run("simulate", "--goal=1.5,0,0,0,0,0", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.splitlines() == [
        "duallqr simulate: error: the goal is out of the UR5e's reach: 1.90 m from the shoulder (at most 1.01 m)"
    ], r.stderr
    assert not any(tmp_path.iterdir())


def test_a_simulate_that_works_prints_no_drake_log_line(tmp_path):
    r = _run("simulate", "--axis", "none", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == "wrote replay.html\n" and (tmp_path / "replay.html").is_file()  # the note only


def test_drake_ik_warnings_stay_off_stderr_unless_verbose(tmp_path):
    """The grasp preset at goal x- drives differential IK into 'stuck' for a moment.
    Before: several 'WARNING:drake:Differential IK started returning status:"stuck"' lines."""
    args = ["simulate", "--preset", "grasp", "--goal", "x-", "--axis", "none", "--no-replay"]
    quiet = _run(*args, cwd=tmp_path)
    assert quiet.returncode in (0, 3) and quiet.stderr == "", quiet.stderr
    loud = _run(*args, "--verbose", cwd=tmp_path)
    assert 'Differential IK started returning status:"stuck"' in loud.stderr  # the run does produce them


def test_numpy_runtime_warnings_stay_off_stderr_in_show(tmp_path):
    """A model with n_data = -5: before, 'RuntimeWarning: invalid value encountered in log'
    (the BIC) and a NaN BIC; now the file is refused."""
    with np.load(default_model_path(), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(tmp_path / "m.npz", **{**arrays, "n_data": np.array(-5)})
    r = _run("show", tmp_path / "m.npz")
    assert r.returncode == 1
    assert r.stderr.splitlines() == [
        f"duallqr show: error: model file {tmp_path / 'm.npz'}: 'n_data' must be a whole number >= 0, got -5"
    ], r.stderr


def test_a_runtime_warning_inside_a_command_is_silenced(cli_main, monkeypatch, capfd):
    import warnings

    from drake_duallqr.learning import tpgmm

    real = tpgmm.load_model

    def noisy(path=None):
        np.log(np.array([-1.0]))  # RuntimeWarning: invalid value encountered in log
        return real(path)

    monkeypatch.setattr(tpgmm, "load_model", noisy)
    with warnings.catch_warnings():
        r = cli_main("show")
    assert r.rc == 0 and r.err == "", r.err


@pytest.mark.parametrize("where", ["input", "output"])
def test_a_newline_in_a_path_does_not_split_the_line(tmp_path, cli_main, where):
    odd = tmp_path / "a\nb"
    if where == "input":
        r = cli_main("train", "--demos", odd / "d.csv", "--out", tmp_path / "m.npz")
        expect = r"demonstration file not found: .*a\\nb/d\.csv$"
    else:
        r = cli_main("train", "--out", odd / "m.npz")
        expect = r"cannot write --out '.*a\\nb/m\.npz': the directory '.*a\\nb' does not exist$"
    line = r.one_line_error()
    assert re.search(expect, line), line


def test_a_malformed_rho_grid_is_one_line_not_a_traceback(cli_main):
    """``--rho=0:inf:1``: before, argparse let an OverflowError through as a traceback."""
    line = cli_main("sweep", "--rho=0:inf:1").one_line_error()
    assert "argument --rho: expected finite numbers start:stop:step, got '0:inf:1'" in line, line


def test_a_library_message_with_a_control_character_stays_one_line(cli_main, monkeypatch):
    from drake_duallqr.learning import tpgmm

    monkeypatch.setattr(
        tpgmm, "load_model", lambda path=None: (_ for _ in ()).throw(ValueError("two\nlines\rand a tab\t"))
    )
    assert cli_main("show").one_line_error() == "duallqr show: error: two\\nlines\\rand a tab\\t"
