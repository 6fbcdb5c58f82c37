"""Environment (E rows, round 3): MPLBACKEND, a closed stdout, a deleted current
directory, a read-only HOME. Each runs ``duallqr`` as a process in that environment."""

import hashlib
import os
import subprocess
import sys


def _run(args, env=None, timeout=300, **kw):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        capture_output=kw.pop("capture", True),
        text=True,
        timeout=timeout,
        env={k: v for k, v in {**os.environ, **(env or {})}.items() if v is not None},
        **kw,
    )


def _one_line(r):
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 1 and len(lines) == 1 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    return lines[0]


def test_a_bogus_mplbackend_is_refused_before_the_run_naming_it(tmp_path):
    """Before: the run, r.html replaced and s.parquet written, then a matplotlib
    ValueError ('Key backend: 'bogus' is not a valid value ...') not naming MPLBACKEND."""
    (tmp_path / "r.html").write_text("the old replay")
    r = _run(
        ["simulate", "--plot", "p.png", "--record", "r.html", "--out", "s.parquet"],
        {"MPLBACKEND": "bogus"},
        cwd=tmp_path,
    )
    assert _one_line(r) == (
        "duallqr simulate: error: cannot draw figures: the environment variable MPLBACKEND='bogus' is not a "
        "matplotlib backend; unset it or set MPLBACKEND=agg (figures are drawn with agg)"
    )
    assert (tmp_path / "r.html").read_text() == "the old replay"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.html"]


def test_a_bogus_mplbackend_is_refused_by_report_before_it_writes(tmp_path):
    import pandas as pd

    from drake_duallqr.experiments.sweep import RESULT_COLUMNS

    pd.DataFrame(columns=RESULT_COLUMNS).to_parquet(tmp_path / "r.parquet")
    r = _run(["report", "r.parquet", "--out", "rep"], {"MPLBACKEND": "bogus"}, cwd=tmp_path)
    assert "MPLBACKEND='bogus'" in _one_line(r)
    assert not (tmp_path / "rep").exists()


#: What ``simulate --plot p.png`` says on stderr: its notes (docs/cli.md), nothing else.
WROTE = "wrote replay.html\nwrote p.png\n"


def test_mplbackend_agg_or_unset_still_plots(tmp_path):
    r = _run(["simulate", "--plot", "p.png"], {"MPLBACKEND": "agg"}, cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == WROTE, r.stderr  # the notes only
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def _closed_stdout():
    os.close(1)


def test_a_closed_stdout_is_the_one_line_stdout_error(tmp_path):
    """Before: 'internal error: AttributeError: 'NoneType' object has no attribute 'write'', exit 70."""
    r = _run(["show"], cwd=tmp_path, capture=False, stdout=None, stderr=subprocess.PIPE, preexec_fn=_closed_stdout)
    assert _one_line(r) == "duallqr show: error: cannot write to standard output: it is closed"


def test_a_command_that_prints_nothing_runs_with_stdout_closed_and_its_file_is_whole(tmp_path):
    """fd 1 is held by /dev/null, so the model file never gets descriptor 1 (where
    anything written to stdout would land)."""
    r = _run(
        ["train", "--out", "m.npz", "-K", "3", "--quiet"],
        cwd=tmp_path,
        capture=False,
        stdout=None,
        stderr=subprocess.PIPE,
        preexec_fn=_closed_stdout,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    from drake_duallqr.learning.tpgmm import load_model

    assert load_model(tmp_path / "m.npz").n_components == 3


def test_a_deleted_current_directory_is_named(tmp_path):
    """Before: 'duallqr sweep: error: no such file or directory', no hint why."""
    gone = tmp_path / "gone"
    gone.mkdir()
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
    ]
    r = _run(args, cwd=gone, preexec_fn=lambda: os.rmdir(os.getcwd()))
    line = _one_line(r)
    assert line.startswith("duallqr sweep: error: ") and line.endswith(
        "(the current directory has been deleted: cd to an existing one, or give absolute paths)"
    ), line
    r = _run(["train", "--out", "m.npz", "--quiet"], cwd=_remade(gone), preexec_fn=lambda: os.rmdir(os.getcwd()))
    assert "cannot write --out 'm.npz'" in _one_line(r)


def _remade(d):
    d.mkdir()
    return d


def test_absolute_paths_work_from_a_deleted_directory(tmp_path):
    gone = tmp_path / "gone"
    gone.mkdir()
    r = _run(["demos", "--out", tmp_path / "d.csv", "--quiet"], cwd=gone, preexec_fn=lambda: os.rmdir(os.getcwd()))
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_a_read_only_home_adds_no_matplotlib_warning(tmp_path, read_only_dir):
    """Before: two 'WARNING:matplotlib:' lines (mkdir -p failed ...; created a temporary
    cache directory ...) on every plotting command."""
    before = hashlib.sha256((read_only_dir / "kept.txt").read_bytes()).hexdigest()
    r = _run(
        ["simulate", "--plot", "p.png"],
        {"HOME": str(read_only_dir), "MPLCONFIGDIR": None, "XDG_CONFIG_HOME": None, "XDG_CACHE_HOME": None},
        cwd=tmp_path,
    )
    assert r.returncode == 0 and r.stderr == WROTE, r.stderr  # the notes only
    assert (tmp_path / "p.png").is_file()
    assert hashlib.sha256((read_only_dir / "kept.txt").read_bytes()).hexdigest() == before
    leftovers = [p for p in os.listdir("/tmp") if p.startswith("duallqr-matplotlib-")]
    assert not leftovers, leftovers  # the private configuration directory is removed at exit


def test_a_read_only_cache_directory_alone_adds_no_warning_either(tmp_path, read_only_dir):
    """HOME writable, XDG_CACHE_HOME read-only: matplotlib warned about its cache."""
    (tmp_path / "home").mkdir()
    env = {
        "HOME": str(tmp_path / "home"),
        "MPLCONFIGDIR": None,
        "XDG_CONFIG_HOME": None,
        "XDG_CACHE_HOME": str(read_only_dir),
    }
    r = _run(["report", "--help"], env, cwd=tmp_path)  # no figure: matplotlib is not even loaded
    assert r.returncode == 0 and r.stderr == ""
    r = _run(["simulate", "--plot", "p.png"], env, cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == WROTE, r.stderr
