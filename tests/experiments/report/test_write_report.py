"""The report files end to end (report.write_report), and the results staying a dataset."""

import json

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.experiments import paper_results as P
from drake_duallqr.experiments.report.write_report import REPORT_FILES, _check_out_dir, default_report_dir, write_report
from drake_duallqr.protocol import CONTROLLER_LABELS


def test_write_report_end_to_end(tmp_path, synthetic):
    df = synthetic()
    df.loc[0, "status"] = "error"
    df.loc[1, ["accuracy", "translation_m", "rotation_rad", "rotation_chord"]] = np.nan
    df.loc[1, "status"] = "nan"
    path = tmp_path / "results.parquet"
    df.to_parquet(path)
    out = tmp_path / "report"
    summary = write_report(path, out, rotation_metric="rotation_chord")

    assert sorted(p.name for p in out.iterdir()) == sorted(REPORT_FILES)  # and no temporary left
    for name in REPORT_FILES:
        assert (out / name).stat().st_size > 0, name
    assert summary["chosen_rho"] == {"dual": 0.0, "inf": 0.0, "single": -0.3}
    assert summary["selection"]["hardest_group"]["single"]["rho"] == 0.3
    assert summary["counts"]["excluded"] == 2 and summary["counts"]["usable"] == len(df) - 2
    assert json.loads((out / "summary.json").read_text()) == summary
    assert len(summary["comparison"]) == 63 and len(summary["table1"]) == 63
    assert summary["at_paper_rho"] is None  # our rhos are the paper's

    side = (out / "table1_vs_paper.md").read_text()
    for (g, m, metric), c in P.TABLE1.items():
        dm, ds = {"accuracy": (2, 2)}.get(metric, (2, 3))
        cell = f"{c.mean:.{dm}f}±{c.sd:.{ds}f}"
        prefix = f"| {P.GROUP_LABELS[g]} | {CONTROLLER_LABELS[m]} | {metric} |"
        rows = [line for line in side.splitlines() if line.startswith(prefix)]
        assert len(rows) == 1 and cell in rows[0] and f"<sup>{c.letters}</sup>" in rows[0], (prefix, rows)
    assert "Our selected rhos are the paper's." in side

    tex = (out / "table1.tex").read_text()
    assert "\\toprule" in tex and "\\bottomrule" in tex and tex.count("\\midrule") == 7
    assert "\\multirow[t]{3}{*}{High, Orientation}" in tex
    assert (out / "table1.md").read_text().count("| DualLQR |") == 7
    head = (out / "headline.md").read_text()
    assert "mean over the oscillation groups g of (mean_dual(g) - mean_other(g)) / mean_other(g) * 100" in head
    assert "| translation | InfLQR |" in head
    assert (out / "claims.md").read_text().count("- **") == 5
    report = (out / "report.md").read_text()
    assert "2 excluded" in report and "error 1" in report and "nan 1" in report


def test_write_report_at_other_rhos_adds_the_papers_rhos(tmp_path, synthetic):
    df = synthetic()
    # Shift dual's high-orientation threshold so our rule picks 0.3 instead of 0.0.
    sel = (df.controller == "dual") & (df.amplitude_level == "high") & df.axis.isin(["roll", "pitch", "yaw"])
    df.loc[sel & (df.rho == 0.3), "accuracy"] = 0.95
    path = tmp_path / "results.parquet"
    df.to_parquet(path)
    summary = write_report(path, tmp_path / "out")
    assert summary["chosen_rho"]["dual"] == 0.3
    assert summary["at_paper_rho"] is not None and len(summary["at_paper_rho"]["comparison"]) == 63
    side = (tmp_path / "out" / "table1_vs_paper.md").read_text()
    assert "## At the paper's rhos (dual 0, inf 0, single -0.3)" in side
    assert "## At the paper's rhos (dual 0, inf 0, single -0.3)" in (tmp_path / "out" / "headline.md").read_text()
    assert "chord" in (tmp_path / "out" / "headline.md").read_text()
    # The claims too, at both: ours first, then the paper's, five each.
    claims = (tmp_path / "out" / "claims.md").read_text()
    ours, paper = claims.split("## At the paper's rhos (dual 0, inf 0, single -0.3)")
    assert (
        "## At our selected rhos (dual 0.3, inf 0, single -0.3)" in ours
        and ours.count("- **") == paper.count("- **") == 5
    )
    assert claims.count("# Qualitative claims") == 1 and len(summary["at_paper_rho"]["claims"]) == 5
    assert "rho 0.3" in ours and "rho 0;" in paper  # claim (a) names DualLQR's rho
    # Without the paper's rhos in the sweep there is nothing to repeat.
    df[df.rho != 0.0].to_parquet(path)
    write_report(path, tmp_path / "out2")
    assert "lacks some of the paper's rhos" in (tmp_path / "out2" / "table1_vs_paper.md").read_text()


def test_results_stay_a_parquet_dataset_after_the_report(results_dir, synthetic):
    before = pd.read_parquet(results_dir)
    write_report(results_dir)  # the default: RESULTS/_report
    assert default_report_dir(results_dir) == results_dir / "_report"
    assert sorted(p.name for p in (results_dir / "_report").iterdir()) == sorted(REPORT_FILES)
    after = pd.read_parquet(results_dir)
    pd.testing.assert_frame_equal(after, before)
    assert len(after) == len(synthetic())
    # A report of one file goes beside it, under a name a reader of that directory skips.
    assert default_report_dir(results_dir / "part-0.parquet") == results_dir / "_part-0_report"


def test_a_report_inside_the_results_under_a_visible_name_is_refused(results_dir):
    for name in ("report", "", "sub/report"):
        with pytest.raises(ValueError, match=r"inside the results directory .* choose a name starting with '_'"):
            write_report(results_dir, results_dir / name)
    assert not (results_dir / "report").exists()
    # Below a hidden directory is hidden too, as for pyarrow; outside is always fine.
    for ok in (results_dir / "sub" / "_chord", results_dir / ".r", results_dir.parent / "report"):
        _check_out_dir(results_dir, ok)


def test_write_report_rejects_bad_input_before_writing(tmp_path, results_dir, synthetic):
    with pytest.raises(ValueError, match="rotation_metric must be one of"):
        write_report(results_dir, tmp_path / "out", rotation_metric="deg")
    df = synthetic().assign(status="error")
    df.to_parquet(tmp_path / "bad.parquet")
    with pytest.raises(ValueError, match="none of 570 runs is usable"):
        write_report(tmp_path / "bad.parquet", tmp_path / "out")
    assert not (tmp_path / "out").exists()
