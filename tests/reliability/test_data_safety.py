"""No silent data loss or mixing (L-rows): distinct parameters never share a run id, a
repeated value runs once, a resume matches the sweep's design and inputs byte for byte,
and no output overwrites an input or folds in files the program did not write."""

import json
import re
import shutil

import pandas as pd
import pytest

from drake_duallqr.experiments.ablation import ablation_tasks
from drake_duallqr.experiments.grasp import check_options
from drake_duallqr.experiments.sweep import read_results
from drake_duallqr.experiments.sweep_design import run_id, sweep_spec
from drake_duallqr.learning.demos import read_demonstration_table
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import default_model_path

ONE = [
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
]


def test_rho_0_and_0_001_are_two_runs_each(tmp_path, cli_main):
    """Before: run ids formatted rho to two decimals, so 4 runs were reported and 2 kept."""
    r = cli_main("sweep", "--rho=0,0.001", *ONE, "--out", tmp_path / "s", "--json")
    assert r.rc == 0, r.err
    assert json.loads(r.out.splitlines()[-1])["ran"] == 4
    df = read_results(tmp_path / "s")
    assert len(df) == 4 and df["run_id"].is_unique
    assert sorted(df["rho"].unique()) == [0.0, 0.001]
    assert "paper|dual|+0.001|x|high|central" in set(df["run_id"])


@pytest.mark.parametrize(
    "rho, names, runs",
    [
        ("0,0,0.5", {}, 4),
        ("0,-0", {}, 2),
        ("0", {"--controllers": "dual,dual", "--goals": "central,central", "--axes": "x,x"}, 2),
    ],
    ids=["rho_repeated", "minus_zero", "names_repeated"],
)
def test_repeated_list_entries_run_once(tmp_path, cli_main, rho, names, runs):
    args = {
        "--controllers": "dual",
        "--axes": "x",
        "--amplitudes": "high",
        "--goals": "central",
        "--workers": "1",
        **names,
    }
    r = cli_main(
        "sweep", f"--rho={rho}", *[v for kv in args.items() for v in kv], "--quiet", "--out", tmp_path / "s", "--json"
    )
    assert r.rc == 0, r.err
    summary = json.loads(r.out.splitlines()[-1])
    assert summary["runs"] == summary["ran"] == runs
    df = read_results(tmp_path / "s")
    assert len(df) == runs and df["run_id"].is_unique


def _small_sweep(cli_main, out, *extra):
    r = cli_main("sweep", "--rho=0,1", *ONE, "--out", out, *extra)
    assert r.rc == 0, r.err
    return r


def test_a_model_retrained_in_place_is_not_resumed_into(tmp_path, cli_main, refused):
    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    out = tmp_path / "s"
    _small_sweep(cli_main, out, "--model", model)
    part = sorted(out.glob("*.parquet"))[0]
    df = pd.read_parquet(part)
    df.iloc[:2].to_parquet(part)  # the sweep was killed half-way ...
    assert cli_main("train", "--out", model, "-K", "5", "--quiet").rc == 0  # ... and the model retrained in place
    line = refused("sweep", "--rho=0,1", *ONE, "--out", out, "--model", model, keep=[out])
    assert re.search(
        r"the model file '.*m\.npz' has changed since the sweep in '.*s' started \(sha256 \w{12} then, \w{12} now\): "
        r"its results would mix two models; to start fresh, choose another --out or delete '.*s'",
        line,
    ), line


def test_a_changed_preset_is_not_resumed_into(tmp_path, cli_main, refused):
    out = tmp_path / "s"
    _small_sweep(cli_main, out)
    m = json.loads((out / "_sweep.json").read_text())
    m["inputs"]["scenario"]["sha256"] = "0" * 64  # as if the paper preset had changed since
    (out / "_sweep.json").write_text(json.dumps(m))
    line = refused("sweep", "--rho=0,1", *ONE, "--out", out, keep=[out])
    assert re.search(
        r"the scenario preset 'paper' has changed since the sweep .* started \(sha256 000000000000 then", line
    ), line


def test_another_design_is_not_resumed_into_and_the_message_names_what_differs(tmp_path, cli_main, refused):
    out = tmp_path / "s"
    _small_sweep(cli_main, out)
    line = refused("sweep", "--rho=0,2", *ONE, "--out", out, keep=[out])
    assert re.search(
        r"holds a different sweep \(rhos \[0\.0, 1\.0\] there, \[0\.0, 2\.0\] here; see '.*_sweep\.json'\); to start fresh",
        line,
    ), line


def test_a_manifest_from_before_inputs_were_recorded_resumes_with_a_note(tmp_path, cli_main):
    out = tmp_path / "s"
    _small_sweep(cli_main, out)
    m = json.loads((out / "_sweep.json").read_text())
    rows = read_results(out)
    (out / "_sweep.json").write_text(json.dumps({k: v for k, v in m.items() if k not in ("inputs", "n_runs")}))
    r = cli_main("sweep", "--rho=0,1", *ONE[:-1], "--out", out)
    assert r.rc == 0 and "note: " in r.err and "recorded from now on" in r.err, r.err
    assert json.loads((out / "_sweep.json").read_text()) == m  # the inputs are pinned now
    pd.testing.assert_frame_equal(read_results(out), rows)


def test_a_corrupt_manifest_is_refused_and_kept(tmp_path, cli_main, refused):
    out = tmp_path / "s"
    _small_sweep(cli_main, out)
    (out / "_sweep.json").write_text('{"preset": "pap')
    line = refused("sweep", "--rho=0,1", *ONE, "--out", out, keep=[out])
    assert re.search(r"'.*_sweep\.json' is not a sweep manifest \(JSONDecodeError\); to start fresh", line), line


def test_results_without_a_manifest_are_not_resumed_into(tmp_path, cli_main, refused):
    out = tmp_path / "s"
    _small_sweep(cli_main, out)
    (out / "_sweep.json").unlink()
    line = refused("sweep", "--rho=0,1", *ONE, "--out", out, keep=[out])
    assert "holds sweep results but no _sweep.json" in line, line


def test_parquet_rows_the_sweep_did_not_write_are_never_folded_in(tmp_path, files, refused):
    """Before: a file with a run_id column was read as results, compacted into the sweep's
    file and deleted."""
    out = tmp_path / "s"
    out.mkdir()
    pd.DataFrame({"run_id": ["mine-1", "mine-2"], "value": [1.0, 2.0]}).to_parquet(out / "mine.parquet")
    line = refused("sweep", "--rho=0", *ONE, "--out", out, keep=[out])
    assert re.search(
        r"'.*s' holds Parquet files no sweep wrote \('mine\.parquet'\); a sweep would read them as its results", line
    ), line


def test_demos_never_overwrites_its_input(tmp_path, refused):
    mine = tmp_path / "mine.csv"
    generate_demonstrations(2, seed=5).to_csv(mine, index=False)
    line = refused("demos", "--demos", mine, "--out", mine, keep=[tmp_path])
    assert "is the input --demos" in line and "an output never overwrites an input" in line, line


def test_demos_with_demos_and_out_writes_that_set_not_a_generated_one(tmp_path, cli_main):
    """Before: --demos was ignored and --out received a synthetic set."""
    mine = tmp_path / "mine.csv"
    generate_demonstrations(3, seed=5).to_csv(mine, index=False)
    assert cli_main("demos", "--demos", mine, "--out", tmp_path / "mine.parquet", "--quiet").rc == 0
    pd.testing.assert_frame_equal(read_demonstration_table(tmp_path / "mine.parquet"), read_demonstration_table(mine))


def test_train_never_overwrites_its_demonstrations(tmp_path, refused):
    mine = tmp_path / "mine.csv"
    generate_demonstrations(2, seed=5).to_csv(mine, index=False)
    (tmp_path / "link.csv").symlink_to(mine)  # the same file under another name counts too
    for out in (mine, tmp_path / "link.csv"):
        line = refused("train", "--demos", mine, "--out", out, keep=[tmp_path])
        assert "is the input --demos" in line, line


@pytest.mark.parametrize("name", ["model.csv", "model", "model.npz.bak"])
def test_train_refuses_an_output_that_is_not_a_model_file(tmp_path, name, refused):
    (tmp_path / name).write_text("a user's file")
    line = refused("train", "--out", tmp_path / name, keep=[tmp_path])
    assert re.search(r"unsupported output type '(\.csv|\(none\)|\.bak)' \(expected \.npz\) for --out", line), line


def test_simulate_checks_every_output_before_the_run(tmp_path, monkeypatch, refused):
    """Before: --plot nodir/p.png failed after replay.html and the samples were written."""
    from drake_duallqr.rig import Rig

    monkeypatch.chdir(tmp_path)
    (tmp_path / "replay.html").write_text("an earlier replay")
    monkeypatch.setattr(Rig, "run", lambda *a, **k: pytest.fail("simulated before checking the outputs"))
    line = refused("simulate", "--out", "s.parquet", "--plot", "nodir/p.png", keep=[tmp_path])
    assert "cannot write --plot 'nodir/p.png': the directory 'nodir' does not exist" in line, line


@pytest.mark.parametrize(
    "option, name",
    [("--out", "samples.csv"), ("--plot", "plot.jpg"), ("--record", "replay")],
    ids=["samples_csv", "plot_jpg", "record_no_suffix"],
)
def test_simulate_refuses_an_output_of_another_type(tmp_path, monkeypatch, refused, option, name):
    """Before: --out samples.csv received Parquet bytes, over the user's CSV."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).write_text("a user's file")
    line = refused("simulate", "--no-replay" if option != "--record" else "--axis=none", option, name, keep=[tmp_path])
    assert re.search(rf"unsupported output type '[^']*' \(expected [.a-z ]+\) for {option} '{name}'", line), line


def test_two_outputs_of_one_command_may_not_be_one_file(tmp_path, monkeypatch, refused):
    """``execute --out run.parquet --commands run.parquet``: the commands would replace the
    samples (after the arm had moved)."""
    monkeypatch.chdir(tmp_path)
    line = refused("execute", "--dry-run", "--out", "run.parquet", "--commands", "./run.parquet", keep=[tmp_path])
    assert line.endswith("--commands and --out are the same file 'run.parquet': one would overwrite the other"), line


def test_grasp_runs_a_repeated_rho_once():
    assert check_options([-1.2, -1.2, -0.0, 0.0], 2, "dual") == (-1.2, 0.0)


def test_ablation_runs_a_repeated_variant_once():
    name = "kinematic 6 Hz (paper preset)"
    assert len(ablation_tasks([name, name])) == len(ablation_tasks([name])) == 2  # dual and inf


def test_the_quick_preset_keeps_its_run_ids():
    """Two-decimal rhos keep their old ids, so results written before resume."""
    spec = sweep_spec("quick")
    assert run_id("paper", "dual", -1.5, "x", "high", "central") == "paper|dual|-1.50|x|high|central"
    assert {run_id("paper", "inf", r, "none", "none", "y+") for r in spec.rhos} == {
        "paper|inf|-1.50|none|none|y+",
        "paper|inf|+0.00|none|none|y+",
        "paper|inf|+1.50|none|none|y+",
    }
    # Distinct floats, distinct ids, each reading back as its value (tests/reliability/test_run_ids.py: all of them).
    a, b = (run_id("paper", "dual", r, "x", "high", "central").split("|")[2] for r in (0.1 + 0.2, 0.3))
    assert a != b and float(a) == 0.1 + 0.2 and float(b) == 0.3
