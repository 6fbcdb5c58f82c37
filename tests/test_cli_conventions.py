"""--conventions and --convention on train, simulate and sweep, as a user runs them."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd

from drake_duallqr.learning.tpgmm import load_model


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def assert_one_line_error(r):
    assert r.returncode != 0 and "Traceback" not in r.stderr
    lines = [line for line in r.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, r.stderr
    return lines[0]


def last_json(r):
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_train_the_authors_way_records_the_conventions(tmp_path):
    demos, model = tmp_path / "d.csv", tmp_path / "m.npz"
    assert run("demos", "--n", "5", "--seed", "3", "--out", str(demos)).returncode == 0
    out = last_json(
        run(
            "train", "--demos", str(demos), "--samples", "30", "--conventions", "authors", "--out", str(model), "--json"
        )
    )
    assert out["conventions"] == "authors" and out["n_components"] == 5
    m = load_model(model)
    assert (
        m.training_conventions == {"frame_transform": "mirrored", "em_init": "random", "pairing": "cross"}
        and m.n_data == 5 * 5 * 30
    )
    shown = last_json(run("show", str(model), "--json"))
    assert shown["conventions"] == "authors" and shown["training_conventions"]["pairing"] == "cross"
    # -K is the n_components switch: another K is no longer the authors' set.
    out = last_json(
        run(
            "train",
            "--demos",
            str(demos),
            "--samples",
            "30",
            "--conventions",
            "authors",
            "-K",
            "3",
            "--out",
            str(tmp_path / "k3.npz"),
            "--json",
        )
    )
    assert (out["conventions"], out["n_components"]) == ("custom", 3)
    # Run under other frame conventions: one line.
    line = assert_one_line_error(run("simulate", "--model", str(model), "--no-replay"))
    assert (
        f"model {model} was trained with frame_transform=mirrored, but the run's conventions say frame_transform=proper"
        in line
    )
    assert (
        last_json(
            run(
                "simulate", "--conventions", "authors", "--model", str(model), "--axis", "none", "--no-replay", "--json"
            )
        )["conventions"]
        == "authors"
    )


def test_simulate_names_its_conventions():
    paper = last_json(run("simulate", "--controller", "inf", "--axis", "roll", "--no-replay", "--json"))
    authors = last_json(
        run("simulate", "--controller", "inf", "--axis", "roll", "--conventions", "authors", "--no-replay", "--json")
    )
    preset = last_json(
        run("simulate", "--controller", "inf", "--axis", "roll", "--preset", "authors", "--no-replay", "--json")
    )
    custom = last_json(
        run(
            "simulate",
            "--controller",
            "inf",
            "--axis",
            "roll",
            "--convention",
            "gmr_covariance=moment_matched",
            "--no-replay",
            "--json",
        )
    )
    assert (paper["conventions"], authors["conventions"], preset["conventions"], custom["conventions"]) == (
        "paper",
        "authors",
        "authors",
        "custom",
    )
    assert authors["accuracy"] == preset["accuracy"] and authors["phase"] == preset["phase"] != 0.0  # the same runs
    assert paper["phase"] == 0.0 and custom["translation_m"] != paper["translation_m"]
    # --convention goes on top of --conventions.
    back = last_json(
        run(
            "simulate",
            "--controller",
            "inf",
            "--axis",
            "roll",
            "--conventions",
            "authors",
            *sum((["--convention", f"{n}={v}"] for n, v in (("ik", "differential"), ("phase", "zero"))), []),
            "--no-replay",
            "--json",
        )
    )
    assert back["conventions"] == "custom" and back["phase"] == 0.0


def test_a_bad_convention_is_one_line():
    assert "unknown convention 'colour'" in assert_one_line_error(run("simulate", "--convention", "colour=red"))
    assert "unknown value 'sideways' for convention ik (expected differential or position)" in assert_one_line_error(
        run("sweep", "--convention", "ik=sideways")
    )
    assert "invalid choice: 'pbdlib'" in assert_one_line_error(run("train", "--conventions", "pbdlib"))
    assert "no shipped model was trained with frame_transform=mirrored" in assert_one_line_error(
        run("simulate", "--convention", "frame_transform=mirrored", "--no-replay")
    )


def test_sweep_under_the_authors_conventions_has_its_own_ids_and_directory(tmp_path):
    args = (
        "sweep",
        "--preset",
        "quick",
        "--controllers",
        "inf",
        "--rho",
        "0",
        "--axes",
        "roll",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "1",
        "--quiet",
    )
    assert run(*args, "--conventions", "authors", cwd=tmp_path).returncode == 0
    assert run(*args, cwd=tmp_path).returncode == 0
    a, p = pd.read_parquet(tmp_path / "results" / "quick-authors"), pd.read_parquet(tmp_path / "results" / "quick")
    assert sorted(a["run_id"]) == [i + "|authors" for i in sorted(p["run_id"])]
    assert not np.allclose(a.sort_values("run_id")["translation_m"], p.sort_values("run_id")["translation_m"])
    line = assert_one_line_error(
        run(*args, "--out", str(tmp_path / "results" / "quick"), "--conventions", "authors", cwd=tmp_path)
    )
    assert "holds a different sweep" in line
