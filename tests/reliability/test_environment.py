"""Environment errors are one line naming the path and the cause, exit 1 (never the
"internal error" 70), nothing half-written; a closed pipe exits quietly (E-rows; the
output matrix is tests/reliability/test_outputs.py)."""

import errno
import re
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from drake_duallqr.learning.tpgmm import default_model_path


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)], stderr=subprocess.PIPE, text=True, **kw
    )


@pytest.mark.parametrize("argv", [["demos", "--stats"], ["show", "--json"], ["--help"]], ids=["demos", "show", "help"])
def test_a_closed_pipe_exits_quietly(argv):
    """``duallqr demos --stats | true``: before, 'internal error: BrokenPipeError', exit 70."""
    p = _cli(*argv, stdout=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before the first byte
    err = p.stderr.read()
    assert p.wait(timeout=120) in (0, 141), err  # 141 = 128 + SIGPIPE; --help may fit the pipe's buffer
    assert err == ""


def test_stdout_on_a_full_disk_is_one_line():
    """``duallqr demos --stats > /dev/full``: before, 'internal error: OSError', exit 70."""
    with open("/dev/full", "w") as full:
        p = _cli("demos", "--stats", stdout=full)
        err = p.stderr.read()
        assert p.wait(timeout=120) == 1
    assert err.strip() == "duallqr demos: error: cannot write to standard output: no space left on device", err


def test_a_full_disk_while_writing_the_model_names_it_and_keeps_the_old_one(tmp_path, monkeypatch, refused):
    import numpy as np

    out = tmp_path / "model.npz"
    shutil.copy(default_model_path(), out)

    def full(path, **arrays):
        with open(path, "wb") as f:
            f.write(b"PK half a model")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    line = refused("train", "--out", out, "--quiet", keep=[tmp_path])
    assert re.fullmatch(r"duallqr train: error: cannot write '.*model\.npz': no space left on device", line), line


def test_a_full_disk_while_a_sweep_writes_a_part_is_one_line(tmp_path, cli_main, monkeypatch):
    def full(self, path, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full)
    out = tmp_path / "s"
    r = cli_main(
        "sweep",
        "--controllers",
        "dual",
        "--rho=0",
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
        out,
    )
    line = r.one_line_error()
    assert r.rc == 1 and re.search(r"cannot write '.*/s/part-\d+-\w+\.parquet': no space left on device", line), line
    assert not [p for p in out.iterdir() if p.suffix in (".parquet", ".tmp")]  # nothing half-written


def test_a_sweep_directory_holding_unrelated_parquet_is_one_line(tmp_path, files, refused):
    """Before: 'results ... have no run_id column' after the manifest was written into it."""
    out = tmp_path / "data"
    out.mkdir()
    pd.DataFrame({"x": [1, 2]}).to_parquet(out / "measurements.parquet")
    (out / "sub").mkdir()
    pd.DataFrame({"y": [3]}).to_parquet(out / "sub" / "more.parquet")
    line = refused("sweep", "--rho=0", "--goals", "central", "--out", out, keep=[out])
    assert re.search(
        r"holds Parquet files no sweep wrote \('measurements\.parquet' and 1 more\); .*choose a new or empty --out",
        line,
    ), line


@pytest.fixture
def results_file(tmp_path):
    from drake_duallqr.experiments.results import REQUIRED_COLUMNS

    p = tmp_path / "r.parquet"
    pd.DataFrame({c: ["x"] for c in REQUIRED_COLUMNS}).to_parquet(p)
    return p


def test_report_of_a_file_whose_default_output_is_taken_by_a_file(tmp_path, results_file, refused):
    """The default report directory of r.parquet is _r_report beside it; here a file has
    that name. Before: 'internal error: FileExistsError'."""
    (tmp_path / "_r_report").write_text("not a directory")
    line = refused("report", results_file, keep=[tmp_path])
    assert re.search(r"the report directory '.*_r_report' exists and is not a directory", line), line


def test_report_of_a_directory_whose_default_output_is_a_file(tmp_path, results_file, refused):
    d = tmp_path / "results"
    d.mkdir()
    shutil.move(results_file, d / "results-1.parquet")
    (d / "_report").write_text("not a directory")
    line = refused("report", d, keep=[tmp_path])
    assert re.search(r"the report directory '.*results/_report' exists and is not a directory", line), line


def test_report_out_inside_a_file(tmp_path, results_file, refused):
    line = refused("report", results_file, "--out", results_file / "report", keep=[tmp_path])
    assert re.search(r"cannot write --out '.*r\.parquet/report': '.*r\.parquet' is a file, not a directory", line), line


def test_an_output_that_is_a_directory(tmp_path, refused):
    (tmp_path / "model.npz").mkdir()
    line = refused("train", "--out", tmp_path / "model.npz", keep=[tmp_path])
    assert re.search(r"cannot write --out '.*model\.npz': it is a directory", line), line


def test_an_os_error_a_library_raises_names_its_file(cli_main, monkeypatch):
    from drake_duallqr.learning import tpgmm

    def denied(path=None):
        raise PermissionError(errno.EACCES, "Permission denied", "/models/m.npz")

    monkeypatch.setattr(tpgmm, "load_model", denied)
    line = cli_main("show").one_line_error()
    assert line == "duallqr show: error: '/models/m.npz': permission denied", line
