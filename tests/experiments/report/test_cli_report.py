"""``duallqr report``: the one command line of the report (cli.cmd_report)."""

import json

import pandas as pd
import pytest

from drake_duallqr.cli import main


def run(capsys, *args):
    rc = main(["report", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_report_writes_beside_the_data_and_keeps_the_dataset(capsys, results_dir):
    rc, out, err = run(capsys, results_dir)
    assert rc == 0, err
    assert out == "chosen rho: dual 0, inf 0, single -0.3\n"  # the result; what was written is a note on stderr
    # The synthetic sweep has 2 goals: one warning that its groups are smaller than the
    # paper's protocol, then the note of what was written.
    caveat, wrote = err.splitlines()
    assert caveat.startswith("duallqr report: warning: small sample: ") and "against 11" in caveat
    assert wrote.startswith(f"wrote the report to {results_dir / '_report'}: ")
    assert "table1.tex" in err and "summary.json" in err
    assert len(pd.read_parquet(results_dir)) == 570


def test_rotation_metric_spelling_of_the_old_entry_point_and_json(capsys, results_dir, tmp_path):
    rc, out, err = run(capsys, results_dir, "--out", tmp_path / "rep", "--rotation-metric", "rotation_chord", "--json")
    assert rc == 0, err
    summary = json.loads(out)
    assert summary["rotation_metric"] == "rotation_chord" and summary["chosen_rho"]["single"] == -0.3
    assert (tmp_path / "rep" / "table1.md").is_file()


def test_report_errors_are_one_line(capsys, results_dir, tmp_path):
    rc, out, err = run(capsys, tmp_path / "absent")
    assert rc == 1 and err.strip().count("\n") == 0
    assert err.startswith("duallqr report: error: results not found:")
    rc, out, err = run(capsys, results_dir, "--out", results_dir / "report")
    assert rc == 1 and err.strip().count("\n") == 0 and "choose a name starting with '_'" in err
    with pytest.raises(SystemExit) as exit_:
        run(capsys, results_dir, "--rotation", "degrees")
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and "invalid choice: 'degrees'" in err
