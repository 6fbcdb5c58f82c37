"""Every command's every output aimed at a read-only directory, a missing directory, an
existing file and the command's own input: one line, exit 1, nothing changed (E-rows).

A file output "in a missing directory" is ``missing/x.SUF``; "at an existing file" is
``afile/x.SUF`` (a file where a directory must be). A directory output is the read-only
directory itself, ``missing/sub``, the file ``afile``, or the input file. Every case
runs in this process: the checks happen before any simulation, so a case that got past
them would show as a long run and a changed snapshot.
"""

import re
import shutil

import pandas as pd
import pytest

from drake_duallqr._paths import quote
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import default_model_path

TARGETS = ("read_only", "missing_dir", "existing_file", "the_input")
CAUSE = {
    "read_only": r"is not writable \((read-only file system|permission denied)\)",
    "missing_dir": r"the directory '.*missing.*' does not exist",
    "existing_file": r"('.*afile' is a file, not a directory|'.*afile' exists and is not a directory)",
    "the_input": r"is the input .*: an output never overwrites an input",
}
SWEEP = [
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
]
ABLATION = ["--variant", "kinematic 6 Hz (paper preset)", "--workers", "1", "--quiet"]

# command id -> (kind, suffix, argv(out, ctx)); ctx holds the input files.
COMMANDS = {
    "demos --out": ("file", ".csv", lambda out, c: ["demos", "--demos", c["demos"], "--out", out, "--quiet"]),
    "train --out": ("file", ".npz", lambda out, c: ["train", "--demos", c["demos"], "--out", out, "--quiet"]),
    "simulate --record": ("file", ".html", lambda out, c: ["simulate", "--model", c["model"], "--record", out]),
    "simulate --out": (
        "file",
        ".parquet",
        lambda out, c: ["simulate", "--model", c["model"], "--no-replay", "--out", out],
    ),
    "simulate --plot": (
        "file",
        ".png",
        lambda out, c: ["simulate", "--model", c["model"], "--no-replay", "--plot", out],
    ),
    "execute --out": ("file", ".parquet", lambda out, c: ["execute", "--model", c["model"], "--dry-run", "--out", out]),
    "execute --commands": (
        "file",
        ".parquet",
        lambda out, c: ["execute", "--model", c["model"], "--dry-run", "--commands", out],
    ),
    "execute --record": (
        "file",
        ".html",
        lambda out, c: ["execute", "--model", c["model"], "--dry-run", "--record", out],
    ),
    "execute --plot": ("file", ".png", lambda out, c: ["execute", "--model", c["model"], "--dry-run", "--plot", out]),
    "sweep --out": ("dir", None, lambda out, c: ["sweep", *SWEEP, "--model", c["model"], "--out", out]),
    "grasp --out": (
        "dir",
        None,
        lambda out, c: [
            "grasp",
            "--rho=0",
            "--trials",
            "1",
            "--workers",
            "1",
            "--quiet",
            "--model",
            c["model"],
            "--out",
            out,
        ],
    ),
    "ablation OUT": ("dir", None, lambda out, c: ["ablation", out, *ABLATION]),
    "beyond OUT": ("dir", None, lambda out, c: ["beyond", out, "--workers", "1", "--quiet"]),
    "sensitivity OUT": ("dir", None, lambda out, c: ["sensitivity", out, "--workers", "1", "--quiet"]),
    "attribution OUT": (
        "dir",
        None,
        lambda out, c: ["attribution", out, "--paper", c["results"], "--variant", "paper", "--workers", "1", "--quiet"],
    ),
    "report --out": ("dir", None, lambda out, c: ["report", c["results"], "--out", out]),
}
# The input each command's output is aimed at in the "the_input" case.
INPUT_OF = {
    "demos --out": "demos",
    "train --out": "demos",
    "simulate --record": "model",
    "simulate --out": "model",
    "simulate --plot": "model",
    "execute --out": "model",
    "execute --commands": "model",
    "execute --record": "model",
    "execute --plot": "model",
    "sensitivity OUT": "shipped",
    "attribution OUT": "results",
    "sweep --out": "model",
    "grasp --out": "model",
    "ablation OUT": "shipped",
    "beyond OUT": "shipped",
    "report --out": "results",
}


@pytest.fixture
def ctx(tmp_path, read_only_dir, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # a default output (replay.html) would land here and show
    generate_demonstrations(2, seed=3).to_csv(work / "demos.csv", index=False)
    shutil.copy(default_model_path(), work / "model.npz")
    pd.DataFrame({"run_id": ["a"], "controller": ["dual"]}).to_parquet(work / "results.parquet")
    (work / "afile").write_text("a file, not a directory")
    return {
        "work": work,
        "ro": read_only_dir,
        "demos": work / "demos.csv",
        "model": work / "model.npz",
        "results": work / "results.parquet",
        "shipped": default_model_path(),
    }


def _target(kind, suffix, target, c, input_key):
    if target == "the_input":
        return c[input_key]
    if kind == "file":
        base = {"read_only": c["ro"], "missing_dir": c["work"] / "missing", "existing_file": c["work"] / "afile"}[
            target
        ]
        return base / f"x{suffix}"
    return {"read_only": c["ro"], "missing_dir": c["work"] / "missing" / "sub", "existing_file": c["work"] / "afile"}[
        target
    ]


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_output_that_cannot_be_written_is_refused_before_anything_runs(
    cli_main, files, ctx, tmp_path, command, target
):
    kind, suffix, argv = COMMANDS[command]
    out = _target(kind, suffix, target, ctx, INPUT_OF[command])
    before = files.snapshot(tmp_path, ctx["shipped"])
    r = cli_main(*argv(out, ctx))
    line = r.one_line_error()
    assert r.rc == 1, (r.rc, line)
    assert re.search(CAUSE[target], line), line
    assert quote(out) in line, line  # the path, quoted
    assert files.snapshot(tmp_path, ctx["shipped"]) == before  # nothing created, changed or removed
