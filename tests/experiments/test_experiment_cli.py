"""``duallqr grasp | ablation | beyond``: the CLI parses, calls the library and prints."""

import functools
import json

import pytest

from drake_duallqr.cli import main
from drake_duallqr.experiments import beyond
from drake_duallqr.experiments.paper_results import GRASP


@pytest.fixture
def cli(capfd):
    def run(*args):
        capfd.readouterr()
        rc = main([str(a) for a in args])
        out, err = capfd.readouterr()
        return rc, out, err

    return run


def test_grasp_writes_trials_figures_and_summary(tmp_path, cli):
    rc, out, err = cli("grasp", "--rho=-1.2", "--trials", "1", "--workers", "1", "--out", tmp_path, "--quiet")
    assert rc == 0, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["attempts"] == 1 and summary["trials_file"] == str(tmp_path / "trials.parquet")
    assert [p.split("/")[-1] for p in summary["figures"]] == [
        "grasp_boxplots.png",
        "grasp_vs_paper.png",
        "grasp_contacts.png",
        "grasp_approach_rho-1.2.png",
    ]
    assert (
        summary["latency_model"] == "chain" and "contacts" in out.splitlines()[0] and "bounces" in out.splitlines()[0]
    )
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left
    assert (
        f"paper {GRASP['successes']}/{GRASP['attempts']}, 99 %" in out
        and f"paper {GRASP['fastest_rho']:g}, {GRASP['fastest_time_s']:g} s" in out
    )
    assert out.splitlines()[2].split()[:2] == ["-1.2", "1/1" if summary["successes"] else "0/1"]


def test_ablation_runs_one_variant_and_prints_its_table(tmp_path, cli):
    rc, out, err = cli("ablation", tmp_path, "--variant", "kinematic 6 Hz (paper preset)", "--workers", "1", "--quiet")
    assert rc == 0, err
    assert out == (tmp_path / "ablation.md").read_text()
    assert "| kinematic 6 Hz (paper preset) | orientation |" in out and "Runs per variant: 42" in out


def test_an_unknown_ablation_variant_is_one_line(tmp_path, cli):
    rc, out, err = cli("ablation", tmp_path, "--variant", "warp drive")
    assert (
        rc == 1
        and err.startswith("duallqr ablation: error: unknown ablation variants ['warp drive']")
        and len(err.strip().splitlines()) == 1
    )


def test_beyond_prints_both_tables(tmp_path, cli, monkeypatch):
    # The full measurement is 108 runs; the CLI's part (parse, call, print) is the same on a
    # small one (test_beyond.py runs the grasp part).
    small = functools.partial(
        beyond.run_beyond, paper={"latencies": (0.045,), "axes": ("x",), "goals": ("central",)}, grasp={"rhos": ()}
    )
    monkeypatch.setattr(beyond, "run_beyond", small)
    rc, out, err = cli("beyond", tmp_path, "--workers", "2", "--quiet")
    assert rc == 0, err
    assert {p.name for p in tmp_path.iterdir()} == {"latency_paper.parquet", "latency_grasp.parquet"}
    assert "position" in out and "time_to_grasp_s" in out and out.count("True") == 1
