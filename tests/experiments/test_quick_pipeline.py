"""The quick preset end to end, as a user runs it: duallqr sweep -> duallqr report."""

import json
import subprocess
import sys

import pandas as pd


def cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *args], capture_output=True, text=True, timeout=600
    )


def test_quick_sweep_then_report(tmp_path):
    out = tmp_path / "quick"
    r = cli("sweep", "--preset", "quick", "--workers", "2", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["runs"] == summary["ran"] == 54
    before = pd.read_parquet(out)
    r = cli("report", str(out), "--json")  # into out/_report, beside the data
    assert r.returncode == 0, r.stderr
    rep = out / "_report"
    for name in (
        "fig_accuracy_distance.png",
        "table1.md",
        "table1.tex",
        "table1_vs_paper.md",
        "headline.md",
        "claims.md",
        "summary.json",
    ):
        assert (rep / name).stat().st_size > 0, name
    table = (rep / "table1.md").read_text()
    assert all(m in table for m in ("DualLQR", "InfLQR", "Single LQR"))
    # The results are still a Parquet dataset.
    pd.testing.assert_frame_equal(pd.read_parquet(out), before)
    # Rerunning the sweep finds everything done.
    r = cli("sweep", "--preset", "quick", "--workers", "2", "--out", str(out), "--json")
    assert json.loads(r.stdout.strip().splitlines()[-1])["skipped"] == 54
