"""Table 1 under both conventions, four columns per cell (report.conventions_table1)."""

import numpy as np
import pandas as pd

from drake_duallqr.experiments.paper_results import CHOSEN_RHO, paper_table1
from drake_duallqr.experiments.report.conventions_table1 import (
    FOUR_COLUMNS,
    format_four_columns_latex,
    format_four_columns_markdown,
    four_columns,
)
from drake_duallqr.experiments.report.table1 import table1
from drake_duallqr.experiments.results import add_oscillation


def _pair(synthetic):
    paper = add_oscillation(synthetic())
    authors = paper.copy()
    # The authors' set: every accuracy 0.05 lower, InfLQR's translation 0.1 m longer.
    authors["accuracy"] -= 0.05
    authors.loc[authors["controller"] == "inf", "translation_m"] += 0.1
    return paper, authors


def test_columns_are_the_published_cell_and_each_sets_table1(synthetic):
    paper, authors = _pair(synthetic)
    t = four_columns(paper, authors)
    assert list(t.columns) == FOUR_COLUMNS and len(t) == 63
    pub = paper_table1()
    np.testing.assert_array_equal(t["paper_mean"], pub["mean"])
    for prefix, runs in (("ours_paper", paper), ("ours_authors", authors)):
        own = table1(runs, CHOSEN_RHO).set_index(["oscillation", "controller", "metric"])
        got = t.set_index(["oscillation", "controller", "metric"]).loc[own.index]
        np.testing.assert_allclose(got[f"{prefix}_mean"], own["mean"], rtol=0, atol=0)
        assert list(got[f"{prefix}_letters"]) == list(own["letters"])
    acc, tr = t[t["metric"] == "accuracy"], t[t["metric"] == "translation"]
    np.testing.assert_allclose(acc["diff"], -0.05, atol=1e-12)
    np.testing.assert_allclose(tr.loc[tr["controller"] == "inf", "diff"], 0.1, atol=1e-12)
    np.testing.assert_allclose(tr.loc[tr["controller"] != "inf", "diff"], 0.0, atol=1e-12)


def test_markdown_and_latex(synthetic):
    paper, authors = _pair(synthetic)
    t = four_columns(paper, authors)
    md = format_four_columns_markdown(t)
    assert (
        md.count("### ") == 3
        and md.count("| paper | ours, paper conventions | ours, authors conventions | authors - paper |") == 3
    )
    rows = [line for line in md.splitlines() if line.startswith("| none |")]
    # published accuracy of DualLQR without oscillation, then ours, then the difference
    assert rows[0].startswith(
        "| none | DualLQR | **0.96±0.11**<sup>a</sup> | **0.95±0.01**<sup>a</sup> | **0.90±0.01**<sup>a</sup> |"
    ) and rows[0].endswith("| -0.05 |")
    tex = format_four_columns_latex(t)
    assert tex.count("\\\\") == 2 + 21 and "0.96 &" in tex and "-0.05" in tex


def test_a_missing_set_gives_na_cells(synthetic):
    paper, _ = _pair(synthetic)
    t = four_columns(paper, paper[paper["controller"] != "single"])
    single = t[t["controller"] == "single"]
    assert single["ours_authors_mean"].isna().all() and single["diff"].isna().all()
    assert "n/a" in format_four_columns_markdown(t)
    assert pd.notna(t.loc[t["controller"] == "dual", "diff"]).all()
