"""The CLI as a user runs it: real subprocesses, one clear line on errors."""

import json
import subprocess
import sys


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def assert_one_line_error(r):
    assert r.returncode != 0
    lines = [l for l in r.stderr.strip().splitlines() if l.strip()]
    assert "Traceback" not in r.stderr
    assert len(lines) == 1, r.stderr
    return lines[-1]


def test_demos_stats_json_meets_the_papers_fraction():
    r = run("demos", "--stats", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)  # one JSON document and nothing else: before, the table came first
    assert s["n_demos"] == 40 and s["n_samples"] > 40 * 96
    assert abs(s["fraction_within_limits"] - 0.88) <= 0.04
    assert set(s["mad"]) == {"x", "y", "z", "roll", "pitch", "yaw"}
    assert "fraction within limits" in run("demos", "--stats").stdout


def test_generate_train_show(tmp_path):
    demos = tmp_path / "d.csv"
    assert run("demos", "--n", "4", "--seed", "3", "--out", str(demos)).returncode == 0
    model = tmp_path / "m.npz"
    r = run("train", "--demos", str(demos), "--components", "3", "--samples", "40", "--out", str(model), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["n_components"] == 3 and out["n_demos"] == 4 and model.is_file()
    r = run("show", str(model), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["n_steps"] == 40


def test_train_select_reports_bic(tmp_path):
    r = run("train", "--select", "--k-min", "2", "--k-max", "4", "--out", str(tmp_path / "m.npz"))
    assert r.returncode == 0, r.stderr
    assert "BIC" in r.stdout and r.stdout.count("*") == 1


def test_bad_inputs_give_one_line_and_nonzero_exit(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("demo,t,x\n0,0,1\n")
    assert "missing columns" in assert_one_line_error(run("train", "--demos", str(bad)))
    assert "not found" in assert_one_line_error(run("show", str(tmp_path / "none.npz")))
    assert "positive integer" in assert_one_line_error(run("train", "--components", "-3"))
    assert "unrecognized" in assert_one_line_error(run("demos", "--frobnicate"))
    assert "must be in 1.." in assert_one_line_error(run("train", "--components", "80"))


def test_failed_write_keeps_the_previous_model(tmp_path):
    model = tmp_path / "m.npz"
    assert run("train", "--components", "2", "--samples", "30", "--out", str(model)).returncode == 0
    before = model.read_bytes()
    bad = tmp_path / "bad.csv"
    bad.write_text("garbage\x00\x01")
    assert_one_line_error(run("train", "--demos", str(bad), "--out", str(model)))
    assert model.read_bytes() == before


def test_cli_reference_in_docs_is_current():
    from pathlib import Path

    from drake_duallqr.cli import cli_reference

    doc = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
    assert doc.read_text() == cli_reference(), (
        'regenerate docs/cli.md: python -c \'from drake_duallqr.cli import cli_reference; open("docs/cli.md","w").write(cli_reference())\''
    )


def test_train_a_via_frame_and_simulate_with_it(tmp_path):
    model = tmp_path / "via.npz"
    r = run("train", "--via-frame", "50", "--components", "4", "--samples", "60", "--out", str(model), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    (pose,) = out["extra_frames_in_start_frame"]
    assert len(pose) == 6
    r = run(
        "simulate",
        "--model",
        str(model),
        "--extra-frame",
        ",".join(map(str, pose)),
        "--axis",
        "none",
        "--no-replay",
        "--json",
        cwd=tmp_path,
    )
    assert r.returncode in (0, 3), r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["n_final"] > 0
    r = run("simulate", "--model", str(model), "--no-replay", cwd=tmp_path)
    assert_one_line_error(r)
    assert "3 task frames" in r.stderr
    assert "percentage" in assert_one_line_error(run("train", "--via-frame", "150", "--out", str(tmp_path / "x.npz")))
