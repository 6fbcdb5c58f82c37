"""Table 1, the side-by-side with the paper and the headline percentages (report.table1)."""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.experiments import paper_results as P
from drake_duallqr.experiments.report.table1 import (
    compare_with_paper,
    headline,
    headline_percentages,
    protocol_group_size,
    small_sample_caveat,
    table1,
)
from drake_duallqr.experiments.results import add_oscillation
from drake_duallqr.protocol import CONTROLLERS


def test_table1_cells_are_groupby_mean_and_std(synthetic):
    df = add_oscillation(synthetic())
    chosen = {"dual": 0.0, "inf": 0.3, "single": -0.3}
    tab = table1(df, chosen, rotation_metric="rotation_chord")
    assert len(tab) == 7 * 3 * 3
    at = pd.concat([df[(df.controller == m) & np.isclose(df.rho, r)] for m, r in chosen.items()])
    for metric, col in (("accuracy", "accuracy"), ("translation", "translation_m"), ("rotation", "rotation_chord")):
        expected = at.groupby(["oscillation", "controller"])[col].agg(["mean", "std", "count"])
        got = tab[tab.metric == metric].set_index(["oscillation", "controller"])
        assert set(got.index) == set(expected.index)
        np.testing.assert_allclose(got.loc[expected.index, "mean"], expected["mean"], rtol=1e-12)
        np.testing.assert_allclose(got.loc[expected.index, "sd"], expected["std"], rtol=1e-12)
        np.testing.assert_array_equal(got.loc[expected.index, "n"], expected["count"])
    assert set(tab["rho"][tab.controller == "inf"]) == {0.3}
    # Bold = shares a letter with the best; the best carries "a".
    for (_, _), cell in tab.groupby(["oscillation", "metric"]):
        best = cell[cell["best"]].iloc[0]
        assert "a" in best["letters"] and best["bold"]
        for row in cell.itertuples():
            assert row.bold == bool(set(row.letters) & set(best["letters"]))


def test_table1_letters_follow_tukey_on_clear_cases(synthetic):
    df = add_oscillation(synthetic(goals=("central", "x+", "x-", "y+")))
    tab = table1(df, {"dual": 0.0, "inf": 0.0, "single": -0.3}).set_index(["oscillation", "controller", "metric"])
    # High position translation: dual 0.96, inf 1.00, single 1.50 m (noise 0.01) -> a, b, c.
    hp = [tab.loc[("high, position", m, "translation"), "letters"] for m in CONTROLLERS]
    assert hp == ["a", "b", "c"]
    assert tab.loc[("high, position", "single", "translation"), "bold"] == False  # noqa: E712


def test_table1_method_without_runs_in_a_group(synthetic):
    df = add_oscillation(synthetic())
    df = df[~((df.controller == "inf") & (df.oscillation == "none"))]
    tab = table1(df, {"dual": 0.0, "inf": 0.0, "single": -0.3}).set_index(["oscillation", "controller", "metric"])
    cell = tab.loc[("none", "inf", "accuracy")]
    assert cell["n"] == 0 and np.isnan(cell["mean"]) and cell["letters"] == "" and not cell["bold"]
    assert tab.loc[("none", "dual", "accuracy"), "n"] == 2  # one still oscillation x two goals


def test_compare_with_paper_lists_every_cell_and_the_differences():
    paper = P.paper_table1()
    fake = paper.assign(column="x", rho=paper.controller.map(P.CHOSEN_RHO), n=10, best=False)
    key = (fake.oscillation == "high, orientation") & (fake.controller == "inf") & (fake.metric == "accuracy")
    fake.loc[key, ["mean", "letters", "bold"]] = [0.66, "a", True]  # paper: 0.55, b, not bold
    cmp = compare_with_paper(fake)
    assert len(cmp) == 63
    row = cmp[(cmp.oscillation == "high, orientation") & (cmp.controller == "inf") & (cmp.metric == "accuracy")].iloc[0]
    assert row["diff"] == pytest.approx(0.11) and row["rel_diff_pct"] == pytest.approx(20.0)
    assert not row["letters_match"] and not row["bold_match"]
    others = cmp.drop(index=row.name)
    np.testing.assert_allclose(others["diff"], 0.0)
    assert others["letters_match"].all() and others["bold_match"].all()
    partial = compare_with_paper(fake[fake.oscillation != "none"])
    assert len(partial) == 63 and partial["ours_mean"].isna().sum() == 9
    assert not partial.loc[partial.ours_mean.isna(), "bold_match"].any()
    assert not partial.loc[partial.ours_mean.isna(), "letters_match"].any()


def test_headline_on_a_constructed_table():
    rows = []
    for g in P.OSCILLATION_GROUPS:
        for m, v in (("dual", 1.1), ("inf", 1.0), ("single", 2.2)):
            for metric in P.METRICS:
                rows.append({"oscillation": g, "controller": m, "metric": metric, "mean": v})
    hl = headline(pd.DataFrame(rows)).set_index(["metric", "other"])
    assert hl.loc[("accuracy", "inf"), "ours_pct"] == pytest.approx(10.0)
    assert hl.loc[("rotation", "single"), "ours_pct"] == pytest.approx(-50.0)
    assert hl.loc[("translation", "inf"), "paper_pct"] == -3.9
    assert (hl["n_groups"] == 7).all()


def test_headline_averages_over_groups_where_both_exist():
    rows = [
        {"oscillation": "none", "controller": "dual", "metric": "accuracy", "mean": 1.0},
        {"oscillation": "none", "controller": "inf", "metric": "accuracy", "mean": 0.8},
        {"oscillation": "high, position", "controller": "dual", "metric": "accuracy", "mean": 0.9},
        {"oscillation": "high, position", "controller": "inf", "metric": "accuracy", "mean": 0.6},
        {"oscillation": "high, orientation", "controller": "dual", "metric": "accuracy", "mean": 0.5},
    ]
    pct = headline_percentages(pd.DataFrame(rows))
    assert pct[("accuracy", "inf")] == (pytest.approx((25.0 + 50.0) / 2), 2)
    assert np.isnan(pct[("accuracy", "single")][0]) and pct[("accuracy", "single")][1] == 0


def test_a_group_smaller_than_the_papers_protocol_is_one_caveat_line(synthetic):
    assert (protocol_group_size("none"), protocol_group_size("high, orientation")) == (11, 33)
    df = add_oscillation(synthetic())  # 2 goals: 2 runs without oscillation, 6 per other group
    caveat = small_sample_caveat(table1(df, {"dual": 0.0, "inf": 0.3, "single": -0.3}))
    assert caveat.startswith("caveat: small sample: 21 group(s)") and "\n" not in caveat
    assert "the smallest: 2 runs of" in caveat and "'none', against 11" in caveat
    full = pd.DataFrame({"oscillation": ["none", "high, position"], "controller": ["dual", "dual"], "n": [11, 33]})
    assert small_sample_caveat(full) == ""
