"""What goes where (docs/cli.md, "Output, quiet, and usage errors"): results on stdout,
with ``--json`` exactly one JSON document on every command that has it; progress,
notes and warnings on stderr; ``--quiet`` silences the progress and the notes only."""

import argparse
import json
import subprocess
import sys

import pytest

from drake_duallqr.cli.parser import build_parser


def run(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def _commands():
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def _has(command, option):
    return any(option in a.option_strings for a in command._actions)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A directory with 4 demonstrations and a model of 30 steps (a 5 s task): cheap runs."""
    d = tmp_path_factory.mktemp("small")
    r = run("demos", "--n", "4", "--seed", "3", "--out", "d.csv", "--quiet", cwd=d)
    assert r.returncode == 0 and r.stdout == r.stderr == "", r.stderr
    r = run("train", "--demos", "d.csv", "--samples", "30", "-K", "2", "--out", "m.npz", "--quiet", cwd=d)
    assert r.returncode == 0 and r.stdout == r.stderr == "", r.stderr
    return d


ONE_SWEEP_RUN = ["--controllers", "dual", "--rho", "0", "--axes", "x", "--amplitudes", "high", "--goals", "central"]

#: Every command that has --json, with cheap arguments, and the exit statuses it may end with.
JSON_RUNS = {
    "demos": (["demos", "--stats", "--json"], (0,)),
    "train": (
        ["train", "--demos", "d.csv", "--samples", "30", "--select", "--k-min", "2", "--k-max", "3", "--out", "s.npz"],
        (0,),
    ),
    "show": (["show", "m.npz"], (0,)),
    "simulate": (["simulate", "--model", "m.npz", "--axis", "none", "--plot", "p.png"], (0,)),
    # A loaded host may miss periods: status late, exit 3, the same document.
    "execute": (["execute", "--robot", "sim", "--model", "m.npz", "--dry-run", "--out", "e.parquet"], (0, 3)),
    "sweep": (["sweep", *ONE_SWEEP_RUN, "--out", "sw", "--workers", "1"], (0,)),
    "report": (["report", "sw", "--partial"], (0,)),  # after the sweep above
    "grasp": (["grasp", "--model", "m.npz", "--rho=0", "--trials", "1", "--workers", "1", "--out", "g"], (0,)),
}


def test_every_command_with_json_is_run_below():
    assert {name for name, c in _commands().items() if _has(c, "--json")} == set(JSON_RUNS)


@pytest.mark.xdist_group("json_runs")  # one worker, in order: report reads the sweep's results
@pytest.mark.parametrize("name", list(JSON_RUNS))
def test_json_is_exactly_one_document_on_stdout(small, name):
    argv, statuses = JSON_RUNS[name]
    r = run(*argv, "--json", cwd=small)
    assert r.returncode in statuses, r.stderr
    doc = json.loads(r.stdout)  # one document, nothing before or after it
    assert isinstance(doc, dict) and doc, r.stdout
    assert "Traceback" not in r.stderr


def test_every_command_takes_quiet_and_verbose():
    for name, command in _commands().items():
        assert _has(command, "--quiet") and _has(command, "--verbose"), name


def test_notes_go_to_stderr_and_quiet_silences_them(small):
    r = run("demos", "--n", "3", "--out", "n.csv", cwd=small)
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "wrote 3 demonstrations (seed 0) to n.csv\n")
    r = run("demos", "--n", "3", "--out", "n.csv", "--stats", "--quiet", cwd=small)
    assert r.returncode == 0 and r.stderr == "" and "fraction within limits" in r.stdout  # results stay
    # train: before, 'wrote m.npz: ...' was on stdout (demos' on stderr)
    r = run("train", "--demos", "d.csv", "--samples", "30", "-K", "2", "--out", "t.npz", cwd=small)
    assert r.returncode == 0 and r.stdout == "" and r.stderr.startswith("wrote t.npz: K = 2, 4 demonstrations")
    # simulate: the metrics on stdout, what it wrote on stderr (before: both on stdout)
    r = run("simulate", "--model", "m.npz", "--axis", "none", "--no-replay", "--out", "s.parquet", cwd=small)
    assert r.returncode == 0 and "final-approach accuracy" in r.stdout and "wrote" not in r.stdout
    assert r.stderr == "wrote s.parquet\n"
    r = run("simulate", "--model", "m.npz", "--axis", "none", "--no-replay", "--out", "s.parquet", "--quiet", cwd=small)
    assert r.returncode == 0 and "final-approach accuracy" in r.stdout and r.stderr == ""


def test_select_warns_when_k_is_at_an_end_of_the_range(small):
    """4 demonstrations of 30 samples: the BIC falls from K = 2 to 3, so 3 of 2..3 is the
    top end; the warning shows with --quiet too."""
    args = ["train", "--demos", "d.csv", "--samples", "30", "--select", "--k-min", "2", "--k-max", "3", "--quiet"]
    r = run(*args, "--out", "w.npz", cwd=small)
    assert r.returncode == 0, r.stderr
    assert r.stderr == (
        "duallqr train: warning: --select chose K = 3, the largest K searched (2..3): "
        "a larger K may have a lower BIC; raise --k-max\n"
    )
    assert "BIC" in r.stdout and r.stdout.count("*") == 1  # the table is still the result
    r = run(*args[:-5], "--k-min", "3", "--k-max", "5", "--quiet", "--json", "--out", "w5.npz", cwd=small)
    doc = json.loads(r.stdout)
    best = min(doc["selection"], key=lambda row: row["bic"])["n_components"]
    assert doc["n_components"] == best and [row["n_components"] for row in doc["selection"]] == [3, 4, 5]
    assert ("warning" in r.stderr) == (best in (3, 5)), r.stderr
